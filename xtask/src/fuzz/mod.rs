//! `cargo xtask fuzz`: generated and mutated inputs against parsing and
//! validation, on stable Rust.
//!
//! Every input is a function of `--seed` and its index ([`gen::generate`]):
//! a scenario spec with `--set` strings, a robot variant with its URDF, or a
//! lone `--set` string, mutated from the corpora (specs/,
//! harness/tests/bad_specs/, models/, the bad-model cases of
//! controller/tests/corpus/) by operations drawn with `arbitrary`
//! ([`gen`]). Each input is checked in-process ([`check`]): nothing panics,
//! a rejection is a list of errors that each carry a location, and an
//! accepted input is runnable (every number the run uses is finite, the
//! control period is a whole number of plant steps, a model's H and g are
//! finite). Models are loaded once and reused.
//!
//! The inputs run in batches in worker processes (this binary, `--worker`),
//! two at a time; a worker reports each input's index before checking it,
//! so an input that hangs (no report for `--hang` seconds) or kills its
//! worker (a stack overflow, an abort) is known by its index. The driver
//! then restarts the batch after it. Findings are written to
//! `target/fuzz/<seed>-<index>.txt`; `--show INDEX` prints one input and its
//! verdict. Exit code: 0 nothing found, 1 findings, 2 bad arguments.

mod check;
mod gen;

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct Args {
    /// Inputs to try.
    #[arg(long, default_value_t = 100_000)]
    pub runs: u64,
    /// Seed: every input is a function of the seed and its index.
    #[arg(long, default_value_t = 14)]
    pub seed: u64,
    /// Worker processes at once.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Inputs per worker batch.
    #[arg(long, default_value_t = 5_000)]
    pub batch: u64,
    /// Seconds without progress after which an input counts as a hang.
    #[arg(long, default_value_t = 10.0)]
    pub hang: f64,
    /// Print input INDEX of this seed and its verdict (no workers).
    #[arg(long, value_name = "INDEX")]
    pub show: Option<u64>,
    /// Internal: check inputs START..START+COUNT in this process and report on stdout.
    #[arg(long, hide = true, value_name = "START")]
    pub worker: Option<u64>,
    #[arg(long, hide = true, default_value_t = 0)]
    pub count: u64,
}

pub fn run(args: Args) -> ExitCode {
    let corpus = match gen::Corpus::load(&crate::workspace_root()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: fuzz corpus: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(start) = args.worker {
        return worker(&corpus, args.seed, start, args.count);
    }
    if let Some(index) = args.show {
        let input = gen::generate(&corpus, args.seed, index);
        println!("{}", input.render());
        let checker = check::Checker::new();
        println!("\n== verdict: {}", checker.verdict(&input));
        return ExitCode::SUCCESS;
    }
    if args.workers == 0 || args.batch == 0 || args.hang.is_nan() || args.hang <= 0.0 {
        eprintln!("error: --workers, --batch and --hang must be > 0");
        return ExitCode::from(2);
    }
    drive(&args, &corpus)
}

/// A worker: check inputs `start..start + count`; `at I` before each,
/// `finding I <what>` for each finding, `done <accepted> <rejected>` at the end.
fn worker(corpus: &gen::Corpus, seed: u64, start: u64, count: u64) -> ExitCode {
    std::panic::set_hook(Box::new(|_| {}));
    let checker = check::Checker::new();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let (mut accepted, mut rejected) = (0u64, 0u64);
    for i in start..start + count {
        let _ = writeln!(out, "at {i}");
        let _ = out.flush();
        let input = gen::generate(corpus, seed, i);
        match checker.run(&input) {
            check::Verdict::Accepted => accepted += 1,
            check::Verdict::Rejected => rejected += 1,
            check::Verdict::Finding(what) => {
                let _ = writeln!(out, "finding {i} {}", what.replace('\n', "\\n"));
            }
        }
    }
    let _ = writeln!(out, "done {accepted} {rejected}");
    ExitCode::SUCCESS
}

/// One running worker.
struct Running {
    child: Child,
    /// The batch (start inclusive, end exclusive).
    start: u64,
    end: u64,
    /// The input it reported last, and when.
    at: Option<u64>,
    since: Instant,
    done: bool,
}

enum Event {
    Line(u64, String),
    Closed(u64),
}

/// What the driver found.
#[derive(Default)]
struct Tally {
    accepted: u64,
    rejected: u64,
    /// Inputs checked by a worker that died or hung before its summary.
    unsplit: u64,
    findings: Vec<(u64, String)>,
}

impl Tally {
    /// A worker stopped on input `at` of its batch: count the inputs before it,
    /// record the finding, and queue the rest of the batch.
    fn stopped(&mut self, r: &Running, what: String, queue: &mut std::collections::VecDeque<(u64, u64)>) {
        let i = r.at.unwrap_or(r.start);
        self.unsplit += i - r.start;
        self.findings.push((i, what));
        if i + 1 < r.end {
            queue.push_back((i + 1, r.end));
        }
    }
}

fn spawn(args: &Args, id: u64, start: u64, end: u64, tx: &mpsc::Sender<Event>) -> Result<Running, String> {
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let mut child = Command::new(exe)
        .args(["fuzz", "--seed", &args.seed.to_string(), "--worker", &start.to_string()])
        .args(["--count", &(end - start).to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| format!("cannot start a worker: {e}"))?;
    let stdout = child.stdout.take().ok_or("worker without stdout")?;
    let tx = tx.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            match line {
                Ok(l) => {
                    if tx.send(Event::Line(id, l)).is_err() {
                        return;
                    }
                }
                Err(_) => break,
            }
        }
        let _ = tx.send(Event::Closed(id));
    });
    Ok(Running { child, start, end, at: None, since: Instant::now(), done: false })
}

