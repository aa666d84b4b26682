//! `cargo xtask ci`: exactly what CI runs, in one place (`.ci/run` and the
//! GitHub workflow both call it). The steps: the format check, the feature
//! resolution check (xtask/src/features.rs: `cargo xtask` and the tests
//! share one compile of every dependency), clippy with
//! warnings denied, the API docs with warnings denied, Chromium for the report page's browser test (installed
//! from Debian's packages in CI when missing), the README's test command (read from the README's
//! set-up block, so the README stays true), the model checks, the fuzzer
//! (`CI_FUZZ_RUNS` inputs, under a minute), the main job `verify`, then
//! `report --check` (the committed report is what these results give). The
//! goldens are checked by verify only, once per CI run. Some tests simulate
//! small or short cases of their own (the report page's four specs, the
//! determinism, bounded-memory and fault runs), each for what it tests, not
//! for its golden. The step timings are printed at the end.

use std::path::Path;
use std::process::{Command, ExitCode};
use std::time::Instant;

/// Fuzz inputs per CI run (issue 14: at least 100 000, in under 60 s).
pub const CI_FUZZ_RUNS: u64 = 100_000;

#[derive(clap::Args)]
pub struct Args {
    /// Skip these steps (e.g. `--skip clippy`), for local use.
    #[arg(long, value_delimiter = ',')]
    skip: Vec<String>,
}

/// The two commands of the README's set-up block: (main job, tests).
pub fn readme_commands(readme: &str) -> Result<(String, String), String> {
    let start = readme.find("## Set-up").ok_or("README.md has no `## Set-up` section")?;
    let block = &readme[start..];
    let open = block.find("```sh\n").ok_or("README.md's set-up has no ```sh block")? + "```sh\n".len();
    let close = block[open..].find("```").ok_or("README.md's set-up block is not closed")?;
    let lines: Vec<String> = block[open..open + close]
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim().to_string())
        .filter(|l| !l.is_empty())
        .collect();
    match lines.as_slice() {
        [main, tests] => Ok((main.clone(), tests.clone())),
        _ => Err(format!("README.md's set-up block should hold two commands, found {}: {lines:?}", lines.len())),
    }
}

fn shell(root: &Path, line: &str) -> Result<(), String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let (prog, args) = words.split_first().ok_or("empty command")?;
    let status = Command::new(prog).args(args).current_dir(root).status().map_err(|e| format!("{line}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{line}` failed ({status})"))
    }
}

pub fn run(args: Args) -> ExitCode {
    let root = crate::workspace_root();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap_or_default();
    let (main_job, tests) = match readme_commands(&readme) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if main_job != "cargo xtask verify" {
        eprintln!("error: README.md's main job is `{main_job}`, CI runs `cargo xtask verify`");
        return ExitCode::from(2);
    }
    type Step = Box<dyn Fn() -> Result<(), String>>;
    let r = root.clone();
    let steps: Vec<(&str, Step)> = vec![
        ("format", Box::new(move || shell(&r, "cargo fmt --all -- --check"))),
        ("features", {
            let r = root.clone();
            Box::new(move || crate::features::check(&r))
        }),
        ("clippy", {
            let r = root.clone();
            Box::new(move || shell(&r, "cargo clippy --workspace --all-targets --release -- -D warnings"))
        }),
        ("docs", {
            let r = root.clone();
            Box::new(move || docs(&r))
        }),
        ("browser", Box::new(browser)),
        ("tests", {
            let r = root.clone();
            Box::new(move || shell(&r, &tests))
        }),
        ("models", {
            let r = root.clone();
            Box::new(move || models(&r))
        }),
        ("fuzz", {
            let r = root.clone();
            Box::new(move || shell(&r, &format!("cargo xtask fuzz --runs {CI_FUZZ_RUNS}")))
        }),
        ("verify", Box::new(verify)),
        ("report", Box::new(report_check)),
    ];
    let free_at_start = free_gib(&root);
    if let Some(g) = free_at_start {
        println!("disk: {g:.1} GiB free where the build goes (a clean run takes up to about {CLEAN_BUILD_GIB} GiB)");
        if g < CLEAN_BUILD_GIB {
            eprintln!(
                "warning: only {g:.1} GiB free; a clean run takes up to about {CLEAN_BUILD_GIB} GiB, and a full disk \
                 shows as a linker killed by signal 7 (Bus error)"
            );
        }
    }
    let mut timings = Vec::new();
    let mut failed = None;
    for (name, step) in &steps {
        if args.skip.iter().any(|s| s == name) {
            println!("\n== {name}: skipped");
            continue;
        }
        println!("\n== {name}");
        let t0 = Instant::now();
        let r = step();
        timings.push((*name, t0.elapsed().as_secs_f64(), r.is_ok()));
        if let Err(e) = r {
            eprintln!("error: step `{name}`: {e}");
            failed = Some(*name);
            break;
        }
    }
    println!("\n== timings");
    for (name, s, ok) in &timings {
        println!("  {name:<8} {s:>7.1} s {}", if *ok { "ok" } else { "FAILED" });
    }
    if let (Some(a), Some(b)) = (free_at_start, free_gib(&root)) {
        println!("  disk: {a:.1} GiB free at the start, {b:.1} GiB at the end");
    }
    match failed {
        Some(_) => ExitCode::from(1),
        None => ExitCode::SUCCESS,
    }
}

