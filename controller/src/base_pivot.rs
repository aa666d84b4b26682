//! `base_pivot`: move the pivot of a model's base coordinates without moving
//! the robot (e.g. a floor-level spring base's axes 0.3 m higher), so the
//! sensitivity of a finding to the base's geometry can be studied with the
//! same URDF.
//!
//! For base joints declared in the variant, every declared pivot moves by
//! the offset p. For base joints in the URDF (the tree's first joints), the
//! first base joint's origin moves by p (its parent is the root, whose frame
//! is the world), which moves the whole chain; the link the last base joint
//! carries then takes −R_Lᵀ p (R_L its orientation in the root frame at
//! q = 0, the product of the base joints' origin rotations) on its inertia's
//! origin and on the origins of its child joints, so every body below it
//! stays where it was. The base links themselves (fillers and the carried
//! link's frame) move with the pivot.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Vector3};

use crate::model::rpy_to_matrix;
use crate::virtual_base::DeclaredBase;

/// Move every declared pivot by `p`.
pub(crate) fn shift_declared(declared: &mut [DeclaredBase], p: [f64; 3]) {
    for d in declared.iter_mut() {
        d.pivot += Vector3::from(p);
    }
}

/// Move the pivot of the URDF's base joints `urdf_base` (root-most first) by `p`.
pub(crate) fn shift_urdf(robot: &mut urdf_rs::Robot, urdf_base: &[String], p: [f64; 3]) -> Result<(), String> {
    let p = Vector3::from(p);
    let Some(first) = urdf_base.first() else {
        return Err("the model has no base coordinates to move".into());
    };
    let mut R = Matrix3::identity();
    let mut carried = String::new();
    for name in urdf_base {
        let j = robot.joints.iter().find(|j| &j.name == name).ok_or_else(|| format!("no URDF joint `{name}`"))?;
        R *= rpy_to_matrix(*j.origin.rpy);
        carried = j.child.link.clone();
    }
    let j0 = robot.joints.iter_mut().find(|j| &j.name == first).expect("found above");
    for i in 0..3 {
        j0.origin.xyz.0[i] += p[i];
    }
    let back = -(R.transpose() * p);
    for j in robot.joints.iter_mut().filter(|j| j.parent.link == carried) {
        for i in 0..3 {
            j.origin.xyz.0[i] += back[i];
        }
    }
    if let Some(l) = robot.links.iter_mut().find(|l| l.name == carried) {
        for i in 0..3 {
            l.inertial.origin.xyz.0[i] += back[i];
        }
    }
    Ok(())
}
