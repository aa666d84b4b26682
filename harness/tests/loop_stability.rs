//! The sampled-loop check ([`rns_harness::loop_stability`]) against the
//! plant it predicts: a finger whose ordinary gain is unstable at 1 kHz is
//! reported, and the reference plant's torque grows at the predicted rate
//! per control period; the committed gain is not reported.

use std::path::Path;

use rns_controller::control::Registry;
use rns_harness::loop_stability;
use rns_harness::overrides::Set;
use rns_harness::runner;
use rns_harness::validate::Scenario;

/// byor-testbot-spring's reference-plant case, `off` only, with `sets`.
fn testbot(sets: &[&str]) -> Scenario {
    let sets: Vec<Set> =
        ["controller.modes=[\"off\"]", "criteria=[]"].iter().chain(sets).map(|s| Set::parse(s).unwrap()).collect();
    rns_harness::validate::load(Path::new("../specs/byor-testbot-spring.toml"), &sets)
        .unwrap_or_else(|e| panic!("{e}"))
        .into_iter()
        .find(|s| s.name.ends_with("@kind=reference"))
        .unwrap()
}

/// The amplitude of `x`'s alternating part around sample `i`: the largest
/// |x_k − x_{k−1}| / 2 within ±5 samples (a mode at the Nyquist frequency
/// alternates sign every sample; the slow modes' part cancels).
fn amplitude(x: &[f64], i: usize) -> f64 {
    (i - 5..=i + 5).map(|k| 0.5 * (x[k] - x[k - 1]).abs()).fold(0.0, f64::max)
}

#[test]
fn an_unstable_finger_loop_is_reported_and_grows_in_the_plant_at_the_predicted_rate() {
    // kp 1.0 Nm/rad on a finger of 3.7e-7 kg·m² at 1 kHz: its explicit
    // damping overshoots (a mode at the Nyquist frequency).
    let sc = testbot(&["controller.kp.right_index=[1.0, 1.0, 1.0]"]);
    let reg = Registry::builtin();
    let q0 = runner::initial_state(&sc).unwrap();
    let l = loop_stability::check(&sc, "off", &reg, &q0).unwrap();
    assert!(l.unstable(), "{l:?}");
    assert_eq!(l.frequency_hz, 500.0, "{l:?}");
    assert!(l.carriers.iter().any(|(n, _)| n.starts_with("right_hand_index")), "{l:?}");

    let run = runner::run_mode(&sc, "off", &reg);
    assert_eq!(run.warnings.len(), 1, "{:?}", run.warnings);
    assert!(run.warnings[0].contains("the Nyquist frequency of the 1000 Hz control rate"), "{}", run.warnings[0]);
    let tr = run.trace.unwrap();
    let tau = tr.signal("tau[right_hand_index_middle]").unwrap();
    // Between 0.15 s and 0.3 s the mode dominates and its torque is still
    // small (0.017 to 0.14 Nm of the 1 Nm limit): its growth per period,
    // against ln ρ.
    let (a, b) = (150, 300);
    let measured = (amplitude(tau, b).ln() - amplitude(tau, a).ln()) / (b - a) as f64;
    let predicted = l.radius.ln();
    println!("growth per period: measured {measured:.5}, predicted {predicted:.5}");
    // Measured 1.5 % apart (0.01411 against 0.01433 per period; the local
    // rate falls as the amplitude grows, 0.0142 at 0.15 s, 0.0140 at 0.3 s:
    // the finger leaves the linear range).
    assert!(
        (measured / predicted - 1.0).abs() < 0.05,
        "growth per period: measured {measured:.5}, predicted {predicted:.5}"
    );
}

#[test]
fn the_faster_rate_the_report_names_runs_the_same_gains_stably() {
    let sets = ["controller.kp.right_index=[1.0, 1.0, 1.0]"];
    let sc = testbot(&sets);
    let reg = Registry::builtin();
    let q0 = runner::initial_state(&sc).unwrap();
    let l = loop_stability::check(&sc, "off", &reg, &q0).unwrap();
    let faster = l.faster.clone().expect("a reported mode tries faster rates");
    let rate = faster.passes_at_hz.expect("a faster rate passes");
    assert!(rate > l.rate_hz, "{l:?}");
    assert!(l.warning().unwrap().contains(&format!("passes at controller.rate = {rate} Hz")), "{:?}", l.warning());
    // The reference plant at that rate (plant.dt 2.5e-4 divides its period):
    // no report, and the finger's alternating torque neither grows over the
    // window where, at 1 kHz, it grew ×e^(0.0141·150) = ×8.3 (to 0.14 Nm)
    // nor leaves the level of the motion's own tick-to-tick change
    // (measured 9.2e-6 Nm at 0.15 s, 8.3e-6 Nm at 0.3 s).
    let at = testbot(&[sets[0], &format!("controller.rate={rate}")]);
    let run = runner::run_mode(&at, "off", &reg);
    assert!(run.warnings.is_empty(), "{:?}", run.warnings);
    let tr = run.trace.unwrap();
    let tau = tr.signal("tau[right_hand_index_middle]").unwrap();
    let per_ms = (rate / 1000.0) as usize;
    let (a, b) = (amplitude(tau, 150 * per_ms), amplitude(tau, 300 * per_ms));
    println!("at {rate} Hz: alternating torque {a:e} at 0.15 s, {b:e} at 0.3 s");
    assert!(b < 2.0 * a && b < 1e-4, "the alternating torque grew from {a:e} to {b:e} Nm at {rate} Hz");
}

#[test]
fn the_committed_finger_gain_is_stable_and_not_reported() {
    let sc = testbot(&[]);
    let q0 = runner::initial_state(&sc).unwrap();
    let l = loop_stability::check(&sc, "off", &Registry::builtin(), &q0).unwrap();
    assert!(!l.unstable() && l.radius < 1.0, "{l:?}");
    assert_eq!(l.warning(), None);
}
