//! `Controller::tick` allocates nothing after its first call, in every mode
//! and Kd policy: a counting global allocator proves it. Its own test binary
//! with a single test, so no other test's allocations count.

mod common;

use common::*;
use rns_controller::control::{
    BaseState, CompensatingReference, Controller, KdFrom, KdPolicy, Measured, Reference, VelocityTerm,
};

mod counting_alloc;
use counting_alloc::count;

/// (q, q̇, q_r, q̇_r, q̈_r) of one tick.
type State = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

#[test]
fn tick_does_not_allocate_after_the_first_call() {
    let m = justin();
    let nb = m.nb();
    let q_a0: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[nb..].to_vec();
    let na = q_a0.len();
    let r_idx = actuated_of(&m, &["right_arm"]);
    let mut checked = 0;
    // rns_return twice: the shared weights, and its own W = H_cc (LawInverse)
    // with the range return acting from the first tick.
    let own_weights: toml::Table = toml::from_str("pinv_weights = \"inertia\"\nrange_return = \"throughout\"").unwrap();
    let cases = [
        ("off", None),
        ("rns", None),
        ("rns_feedback", Some(feedback_params(1.0, 2.0))),
        ("rns_return", None),
        ("rns_return", Some(own_weights)),
    ];
    for (mode, params) in &cases {
        let mode = *mode;
        for dd in [false, true] {
            for (vt, cr, bs) in [
                (VelocityTerm::Desired, CompensatingReference::Regulate, BaseState::Measured),
                (VelocityTerm::Measured, CompensatingReference::Track, BaseState::AssumedZero),
            ] {
                let mut cfg = justin_config(&m, mode, &["right_arm"], &["torso", "left_arm"]);
                if dd {
                    cfg.kd = KdPolicy::DoubleDiagonalization { zeta: 0.7, from: KdFrom::Scaled };
                }
                cfg.velocity_term = vt;
                cfg.compensating_reference = cr;
                cfg.base_state = bs;
                if let Some(p) = params {
                    cfg.params = p.clone();
                }
                let mut ctl = Controller::new(m.clone(), cfg).unwrap();
                // States and references prepared before counting.
                let states: Vec<State> = (0..50)
                    .map(|s| {
                        let t = s as f64 * 1e-3;
                        let q: Vec<f64> = (0..na).map(|k| q_a0[k] + 0.01 * (t * 20.0 + k as f64).sin()).collect();
                        let qd: Vec<f64> = (0..na).map(|k| 0.2 * (t * 20.0 + k as f64).cos()).collect();
                        let q_r: Vec<f64> = r_idx.iter().map(|&k| q_a0[k] + t).collect();
                        let qd_r = vec![1.0; 7];
                        let qdd_r: Vec<f64> = (0..7).map(|i| 10.0 - i as f64).collect();
                        (q, qd, q_r, qd_r, qdd_r)
                    })
                    .collect();
                let base = [1e-3, -1e-3];
                let tick = |ctl: &mut Controller, s: &State, t: f64| {
                    let meas = Measured { q: &s.0, qd: &s.1, base_q: &base, base_qd: &base };
                    let r = Reference { q_r: &s.2, qd_r: &s.3, qdd_r: &s.4 };
                    ctl.tick(t, &meas, &r).unwrap();
                    // The predicted base reaction too (the harness records it every tick).
                    let o = ctl.predict_base_reaction().unwrap();
                    o.tau[0] + o.diagnostics.predicted_base_reaction[0]
                };
                tick(&mut ctl, &states[0], 0.0);
                let before = count();
                let mut sink = 0.0;
                for (i, s) in states.iter().enumerate() {
                    sink += tick(&mut ctl, s, i as f64 * 1e-3);
                }
                let n = count() - before;
                assert!(sink.is_finite());
                assert_eq!(n, 0, "{mode:?} {params:?} dd={dd} {vt:?} {cr:?} {bs:?}: {n} allocations in 50 ticks");
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 20, "every combination exercised");
}
