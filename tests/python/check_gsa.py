"""CI check of dhis's Sobol and Morris indices against SALib.

SALib reads the same design (the parameter columns of runs.parquet, in run order) and the same
outputs, and its point estimates must match the ones dhis wrote to sensitivity.parquet to 1e-9:
S1, ST (Saltelli 2010 / Jansen, SALib's estimator) and, with second order, S2 for a sobol
design; mu, mu_star and sigma for a morris design. Bootstrap intervals are not compared: they depend on each library's random
generator.

usage: check_gsa.py STUDY_DIR [STUDY_DIR ...]
"""

import json
import sys

import numpy as np
import pyarrow.parquet as pq
from SALib.analyze import morris, sobol

TOL = 1e-9


def check(study_dir: str) -> int:
    runs_file = pq.ParquetFile(f"{study_dir}/runs.parquet")
    spec = json.loads(runs_file.metadata.metadata[b"dhis.gsa"])
    runs = runs_file.read().to_pandas()
    sens = pq.read_table(f"{study_dir}/sensitivity.parquet").to_pandas()
    names = [f["name"] for f in spec["factors"]]
    problem = {"num_vars": len(names), "names": names, "bounds": [[f["from"], f["to"]] for f in spec["factors"]]}
    compared, worst = 0, 0.0
    for (susp, analysis, mode), group in runs.groupby(["suspension", "analysis", "mode"], dropna=False, sort=True):
        group = group.sort_values("run")
        assert (group["status"] != "failed").all(), f"{study_dir}: failed runs; this check covers complete designs"
        for metric in sorted(set(sens["metric"])):
            y = group[metric].to_numpy(dtype=float)
            mine = sens[(sens.suspension == susp) & (sens.analysis == analysis) & (sens.metric == metric)]
            mine = mine[mine["mode"].isna()] if mode is None or mode != mode else mine[mine["mode"] == mode]
            if mine.empty or np.isnan(y).any():
                continue
            if spec["method"] == "sobol":
                ref = sobol.analyze(problem, y, calc_second_order=spec["second_order"], print_to_console=False, seed=1)
                pairs = [("S1", ref["S1"]), ("ST", ref["ST"])]
                if spec["second_order"]:
                    for j in range(len(names)):
                        for k in range(j + 1, len(names)):
                            row = mine[(mine.statistic == "S2") & (mine.parameter == names[j]) & (mine.parameter2 == names[k])]
                            assert len(row) == 1, f"{study_dir}: {susp} {metric} S2 {names[j]} x {names[k]}: {len(row)} rows"
                            diff = abs(float(row["value"].iloc[0]) - float(ref["S2"][j, k]))
                            worst = max(worst, diff)
                            assert diff <= TOL, f"{study_dir}: {susp} {metric} S2 {names[j]} x {names[k]}: {diff}"
                            compared += 1
            else:
                x = group[names].to_numpy(dtype=float)
                ref = morris.analyze(problem, x, y, num_levels=spec["levels"], print_to_console=False, seed=1)
                pairs = [("mu", ref["mu"]), ("mu_star", ref["mu_star"]), ("sigma", ref["sigma"])]
            for stat, values in pairs:
                for name, value in zip(names, values):
                    row = mine[(mine.statistic == stat) & (mine.parameter == name) & mine.parameter2.isna()]
                    assert len(row) == 1, f"{study_dir}: {susp} {mode} {metric} {stat} {name}: {len(row)} rows"
                    diff = abs(float(row["value"].iloc[0]) - float(value))
                    worst = max(worst, diff)
                    assert diff <= TOL, f"{study_dir}: {susp} {mode} {metric} {stat} {name}: dhis {row['value'].iloc[0]!r} SALib {value!r}"
                    compared += 1
    assert compared > 0, f"{study_dir}: nothing compared"
    print(f"{study_dir}: {compared} {spec['method']} estimates match SALib (max |diff| {worst:.2e} <= {TOL})")
    return compared


for d in sys.argv[1:]:
    check(d)
