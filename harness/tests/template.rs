//! The `cargo xtask new` template passes its own criteria on its first run,
//! and its reduction criterion means something: with compensation off in
//! both modes (its `rns` mode replaced by a second `off`) it fails, so
//! lowering the bound to pass would not do.

use std::path::{Path, PathBuf};

use rns_controller::control::{BuildContext, ControlError, ControlLaw, LawSpec, NoParams, Registry, Tick};
use rns_controller::error::FieldError;
use rns_harness::pipeline::{self, Goldens, Outcome};

/// `off` under another name (the augmented PD of eq. (11), no compensating
/// feedforward), so that a spec can compare two uncompensated modes.
struct OffAgain;

impl ControlLaw for OffAgain {
    fn tick(&mut self, tick: &mut Tick<'_>) -> Result<(), ControlError> {
        let v = tick.config().velocity_term;
        tick.dynamics(v)?;
        tick.feedforward()?;
        tick.pd()
    }
}

fn build(_: &BuildContext, _: NoParams) -> Result<Box<dyn ControlLaw>, Vec<FieldError>> {
    Ok(Box::new(OffAgain))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The spec `cargo xtask new my-test` writes for `robot` (a name under models/).
fn scaffolded(robot: &str) -> String {
    let file = format!("models/{robot}.toml");
    let model = rns_controller::Model::load(root().join(&file)).unwrap_or_else(|e| panic!("{e}"));
    // A name for a variant directly in models/; the path `new` writes (from
    // specs/) for one in a subfolder.
    let field = if robot.contains('/') { format!("../{file}") } else { robot.to_string() };
    rns_harness::scaffold::scaffold("my-test", &field, &file, &model).unwrap_or_else(|e| panic!("{e}"))
}

/// The template as `cargo xtask new my-test` writes it (robot planar2, the
/// default), with `edit` applied, run with the goldens skipped.
fn run_template(edit: &dyn Fn(String) -> String) -> Outcome {
    let text = edit(scaffolded("planar2"));
    // Placed in specs/ so that the robot resolves as for a generated spec.
    let mut reg = Registry::builtin();
    reg.register(LawSpec::new("off_again", "off under another name", build)).unwrap();
    let scenarios = rns_harness::validate::load_str_with(&root().join("specs/my-test.toml"), text, &[], &reg)
        .unwrap_or_else(|e| panic!("{e}"));
    pipeline::run(scenarios, 0, &reg, Goldens::Skip("a test"), &|_, _| {}).remove(0)
}

#[test]
fn the_template_passes_as_generated_and_its_reduction_fails_without_compensation() {
    let generated = run_template(&|t| t);
    let v = &generated.evaluated.verdicts;
    assert!(!v.is_empty(), "the template has no criteria");
    for x in v {
        assert!(
            x.pass && !x.not_evaluated,
            "as generated: {} = {:?} ({}), margin {:?}",
            x.name,
            x.actual,
            x.bound,
            x.margin
        );
    }
    assert!(
        generated.pass(),
        "as generated, a mode failed: {:?}",
        generated.evaluated.modes.iter().map(|m| &m.error).collect::<Vec<_>>()
    );

    let (modes, of) = ("modes = [\"off\", \"rns\"]", "reduction = { of = \"rns\", against = \"off\" }");
    let both_off = run_template(&|t| {
        assert!(t.contains(modes) && t.contains(of), "the template's modes or reduction changed: update this test");
        t.replace(modes, "modes = [\"off\", \"off_again\"]")
            .replace(of, "reduction = { of = \"off_again\", against = \"off\" }")
    });
    let r =
        both_off.evaluated.verdicts.iter().find(|x| x.subject.starts_with("reduction")).expect("a reduction criterion");
    assert!(!r.not_evaluated, "{}: {:?}", r.name, r.reason);
    // The two modes run the same law on the same plant: bitwise the same numbers.
    assert_eq!(r.actual, Some(0.0), "off against off reduces nothing");
    assert!(!r.pass, "the reduction criterion passes without compensation: {} ({})", r.name, r.bound);
}

#[test]
fn the_template_validates_on_every_committed_robot() {
    // Spring bases, a free-floating one (attitude nulled, reference tracked),
    // a coupled torso, testbot's locked fingers: each as `new` writes it.
    for robot in ["planar2", "justin", "ets7", "ets7-redundant", "testbot/testbot_spring", "testbot/testbot_standing"] {
        let text = scaffolded(robot);
        assert!(!text.contains("{{"), "{robot}: a placeholder is left: {text}");
        let loaded = rns_harness::validate::load_str(&root().join("specs/my-test.toml"), text.clone(), &[]);
        assert!(loaded.is_ok(), "{robot}: {}\n{text}", loaded.err().map(|e| e.to_string()).unwrap_or_default());
    }
    // testbot_floating leaves its neck in no group: what the spec cannot
    // give a Kp, validation names (and `new` prints).
    let text = scaffolded("testbot/testbot_floating");
    let e = rns_harness::validate::load_str(&root().join("specs/my-test.toml"), text, &[]).unwrap_err().to_string();
    assert!(e.contains("joint `neck_yaw` has no Kp: it is in no group of the robot variant"), "{e}");
    // ETS-VII's 1 rad/s velocity limit: the 20° quintic takes 0.82 s, the run 1.4 s.
    let ets7 = scaffolded("ets7");
    assert!(ets7.contains("duration = 0.82 ") && ets7.contains("duration = 1.4 "), "{ets7}");
    assert!(scaffolded("ets7").contains("nulled_base = [\"float_roll\", \"float_pitch\", \"float_yaw\"]"));
    assert!(scaffolded("justin").contains("metric = \"base_roll_torque_change.peak_abs.acceleration\""));
}

#[test]
fn a_robot_without_two_groups_is_refused_with_what_to_add() {
    let mut model = rns_controller::Model::load(root().join("models/planar2.toml")).unwrap();
    model.groups.truncate(1);
    let e = rns_harness::scaffold::scaffold("my-test", "planar2", "models/planar2.toml", &model).unwrap_err();
    assert!(e.contains("has 1 group(s)") && e.contains("[groups]"), "{e}");
}

#[test]
fn a_prismatic_driven_joint_moves_5_cm_within_its_limits() {
    // testbot's torso (torso_lift, prismatic, at its lower limit 0 m) as the driven group.
    let file = "models/testbot/testbot_standing.toml";
    let mut model = rns_controller::Model::load(root().join(file)).unwrap();
    let torso = model.groups.iter().position(|g| g.name == "torso").unwrap();
    model.groups.swap(0, torso);
    let text = rns_harness::scaffold::scaffold("my-test", &format!("../{file}"), file, &model).unwrap();
    assert!(
        text.contains("joint = \"torso_lift\"") && text.contains("by = 0.05") && text.contains("unit = \"rad\""),
        "{text}"
    );
    let loaded = rns_harness::validate::load_str(&root().join("specs/my-test.toml"), text, &[]);
    assert!(loaded.is_ok(), "{}", loaded.err().map(|e| e.to_string()).unwrap_or_default());
}
