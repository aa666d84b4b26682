//! The `rapier` plant: a rapier3d-f64 reduced-coordinate multibody built from
//! the truth model's tree; rapier computes the dynamics itself.
//!
//! Construction, per body i of the model (one moving joint each):
//! - a dynamic rigid body whose frame is the model's body frame, no collider,
//!   sleeping off, with mass properties from the model's spatial inertia:
//!   the inertia about the CoM is diagonalised here (nalgebra's symmetric
//!   eigen-decomposition, right-handed) and given to rapier as principal
//!   moments and frame (`with_principal_inertia_frame`), because
//!   `with_inertia_matrix` mis-handles some diagonal tensors in 0.36;
//! - a multibody joint from the parent body (or a fixed world body) with
//!   `local_frame1 = (p_tree, R_tree·R_a)`, `local_frame2 = (0, R_a)`, where
//!   `(R_tree, p_tree)` is `X_tree`'s pose and `R_a` the minimal rotation taking
//!   x to the joint axis; the joint's free axis is rapier's x (angular for
//!   revolute, linear for prismatic), so rapier's joint coordinate equals q_i;
//! - rapier's default multibody damping (0.1 per DOF) is zeroed, CCD is off,
//!   no joint limits, motors or springs: every joint force is explicit.
//!
//! Each plant step evaluates the generalised forces τ (actuation, friction,
//! base springs, cables; see `simulated::Forces`) at the current state and
//! applies τ_i as equal and opposite body torques ±τ_i·a_W about the joint
//! axis on child and parent (forces along the axis at the child origin for
//! prismatic joints), which yields exactly τ_i on joint i and nothing
//! elsewhere; all user forces are reset first. The torques are held over
//! rapier's `substeps` (its integrator is first order: semi-implicit Euler on
//! velocities with an implicit Coriolis term, then positions).
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, SymmetricEigen, Vector3, Vector6};
use rapier3d_f64::math::{Matrix as RMat, Pose as RPose, Rotation as RRot, Vector as RVec};
use rapier3d_f64::prelude::{
    GenericJoint, JointAxesMask, MassProperties, MultibodyIndex, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};
use rns_controller::kinematics::forward_kinematics;
use rns_controller::model::JointType;
use rns_controller::{Data, Model};

use super::simulated::{start_configuration, Engine, Forces, Simulated};
use super::{PlantError, PlantOptions};

#[inline]
fn rv(v: &Vector3<f64>) -> RVec {
    RVec::new(v.x, v.y, v.z)
}
#[inline]
fn nv(v: RVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}
fn rmat(m: &Matrix3<f64>) -> RMat {
    RMat::from_cols(rv(&m.column(0).into()), rv(&m.column(1).into()), rv(&m.column(2).into()))
}
fn nmat(m: &RMat) -> Matrix3<f64> {
    Matrix3::from_columns(&[nv(m.x_axis), nv(m.y_axis), nv(m.z_axis)])
}
fn rrot(m: &Matrix3<f64>) -> RRot {
    RRot::from_mat3(&rmat(m)).normalize()
}

/// Minimal rotation taking x to the unit `axis`.
fn x_to(axis: &Vector3<f64>) -> Matrix3<f64> {
    match Rotation3::rotation_between(&Vector3::x(), axis) {
        Some(r) => *r.matrix(),
        // Antiparallel: a half turn about z.
        None => Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0),
    }
}

/// One model body as rapier sees it; everything the plant step needs, looked
/// up once at build.
#[derive(Clone, Debug)]
struct Link {
    handle: RigidBodyHandle,
    /// The parent body's index (model order = `RapierEngine::links` order).
    parent: Option<usize>,
    link_id: usize,
    assembly: usize,
    /// The joint coordinate's index in rapier's `coords()`.
    coord: usize,
    prismatic: bool,
    /// The joint axis in the body frame.
    axis: RVec,
}

