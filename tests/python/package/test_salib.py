"""SALib drives the model: the documented chain runs, and on dhis's own design (SALib's
unscrambled Sobol sequence with SALib's skip) its indices equal those of `dhis run`."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest
from SALib import ProblemSpec

import dhis

N = 256
STUDY = f"""name = "sobol_small"
analyses = ["handling"]
suspensions = ["S-III"]

[design]
kind = "sobol"
ranges = "table3"
n = {N}

[sensitivity]
bootstrap = 100
seed = 1
"""


def salib_skip(n: int) -> int:
    """dhis-gsa's saltelli_skip: the smallest power of two >= n, at least 16."""
    return max(16, 1 << (n - 1).bit_length())


def test_the_documented_chain_runs(repo):
    s = repo / "studies" / "gsa_handling.toml"
    model = dhis.Model.from_study(s)
    sp = (
        ProblemSpec(dhis.salib_problem(s))
        .sample_sobol(64, calc_second_order=False)
        .evaluate(model.evaluate)
        .analyze_sobol(calc_second_order=False)
    )
    Y = sp.results
    assert Y.shape == (64 * 6, len(model.outputs)) and np.isfinite(Y).all()
    si = sp.analysis["Y1"]
    assert np.all(np.isfinite(si["ST"])) and np.all(si["ST"] > -0.2)


@pytest.fixture(scope="module")
def sobol_study(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("sobol")
    (d / "sobol.toml").write_text(STUDY)
    cli("run", d / "sobol.toml", "--out", d / "out", "--quiet")
    return d / "sobol.toml", d / "out"


def test_indices_equal_dhis_analyze(sobol_study, cli):
    study, out = sobol_study
    cli("analyze", out)
    model = dhis.Model.from_study(study)
    problem = dhis.salib_problem(study, outputs=model.output_names)
    sp = ProblemSpec(problem).sample_sobol(N, calc_second_order=False, scramble=False, skip_values=salib_skip(N))

    runs = pq.read_table(out / "runs.parquet").to_pandas().sort_values("run")
    # SALib's sample is dhis's design, bit for bit, and so are the outputs.
    design = runs[problem["names"]].to_numpy()
    np.testing.assert_array_equal(sp.samples.view(np.uint64), design.view(np.uint64))
    sp.evaluate(model.evaluate)
    want = runs[model.outputs].to_numpy(dtype=np.float64)
    np.testing.assert_array_equal(sp.results.view(np.uint64), want.view(np.uint64))

    sp.analyze_sobol(calc_second_order=False, seed=1)
    sens = pq.read_table(out / "sensitivity.parquet").to_pandas()
    compared = 0
    for metric in model.outputs:
        mine = sens[sens.metric == metric]
        if mine.empty:
            continue
        ref = sp.analysis[metric]
        for stat in ("S1", "ST"):
            for j, name in enumerate(problem["names"]):
                row = mine[(mine.statistic == stat) & (mine.parameter == name)]
                assert len(row) == 1, (metric, stat, name)
                assert abs(float(row["value"].iloc[0]) - float(ref[stat][j])) <= 1e-9, (metric, stat, name)
                compared += 1
    assert compared >= 8 * 2 * 4 - 8


def test_distributions_and_groups_reach_the_problem():
    study = {
        "name": "tolerances",
        "analyses": ["handling"],
        "suspensions": ["S-III"],
        "design": {
            "kind": "sobol",
            "n": 16,
            "factor": [
                {"name": "hydraulics.p0_mpa", "dist": "norm", "bounds": [2.0, 0.1], "group": "gas"},
                {"name": "hydraulics.v20_l", "from": 0.1, "to": 0.2, "group": "gas"},
                {"name": "hydraulics.delta_a_f_cm2", "from": 3.0, "to": 5.0},
            ],
        },
    }
    p = dhis.salib_problem(study)
    assert p["names"] == ["hydraulics.p0_mpa", "hydraulics.v20_l", "hydraulics.delta_a_f_cm2"]
    assert p["dists"] == ["norm", "unif", "unif"]
    assert p["bounds"] == [[2.0, 0.1], [0.1, 0.2], [3.0, 5.0]]
    assert p["groups"] == ["gas", "gas", "hydraulics.delta_a_f_cm2"]
    # SALib samples the problem as given, and the model evaluates its sample.
    sp = ProblemSpec(p).sample_sobol(16, calc_second_order=False, seed=1)
    y = dhis.Model.from_study(study).evaluate(sp.samples)
    assert y.shape == (16 * 4, 8) and np.isfinite(y).all()
