"""CI check of dhis's input distributions, factor groups, RBD-FAST and delta against SALib.

For each study folder, SALib rebuilds what dhis computed from the same files:

* sobol designs: SALib's `sobol.sample` of the problem recorded in runs.parquet (its `dists`,
  `bounds` and `groups`; unscrambled, skipping the first power of two >= N points, as dhis
  does) must equal the factor columns of every suspension/analysis/mode block in run order to
  1e-12 (relative), and `sobol.analyze` of the same outputs must give the S1 and ST that
  sensitivity.parquet holds, per factor or per group, to 1e-9;
* given-data designs (lhs, points, grid): `rbd_fast.analyze` (M = 10) must give the RBD-FAST S1
  to 1e-9, and `delta.analyze` with the study's resamples, confidence and seed the delta,
  delta_balanced and S1 values and their half-widths to 1e-9 (both draw numpy's legacy
  generator, which dhis reproduces).

SALib's delta takes about 20 s per metric of a 1000-row sample (dhis: under 1 s), so
`--delta-metrics K` limits the delta comparison to the first K metrics (in name order).

usage: check_gsa_extra.py [--delta-metrics K] STUDY_DIR [STUDY_DIR ...]
"""

import argparse
import json

import numpy as np
import pyarrow.parquet as pq
from SALib.analyze import delta, rbd_fast, sobol
from SALib.sample import sobol as sobol_sample

TOL = 1e-9
DESIGN_RTOL = 1e-12


def problem_of(spec):
    names = [f["name"] for f in spec["factors"]]
    problem = {
        "num_vars": len(names),
        "names": names,
        "bounds": [f["bounds"] for f in spec["factors"]],
        "dists": [f["dist"] for f in spec["factors"]],
    }
    if any(f.get("group") for f in spec["factors"]):
        problem["groups"] = [f["group"] for f in spec["factors"]]
    return names, problem


def rows_of(sens, susp, analysis, mode, metric):
    mine = sens[(sens.suspension == susp) & (sens.analysis == analysis) & (sens.metric == metric)]
    return mine[mine["mode"].isna()] if mode is None or mode != mode else mine[mine["mode"] == mode]


def one(mine, method, stat, name, what):
    row = mine[(mine.method == method) & (mine.statistic == stat) & (mine.parameter == name) & mine.parameter2.isna()]
    assert len(row) == 1, f"{what}: {method} {stat} {name}: {len(row)} rows"
    return row.iloc[0]


def check(study_dir: str, delta_metrics: int | None) -> None:
    runs_file = pq.ParquetFile(f"{study_dir}/runs.parquet")
    spec = json.loads(runs_file.metadata.metadata[b"dhis.gsa"])
    runs = runs_file.read().to_pandas()
    sens = pq.read_table(f"{study_dir}/sensitivity.parquet").to_pandas()
    names, problem = problem_of(spec)
    settings = spec["settings"]
    design_checked, compared, worst = 0, 0, 0.0
    if spec["method"] == "sobol":
        n_rows = len(runs[["suspension", "analysis", "mode"]].drop_duplicates())
        block = len(runs) // n_rows
        k = len(set(problem.get("groups", names)))
        n = block // (2 * k + 2 if spec["second_order"] else k + 2)
        skip = max(16, 1 << (n - 1).bit_length())
        ref_design = sobol_sample.sample(
            problem, n, calc_second_order=spec["second_order"], scramble=False, skip_values=skip
        )
        assert ref_design.shape == (block, len(names)), f"{study_dir}: SALib design {ref_design.shape}, dhis {block} rows"
    for (susp, analysis, mode), group in runs.groupby(["suspension", "analysis", "mode"], dropna=False, sort=True):
        group = group.sort_values("run")
        what = f"{study_dir}: {susp} {analysis} {mode}"
        assert (group["status"] != "failed").all(), f"{what}: failed runs; this check covers complete designs"
        x = group[names].to_numpy(dtype=float)
        if spec["method"] == "sobol":
            np.testing.assert_allclose(x, ref_design, rtol=DESIGN_RTOL, atol=0, err_msg=f"{what}: design")
            design_checked += 1
        for m_index, metric in enumerate(sorted(set(sens["metric"]))):
            y = group[metric].to_numpy(dtype=float)
            mine = rows_of(sens, susp, analysis, mode, metric)
            if mine.empty or np.isnan(y).any():
                continue
            pairs = []  # (method, statistic, factor or group, dhis column, SALib value)
            if spec["method"] == "sobol":
                ref = sobol.analyze(problem, y, calc_second_order=spec["second_order"], print_to_console=False, seed=1)
                labels = list(dict.fromkeys(problem.get("groups", names)))
                for stat in ["S1", "ST"]:
                    pairs += [("sobol", stat, label, "value", ref[stat][j]) for j, label in enumerate(labels)]
            else:
                methods = spec["methods"]
                if "rbd_fast" in methods:
                    ref = rbd_fast.analyze(problem, x, y, M=10, num_resamples=settings["bootstrap"],
                                           conf_level=settings["confidence"], seed=settings["seed"])
                    pairs += [("rbd_fast", "S1", name, "value", ref["S1"][j]) for j, name in enumerate(names)]
                if "delta" in methods and (delta_metrics is None or m_index < delta_metrics):
                    ref = delta.analyze(problem, x, y, num_resamples=settings["bootstrap"],
                                        conf_level=settings["confidence"], seed=max(settings["seed"], 1))
                    for stat, salib in [("delta", "delta_raw"), ("delta_balanced", "delta_balanced"), ("S1", "S1")]:
                        for j, name in enumerate(names):
                            pairs.append(("delta", stat, name, "value", ref[salib][j]))
                            pairs.append(("delta", stat, name, "conf", ref[salib + "_conf"][j]))
            for method, stat, label, column, want in pairs:
                got = float(one(mine, method, stat, label, f"{what} {metric}")[column])
                diff = abs(got - float(want))
                worst = max(worst, diff)
                assert diff <= TOL, f"{what} {metric} {method} {stat} {label} {column}: dhis {got!r} SALib {want!r}"
                compared += 1
    assert compared > 0, f"{study_dir}: nothing compared"
    design = f"; {design_checked} design blocks equal SALib's sobol.sample" if design_checked else ""
    methods = spec["method"] if spec["method"] != "given" else "+".join(spec["methods"])
    print(f"{study_dir}: {compared} {methods} estimates match SALib (max |diff| {worst:.2e} <= {TOL}){design}")


parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--delta-metrics", type=int, default=None, metavar="K")
parser.add_argument("study_dirs", nargs="+", metavar="STUDY_DIR")
args = parser.parse_args()
for d in args.study_dirs:
    check(d, args.delta_metrics)