/// The rapier plant's engine.
pub struct RapierEngine {
    world: PhysicsWorld,
    multibody: MultibodyIndex,
    links: Vec<Link>,
    substeps: usize,
    /// rapier's state after the last step, model full order: the next step's
    /// forces are evaluated on it and `read_state` returns it.
    q: DVector<f64>,
    qd: DVector<f64>,
    /// Workspace: generalised forces, and per body the user force and torque
    /// that realise them.
    tau: DVector<f64>,
    body_force: Vec<RVec>,
    body_torque: Vec<RVec>,
}

/// The rapier plant.
pub type RapierPlant = Simulated<RapierEngine>;

/// Mass properties for rapier from a model body (diagonalised here).
fn mass_properties(inertia: &rns_controller::spatial::SpatialInertia) -> MassProperties {
    let c = inertia.com();
    let Ic = inertia.inertia_about_com();
    let Ic = 0.5 * (Ic + Ic.transpose());
    let eig = SymmetricEigen::new(Ic);
    let mut V = eig.eigenvectors;
    if V.determinant() < 0.0 {
        V.column_mut(2).neg_mut();
    }
    let moments = eig.eigenvalues.map(|e| e.max(0.0));
    MassProperties::with_principal_inertia_frame(rv(&c), inertia.m, rv(&moments), rrot(&V))
}

/// Build the rapier plant at rest at the independent configuration `q0`.
pub fn build(model: &Model, options: &PlantOptions, q0: &[f64]) -> Result<RapierPlant, PlantError> {
    let q_full = start_configuration(model, options, q0)?;
    let n = model.nq_full();
    let mut world = PhysicsWorld::new();
    let g = model.gravity;
    world.gravity = RVec::new(g.x, g.y, g.z);
    world.integration_parameters.dt = options.dt;
    world.integration_parameters.num_solver_iterations = options.substeps;
    world.integration_parameters.max_ccd_substeps = 0;
    world.integration_parameters.normalized_max_linear_velocity = f64::MAX;

    // Body poses at q = 0 (the multibody's forward kinematics moves them to q0).
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &vec![0.0; n]);
    let ground = world.insert_body(RigidBodyBuilder::fixed().can_sleep(false));
    let mut handles = Vec::with_capacity(n);
    for (i, body) in model.bodies.iter().enumerate() {
        let (R, p) = data.X_world[i].pose();
        let rb = RigidBodyBuilder::dynamic()
            .pose(RPose::from_parts(rv(&p), rrot(&R)))
            .additional_mass_properties(mass_properties(&body.inertia))
            .can_sleep(false)
            .build();
        let h = world.insert_body(rb);
        // Without colliders, rapier only folds the additional mass in at the
        // next step; do it now so the mass matrix is right before any step.
        world.bodies[h].recompute_mass_properties_from_colliders(&world.colliders);
        handles.push(h);
    }
    for (i, body) in model.bodies.iter().enumerate() {
        let parent = body.parent.map_or(ground, |p| handles[p]);
        let (R_tree, p_tree) = body.X_tree.pose();
        let R_a = x_to(&body.axis);
        let locked = match body.joint_type {
            JointType::Revolute => JointAxesMask::LOCKED_REVOLUTE_AXES,
            JointType::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
        };
        let mut joint = GenericJoint::new(locked);
        joint.set_local_frame1(RPose::from_parts(rv(&p_tree), rrot(&(R_tree * R_a))));
        joint.set_local_frame2(RPose::from_parts(RVec::ZERO, rrot(&R_a)));
        joint.set_contacts_enabled(false);
        world
            .multibody_joints
            .insert(parent, handles[i], joint, false)
            .ok_or_else(|| PlantError::Build(format!("rapier refused the multibody joint `{}`", body.joint)))?;
    }

    let first = *world
        .multibody_joints
        .rigid_body_link(handles[0])
        .ok_or_else(|| PlantError::Build("rapier built no multibody".into()))?;
    let mb_index = first.multibody;
    {
        // Collapse the root's provisional free joint (the ground is fixed) so
        // that DOF count and assembly ids are final.
        let mb = world.multibody_joints.get_multibody_mut(mb_index).expect("multibody exists");
        mb.forward_kinematics(&world.bodies, false);
    }
    let mut links = Vec::with_capacity(n);
    for (i, body) in model.bodies.iter().enumerate() {
        let id = world
            .multibody_joints
            .rigid_body_link(handles[i])
            .copied()
            .ok_or_else(|| PlantError::Build(format!("body of `{}` is not in the multibody", body.joint)))?;
        if id.multibody != mb_index {
            return Err(PlantError::Build(format!("body of `{}` ended up in a second multibody", body.joint)));
        }
        let mb = world.multibody_joints.get_multibody(mb_index).expect("multibody exists");
        let link = mb.link(id.id).expect("link exists");
        let prismatic = body.joint_type == JointType::Prismatic;
        links.push(Link {
            handle: handles[i],
            parent: body.parent,
            link_id: id.id,
            assembly: link.assembly_id(),
            coord: if prismatic { 0 } else { 3 },
            prismatic,
            axis: rv(&body.axis),
        });
    }
    {
        let mb = world.multibody_joints.get_multibody_mut(mb_index).expect("multibody exists");
        if mb.ndofs() != n {
            return Err(PlantError::Build(format!("rapier multibody has {} DOFs, model has {n}", mb.ndofs())));
        }
        mb.damping_mut().fill(0.0);
        mb.armature_mut().fill(0.0);
        mb.frictions_mut().fill(0.0);
        let mut disp = vec![0.0; n];
        for (i, l) in links.iter().enumerate() {
            disp[l.assembly] = q_full[i];
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, false);
        mb.update_rigid_bodies(&mut world.bodies, true);
    }
    let mut engine = RapierEngine {
        world,
        multibody: mb_index,
        links,
        substeps: options.substeps,
        q: DVector::zeros(n),
        qd: DVector::zeros(n),
        tau: DVector::zeros(n),
        body_force: vec![RVec::ZERO; n],
        body_torque: vec![RVec::ZERO; n],
    };
    engine.update_state();
    Simulated::new(model, options, engine)
}