/// What a clean CI run takes, with a margin: a clean clone held 2.3 GiB
/// after its CI run at 996e64f (sources, `target/`, verify's outputs; 3.8
/// GiB at a2345bd, before the dependencies lost their line tables), and a
/// first install of Chromium takes 0.4 GiB more outside it. The free space
/// the step table reports is read after `cargo xtask` built itself, so it
/// falls by less (1.7 GiB at 996e64f).
const CLEAN_BUILD_GIB: f64 = 3.0;

/// The space free on the file system of `dir`, in GiB, from POSIX `df -Pk`
/// (its fourth column, in 1024-byte blocks); `None` where `df` is missing or
/// prints something else.
fn free_gib(dir: &Path) -> Option<f64> {
    let out = Command::new("df").arg("-Pk").arg(dir).output().ok()?;
    df_free_gib(&String::from_utf8(out.stdout).ok()?)
}

/// The free space in `df -Pk`'s output (a header line, then one line per
/// file system), in GiB.
fn df_free_gib(text: &str) -> Option<f64> {
    let kib: f64 = text.lines().nth(1)?.split_whitespace().nth(3)?.parse().ok()?;
    Some(kib / (1024.0 * 1024.0))
}

/// The API docs build without a warning (a broken or private link, an
/// unclosed tag): `cargo doc --workspace --no-deps` with warnings denied.
/// In the release profile, so that the dependencies' metadata is clippy's
/// (in the dev profile they were all checked again: 157 s on CI's 2 cores,
/// against ~25 s).
fn docs(root: &Path) -> Result<(), String> {
    let line = "cargo doc --workspace --no-deps --release";
    let status = Command::new("cargo")
        .args(["doc", "--workspace", "--no-deps", "--release"])
        .env("RUSTDOCFLAGS", "-D warnings")
        .current_dir(root)
        .status()
        .map_err(|e| format!("{line}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`RUSTDOCFLAGS=\"-D warnings\" {line}` failed ({status})"))
    }
}

/// models/check_urdf.py (the generator reproduces the URDFs; the Python-side
/// checks). Python is optional locally; in CI it must be there.
fn models(root: &Path) -> Result<(), String> {
    let has_python = Command::new("python3").arg("--version").output().is_ok_and(|o| o.status.success());
    if !has_python {
        if crate::git::is_ci() {
            return Err("python3 is not installed; CI needs it for models/check_urdf.py".into());
        }
        println!("skipped: python3 not found (models/check_urdf.py needs it)");
        return Ok(());
    }
    let out = Command::new("python3")
        .arg("models/check_urdf.py")
        .current_dir(root)
        .output()
        .map_err(|e| format!("python3: {e}"))?;
    if out.status.success() {
        println!("models/check_urdf.py: all checks passed");
        Ok(())
    } else {
        Err(format!("models/check_urdf.py failed:\n{}", String::from_utf8_lossy(&out.stdout)))
    }
}

