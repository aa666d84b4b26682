#![allow(non_snake_case)]
//! Reference trajectories of the driven joints: point-to-point segments with
//! cubic or quintic time scaling, and the phases derived from them.

use crate::metrics::Window;
use crate::spec::Profile;

/// One segment, in radians and seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    pub t0: f64,
    pub t1: f64,
    pub from: f64,
    pub to: f64,
    pub profile: Profile,
}

/// The reference of one driven joint: its initial value, then its pieces in time order.
#[derive(Clone, Debug, PartialEq)]
pub struct JointReference {
    pub q0: f64,
    pub pieces: Vec<Piece>,
}

/// Time scaling s(τ), s'(τ), s''(τ) on τ ∈ [0, 1].
pub fn scaling(profile: Profile, tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    match profile {
        Profile::Cubic => (3.0 * t * t - 2.0 * t * t * t, 6.0 * t - 6.0 * t * t, 6.0 - 12.0 * t),
        Profile::Quintic => {
            let (t2, t3) = (t * t, t * t * t);
            (
                10.0 * t3 - 15.0 * t3 * t + 6.0 * t3 * t2,
                30.0 * t2 - 60.0 * t3 + 30.0 * t3 * t,
                60.0 * t - 180.0 * t2 + 120.0 * t3,
            )
        }
    }
}

impl JointReference {
    /// (q, q̇, q̈) at time t. Inside a piece the profile's values; between
    /// pieces the joint holds. A cubic's acceleration jumps at both ends of a
    /// piece: at t = t1 exactly, the piece is over (q̈ = 0).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let mut q = self.q0;
        for p in &self.pieces {
            if t < p.t0 {
                break;
            }
            if t >= p.t1 {
                q = p.to;
                continue;
            }
            let T = p.t1 - p.t0;
            let (s, sd, sdd) = scaling(p.profile, (t - p.t0) / T);
            let d = p.to - p.from;
            return (p.from + d * s, d * sd / T, d * sdd / (T * T));
        }
        (q, 0.0, 0.0)
    }
}

/// References of all driven joints (driven order).
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub joints: Vec<JointReference>,
}

impl Trajectory {
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        for (i, j) in self.joints.iter().enumerate() {
            (q[i], qd[i], qdd[i]) = j.eval(t);
        }
    }

    /// [first start, last end] over every piece, if there is any motion.
    pub fn motion_window(&self) -> Option<(f64, f64)> {
        let pieces = self.joints.iter().flat_map(|j| j.pieces.iter());
        pieces.fold(None, |acc, p| match acc {
            None => Some((p.t0, p.t1)),
            Some((a, b)) => Some((f64::min(a, p.t0), f64::max(b, p.t1))),
        })
    }
}

/// The derived phases when a spec gives none: acceleration = the first half
/// of the motion window, deceleration = its second half, settling = from the
/// end of the motion to the end of the run (half-open, the last one closed).
/// For a cubic or quintic segment the halves are where the acceleration
/// changes sign. The paper's windows differ (its Sec. V: the first 0.35 s,
/// 0.35–0.7 s, after 0.7 s, for a motion of about 0.55 s); the paper specs
/// write them out.
pub fn derived_phases(window: Option<(f64, f64)>, duration: f64) -> Vec<Window> {
    match window {
        Some((a, b)) => {
            let mid = 0.5 * (a + b);
            vec![
                Window::new("acceleration", a, mid, duration),
                Window::new("deceleration", mid, b, duration),
                Window::new("settling", b, duration, duration),
            ]
        }
        None => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_matches_the_paper_check() {
        // 30° in 0.55 s: peak speed 1.5·Δq/T = 1.43 rad/s, peak acceleration 6Δq/T² = 10.4 rad/s².
        let d = 30f64.to_radians();
        let j = JointReference {
            q0: 0.0,
            pieces: vec![Piece { t0: 0.1, t1: 0.65, from: 0.0, to: d, profile: Profile::Cubic }],
        };
        let (_, qd, _) = j.eval(0.375);
        assert!((qd - 1.5 * d / 0.55).abs() < 1e-12);
        let (_, _, qdd) = j.eval(0.1);
        assert!((qdd - 6.0 * d / 0.55f64.powi(2)).abs() < 1e-9 && (qdd - 10.4).abs() < 0.05);
        assert_eq!(j.eval(0.0), (0.0, 0.0, 0.0));
        assert_eq!(j.eval(0.65), (d, 0.0, 0.0));
        assert_eq!(j.eval(2.0), (d, 0.0, 0.0));
    }

    #[test]
    fn quintic_is_smooth_and_derivatives_agree() {
        let j = JointReference {
            q0: 1.0,
            pieces: vec![Piece { t0: 0.0, t1: 1.0, from: 1.0, to: 2.0, profile: Profile::Quintic }],
        };
        assert!(j.eval(0.0).2.abs() < 1e-12);
        let h = 1e-6;
        for t in [0.2, 0.5, 0.8] {
            let (q0, qd, qdd) = j.eval(t);
            let (q1, qd1, _) = j.eval(t + h);
            assert!(((q1 - q0) / h - qd).abs() < 1e-5);
            assert!(((qd1 - qd) / h - qdd).abs() < 1e-4);
        }
    }

    #[test]
    fn phases_split_the_motion_in_halves() {
        let p = derived_phases(Some((0.1, 0.65)), 1.5);
        assert_eq!((p[0].name.as_str(), p[0].start, p[0].end, p[0].closed), ("acceleration", 0.1, 0.375, false));
        assert_eq!((p[2].name.as_str(), p[2].start, p[2].end, p[2].closed), ("settling", 0.65, 1.5, true));
        assert!(!p[0].contains(0.375) && p[1].contains(0.375), "the boundary sample counts once");
    }
}
