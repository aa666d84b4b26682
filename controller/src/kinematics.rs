//! Forward kinematics: joint transforms `X_up`, body poses in the world, link
//! frames and the centre of mass.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Unit, Vector3, Vector6};

use crate::data::{check, Data};
use crate::model::{Body, JointType, Model};
use crate::spatial::{cross3, SpatialInertia, Transform};

impl Body {
    /// Motion subspace `S` (body frame).
    #[inline]
    pub fn S(&self) -> Vector6<f64> {
        let a = self.axis;
        match self.joint_type {
            JointType::Revolute => Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0),
            JointType::Prismatic => Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z),
        }
    }

    /// Joint transform `X_J(q)`: from the joint frame at q = 0 to the body frame.
    #[inline(always)]
    pub fn X_J(&self, q: f64) -> Transform {
        match self.joint_type {
            JointType::Revolute => Transform::rotation(&Unit::new_unchecked(self.axis), q),
            JointType::Prismatic => Transform::translation(self.axis * q),
        }
    }

    /// `X_up(q) = X_J(q) X_tree`: from the parent body's frame to this body's.
    #[inline(always)]
    pub fn X_up(&self, q: f64) -> Transform {
        self.X_J(q).compose(&self.X_tree)
    }
}

/// `S_iᵀ f` for a motion subspace stored as an axis.
#[inline]
pub(crate) fn s_dot(body: &Body, f: &Vector6<f64>) -> f64 {
    let a = body.axis;
    match body.joint_type {
        JointType::Revolute => a.x * f[0] + a.y * f[1] + a.z * f[2],
        JointType::Prismatic => a.x * f[3] + a.y * f[4] + a.z * f[5],
    }
}

/// `S_iᵀ (I [0; a])` for a purely linear acceleration a: `axisᵀ (h × a)`
/// (revolute) or `axisᵀ (m a)` (prismatic), the non-zero terms of
/// `s_dot(body, &I.mul_motion(&[0; a]))`.
#[inline]
pub(crate) fn s_dot_inertia_linear(body: &Body, I: &SpatialInertia, a: &Vector3<f64>) -> f64 {
    let x = body.axis;
    let f = match body.joint_type {
        JointType::Revolute => cross3(&I.h, a),
        JointType::Prismatic => Vector3::new(I.m * a.x, I.m * a.y, I.m * a.z),
    };
    x.x * f.x + x.y * f.y + x.z * f.z
}

/// `S_i · qd`.
#[inline]
pub(crate) fn s_mul(body: &Body, qd: f64) -> Vector6<f64> {
    let a = body.axis * qd;
    match body.joint_type {
        JointType::Revolute => Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0),
        JointType::Prismatic => Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z),
    }
}

/// Compute `X_up[i] = X_J(q_i) X_tree[i]` for every body (full coordinates).
#[inline]
pub fn update_joint_transforms(model: &Model, data: &mut Data, q: &[f64]) {
    for (i, body) in model.bodies.iter().enumerate() {
        data.X_up[i] = body.X_up(q[i]);
    }
}

/// Forward kinematics in full coordinates: `X_up`, `X_world`, the total mass
/// and the centre of mass (world frame).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) {
    check(model, data, &[("q", q.len(), model.nq_full())]);
    update_joint_transforms(model, data, q);
    let mut mass = 0.0;
    let mut mc = Vector3::zeros();
    for (i, body) in model.bodies.iter().enumerate() {
        data.X_world[i] = match body.parent {
            Some(p) => data.X_up[i].compose(&data.X_world[p]),
            None => data.X_up[i],
        };
        let (R, p) = data.X_world[i].pose();
        mass += body.inertia.m;
        mc += body.inertia.m * p + R * body.inertia.h;
    }
    data.mass = mass;
    data.com = if mass > 0.0 { mc / mass } else { Vector3::zeros() };
}

/// Pose `(R_WF, p_WF)` of a URDF link frame in the world, after
/// [`forward_kinematics`]. Panics clearly when `data` was not made for `model`.
pub fn frame_pose(model: &Model, data: &Data, frame: &crate::model::Frame) -> (Matrix3<f64>, Vector3<f64>) {
    check(model, data, &[]);
    let X_WF = match frame.body {
        Some(b) => frame.X_body.compose(&data.X_world[b]),
        None => frame.X_body,
    };
    X_WF.pose()
}
