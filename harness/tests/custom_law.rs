//! A control law of one's own, added from this test crate alone (no edit of
//! the controller or harness crates): "rns with a fraction of the
//! feedforward", registered next to the built-in laws and run through a
//! spec against `off` and `rns`. docs/adding-a-law.md walks through the same code.

use std::path::Path;

use rns_controller::control::{BuildContext, ControlError, ControlLaw, LawSpec, Registry, Tick};
use rns_controller::error::FieldError;
use rns_harness::overrides::Set;

/// `[controller.law.scaled_rns]`.
#[derive(Debug, serde::Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
struct Params {
    /// The fraction of eq. (10)'s compensating acceleration that is commanded.
    scale: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params { scale: 0.5 }
    }
}

struct ScaledRns {
    scale: f64,
}

impl ControlLaw for ScaledRns {
    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        let v = tick.config().velocity_term;
        tick.dynamics(v)?;
        tick.rns_acceleration()?;
        // q̈_cᵈ of eq. (10), scaled (allocation-free: index the compensating set).
        for k in 0..tick.partition().c.len() {
            let i = tick.partition().c[k];
            tick.qdd_des()[i] *= self.scale;
        }
        tick.feedforward()?;
        tick.pd()
    }
}

fn build(_: &BuildContext, p: Params) -> Result<Box<dyn ControlLaw>, Vec<FieldError>> {
    if !(p.scale.is_finite() && (0.0..=1.0).contains(&p.scale)) {
        return Err(vec![FieldError::new("scale", format!("got {}", p.scale)).expected("a fraction in [0, 1]")]);
    }
    Ok(Box::new(ScaledRns { scale: p.scale }))
}

fn registry() -> Registry {
    let mut r = Registry::builtin();
    r.register(LawSpec::new("scaled_rns", "rns with a fraction of the compensating feedforward", build)).unwrap();
    r
}

fn spec() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/planar2-reactionless.toml")
}

/// The traces of `off`, `rns` and `scaled_rns` at `scale` on the planar2 scenario.
fn run(reg: &Registry, scale: f64) -> Vec<rns_harness::runner::Run> {
    let sets = [
        Set::parse(r#"controller.modes=["off", "rns", "scaled_rns"]"#).unwrap(),
        Set::parse(&format!("controller.law.scaled_rns.scale={scale:?}")).unwrap(),
    ];
    let scenarios = rns_harness::validate::load_with(&spec(), &sets, reg).unwrap_or_else(|e| panic!("{e}"));
    let goldens = rns_harness::pipeline::Goldens::Skip("a test");
    let mut outcomes = rns_harness::pipeline::run(scenarios, 0, reg, goldens, &|_, _| {});
    outcomes.remove(0).runs
}

#[test]
fn a_law_from_the_test_crate_runs_through_a_spec() {
    let reg = registry();
    assert!(reg.clone().register(LawSpec::new("rns", "again", build)).is_err(), "names are unique");
    // At its ends the plug-in law is the built-in law, bit for bit: all of
    // eq. (10) is `rns`, none of it is `off`.
    for (scale, same_as) in [(1.0, "rns"), (0.0, "off")] {
        let runs = run(&reg, scale);
        let trace = |m: &str| runs.iter().find(|r| r.mode == m).unwrap().trace.as_ref().unwrap().clone();
        let (a, b) = (trace("scaled_rns"), trace(same_as));
        assert!(a.len() > 900, "the run is not exercising the loop: {} samples", a.len());
        assert!(a.bitwise_eq(&b), "scaled_rns at {scale} differs from {same_as}");
        assert!(!a.bitwise_eq(&trace(if same_as == "rns" { "off" } else { "rns" })), "the modes differ at all");
    }
}

#[test]
fn half_the_feedforward_leaves_half_the_predicted_reaction() {
    // One tick on Justin's own model at the paper's pose with the driven arm
    // accelerating: the feedforward base reaction is c_b + H_br q̈_r + s·H_bc q̈_c
    // and eq. (10) makes H_bc q̈_c = −(c_b + H_br q̈_r): (1 − s) of `off`'s.
    let reg = registry();
    let m = rns_controller::Model::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/justin.toml")).unwrap();
    let nb = m.nb();
    let q_a: Vec<f64> = m.pose("arms_extended").unwrap().as_slice()[nb..].to_vec();
    let reaction = |law: &str| {
        let mut cfg = rns_controller::control::ControllerConfig {
            law: law.into(),
            driven: vec!["right_arm".into()],
            compensating: vec!["left_arm".into()],
            kp: vec![100.0; q_a.len()],
            ..Default::default()
        };
        if law == "scaled_rns" {
            cfg.params.insert("scale".into(), toml::Value::Float(0.5));
        }
        let mut ctl = rns_controller::control::Controller::with_registry(m.clone(), cfg, &reg).unwrap();
        let z = vec![0.0; q_a.len()];
        let meas = rns_controller::control::Measured { q: &q_a, qd: &z, base_q: &[0.0; 2], base_qd: &[0.0; 2] };
        let q_r: Vec<f64> = q_a[3..10].to_vec();
        let r = rns_controller::control::Reference {
            q_r: &q_r,
            qd_r: &[0.0; 7],
            qdd_r: &[0.0, 10.4, 0.0, 0.0, 0.0, 0.0, 0.0],
        };
        ctl.tick(0.0, &meas, &r).unwrap().diagnostics.base_reaction_ff.clone()
    };
    let (off, rns, half) = (reaction("off"), reaction("rns"), reaction("scaled_rns"));
    println!("feedforward base reaction: off {off:?}, rns {rns:?}, scaled_rns(0.5) {half:?}");
    assert!(off.amax() > 10.0, "the reference does not excite the base: {off:?}");
    // measured: rns ~1e-14 Nm, half − off/2 ~1e-14 Nm of ~50 Nm
    assert!(rns.amax() < 1e-9, "{rns:?}");
    assert!((&half - &off * 0.5).amax() < 1e-9, "half {half:?} vs off/2 {:?}", &off * 0.5);
}

#[test]
fn a_law_checks_its_own_parameters_and_they_are_located() {
    let reg = registry();
    let sets = [
        Set::parse(r#"controller.modes=["off", "scaled_rns"]"#).unwrap(),
        Set::parse("controller.law.scaled_rns.scale=2.0").unwrap(),
    ];
    let e = rns_harness::validate::load_with(&spec(), &sets, &reg).unwrap_err().to_string();
    assert!(e.contains("controller.law.scaled_rns.scale") && e.contains("a fraction in [0, 1]"), "{e}");
    let sets = [Set::parse(r#"controller.modes=["off", "scaled_rn"]"#).unwrap()];
    let e = rns_harness::validate::load_with(&spec(), &sets, &reg).unwrap_err().to_string();
    assert!(e.contains("unknown control law `scaled_rn`") && e.contains("did you mean `scaled_rns`?"), "{e}");
    // Without the registration the built-in registry does not know it.
    let sets = [Set::parse(r#"controller.modes=["off", "scaled_rns"]"#).unwrap()];
    assert!(rns_harness::validate::load(&spec(), &sets).is_err());
}
