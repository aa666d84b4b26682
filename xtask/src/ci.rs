//! `cargo xtask ci`: exactly what CI runs, in one place (`.ci/run` and the
//! GitHub workflow both call it). The steps: the format check, clippy with
//! warnings denied, the README's test command (read from the README's
//! set-up block, so the README stays true), the model checks, and the main
//! job `verify`, then `report --check` (the committed report is what these
//! results give). Each scenario is simulated once per CI run: the goldens are
//! checked by verify only (the tests do not re-run the scenarios). The step
//! timings are printed at the end.

use std::path::Path;
use std::process::{Command, ExitCode};
use std::time::Instant;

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
        ("clippy", {
            let r = root.clone();
            Box::new(move || shell(&r, "cargo clippy --workspace --all-targets --release -- -D warnings"))
        }),
        ("tests", {
            let r = root.clone();
            Box::new(move || shell(&r, &tests))
        }),
        ("models", {
            let r = root.clone();
            Box::new(move || models(&r))
        }),
        ("verify", Box::new(verify)),
        ("report", Box::new(report_check)),
    ];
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
    match failed {
        Some(_) => ExitCode::from(1),
        None => ExitCode::SUCCESS,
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

/// docs/paper-reproduction.md is what this verify's results give.
fn report_check() -> Result<(), String> {
    let code = crate::report::run(crate::report::Args::check());
    if code == ExitCode::SUCCESS {
        Ok(())
    } else {
        Err("docs/paper-reproduction.md is stale".into())
    }
}

fn verify() -> Result<(), String> {
    let code = crate::verify::run(crate::verify::Args::default());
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
}