/// What `RigidBody::add_force` / `add_torque` do to the body's accumulator
/// (a zero vector is skipped), so that summing here first and handing rapier
/// the sum gives bitwise the same user forces as adding each term to the body.
#[inline]
fn accumulate(sum: &mut RVec, v: RVec) {
    if v != RVec::ZERO {
        *sum += v;
    }
}

impl RapierEngine {
    /// Read rapier's state (joint coordinates and generalised velocities) into `q`, `qd`.
    fn update_state(&mut self) {
        let mb = &self.world.multibody_joints[self.multibody];
        let v = mb.generalized_velocity();
        for (i, l) in self.links.iter().enumerate() {
            self.q[i] = mb.link(l.link_id).expect("link").joint().coords()[l.coord];
            self.qd[i] = v[l.assembly];
        }
    }

    /// The body forces and torques that realise the generalised forces `tau`:
    /// ±τ_i·a_W about joint i's world axis on child and parent (revolute), ±τ_i·a_W
    /// along it at the child's origin (prismatic; a force at each CoM plus its
    /// moment). Summed in the joints' order, as rapier would sum them.
    fn joint_forces_to_bodies(&mut self) {
        let mb = &self.world.multibody_joints[self.multibody];
        self.body_force.fill(RVec::ZERO);
        self.body_torque.fill(RVec::ZERO);
        for (i, l) in self.links.iter().enumerate() {
            let X = *mb.link(l.link_id).expect("link").local_to_world();
            let a_W = X.rotation * l.axis;
            let t = self.tau[i];
            if l.prismatic {
                let F = a_W * t;
                let p = X.translation;
                for (b, s) in [(Some(i), 1.0), (l.parent, -1.0)] {
                    let Some(b) = b else { continue };
                    let body = &self.links[b];
                    let X_b = mb.link(body.link_id).expect("link").local_to_world();
                    let c =
                        X_b.transform_point(self.world.bodies[body.handle].mass_properties().local_mprops.local_com);
                    accumulate(&mut self.body_force[b], F * s);
                    accumulate(&mut self.body_torque[b], (p - c).cross(F * s));
                }
            } else {
                accumulate(&mut self.body_torque[i], a_W * t);
                if let Some(p) = l.parent {
                    accumulate(&mut self.body_torque[p], -a_W * t);
                }
            }
        }
    }

