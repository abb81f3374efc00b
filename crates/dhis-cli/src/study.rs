//! `dhis run`, `dhis reproduce` and `dhis merge`: studies on a thread pool with progress.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use dhis_study::{Progress, RunError, RunOptions, Silent, Study, Summary, assemble, read_manifest, run_study};
use indicatif::{ProgressBar, ProgressStyle};

use crate::Failure;
use crate::args::{ReproduceConfig, RunConfig};

/// Set by Ctrl-C; the runner stops after the chunk in flight.
static STOP: AtomicBool = AtomicBool::new(false);

fn install_ctrl_c() {
    // A second installation (several studies in one process) is refused; the first stays.
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
}

/// A bar with runs done, rate and ETA on a terminal.
struct Bar(ProgressBar);

impl Progress for Bar {
    fn start(&self, total: u64) {
        self.0.set_length(total);
    }
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// Plain lines every few seconds, for logs and CI.
struct Lines {
    name: String,
    state: Mutex<(u64, u64, Instant, Instant)>,
}

impl Progress for Lines {
    fn start(&self, total: u64) {
        let now = Instant::now();
        *self.state.lock().expect("progress lock") = (0, total, now, now);
    }
    fn advance(&self, n: u64) {
        let mut s = self.state.lock().expect("progress lock");
        s.0 += n;
        if s.3.elapsed() >= Duration::from_secs(5) {
            s.3 = Instant::now();
            let rate = s.0 as f64 / s.2.elapsed().as_secs_f64();
            let eta = (s.1 - s.0) as f64 / rate.max(1e-9);
            eprintln!("{}: {}/{} design points, {rate:.0}/s, ETA {eta:.0} s", self.name, s.0, s.1);
        }
    }
    fn finish(&self) {}
}

fn progress_for(name: &str, quiet: bool) -> Box<dyn Progress> {
    if quiet {
        Box::new(Silent)
    } else if std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(0).with_style(
            ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} design points  {rate}  ETA {eta}")
                .expect("a valid template")
                .with_key("rate", |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.0}/s", s.per_sec());
                })
                .progress_chars("=> "),
        );
        bar.set_prefix(name.to_string());
        Box::new(Bar(bar))
    } else {
        Box::new(Lines { name: name.to_string(), state: Mutex::new((0, 0, Instant::now(), Instant::now())) })
    }
}

fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    b.build().map_err(|e| anyhow!("starting the thread pool: {e}"))
}

pub fn analyze(dir: &Path) -> Result<()> {
    if !dir.join("runs.parquet").is_file() {
        return Err(anyhow!("{}: no runs.parquet; `dhis run` or `dhis merge` writes it", dir.display()));
    }
    match dhis_study::analyze(dir)? {
        dhis_study::Analyzed::Oat => println!("g(x) recomputed -> {}", dir.join("sensitivity.parquet").display()),
        dhis_study::Analyzed::Gsa(s) => println!(
            "indices of {} outputs recomputed ({} constant, skipped; {} base samples or trajectories dropped) -> {}",
            s.analysed,
            s.constant,
            s.dropped,
            dir.join("sensitivity.parquet").display()
        ),
    }
    Ok(())
}

fn report(name: &str, out: &Path, s: &Summary, shard: Option<(usize, usize)>) {
    let rows = s.ok + s.warning + s.failed;
    let what = match shard {
        Some((k, n)) => format!("shard {k}/{n}, {} chunks; join with `dhis merge`", s.chunks),
        None => format!("{} chunks", s.chunks),
    };
    println!(
        "{name}: {rows} rows: {} ok, {} warning, {} failed ({what}, {} computed now) -> {}",
        s.ok,
        s.warning,
        s.failed,
        s.computed_chunks,
        out.display()
    );
}

fn run_one(study: &Study, out: &Path, c: Option<&RunConfig>, quiet: bool) -> Result<Summary, RunError> {
    let progress = progress_for(&study.name, quiet);
    let opts = RunOptions {
        out: out.to_path_buf(),
        resume: c.is_some_and(|c| c.resume),
        shard: c.and_then(|c| c.shard),
        stop: &STOP,
        stop_after_chunks: c.and_then(|c| c.stop_after_chunks),
    };
    run_study(study, &opts, progress.as_ref())
}

pub fn run(c: &RunConfig) -> Result<(), Failure> {
    install_ctrl_c();
    let pool = pool(c.threads).map_err(Failure::Run)?;
    match pool.install(|| run_one(&c.study, &c.out, Some(c), c.quiet)) {
        Ok(s) => {
            report(&c.study.name, &c.out, &s, c.shard);
            Ok(())
        }
        Err(e @ RunError::Interrupted { .. }) => Err(Failure::Interrupted(anyhow!("{}: {e}", c.study.name))),
        Err(e) => Err(Failure::Run(anyhow!(e).context(format!("running {}", c.study.name)))),
    }
}

pub fn reproduce(c: &ReproduceConfig) -> Result<()> {
    install_ctrl_c();
    let pool = pool(c.threads)?;
    let start = Instant::now();
    for study in &c.studies {
        let out = c.out.join(&study.name);
        let s =
            pool.install(|| run_one(study, &out, None, c.quiet)).with_context(|| format!("running {}", study.name))?;
        report(&study.name, &out, &s, None);
    }
    println!("reproduced {} studies in {:.1} s -> {}", c.studies.len(), start.elapsed().as_secs_f64(), c.out.display());
    Ok(())
}

pub fn merge(dirs: &[PathBuf], out: Option<&Path>) -> Result<()> {
    let manifest = read_manifest(&dirs[0])?;
    for d in &dirs[1..] {
        if read_manifest(d)? != manifest {
            return Err(anyhow!("{} holds parts of a different study than {}", d.display(), dirs[0].display()));
        }
    }
    let study = Study::parse(Path::new(&manifest.source.path), &manifest.source.text)?;
    let out = out.unwrap_or(&dirs[0]);
    std::fs::create_dir_all(out).with_context(|| out.display().to_string())?;
    let s = assemble(&study, dirs, out)?;
    report(&study.name, out, &s, None);
    Ok(())
}
