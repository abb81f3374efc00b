"""Speed of dhis.Model.evaluate: throughput against `dhis run`, and per-call overhead.

usage: python crates/dhis-py/bench/bench_evaluate.py --dhis target/release/dhis [--threads 2] [--repeat 3]

1. Throughput. The 24,576 points of studies/gsa_handling.toml (S-III handling, Sobol N = 2^12
   over Table 3), drawn by SALib exactly as dhis draws them (unscrambled, skip 4096), evaluated
   by `Model.from_study(gsa_handling).evaluate(X, threads=T)`; against the wall time of
   `dhis run studies/gsa_handling.toml --threads T --quiet` (which also writes runs.parquet and
   computes the bootstrap intervals), and the runner alone (`run_rows`, timed inside the job).
   Best of --repeat interleaved runs each.

2. Per-call overhead of one row: the wall time of `evaluate` on a single point minus the time
   the runner itself (`dhis_study::run_rows`, timed inside the job on the worker thread) takes
   for the same point, median over many calls; for a ride row (S-III, bounce) and a handling
   row. What remains is the cost of the binding: argument checks, the array copies, the study
   built for the point, handing the job to the rayon pool and back (the GIL released and
   re-acquired), reading the metrics off the rows and the NumPy result.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from SALib import ProblemSpec

import dhis

REPO = Path(__file__).resolve().parents[3]
STUDY = REPO / "studies" / "gsa_handling.toml"


def timed(f) -> float:
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def throughput(dhis_bin: Path, threads: int, repeat: int) -> None:
    problem = dhis.salib_problem(STUDY)
    X = ProblemSpec(problem).sample_sobol(4096, calc_second_order=False, scramble=False, skip_values=4096).samples
    model = dhis.Model.from_study(STUDY)
    n = len(X)
    evaluate, cli, rows = [], [], []
    with tempfile.TemporaryDirectory() as d:
        cmd = [str(dhis_bin), "run", str(STUDY), "--threads", str(threads), "--quiet", "--overwrite", "--out", d]
        # Interleaved, so a change of load on a shared machine hits all three alike.
        for _ in range(repeat):
            evaluate.append(timed(lambda: model.evaluate(X, threads=threads)))
            cli.append(timed(lambda: subprocess.run(cmd, check=True, capture_output=True)))
            rows.extend(model._time_run_rows(X, repeat=1, threads=threads))
    t_eval, t_cli, t_rows = min(evaluate), min(cli), min(rows)
    print(f"throughput, {n} S-III handling points, {threads} threads (best of {repeat}, interleaved):")
    print(f"  Model.evaluate      {t_eval:7.3f} s  {n / t_eval:8.0f} points/s   (all: {', '.join(f'{t:.2f}' for t in evaluate)})")
    print(f"  dhis run            {t_cli:7.3f} s  {n / t_cli:8.0f} points/s   (all: {', '.join(f'{t:.2f}' for t in cli)})")
    print(f"  run_rows (runner)   {t_rows:7.3f} s  {n / t_rows:8.0f} points/s   (all: {', '.join(f'{t:.2f}' for t in rows)})")
    print(f"  evaluate / dhis run throughput: {t_cli / t_eval:.3f}")


def overhead(label: str, model: dhis.Model, x: np.ndarray, calls: int) -> None:
    for _ in range(20):  # warm-up: pool threads, caches
        model.evaluate(x)
    walls = []
    for _ in range(calls):
        t = time.perf_counter()
        model.evaluate(x)
        walls.append(time.perf_counter() - t)
    inner = model._time_run_rows(x, repeat=calls)
    wall, run = statistics.median(walls), statistics.median(inner)
    print(
        f"  {label:<22} evaluate {wall * 1e6:9.1f} us   run_rows {run * 1e6:9.1f} us   "
        f"overhead {(wall - run) * 1e6:6.1f} us  (medians of {calls})"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dhis", type=Path, default=REPO / "target" / "release" / "dhis", help="release dhis binary")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--calls", type=int, default=2000, help="calls per per-call measurement")
    a = ap.parse_args()
    print(f"dhis {dhis.__version__} ({dhis.__commit__ or 'commit unknown'})")
    throughput(a.dhis, a.threads, a.repeat)
    print("per-call overhead, one row:")
    ride = dhis.Model("S-III", "ride", mode="bounce", names=["hydraulics.p0_mpa"])
    overhead("ride (S-III, bounce)", ride, np.array([[2.0]]), a.calls)
    handling = dhis.Model("S-III", names=["hydraulics.p0_mpa"])
    overhead("handling (S-III)", handling, np.array([[2.0]]), max(a.calls // 10, 50))


if __name__ == "__main__":
    main()
