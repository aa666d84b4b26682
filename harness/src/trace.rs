//! The signals of a run and its recorded trace.
//!
//! One signal table ([`SignalKind`], expanded per scenario into
//! [`Signal`]s by [`Layout::signals`]) is the single list of what a run
//! records: each signal has a name, a unit, the MCAP channel it goes to and
//! how its value is read from a tick ([`TickView`]). Trace rows, MCAP
//! channels, the documented signals table (docs/spec-format.md, generated
//! by `cargo xtask schema`) and the key metrics of goldens and reports are
//! all derived from it, so nothing is packed or named by position.
//!
//! A trace samples every signal once per control tick (after the controller
//! computed its output at time t, before the plant steps); link poses go to
//! the MCAP log only ([`crate::spool`]).

#![allow(non_snake_case)]

use rns_controller::control::Output;

use crate::plant::Sensors;

/// Names and index sets of a scenario's signals.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub base: Vec<String>,
    /// Per base coordinate: it has a spring (stiffness > 0). Only a sprung
    /// coordinate has torque signals; a springless (free-floating) one would
    /// show all-zero columns and keeps its deflection and rate signals.
    pub sprung: Vec<bool>,
    pub actuated: Vec<String>,
    /// Indices into `actuated`.
    pub driven: Vec<usize>,
    pub compensating: Vec<usize>,
}

/// The MCAP channel a signal is published on (`/<mode>/<channel>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Base,
    Diagnostics,
    Joints,
}

/// Declares [`SignalKind`] and its list of every kind, in recording order, from one list.
macro_rules! signal_kinds {
    ($($kind:ident),* $(,)?) => {
        /// What a run records, one entry per kind of signal. Per base coordinate
        /// kinds expand to `<base joint>_<suffix>`, per joint kinds to `<family>[<joint>]`.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum SignalKind {
            $($kind),*
        }

        impl SignalKind {
            /// Every kind, in recording order.
            pub const ALL: &'static [SignalKind] = &[$(SignalKind::$kind),*];
        }
    };
}

signal_kinds![
    BaseTorque,
    BaseTorqueChange,
    BaseDynamicTorque,
    BaseDeflection,
    BaseRate,
    BasePredictedReaction,
    DrivenErrorNorm,
    CompensatingErrorNorm,
    CompensatingDisplacementNorm,
    DrivenTorqueNorm,
    CompensatingTorqueNorm,
    SigmaMin,
    Condition,
    Damped,
    CouplingViolationNorm,
    Saturated,
    JointQ,
    JointQd,
    JointQDes,
    JointQdDes,
    JointTau,
    JointTauFf,
    JointTauFb,
];

/// How many of a kind a scenario has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Per {
    Base,
    Scalar,
    Joint,
}