    /// Replace every body's user force and torque (one mutable access per body).
    fn apply_body_forces(&mut self) {
        for (i, l) in self.links.iter().enumerate() {
            let rb = &mut self.world.bodies[l.handle];
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(self.body_force[i], false);
            rb.add_torque(self.body_torque[i], false);
        }
    }

    /// Per body: (mass, CoM in the world, inertia about the CoM in world axes,
    /// CoM velocity, angular velocity), all from rapier's own state.
    fn body_states(&self) -> impl Iterator<Item = (f64, RVec, RMat, RVec, RVec)> + '_ {
        let mb = &self.world.multibody_joints[self.multibody];
        let qd = mb.generalized_velocity();
        self.links.iter().map(move |l| {
            let rb = &self.world.bodies[l.handle];
            let link = mb.link(l.link_id).expect("link");
            let X = link.local_to_world();
            let lm = &rb.mass_properties().local_mprops;
            let R = RMat::from_quat(X.rotation);
            let I = R * lm.reconstruct_inertia_matrix() * R.transpose();
            let com = X.transform_point(lm.local_com);
            let J = mb.body_jacobian(l.link_id);
            let v6 = J * qd;
            let (v, w) = (RVec::new(v6[0], v6[1], v6[2]), RVec::new(v6[3], v6[4], v6[5]));
            (lm.mass(), com, I, v, w)
        })
    }

    /// rapier's joint-space mass matrix in the model's full order, rebuilt
    /// from the LU factors rapier solves with (`dof_inverse_inertia` refreshes
    /// it at the current configuration with dt = 0: no damping or spring terms).
    pub fn mass_matrix(&mut self) -> DMatrix<f64> {
        let mb = self.world.multibody_joints.get_multibody_mut(self.multibody).expect("multibody");
        mb.dof_inverse_inertia(&self.world.bodies);
        let (p, l, u) = mb.inv_augmented_mass().clone().unpack();
        let mut M = l * u;
        p.inv_permute_rows(&mut M);
        let n = self.links.len();
        let mut out = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                out[(i, j)] = M[(self.links[i].assembly, self.links[j].assembly)];
            }
        }
        out
    }

    /// Per body: rapier's (mass, CoM, inertia about the CoM), world frame.
    pub fn body_inertias(&self) -> Vec<(f64, Vector3<f64>, Matrix3<f64>)> {
        self.body_states().map(|(m, c, I, _, _)| (m, nv(c), nmat(&I))).collect()
    }
}

impl Engine for RapierEngine {
    fn advance(&mut self, dt: f64, forces: &Forces) -> Result<(), String> {
        forces.eval(self.q.as_slice(), self.qd.as_slice(), self.tau.as_mut_slice());
        self.joint_forces_to_bodies();
        self.apply_body_forces();
        let params = &mut self.world.integration_parameters;
        params.dt = dt;
        params.num_solver_iterations = self.substeps;
        self.world.step();
        self.update_state();
        Ok(())
    }

    fn read_state(&self, q: &mut DVector<f64>, qd: &mut DVector<f64>) {
        q.copy_from(&self.q);
        qd.copy_from(&self.qd);
    }

    fn mechanical_energy(&mut self) -> f64 {
        let g = self.world.gravity;
        self.body_states().map(|(m, c, I, v, w)| 0.5 * m * v.dot(v) + 0.5 * w.dot(I * w) - m * g.dot(c)).sum()
    }

    fn momentum(&mut self) -> Vector6<f64> {
        let mut h = Vector6::zeros();
        for (m, c, I, v, w) in self.body_states() {
            let L = c.cross(v * m) + I * w;
            h += Vector6::new(L.x, L.y, L.z, m * v.x, m * v.y, m * v.z);
        }
        h
    }
}

impl RapierPlant {
    /// rapier's joint-space mass matrix at the current state, model full order.
    pub fn mass_matrix(&mut self) -> DMatrix<f64> {
        self.engine.mass_matrix()
    }
    /// rapier's per-body (mass, CoM, inertia about the CoM) in the world frame.
    pub fn body_inertias(&self) -> Vec<(f64, Vector3<f64>, Matrix3<f64>)> {
        self.engine.body_inertias()
    }
}
