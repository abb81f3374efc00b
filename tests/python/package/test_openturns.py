"""OpenTURNS drives the model through a small Saltelli study (PythonFunction with
func_sample = model.evaluate); its indices agree with those `dhis run` estimates from its own
Sobol design of the same problem."""

from __future__ import annotations

import numpy as np
import openturns as ot
import pyarrow.parquet as pq
import pytest

import dhis

NAMES = ["hydraulics.p0_mpa", "hydraulics.delta_a_f_cm2", "hydraulics.lambda_a_f", "hydraulics.r_g12_pa_s_per_m3"]
BOUNDS = [(0.0, 4.0), (1.0, 13.0), (0.1, 0.8), (0.0, 4.6e8)]
OUTPUTS = ["roll_amplitude_deg", "ftz1_amplitude_n"]
# Two estimates of the same indices from different samples (OpenTURNS' Monte Carlo design of
# 512, dhis's Sobol sequence of 1024): both carry a sampling error of a few hundredths.
AGREE = 0.1


@pytest.fixture(scope="module")
def dhis_indices(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("ot")
    (d / "sobol.toml").write_text(
        'name = "ot_reference"\nanalyses = ["handling"]\nsuspensions = ["S-III"]\n'
        '[design]\nkind = "sobol"\nranges = "table3"\nn = 1024\n'
    )
    cli("run", d / "sobol.toml", "--out", d / "out", "--quiet")
    s = pq.read_table(d / "out" / "sensitivity.parquet").to_pandas()
    return {
        (m, stat): np.array([float(s[(s.metric == m) & (s.statistic == stat) & (s.parameter == p)]["value"].iloc[0]) for p in NAMES])
        for m in OUTPUTS
        for stat in ("S1", "ST")
    }


def test_saltelli_study_through_openturns(dhis_indices):
    model = dhis.Model("S-III", names=NAMES, outputs=OUTPUTS)
    f = ot.PythonFunction(len(NAMES), len(OUTPUTS), func_sample=model.evaluate)
    ot.RandomGenerator.SetSeed(1)
    dist = ot.JointDistribution([ot.Uniform(a, b) for a, b in BOUNDS])
    size = 512
    X = ot.SobolIndicesExperiment(dist, size).generate()
    Y = f(X)
    assert Y.getSize() == size * (len(NAMES) + 2)
    # The function's outputs are Model.evaluate's, bit for bit.
    direct = model.evaluate(np.asarray(X))
    np.testing.assert_array_equal(np.asarray(Y).view(np.uint64), direct.view(np.uint64))

    algo = ot.MartinezSensitivityAlgorithm(X, Y, size)
    for k, metric in enumerate(OUTPUTS):
        s1 = np.array(algo.getFirstOrderIndices(k))
        st = np.array(algo.getTotalOrderIndices(k))
        ref_s1, ref_st = dhis_indices[(metric, "S1")], dhis_indices[(metric, "ST")]
        np.testing.assert_allclose(s1, ref_s1, atol=AGREE, err_msg=f"{metric} S1")
        np.testing.assert_allclose(st, ref_st, atol=AGREE, err_msg=f"{metric} ST")
        # The same most and least influential factor.
        assert np.argmax(st) == np.argmax(ref_st) and np.argmin(st) == np.argmin(ref_st), metric
