//! The reactionless path the motion check integrates
//! ([`rns_harness::motion_check`]) against the runs it predicts: with the
//! compensating reference tracked, `rns` on the reference plant drives the
//! compensating joints along it, and where it turns singular the base
//! reaction is no longer nulled.

use std::path::Path;

use rns_controller::control::Registry;
use rns_controller::reactionless_path::{PathEnd, ReactionlessPath};
use rns_harness::motion_check;
use rns_harness::overrides::Set;
use rns_harness::runner;
use rns_harness::trace::Trace;
use rns_harness::validate::Scenario;

/// A committed spec with the compensating reference tracked (so that `rns`
/// follows the path instead of being pulled back to the start), `off` and
/// `rns`, on the reference plant.
fn tracked(file: &str) -> Scenario {
    let sets: Vec<Set> = [
        "controller.compensating_reference=\"track\"",
        "controller.modes=[\"off\", \"rns\"]",
        "plant.kind=\"reference\"",
        "criteria=[]",
    ]
    .iter()
    .map(|s| Set::parse(s).unwrap())
    .collect();
    rns_harness::validate::load(Path::new(file), &sets).unwrap_or_else(|e| panic!("{e}")).remove(0)
}

fn traces(sc: &Scenario) -> (Trace, Trace) {
    let reg = Registry::builtin();
    let run = |m| runner::run_mode(sc, m, &reg).trace.unwrap();
    (run("off"), run("rns"))
}

fn peak(tr: &Trace, name: &str, from: f64, to: f64) -> f64 {
    let x = tr.signal(name).unwrap();
    tr.t.iter().zip(x).filter(|(t, _)| (from..=to).contains(*t)).map(|(_, x)| x.abs()).fold(0.0, f64::max)
}

/// The largest |q_c(run) − q_c(path)| (rad) and relative σ_min difference
/// over the path's samples up to `until`, the run read at its first sample
/// at or after each.
fn run_against_path(path: &ReactionlessPath, rns: &Trace, joints: &[&str], until: f64) -> (f64, f64) {
    let sigma = rns.signal("hbc_sigma_min").unwrap();
    let (mut dq, mut ds) = (0.0_f64, 0.0_f64);
    for s in path.samples.iter().take_while(|s| s.t <= until) {
        let k = rns.t.iter().position(|t| *t >= s.t).unwrap();
        for (j, name) in joints.iter().enumerate() {
            dq = dq.max((rns.signal(&format!("q[{name}]")).unwrap()[k] - s.q_c[j]).abs());
        }
        ds = ds.max((sigma[k] / s.sigma_min - 1.0).abs());
    }
    (dq, ds)
}

#[test]
fn where_the_path_turns_singular_rns_stops_nulling_and_before_it_follows_the_path() {
    // planar2 on its spring base, joint 1 +20° in 0.5 s: joint 2 must swing
    // through the configuration where H_bc = 0.
    let sc = tracked("../specs/planar2-reactionless.toml");
    let q0 = runner::initial_state(&sc).unwrap();
    let path = motion_check::path(&sc, &q0).unwrap();
    assert_eq!(path.end, PathEnd::Singular, "{:?}", path.samples.last());
    let last = path.samples.last().unwrap();
    let t_s = last.t;
    // There H_bc = H_02 = H22 + e cos q2 + b cos(q1 + q2) (models/README.md's
    // closed form) is σ_min, below the threshold.
    let (mut q1, mut qd, mut qdd) = ([0.0], [0.0], [0.0]);
    sc.trajectory.eval(t_s, &mut q1, &mut qd, &mut qdd);
    let q2 = last.q_c[0];
    let h02 = 0.64 / 12.0 + 0.16 + 0.4 * q2.cos() + 0.16 * (q1[0] + q2).cos();
    assert!((h02.abs() / last.sigma_min - 1.0).abs() < 1e-9, "H_02 {h02:e}, σ_min {:e}", last.sigma_min);
    println!("singular at t = {t_s}: σ_min {:e}, {} samples", last.sigma_min, path.samples.len());
    assert!(last.sigma_min < sc.config.sigma_threshold);
    let w = motion_check::warnings(&sc, &q0);
    assert!(w[0].contains(&format!("H_bc turns singular at t = {}", rns_harness::fmt::sig4(t_s))), "{w:?}");

    let (off, rns) = traces(&sc);
    // Up to 30 ms before: measured 6.0e-3 rad and 1.1 % (the PD's tracking error).
    let (dq, ds) = run_against_path(&path, &rns, &["joint2"], t_s - 0.03);
    assert!(dq < 0.02 && ds < 0.05, "rns against the path: {dq:e} rad, σ_min {ds:e}");
    // The reaction: nulled before (measured 0.13 Nm against off's 23.4),
    // worse than no compensation after (157 Nm against 29.5).
    let before = |tr: &Trace| peak(tr, "base_torque_change", 0.1, t_s - 0.03);
    let after = |tr: &Trace| peak(tr, "base_torque_change", t_s, f64::INFINITY);
    println!(
        "before: rns {:.3e} off {:.3e}; after: rns {:.3e} off {:.3e}",
        before(&rns),
        before(&off),
        after(&rns),
        after(&off)
    );
    assert!(before(&rns) < 0.05 * before(&off));
    assert!(after(&rns) > after(&off));
}

#[test]
fn on_a_free_floating_base_rns_drives_the_compensating_joints_along_the_path() {
    // ETS-VII, zero gravity, wrist +40° in 1 s, the proximal joints nulling
    // the attitude: the path is regular throughout.
    let sc = tracked("../specs/beyond-ets7-free-floating.toml");
    let q0 = runner::initial_state(&sc).unwrap();
    let path = motion_check::path(&sc, &q0).unwrap();
    assert_eq!(path.end, PathEnd::Completed);
    assert!(!motion_check::warnings(&sc, &q0).iter().any(|w| w.contains("singular")));
    let (off, rns) = traces(&sc);
    // Measured 6.8e-3 rad and 0.44 % over the whole motion.
    let (dq, ds) = run_against_path(&path, &rns, &["arm_joint_1", "arm_joint_2", "arm_joint_3"], f64::INFINITY);
    assert!(dq < 0.02 && ds < 0.05, "rns against the path: {dq:e} rad, σ_min {ds:e}");
    let roll = |tr: &Trace| peak(tr, "float_roll_deflection", 0.0, f64::INFINITY);
    assert!(roll(&rns) < 0.01 * roll(&off), "roll: rns {:e}, off {:e}", roll(&rns), roll(&off));
}
