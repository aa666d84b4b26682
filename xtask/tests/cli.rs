//! `cargo xtask run` as a user calls it: the binary, its exit code and what it
//! prints and writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn xtask(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask")).args(args).current_dir(root()).env_remove("CI").output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A passing spec: exit 0, its verdicts and golden, and the files it names.
#[test]
fn run_a_spec_passes_and_writes_its_outputs() {
    let out = tempfile::tempdir().unwrap();
    let o = xtask(&["run", "specs/planar2-reactionless.toml", "--out", out.path().to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "exit {:?}:\n{t}", o.status);
    assert!(t.contains("PASS planar2-reactionless"), "{t}");
    assert!(t.contains("PASS golden golden/planar2-reactionless.snap"), "{t}");
    assert!(t.contains("peak memory:"), "{t}");
    for f in ["planar2-reactionless.mcap", "planar2-reactionless.svg", "index.html", "results.json"] {
        let p = out.path().join(f);
        assert!(p.metadata().map(|m| m.len() > 0).unwrap_or(false), "{} missing or empty:\n{t}", p.display());
    }
}

/// The golden holds the metrics the claims read as well as the criteria's:
/// `run` must compute them too, or it reports a drift that verify does not
/// (it did: four damping-ratio metrics of paper-set3-settle). Here the claims'
/// attitude metrics of beyond-return-ets7, which no criterion of it reads.
#[test]
fn run_attaches_the_metrics_the_claims_read() {
    let out = tempfile::tempdir().unwrap();
    let o = xtask(&["run", "specs/beyond-return-ets7.toml", "--out", out.path().to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "exit {:?}:\n{t}", o.status);
    assert!(t.contains("float_pitch_deflection.peak_abs.all"), "the claims' metric is not printed:\n{t}");
    assert!(t.contains("PASS golden golden/beyond-return-ets7.snap"), "{t}");
}

/// A bad spec: a non-zero exit and the error located in the file.
#[test]
fn run_a_bad_spec_fails_with_a_located_error() {
    let o = xtask(&["run", "harness/tests/bad_specs/unknown_field.toml", "--no-golden"]);
    let t = text(&o);
    assert!(!o.status.success(), "a bad spec exited 0:\n{t}");
    assert!(t.contains("unknown_field.toml:6:") && t.contains("durration"), "{t}");
}

/// A spec that does not exist: a non-zero exit naming the path.
#[test]
fn run_a_missing_spec_names_it() {
    let o = xtask(&["run", "specs/no-such-spec.toml"]);
    let t = text(&o);
    assert!(!o.status.success(), "a missing spec exited 0:\n{t}");
    assert!(t.contains("no-such-spec.toml"), "{t}");
}

/// `new` with a robot that does not exist: exit 2, the variants it knows,
/// and no file written.
#[test]
fn new_with_an_unknown_robot_names_the_known_ones_and_writes_nothing() {
    let o = xtask(&["new", "zz-no-robot", "--robot", "justn"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("--robot justn: no variant file") && t.contains("justin, planar2"), "{t}");
    assert!(!root().join("specs/zz-no-robot.toml").exists());
}

/// `converge` as a user calls it: the table on the planar spec, exit 0; a
/// plant step that does not divide the control period, exit 2 naming the flag.
#[test]
fn converge_prints_the_table_and_refuses_a_step_that_does_not_divide_the_period() {
    let o = xtask(&["converge", "specs/planar2-reactionless.toml", "--dt", "5e-4", "--dt", "2.5e-4"]);
    let t = text(&o);
    assert!(o.status.success(), "exit {:?}:\n{t}", o.status);
    assert!(t.contains("## planar2-reactionless: rapier against the reference plant (RK4, dt 1.25e-4)"), "{t}");
    assert!(t.contains("| 5e-4 | 2 |") && t.contains("| 2.5e-4 | 4 |"), "{t}");
    let o = xtask(&["converge", "specs/planar2-reactionless.toml", "--dt", "3e-4"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("error: --dt 3e-4: the control period 0.001 s is not a whole number of plant steps"), "{t}");
}