impl SignalKind {
    /// (name or suffix/family, per, unit, meaning, key signal of goldens and reports).
    fn info(self) -> (&'static str, Per, &'static str, &'static str, bool) {
        use SignalKind::*;
        match self {
            BaseTorque => (
                "torque",
                Per::Base,
                "Nm",
                "base spring-damper torque τ_b = −k(Δξ − rest) − d Δξ̇ (the paper's base force sensors)",
                true,
            ),
            BaseTorqueChange => (
                "torque_change",
                Per::Base,
                "Nm",
                "the base torque minus its value at t = 0 (without the initial static load; a new pose's static load stays in it)",
                true,
            ),
            BaseDynamicTorque => (
                "dynamic_torque",
                Per::Base,
                "Nm",
                "the base torque minus the static gravity torque g_b(q) the robot exerts on the coordinate at the same configuration (base deflection included; truth model at the plant's true state): zero at rest in any pose, the reaction H_b q̈ + c_b that RNS cancels",
                true,
            ),
            BaseDeflection => ("deflection", Per::Base, "rad", "base coordinate Δξ", true),
            BaseRate => ("rate", Per::Base, "rad/s", "base coordinate rate Δξ̇", false),
            BasePredictedReaction => {
                ("predicted_reaction", Per::Base, "Nm", "the controller model's predicted base reaction", false)
            }
            DrivenErrorNorm => ("driven_error_norm", Per::Scalar, "rad", "‖q_des − q‖ over the driven joints", true),
            CompensatingErrorNorm => {
                ("compensating_error_norm", Per::Scalar, "rad", "‖q_des − q‖ over the compensating joints", true)
            }
            CompensatingDisplacementNorm => (
                "compensating_displacement_norm",
                Per::Scalar,
                "rad",
                "‖q_c − q_c(0)‖: how far the compensating subsystem is from its initial pose",
                true,
            ),
            DrivenTorqueNorm => ("driven_torque_norm", Per::Scalar, "Nm", "‖τ‖ over the driven joints", true),
            CompensatingTorqueNorm => {
                ("compensating_torque_norm", Per::Scalar, "Nm", "‖τ‖ over the compensating joints", true)
            }
            SigmaMin => ("hbc_sigma_min", Per::Scalar, "kg·m²", "smallest singular value of H_bc", false),
            Condition => ("hbc_condition", Per::Scalar, "1", "condition number of H_bc", false),
            Damped => ("damped", Per::Scalar, "0/1", "the damped pseudo-inverse is in use", false),
            CouplingViolationNorm => {
                ("coupling_violation_norm", Per::Scalar, "rad", "‖coupling cable violation‖ of the plant", false)
            }
            Saturated => ("saturated", Per::Scalar, "count", "actuated torques saturated in the last period", false),
            JointQ => ("q", Per::Joint, "rad", "measured joint position", false),
            JointQd => ("qd", Per::Joint, "rad/s", "measured joint velocity", false),
            JointQDes => ("q_des", Per::Joint, "rad", "desired joint position", false),
            JointQdDes => ("qd_des", Per::Joint, "rad/s", "desired joint velocity", false),
            JointTau => ("tau", Per::Joint, "Nm", "commanded joint torque τ = τ_ff + τ_fb", false),
            JointTauFf => ("tau_ff", Per::Joint, "Nm", "feedforward torque", false),
            JointTauFb => ("tau_fb", Per::Joint, "Nm", "feedback torque", false),
        }
    }

    pub fn per(self) -> Per {
        self.info().1
    }
    pub fn unit(self) -> &'static str {
        self.info().2
    }
    /// A base torque signal: recorded for sprung base coordinates only.
    pub fn needs_spring(self) -> bool {
        matches!(self, SignalKind::BaseTorque | SignalKind::BaseTorqueChange | SignalKind::BaseDynamicTorque)
    }
    pub fn meaning(self) -> &'static str {
        self.info().3
    }
    /// A key signal: summarised in goldens and reports.
    pub fn is_key(self) -> bool {
        self.info().4
    }
    /// The name pattern, for documentation: `<base>_torque`, `tau[j]`, `damped`.
    pub fn pattern(self) -> String {
        let (n, per, ..) = self.info();
        match per {
            Per::Base => format!("<base>_{n}"),
            Per::Scalar => n.to_string(),
            Per::Joint => format!("{n}[j]"),
        }
    }
    /// The MCAP channel.
    /// The base torques (measured, change, predicted) at every tick; the base's
    /// deflection and rate, state rather than reaction, at the log rate with the
    /// diagnostics.
    pub fn channel(self) -> Channel {
        match self {
            SignalKind::BaseDeflection
            | SignalKind::BaseRate
            | SignalKind::BaseTorqueChange
            | SignalKind::BasePredictedReaction => return Channel::Diagnostics,
            _ => {}
        }
        match self.per() {
            Per::Base => Channel::Base,
            Per::Scalar => Channel::Diagnostics,
            Per::Joint => Channel::Joints,
        }
    }
    /// The family of a per-joint kind (`tau`), or the suffix of a per-base one (`torque`).
    pub fn short(self) -> &'static str {
        self.info().0
    }

    /// The value of this kind at index `i` (base coordinate or actuated joint) in a tick.
    fn value(self, i: usize, v: &TickView) -> f64 {
        use SignalKind::*;
        let o = v.output;
        let s = v.sensors;
        let L = v.layout;
        let norm = |idx: &[usize], f: &dyn Fn(usize) -> f64| idx.iter().map(|&i| f(i).powi(2)).sum::<f64>().sqrt();
        match self {
            BaseTorque => s.base_tau[i],
            BaseTorqueChange => s.base_tau[i] - v.base_tau0[i],
            BaseDynamicTorque => s.base_tau[i] - v.base_gravity[i],
            BaseDeflection => s.base_q[i],
            BaseRate => s.base_qd[i],
            BasePredictedReaction => o.diagnostics.predicted_base_reaction.get(i).copied().unwrap_or(f64::NAN),
            DrivenErrorNorm => norm(&L.driven, &|i| o.q_des[i] - s.q[i]),
            CompensatingErrorNorm => norm(&L.compensating, &|i| o.q_des[i] - s.q[i]),
            CompensatingDisplacementNorm => norm(&L.compensating, &|i| s.q[i] - v.q0[i]),
            DrivenTorqueNorm => norm(&L.driven, &|i| o.tau[i]),
            CompensatingTorqueNorm => norm(&L.compensating, &|i| o.tau[i]),
            SigmaMin => o.diagnostics.sigma_min,
            Condition => o.diagnostics.condition,
            Damped => f64::from(u8::from(o.diagnostics.damped)),
            CouplingViolationNorm => s.coupling_violation.norm(),
            Saturated => s.saturated as f64,
            JointQ => s.q[i],
            JointQd => s.qd[i],
            JointQDes => o.q_des[i],
            JointQdDes => o.qd_des[i],
            JointTau => o.tau[i],
            JointTauFf => o.tau_ff[i],
            JointTauFb => o.tau_fb[i],
        }
    }
}