/// Where CI expects Debian's Chromium.
const CHROMIUM: &str = "/usr/bin/chromium";

/// Chromium for the report page's browser test (harness/tests/report_page.rs,
/// which fails without one when CI=true). In CI, Debian's `chromium` is
/// installed with apt-get when /usr/bin/chromium is missing (and `CHROME`
/// names no other browser); locally nothing is installed, and the test says
/// it was skipped.
fn browser() -> Result<(), String> {
    if let Some(p) = std::env::var_os("CHROME").filter(|p| Path::new(p).is_file()) {
        println!("CHROME={}", Path::new(&p).display());
        return Ok(());
    }
    if !Path::new(CHROMIUM).is_file() {
        if !crate::git::is_ci() {
            println!(
                "skipped: no {CHROMIUM}; the report page's browser test will say it skipped \
                 (`apt-get install chromium` or CHROME=/path/to/chrome to run it)"
            );
            return Ok(());
        }
        let t0 = Instant::now();
        install_chromium()?;
        println!("installed chromium in {:.0} s", t0.elapsed().as_secs_f64());
    }
    let out = Command::new(CHROMIUM).arg("--version").output().map_err(|e| format!("{CHROMIUM} --version: {e}"))?;
    if !out.status.success() {
        return Err(format!("{CHROMIUM} --version failed: {}", String::from_utf8_lossy(&out.stderr).trim()));
    }
    println!("{}", String::from_utf8_lossy(&out.stdout).trim());
    Ok(())
}

/// `apt-get update && apt-get install -y chromium` (CI runs as root).
fn install_chromium() -> Result<(), String> {
    let fail = |why: String| {
        format!(
            "installing Chromium for the report page's browser test: {why}. CI needs root and Debian's package \
             `chromium` (apt-get install chromium), or CHROME=/path/to/chrome naming an installed Chrome or Chromium"
        )
    };
    for args in [&["update"][..], &["install", "-y", "--no-install-recommends", "chromium"][..]] {
        println!("apt-get {}", args.join(" "));
        let status = Command::new("apt-get")
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .map_err(|e| fail(format!("apt-get: {e}")))?;
        if !status.success() {
            return Err(fail(format!("`apt-get {}` failed ({status})", args.join(" "))));
        }
    }
    if Path::new(CHROMIUM).is_file() {
        Ok(())
    } else {
        Err(fail(format!("apt-get installed `chromium` but there is no {CHROMIUM}")))
    }
}

/// docs/paper-reproduction.md is what this verify's results give.
fn report_check() -> Result<(), String> {
    let code = crate::report::run(crate::report::Args::check());
    if code == ExitCode::SUCCESS {
        Ok(())
    } else {
        Err("docs/paper-reproduction.md is stale".into())
    }
}

/// `cargo xtask verify`; with `RNS_AGAINST=REV` set (the workflow sets it to a
/// pull request's base), also the golden changes against REV.
fn verify() -> Result<(), String> {
    let against = std::env::var("RNS_AGAINST").ok().filter(|s| !s.trim().is_empty());
    let code = crate::verify::run(crate::verify::Args { against, ..Default::default() });
    if code == ExitCode::SUCCESS {
        Ok(())
    } else {
        Err("verify failed".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readme_names_the_two_commands() {
        let readme = std::fs::read_to_string(crate::workspace_root().join("README.md")).unwrap();
        let (main, tests) = readme_commands(&readme).unwrap();
        assert_eq!(main, "cargo xtask verify");
        assert!(tests.starts_with("cargo test"), "{tests}");
    }

    #[test]
    fn the_free_space_is_read_from_dfs_fourth_column() {
        let text = "Filesystem     1024-blocks     Used Available Capacity Mounted on\n\
                    /dev/vda         263174212 93323084   2306930      98% /\n";
        let g = df_free_gib(text).unwrap();
        assert!((g - 2_306_930.0 / 1_048_576.0).abs() < 1e-12, "{g}");
        assert_eq!(df_free_gib("Filesystem 1024-blocks Used Available\n"), None);
        assert_eq!(df_free_gib("header\n/dev/vda 1 2 lots 4% /\n"), None);
    }
}
