//! The project's command line: `cargo xtask <command>` (alias in
//! `.cargo/config.toml`). Subcommands are declared here, one module each.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod ci;
mod converge;
mod dynamics;
mod features;
mod fuzz;
mod git;
mod golden_diff;
mod progress;
mod report;
mod scenarios;
mod verify;

#[derive(Parser)]
#[command(name = "xtask", about = "Reactionless motion control: scenarios, dynamics and checks")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run every check and scenario (the main job; CI runs it).
    Verify(verify::Args),
    /// Run one spec verbosely: verdicts, metrics, where its MCAP and SVG are.
    Run(scenarios::RunArgs),
    /// Accept the current results as goldens (never in CI).
    Bless(scenarios::BlessArgs),
    /// Scaffold specs/NAME.toml from a commented template.
    New(scenarios::NewArgs),
    /// Write specs/scenario.schema.json from the spec types.
    Schema(scenarios::SchemaArgs),
    /// Join shard outputs (folders with results.json) into one matrix.
    Merge(scenarios::MergeArgs),
    /// Print H, c, g, mass, centre of mass and the partition blocks of a model at a configuration.
    Dynamics(dynamics::Args),
    /// Fuzz parsing and validation: mutated specs, variants, URDFs and --set strings.
    Fuzz(fuzz::Args),
    /// Everything CI runs, in order: format, features, clippy, docs, the tests, model checks, fuzz, verify.
    Ci(ci::Args),
    /// Plant convergence of one spec: rapier at several plant steps against the reference plant.
    Converge(converge::Args),
    /// Regenerate docs/paper-reproduction.md from the last verify's results (`--check`: only compare).
    Report(report::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Verify(args) => verify::run(args),
        Command::Run(args) => scenarios::run(args),
        Command::Bless(args) => scenarios::bless(args),
        Command::New(args) => scenarios::new(args),
        Command::Schema(args) => scenarios::schema(args),
        Command::Merge(args) => scenarios::merge(args),
        Command::Dynamics(args) => dynamics::run(args),
        Command::Fuzz(args) => fuzz::run(args),
        Command::Ci(args) => ci::run(args),
        Command::Report(args) => report::run(args),
        Command::Converge(args) => converge::run(args),
    }
}

/// Path of the workspace root (xtask's parent folder), so commands work from any directory.
pub fn workspace_root() -> std::path::PathBuf {
    let manifest = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}

/// A robot name (`justin` → `models/justin.toml`) or a path to a variant file
/// (relative to the working directory); names fall back to this workspace's models/.
pub fn resolve_model(name: &str) -> std::path::PathBuf {
    let cwd = std::env::current_dir().unwrap_or_else(|_| workspace_root());
    let p = rns_harness::robots::resolve(&cwd, name);
    if p.exists() {
        p
    } else {
        rns_harness::robots::resolve(&workspace_root(), name)
    }
}