/// One signal of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Signal {
    pub name: String,
    pub kind: SignalKind,
    /// The base coordinate or actuated joint it belongs to (0 for scalars).
    pub index: usize,
    /// The base joint or actuated joint name (empty for scalars).
    pub of: String,
}

impl Signal {
    pub fn unit(&self) -> &'static str {
        self.kind.unit()
    }
    pub fn value(&self, v: &TickView) -> f64 {
        self.kind.value(self.index, v)
    }
}

/// What a signal is read from: the plant's sensors after the last step, the
/// controller's output of this tick and the run's initial values.
pub struct TickView<'a> {
    pub layout: &'a Layout,
    pub sensors: &'a Sensors,
    pub output: &'a Output,
    /// Base torques at t = 0.
    pub base_tau0: &'a [f64],
    /// The static gravity torque g_b on each base coordinate at the plant's
    /// true state (truth model, full coordinates).
    pub base_gravity: &'a [f64],
    /// Actuated joint positions at t = 0.
    pub q0: &'a [f64],
}

impl Layout {
    /// Every signal of the scenario, in recording order.
    pub fn signals(&self) -> Vec<Signal> {
        let mut out = Vec::new();
        // Per base coordinate all its kinds, then the scalars, then per kind all joints.
        for (i, b) in self.base.iter().enumerate() {
            let sprung = self.sprung[i];
            for k in SignalKind::ALL.iter().copied().filter(|k| k.per() == Per::Base && (sprung || !k.needs_spring())) {
                out.push(Signal { name: format!("{b}_{}", k.short()), kind: k, index: i, of: b.clone() });
            }
        }
        for &k in SignalKind::ALL {
            match k.per() {
                Per::Base => {}
                Per::Scalar => out.push(Signal { name: k.short().to_string(), kind: k, index: 0, of: String::new() }),
                Per::Joint => {
                    for (i, j) in self.actuated.iter().enumerate() {
                        out.push(Signal { name: format!("{}[{j}]", k.short()), kind: k, index: i, of: j.clone() });
                    }
                }
            }
        }
        out
    }

    /// Every signal name in recording order.
    pub fn signal_names(&self) -> Vec<String> {
        self.signals().into_iter().map(|s| s.name).collect()
    }

    /// The key signals summarised in goldens and reports: per key kind, every
    /// base coordinate (kind-major order), then the key scalars.
    pub fn key_signals(&self) -> Vec<String> {
        let sigs = self.signals();
        SignalKind::ALL
            .iter()
            .filter(|k| k.is_key())
            .flat_map(|k| sigs.iter().filter(move |s| s.kind == *k).map(|s| s.name.clone()))
            .collect()
    }
}

/// The documented signals table (Markdown), generated into docs/spec-format.md.
pub fn signals_doc_table() -> String {
    let mut s = String::from("| signal | unit | meaning |\n|---|---|---|\n");
    for k in SignalKind::ALL {
        let only = if k.needs_spring() { " (sprung base coordinates only: stiffness > 0)" } else { "" };
        s.push_str(&format!("| `{}` | {} | {}{only} |\n", k.pattern(), k.unit(), k.meaning()));
    }
    s
}

/// Link poses at one time: (link name index, translation, quaternion x y z w).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseSample {
    pub t: f64,
    pub poses: Vec<([f64; 3], [f64; 4])>,
}

/// Link poses are sampled every this many seconds (the MCAP's `tf`).
pub const POSE_PERIOD: f64 = 0.01;

