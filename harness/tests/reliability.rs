//! Reliability under bad input, long runs and untrusted specs (issue 14):
//! what validation accepts at the edges, `--set` on selected specs only,
//! progress and the wall-clock limit, confined paths.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rns_controller::control::Registry;
use rns_harness::overrides::Set;
use rns_harness::runner::{self, Watch};
use rns_harness::validate::{self, LoadOptions, Scenario};

fn spec(name: &str) -> PathBuf {
    Path::new("../specs").join(format!("{name}.toml"))
}

fn set(s: &str) -> Set {
    Set::parse(s).unwrap()
}

fn load(name: &str, sets: &[&str]) -> Result<Vec<Scenario>, String> {
    let sets: Vec<Set> = sets.iter().map(|s| set(s)).collect();
    validate::load(&spec(name), &sets).map_err(|e| e.to_string())
}

/// planar2-reactionless cut to 0.3 s (its motion starts at 0.1 s), `off` only.
fn short(extra: &[&str]) -> Scenario {
    let mut sets =
        vec!["scenario.duration=0.3", "trajectory[0].duration=0.2", "controller.modes=[\"off\"]", "criteria=[]"];
    sets.extend_from_slice(extra);
    load("planar2-reactionless", &sets).unwrap_or_else(|e| panic!("{e}")).remove(0)
}

#[test]
fn a_period_within_the_step_tolerance_runs_with_the_rounded_count() {
    // The case: 3 kHz with dt written to 8 digits, 4.000000016 steps per period.
    let sc = short(&["controller.rate=3000", "plant.dt=8.3333333e-5"]);
    assert_eq!(rns_harness::plant::steps_per_period(sc.period, sc.plant.dt), Ok(4));
    let run = runner::run_mode(&sc, "off", &Registry::builtin());
    assert!(run.trace.is_ok(), "{:?}", run.trace.err());
    // One step in 10 000 off is a mismatch, found by validation (exit 2), not at run time.
    let e = load("planar2-reactionless", &["controller.rate=3000", "plant.dt=8.3325e-5"]).unwrap_err();
    assert!(e.contains("plant.dt") && e.contains("not a whole number"), "{e}");
}

#[test]
fn steps_per_tick_sets_the_plant_step() {
    let sc = short(&["controller.rate=3000", "plant={ steps_per_tick = 4 }"]);
    assert_eq!(sc.plant.dt, sc.period / 4.0);
    let run = runner::run_mode(&sc, "off", &Registry::builtin());
    assert!(run.trace.is_ok(), "{:?}", run.trace.err());
}

#[test]
fn a_long_run_needs_allow_long() {
    let e = load("planar2-reactionless", &["scenario.duration=601"]).unwrap_err();
    assert!(e.contains("scenario.duration") && e.contains("allow_long = true"), "{e}");
    let ok = load("planar2-reactionless", &["scenario.duration=601", "scenario.allow_long=true"]).unwrap();
    assert_eq!(ok[0].ticks, 601_000);
}

#[test]
fn an_error_on_an_overridden_field_names_the_override() {
    let e = load("planar2-reactionless", &["scenario.duration=-1"]).unwrap_err();
    assert!(e.contains("the value comes from the override `scenario.duration=-1`"), "{e}");
    let e = load("planar2-reactionless", &["trajectory[0].by=nan"]).unwrap_err();
    assert!(e.contains("--set `trajectory[0].by=nan`: NaN is not a finite number"), "{e}");
}

#[test]
fn set_applies_to_the_selected_specs_only() {
    // The case: a settling window for the 1.5 s paper specs fails on the 1 s planar2 specs.
    let files = [spec("planar2-reactionless"), spec("paper-set2-left-arm")];
    let reg = Registry::builtin();
    let opts = LoadOptions::new(&reg);
    let sets = [set("phases.settling=[0.8,1.5]")];
    let loaded = rns_harness::pipeline::load_selected(&files, &sets, &opts, Some("paper-set2"), None)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(loaded.all.len(), 2, "the catalogue holds every spec, as written");
    let names: Vec<&str> = loaded.selected.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["paper-set2-left-arm"]);
    let w = loaded.selected[0].phases.get("settling").unwrap();
    assert_eq!((w.start, w.end), (0.8, 1.5), "the override is applied to the selected spec");
    let e = rns_harness::pipeline::load_selected(&files, &sets, &opts, Some("planar2"), None).err().unwrap();
    assert!(e.to_string().contains("phases.settling"), "{e}");
}

#[test]
fn progress_is_reported_and_a_run_over_its_limit_fails_with_its_simulated_time() {
    let sc = short(&[]);
    let reg = Registry::builtin();
    let seen = std::sync::Mutex::new(Vec::new());
    let on_progress = |p: &runner::Progress| seen.lock().unwrap().push((p.t, p.duration));
    let watch = Watch { on_progress: Some(&on_progress), ..Watch::quiet() };
    let run = runner::run_mode_watched(&sc, "off", &reg, &watch);
    assert!(run.trace.is_ok());
    let seen = seen.into_inner().unwrap();
    assert!(seen.len() >= 2, "{seen:?}");
    assert!(seen.windows(2).all(|w| w[1].0 > w[0].0), "simulated time increases: {seen:?}");
    assert_eq!(*seen.last().unwrap(), (0.3, 0.3), "the last report is the end of the run");

    let watch = Watch { timeout: Some(Duration::ZERO), ..Watch::quiet() };
    let e = runner::run_mode_watched(&sc, "off", &reg, &watch).trace.unwrap_err();
    assert!(e.contains("wall-clock limit") && e.contains("reached at t = 0.256 s of 0.3 s simulated"), "{e}");
}

#[test]
fn confined_paths_stay_inside_the_repository_after_symlinks() {
    let root = Path::new("..").canonicalize().unwrap();
    let justin = root.join("models/justin.toml");
    assert_eq!(rns_harness::robots::confined(&root, &justin), Ok(()));
    // A variant inside whose URDF is a symlink to a file outside.
    let dir = root.join("target/reliability-test-paths");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let outside = std::env::temp_dir().join(format!("rns-outside-{}.urdf", std::process::id()));
    std::fs::copy(root.join("models/planar2.urdf"), &outside).unwrap();
    std::os::unix::fs::symlink(&outside, dir.join("p.urdf")).unwrap();
    let variant = std::fs::read_to_string(root.join("models/planar2.toml")).unwrap().replace("planar2.urdf", "p.urdf");
    std::fs::write(dir.join("p.toml"), variant).unwrap();
    let e = rns_harness::robots::confined(&root, &dir.join("p.toml")).unwrap_err();
    assert!(e.contains("outside the repository"), "{e}");
    // Through a spec: a located error at `robot` when confined, a normal load when not.
    let text = std::fs::read_to_string(spec("planar2-reactionless"))
        .unwrap()
        .replace("robot = \"planar2\"", "robot = \"p.toml\"");
    let file = dir.join("s.toml");
    let reg = Registry::builtin();
    let confined = LoadOptions { confine_to: Some(&root), ..LoadOptions::new(&reg) };
    let e = validate::load_str_with_options(&file, text.clone(), &[], &confined).err().unwrap();
    assert!(e.0[0].path == "robot" && e.0[0].line == Some(4) && e.to_string().contains("outside"), "{e}");
    assert!(validate::load_str_with_options(&file, text, &[], &LoadOptions::new(&reg)).is_ok());
    let _ = std::fs::remove_file(outside);
}
