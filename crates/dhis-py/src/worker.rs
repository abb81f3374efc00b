//! Work off the interpreter: a job runs on the rayon pool with the GIL released while the
//! calling thread waits in slices of [`POLL`], checking for signals (Ctrl-C raises
//! `KeyboardInterrupt` and sets the job's stop flag, which the runner reads between chunks) and
//! reporting progress to a Python callable. Python is only ever called from the calling
//! thread; the job reports progress through atomics ([`Counter`]). After a stop request the
//! caller waits for the job to reach the runner's next chunk boundary (a second Ctrl-C gives up
//! at once).

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use crate::value_error;

/// How often the waiting thread checks for signals and progress.
const POLL: Duration = Duration::from_millis(50);

/// Progress of a job: the [`dhis_study::Progress`] the runner reports to, as atomics.
#[derive(Default)]
pub(crate) struct Counter {
    total: AtomicU64,
    done: AtomicU64,
    started: AtomicBool,
}

impl dhis_study::Progress for Counter {
    fn start(&self, total: u64) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(0, Ordering::Relaxed);
        self.started.store(true, Ordering::Release);
    }
    fn advance(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }
    fn finish(&self) {}
}

impl Counter {
    fn snapshot(&self) -> Option<(u64, u64)> {
        self.started
            .load(Ordering::Acquire)
            .then(|| (self.done.load(Ordering::Relaxed), self.total.load(Ordering::Relaxed)))
    }
}

/// What a job gets: the stop flag to honour and the progress to report to.
pub(crate) struct Job {
    /// Set when the caller was interrupted or its progress callback raised.
    pub stop: Arc<AtomicBool>,
    /// Progress of the job.
    pub progress: Arc<Counter>,
}

/// Pools built for a thread count, or (after a fork, key 0) for the default count.
static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();

/// Set in a child process after `fork`: rayon's global pool (and every pool built before) has no
/// threads there, so jobs go to pools built in the child.
static FORKED: AtomicBool = AtomicBool::new(false);

/// Called in the child after `os.fork()` (registered by `dhis/__init__.py`): forgets the pools of
/// the parent, whose threads did not survive the fork.
#[pyfunction]
pub fn _after_fork() {
    FORKED.store(true, Ordering::Relaxed);
    if let Some(pools) = POOLS.get() {
        // Not dropped: their threads are gone, and dropping would signal them.
        let old = std::mem::take(&mut *pools.lock().unwrap_or_else(|p| p.into_inner()));
        std::mem::forget(old);
    }
}

/// The pool of `threads` workers (built once per count and kept), or the global pool (`None`).
fn pool(threads: Option<usize>) -> PyResult<Option<Arc<rayon::ThreadPool>>> {
    let key = match threads {
        Some(n) if !(1..=usize::from(u16::MAX)).contains(&n) => {
            return Err(value_error(format!("threads={n}: outside its valid range [1, 65535]")));
        }
        Some(n) => n,
        None if FORKED.load(Ordering::Relaxed) => 0,
        None => return Ok(None),
    };
    let mut pools = POOLS.get_or_init(Default::default).lock().unwrap_or_else(|p| p.into_inner());
    if let Some(p) = pools.get(&key) {
        return Ok(Some(p.clone()));
    }
    let mut b = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("dhis-{i}"));
    if key > 0 {
        b = b.num_threads(key);
    }
    let p = Arc::new(b.build().map_err(|e| PyRuntimeError::new_err(format!("starting the thread pool: {e}")))?);
    pools.insert(key, p.clone());
    Ok(Some(p))
}

type Outcome<T> = std::thread::Result<T>;

/// Runs a small `work` on the calling thread with the GIL released: for a job that ends in well
/// under [`POLL`] (one design point), handing it to the pool and waiting for it costs more than
/// the job. Signals are checked once it returned.
pub(crate) fn run_inline<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&Job) -> T + Send,
{
    let job = Job { stop: Arc::new(AtomicBool::new(false)), progress: Arc::new(Counter::default()) };
    let out = py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&job))));
    let value = out.map_err(|panic| PyRuntimeError::new_err(panic_message(&panic)))?;
    py.check_signals()?;
    Ok(value)
}

/// Runs `work` on the pool of `threads` (the global pool when `None`) with the GIL released,
/// returning its result. Meanwhile the calling thread checks for signals every [`POLL`] and calls
/// `progress(done, total)` when the job advanced. A signal handler's exception (Ctrl-C:
/// `KeyboardInterrupt`) or one raised by `progress` sets the stop flag and is raised once the
/// job stopped at its next chunk boundary ([`wait_for_stop`]).
pub(crate) fn run<T, F>(
    py: Python<'_>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
    work: F,
) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce(&Job) -> T + Send + 'static,
{
    let pool = pool(threads)?;
    let job = Job { stop: Arc::new(AtomicBool::new(false)), progress: Arc::new(Counter::default()) };
    let (stop, counter) = (job.stop.clone(), job.progress.clone());
    let (tx, rx) = mpsc::channel::<Outcome<T>>();
    let task = move || {
        let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&job)));
        let _ = tx.send(out);
    };
    match &pool {
        Some(p) => p.spawn(task),
        None => rayon::spawn(task),
    }
    let mut rx = Some(rx);
    let mut reported: Option<(u64, u64)> = None;
    let report = |reported: &mut Option<(u64, u64)>| -> PyResult<()> {
        let (Some(cb), Some(now)) = (progress, counter.snapshot()) else { return Ok(()) };
        if *reported != Some(now) {
            *reported = Some(now);
            cb.call1(now)?;
        }
        Ok(())
    };
    loop {
        let r = rx.take().expect("the receiver is put back after every wait");
        let (got, r) = py.detach(move || (r.recv_timeout(POLL), r));
        rx = Some(r);
        match got {
            Ok(Ok(value)) => {
                report(&mut reported)?;
                return Ok(value);
            }
            Ok(Err(panic)) => return Err(PyRuntimeError::new_err(panic_message(&panic))),
            Err(RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err("internal error in dhis: the worker ended without a result"));
            }
            Err(RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals().and_then(|_| report(&mut reported)) {
                    stop.store(true, Ordering::Relaxed);
                    let r = rx.take().expect("the receiver is back");
                    return Err(wait_for_stop(py, r, e));
                }
            }
        }
    }
}

/// After a stop request: waits for the job to reach its next chunk boundary (so a folder it
/// writes is unlocked and no work goes on behind the caller's back), still answering signals —
/// a second Ctrl-C abandons the job at once. Returns the error to raise.
fn wait_for_stop<T: Send + 'static>(py: Python<'_>, rx: mpsc::Receiver<Outcome<T>>, first: PyErr) -> PyErr {
    let mut rx = Some(rx);
    loop {
        let r = rx.take().expect("the receiver is put back after every wait");
        let (got, r) = py.detach(move || (r.recv_timeout(POLL), r));
        rx = Some(r);
        match got {
            Ok(_) | Err(RecvTimeoutError::Disconnected) => return first,
            Err(RecvTimeoutError::Timeout) => {
                if py.check_signals().is_err() {
                    return first;
                }
            }
        }
    }
}

fn panic_message(payload: &Box<dyn std::any::Any + Send>) -> String {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_default();
    format!("internal error in dhis ({what}); please report it with the inputs")
}