/// One run's trace: every signal, one row per kept sample.
///
/// A trace made by [`Trace::new`] keeps every row. One made by
/// [`Trace::bounded`] keeps at most `max_len` rows (plus the last one, see
/// [`Trace::offer_last`]): when it is full it drops every other row and from
/// then on keeps every 2nd offered row, then every 4th, and so on, so its
/// memory does not grow with the run's duration and its rows stay evenly
/// spaced (every `stride`-th offered sample).
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    pub names: Vec<String>,
    pub t: Vec<f64>,
    /// `columns[i]` holds the samples of `names[i]`.
    pub columns: Vec<Vec<f64>>,
    /// Offered samples per kept row (1: every sample kept).
    pub stride: usize,
    /// The most rows kept before halving (`usize::MAX`: unbounded).
    pub max_len: usize,
    /// Samples offered so far.
    offered: usize,
}

impl Trace {
    pub fn new(names: Vec<String>, capacity: usize) -> Trace {
        let columns = names.iter().map(|_| Vec::with_capacity(capacity)).collect();
        Trace { names, t: Vec::with_capacity(capacity), columns, stride: 1, max_len: usize::MAX, offered: 0 }
    }

    /// A trace of at most `max_len` (≥ 2) evenly spaced rows, whatever the
    /// number of samples offered; `expected` samples size its first allocation.
    pub fn bounded(names: Vec<String>, expected: usize, max_len: usize) -> Trace {
        let max_len = max_len.max(2);
        Trace { max_len, ..Trace::new(names, expected.min(max_len)) }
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

    /// Offer one sample of a stream: kept when it falls on the stride, the
    /// trace halved first when it is full. Returns whether it was kept.
    pub fn offer(&mut self, t: f64, row: &[f64]) -> bool {
        let k = self.offered;
        self.offered += 1;
        if !k.is_multiple_of(self.stride) {
            return false;
        }
        if self.len() >= self.max_len {
            self.halve();
            if !k.is_multiple_of(self.stride) {
                return false;
            }
        }
        self.push(t, row);
        true
    }

    /// Offer the stream's last sample: always kept, so the trace ends where
    /// the run ends (a bounded trace may then hold `max_len + 1` rows).
    pub fn offer_last(&mut self, t: f64, row: &[f64]) {
        if !self.offer(t, row) {
            self.push(t, row);
        }
    }

    /// Keep every other row (rows 0, 2, 4, …) and double the stride.
    fn halve(&mut self) {
        fn keep_even(v: &mut Vec<f64>) {
            let n = v.len().div_ceil(2);
            for i in 0..n {
                v[i] = v[2 * i];
            }
            v.truncate(n);
        }
        keep_even(&mut self.t);
        for c in &mut self.columns {
            keep_even(c);
        }
        self.stride *= 2;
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_expands_in_recording_order() {
        let l = Layout {
            base: vec!["b".into()],
            sprung: vec![true],
            actuated: vec!["j1".into(), "j2".into()],
            driven: vec![0],
            compensating: vec![1],
        };
        let names = l.signal_names();
        assert_eq!(
            &names[..7],
            [
                "b_torque",
                "b_torque_change",
                "b_dynamic_torque",
                "b_deflection",
                "b_rate",
                "b_predicted_reaction",
                "driven_error_norm"
            ]
        );
        assert_eq!(names.last().map(String::as_str), Some("tau_fb[j2]"));
        assert_eq!(names.len(), 6 + 10 + 7 * 2);
        assert_eq!(
            l.key_signals(),
            [
                "b_torque",
                "b_torque_change",
                "b_dynamic_torque",
                "b_deflection",
                "driven_error_norm",
                "compensating_error_norm",
                "compensating_displacement_norm",
                "driven_torque_norm",
                "compensating_torque_norm"
            ]
        );
    }

    #[test]
    fn a_springless_coordinate_has_no_torque_signals() {
        let l = Layout {
            base: vec!["float_x".into(), "b".into()],
            sprung: vec![false, true],
            actuated: vec!["j1".into()],
            driven: vec![0],
            compensating: vec![],
        };
        let names = l.signal_names();
        assert_eq!(&names[..3], ["float_x_deflection", "float_x_rate", "float_x_predicted_reaction"]);
        assert!(!names.iter().any(|n| n.starts_with("float_x") && n.contains("torque")), "{names:?}");
        assert!(names.contains(&"b_dynamic_torque".to_string()));
    }
}