fn drive(args: &Args, corpus: &gen::Corpus) -> ExitCode {
    let t0 = Instant::now();
    let mut queue: std::collections::VecDeque<(u64, u64)> =
        (0..args.runs).step_by(args.batch as usize).map(|a| (a, (a + args.batch).min(args.runs))).collect();
    let (tx, rx) = mpsc::channel();
    // Workers by a unique id: a hung worker's reader may report after its slot is reused.
    let mut running: std::collections::BTreeMap<u64, Running> = Default::default();
    let mut next_id = 0u64;
    let mut tally = Tally::default();
    let hang = Duration::from_secs_f64(args.hang);
    loop {
        while running.len() < args.workers {
            let Some((a, b)) = queue.pop_front() else { break };
            match spawn(args, next_id, a, b, &tx) {
                Ok(r) => {
                    running.insert(next_id, r);
                    next_id += 1;
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            }
        }
        if running.is_empty() {
            break;
        }
        match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(Event::Line(id, line)) => {
                let Some(r) = running.get_mut(&id) else { continue };
                let mut words = line.splitn(3, ' ');
                match (words.next(), words.next(), words.next()) {
                    (Some("at"), Some(i), _) => {
                        r.at = i.parse().ok();
                        r.since = Instant::now();
                    }
                    (Some("finding"), Some(i), Some(what)) => {
                        tally.findings.push((i.parse().unwrap_or(u64::MAX), what.replace("\\n", "\n")))
                    }
                    (Some("done"), Some(a), Some(rj)) => {
                        tally.accepted += a.parse::<u64>().unwrap_or(0);
                        tally.rejected += rj.parse::<u64>().unwrap_or(0);
                        r.done = true;
                    }
                    _ => {}
                }
            }
            Ok(Event::Closed(id)) => {
                let Some(mut r) = running.remove(&id) else { continue };
                let status = r.child.wait().map(|s| s.to_string()).unwrap_or_else(|e| e.to_string());
                if !r.done {
                    // The worker died on input `at`: a crash that catch_unwind cannot see.
                    tally.stopped(&r, format!("the worker died ({status}) on this input"), &mut queue);
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        let hung: Vec<u64> =
            running.iter().filter(|(_, r)| !r.done && r.since.elapsed() > hang).map(|(id, _)| *id).collect();
        for id in hung {
            if let Some(mut r) = running.remove(&id) {
                let _ = r.child.kill();
                let _ = r.child.wait();
                tally.stopped(&r, format!("hang: no progress for {} s on this input", args.hang), &mut queue);
            }
        }
    }
    report(args, corpus, &tally, t0.elapsed())
}

fn report(args: &Args, corpus: &gen::Corpus, tally: &Tally, took: Duration) -> ExitCode {
    let checked = tally.accepted + tally.rejected + tally.unsplit + tally.findings.len() as u64;
    let dir = crate::workspace_root().join("target").join("fuzz");
    let mut findings = tally.findings.clone();
    findings.sort();
    for (i, what) in &findings {
        let input = gen::generate(corpus, args.seed, *i);
        let path = dir.join(format!("{}-{i}.txt", args.seed));
        let _ = std::fs::create_dir_all(&dir);
        let _ = std::fs::write(&path, format!("{what}\n\n{}\n", input.render()));
        println!("FINDING seed {} input {i}: {what}\n  input in {}", args.seed, path.display());
    }
    println!(
        "fuzz: {checked} inputs (seed {}) in {:.1} s, {:.0} inputs/s: {} accepted, {} rejected with located errors, {} findings",
        args.seed,
        took.as_secs_f64(),
        checked as f64 / took.as_secs_f64().max(1e-9),
        tally.accepted,
        tally.rejected,
        findings.len()
    );
    if checked < args.runs {
        println!("error: {} inputs were not checked", args.runs - checked);
        return ExitCode::from(1);
    }
    if findings.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
