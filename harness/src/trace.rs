//! The recorded trace of one run: a column per signal, sampled once per
//! control tick (after the controller computed its output at time t, before
//! the plant steps), plus decimated link poses for the MCAP log.
//!
//! Signal names (stable, used by metrics `<signal>.<statistic>.<phase>`):
//! - `<base joint>_torque`, `<base joint>_deflection`, `<base joint>_rate`
//!   (e.g. `base_roll_torque`): the base spring-damper torque sensors and the deflection;
//!   `<base joint>_torque_change`: the torque minus its value at t = 0 (the disturbance
//!   without the static gravity load);
//!   `<base joint>_predicted_reaction`: the controller's model-predicted base reaction;
//! - `driven_error_norm`, `compensating_error_norm`: ‖q_des − q‖ over the group's joints, rad;
//!   `compensating_displacement_norm`: ‖q_c − q_c(0)‖, how far the compensating subsystem is
//!   from its initial pose (with `track` its q_des moves too, so its error norm does not say this);
//! - `driven_torque_norm`, `compensating_torque_norm`: ‖τ‖ over the group's joints, Nm;
//! - `hbc_sigma_min`, `hbc_condition`, `damped` (0/1): the RNS pseudo-inverse diagnostics;
//! - `coupling_violation_norm` (rad), `saturated` (count);
//! - per actuated joint j: `q[j]`, `qd[j]`, `q_des[j]`, `qd_des[j]`, `tau[j]`, `tau_ff[j]`, `tau_fb[j]`.

/// Names and index sets of a scenario's signals.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub base: Vec<String>,
    pub actuated: Vec<String>,
    /// Indices into `actuated`.
    pub driven: Vec<usize>,
    pub compensating: Vec<usize>,
}

/// Scalar signals that are not per joint, in recording order.
pub const SCALARS: [&str; 10] = [
    "driven_error_norm",
    "compensating_error_norm",
    "compensating_displacement_norm",
    "driven_torque_norm",
    "compensating_torque_norm",
    "hbc_sigma_min",
    "hbc_condition",
    "damped",
    "coupling_violation_norm",
    "saturated",
];

/// Per-joint signal families.
pub const PER_JOINT: [&str; 7] = ["q", "qd", "q_des", "qd_des", "tau", "tau_ff", "tau_fb"];

/// Per-base-coordinate signal suffixes.
pub const PER_BASE: [&str; 5] = ["torque", "torque_change", "deflection", "rate", "predicted_reaction"];

impl Layout {
    /// Every signal name in recording order.
    pub fn signal_names(&self) -> Vec<String> {
        let mut out = Vec::new();
        for b in &self.base {
            for s in PER_BASE {
                out.push(format!("{b}_{s}"));
            }
        }
        out.extend(SCALARS.iter().map(|s| s.to_string()));
        for fam in PER_JOINT {
            for j in &self.actuated {
                out.push(format!("{fam}[{j}]"));
            }
        }
        out
    }

    /// The key signals summarised in goldens and reports.
    pub fn key_signals(&self) -> Vec<String> {
        let mut out: Vec<String> = self.base.iter().map(|b| format!("{b}_torque")).collect();
        out.extend(self.base.iter().map(|b| format!("{b}_torque_change")));
        out.extend(self.base.iter().map(|b| format!("{b}_deflection")));
        out.extend(
            [
                "driven_error_norm",
                "compensating_error_norm",
                "compensating_displacement_norm",
                "driven_torque_norm",
                "compensating_torque_norm",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        out
    }
}

/// Link poses at one time: (link name index, translation, quaternion x y z w).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseSample {
    pub t: f64,
    pub poses: Vec<([f64; 3], [f64; 4])>,
}

/// One run's trace.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    pub names: Vec<String>,
    pub t: Vec<f64>,
    /// `columns[i]` holds the samples of `names[i]`.
    pub columns: Vec<Vec<f64>>,
    /// URDF link names of `poses[..].poses`, in order.
    pub links: Vec<String>,
    pub poses: Vec<PoseSample>,
}

impl Trace {
    pub fn new(names: Vec<String>, capacity: usize) -> Trace {
        let columns = names.iter().map(|_| Vec::with_capacity(capacity)).collect();
        Trace { names, t: Vec::with_capacity(capacity), columns, links: Vec::new(), poses: Vec::new() }
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    pub fn signal(&self, name: &str) -> Option<&[f64]> {
        self.index(name).map(|i| self.columns[i].as_slice())
    }

    /// Append one sample; `row` is in `names` order.
    pub fn push(&mut self, t: f64, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        self.t.push(t);
        for (c, v) in self.columns.iter_mut().zip(row) {
            c.push(*v);
        }
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Bitwise equality (NaN-safe), for determinism checks.
    pub fn bitwise_eq(&self, other: &Trace) -> bool {
        let same =
            |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        self.names == other.names
            && same(&self.t, &other.t)
            && self.columns.iter().zip(&other.columns).all(|(a, b)| same(a, b))
            && self.poses.len() == other.poses.len()
            && self.poses.iter().zip(&other.poses).all(|(a, b)| {
                a.t.to_bits() == b.t.to_bits()
                    && a.poses.iter().zip(&b.poses).all(|(p, q)| same(&p.0, &q.0) && same(&p.1, &q.1))
            })
    }
}
