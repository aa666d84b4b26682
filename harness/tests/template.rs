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

/// The template as `cargo xtask new my-test` writes it (robot planar2, the
/// default), with `edit` applied, run with the goldens skipped.
fn run_template(edit: &dyn Fn(String) -> String) -> Outcome {
    let text = std::fs::read_to_string(root().join("xtask/template.toml")).unwrap();
    let text = edit(text.replace("{{name}}", "my-test").replace("{{robot}}", "planar2"));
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
