"""Regenerates the SALib reference files of dhis-gsa's distributions, groups, RBD-FAST and delta
tests (see data/README.md for what each file holds and which test reads it).

Every design is one that dhis can rebuild bit for bit (SALib's unscrambled Sobol/Saltelli
designs, or points of scipy's unscrambled Sobol sequence), and every test function below is
evaluated with the same floating-point operations as its Rust twin in
crates/dhis-gsa/tests/salib_extra_reference.rs, so the Rust side recomputes the same X and Y.

usage: make_gsa_references.py [DATA_DIR]        (default: data/ of this repository)

Requires exactly SALib 1.6.0, numpy 2.4.6, scipy 1.17.1 and pandas 3.1.2:
    python3 -m venv /tmp/gsa-venv
    /tmp/gsa-venv/bin/pip install SALib==1.6.0 numpy==2.4.6 scipy==1.17.1 pandas==3.1.2
"""

import os
import sys
import warnings
from importlib.metadata import version

import numpy as np
from scipy.stats import qmc
from SALib.analyze import delta as salib_delta
from SALib.analyze import rbd_fast as salib_rbd_fast
from SALib.analyze import sobol as salib_sobol
from SALib.sample import sobol as salib_sobol_sample
from SALib.util import scale_samples

VERSIONS = {"SALib": "1.6.0", "numpy": "2.4.6", "scipy": "1.17.1", "pandas": "3.1.2"}

# unit-cube coordinates at which each distribution's quantile is tabulated
PPF_U = [0.0, 2.0**-32, 1e-10, 1e-3, 0.01, 0.1, 0.25, 1 / 3, 0.5, 0.6, 0.9, 0.99, 0.999, 1 - 1e-10, 1 - 2.0**-32, 1.0]

# (SALib dist, bounds) tabulated in salib_dists_ppf.csv
PPF_CASES = [
    ("unif", [0.5, 2.5]),
    ("unif", [-3.0, -1.0]),
    ("logunif", [1e-3, 10.0]),
    ("logunif", [2.0, 3.0]),
    ("triang", [1.0, 3.0, 0.5]),
    ("triang", [0.0, 1.0, 0.0]),
    ("triang", [-2.0, 5.0, 0.9]),
    ("norm", [10.0, 2.0]),
    ("norm", [0.0, 1.0]),
    ("norm", [-5.0, 0.01]),
    ("truncnorm", [-1.0, 2.0, 0.5, 1.0]),
    ("truncnorm", [2.0, 6.0, 0.0, 1.0]),
    ("truncnorm", [-6.0, -1.0, 0.0, 1.0]),
    ("truncnorm", [0.0, 10.0, -3.0, 1.5]),
    ("truncnorm", [8.0, 9.0, 0.0, 1.0]),
    ("truncnorm", [-40.0, -38.0, 0.0, 1.0]),
    ("truncnorm", [60.0, 61.0, 0.0, 1.0]),
    ("truncnorm", [-3.0, 3.0, 0.0, 1.0]),
    ("truncnorm", [0.1, 0.2, 0.15, 0.001]),
    ("lognorm", [0.0, 0.5]),
    ("lognorm", [1.2, 0.1]),
    ("weibull", [1.5, 2.0]),
    ("weibull", [2.0, 1.0, 3.0]),
    ("weibull", [0.5, 1.0]),
]

# the problem of salib_dists_design.csv: one factor per distribution
DESIGN_DISTS = [
    ("unif", [0.5, 2.5]),
    ("logunif", [1e-3, 10.0]),
    ("triang", [1.0, 3.0, 0.3]),
    ("norm", [10.0, 2.0]),
    ("truncnorm", [-1.0, 2.0, 0.5, 1.0]),
    ("truncnorm", [2.0, 6.0, 0.0, 1.0]),
    ("lognorm", [0.0, 0.5]),
    ("weibull", [1.5, 2.0, 0.5]),
    ("truncnorm", [-6.0, -1.0, 0.0, 1.0]),
]

# the grouped problem of salib_groups_design.csv (five factors, three groups, with dists)
GROUP_LABELS = ["a", "b", "a", "c", "b"]
GROUP_DISTS = [
    ("norm", [0.0, 1.0]),
    ("unif", [-1.0, 1.0]),
    ("triang", [0.0, 2.0, 0.5]),
    ("lognorm", [0.0, 0.3]),
    ("truncnorm", [0.0, 1.0, 0.2, 0.5]),
]


def check_versions():
    for name, want in VERSIONS.items():
        if version(name) != want:
            sys.exit(f"{name} {version(name)} found, {want} required")


def ishigami(u):
    """Ishigami (a = 7, b = 0.1) of x = -pi + 2 pi u, as dhis_gsa::testfn::ishigami."""
    x = -np.pi + 2 * np.pi * u
    return np.sin(x[:, 0]) + 7.0 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])


def f5(x):
    """x0 x1 + exp(2 x2) - 3 x3^2 x4 + sin(6 x4) x0, as in tests/salib_reference.rs."""
    return x[:, 0] * x[:, 1] + np.exp(2 * x[:, 2]) - 3 * x[:, 3] * x[:, 3] * x[:, 4] + np.sin(6 * x[:, 4]) * x[:, 0]


def sobol_points(d, start, n):
    """Points start .. start + n - 1 of the unscrambled Sobol sequence (dhis SobolSequence)."""
    s = qmc.Sobol(d=d, scramble=False, bits=32)
    s.fast_forward(start)
    return s.random(n)


def unit_problem(d, **extra):
    return {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d, **extra}


def dist_problem(cases, **extra):
    return {
        "num_vars": len(cases),
        "names": [f"x{i}" for i in range(len(cases))],
        "bounds": [b for _, b in cases],
        "dists": [d for d, _ in cases],
        **extra,
    }


def write(path, header, rows, comment):
    with open(path, "w") as f:
        for line in comment:
            f.write(f"# {line}\n")
        f.write(header + "\n")
        for row in rows:
            f.write(",".join(row) + "\n")
    print(f"wrote {path} ({len(rows)} rows)")


def fmt(v):
    return repr(float(v))


def index_rows(case, result, stats, second_order_key=None):
    rows = []
    for stat in stats:
        for j, v in enumerate(result[stat]):
            rows.append([case, stat, str(j), "", fmt(v)])
    if second_order_key:
        s2 = result[second_order_key]
        for j in range(s2.shape[0]):
            for k in range(j + 1, s2.shape[0]):
                rows.append([case, "S2", str(j), str(k), fmt(s2[j, k])])
    return rows


def main():
    check_versions()
    warnings.simplefilter("ignore")
    here = os.path.dirname(os.path.abspath(__file__))
    data = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "data")

    # numpy's legacy generator, which SALib's delta draws its resamples from
    rows = []
    for seed in [0, 1, 7, 12345, 4294967295]:
        for high in [1, 2, 7, 600, 1000, 65537, 2**31 + 5, 2**32]:
            np.random.seed(seed)
            rows.append([str(seed), str(high), " ".join(str(v) for v in np.random.randint(high, size=20))])
    # SALib's delta also calls numpy.random.choice(a, size, replace=True), which must draw the
    # same stream as randint(len(a), size) for dhis to reproduce it
    pool = np.arange(100, 137)
    np.random.seed(1)
    by_choice = np.concatenate([np.random.choice(pool, size=40, replace=True),
                                np.random.choice(600, size=(3, 7), replace=True).ravel()])
    np.random.seed(1)
    by_randint = np.concatenate([pool[np.random.randint(len(pool), size=40)], np.random.randint(600, size=21)])
    assert (by_choice == by_randint).all(), "numpy.random.choice no longer draws like randint"
    write(
        os.path.join(data, "numpy_legacy_randint.csv"),
        "seed,high,draws",
        rows,
        ["numpy.random.seed(seed); numpy.random.randint(high, size=20); see data/README.md"],
    )

    # quantiles through SALib's own scaling
    rows = []
    u = np.array(PPF_U)
    for dist, bounds in PPF_CASES:
        params = u.reshape(-1, 1).copy()
        values = scale_samples(params, {"num_vars": 1, "names": ["x"], "bounds": [bounds], "dists": [dist]})[:, 0]
        padded = [fmt(b) for b in bounds] + [""] * (4 - len(bounds))
        for ui, v in zip(u, values):
            rows.append([dist, *padded, fmt(ui), fmt(v)])
    write(
        os.path.join(data, "salib_dists_ppf.csv"),
        "dist,p0,p1,p2,p3,u,value",
        rows,
        ["SALib.util.scale_samples of one factor with dists=[dist], bounds=[p0..p3]; see data/README.md"],
    )

    # Saltelli design through distributions
    problem = dist_problem(DESIGN_DISTS)
    x = salib_sobol_sample.sample(problem, 16, calc_second_order=False, scramble=False, skip_values=16)
    write(
        os.path.join(data, "salib_dists_design.csv"),
        ",".join(f"x{i}" for i in range(len(DESIGN_DISTS))),
        [[fmt(v) for v in row] for row in x],
        ["SALib.sample.sobol.sample(problem, 16, calc_second_order=False, scramble=False, skip_values=16)"]
        + [f"x{i}: {d} {b}" for i, (d, b) in enumerate(DESIGN_DISTS)],
    )

    # grouped Saltelli design, with distributions
    problem = dist_problem(GROUP_DISTS, groups=GROUP_LABELS)
    x = salib_sobol_sample.sample(problem, 8, calc_second_order=True, scramble=False, skip_values=16)
    write(
        os.path.join(data, "salib_groups_design.csv"),
        ",".join(f"x{i}" for i in range(len(GROUP_DISTS))),
        [[fmt(v) for v in row] for row in x],
        ["SALib.sample.sobol.sample(problem, 8, calc_second_order=True, scramble=False, skip_values=16)",
         f"groups {GROUP_LABELS}"]
        + [f"x{i}: {d} {b}" for i, (d, b) in enumerate(GROUP_DISTS)],
    )

    # grouped Sobol indices
    rows = []
    problem = unit_problem(5, groups=GROUP_LABELS)
    x = salib_sobol_sample.sample(problem, 1024, calc_second_order=True, scramble=False, skip_values=1024)
    res = salib_sobol.analyze(problem, f5(x), calc_second_order=True, print_to_console=False, seed=1)
    rows += index_rows("f5_groups_n1024_second_order", res, ["S1", "ST"], "S2")
    problem = unit_problem(3, groups=["x1x3", "x2", "x1x3"])
    x = salib_sobol_sample.sample(problem, 4096, calc_second_order=False, scramble=False, skip_values=4096)
    res = salib_sobol.analyze(problem, ishigami(x), calc_second_order=False, print_to_console=False, seed=1)
    rows += index_rows("ishigami_groups_n4096_first_order", res, ["S1", "ST"])
    write(
        os.path.join(data, "salib_groups_reference.csv"),
        "case,statistic,j,k,value",
        rows,
        ["SALib.analyze.sobol.analyze with problem['groups']; j, k are 0-based groups; see data/README.md"],
    )

    # RBD-FAST
    rows = []
    x = sobol_points(3, 1, 1000)
    res = salib_rbd_fast.analyze(unit_problem(3), x, ishigami(x), M=10, seed=1)
    rows += index_rows("ishigami_sobol1000_m10", res, ["S1"])
    x = sobol_points(5, 1, 999)
    res = salib_rbd_fast.analyze(unit_problem(5), x, f5(x), M=6, seed=1)
    rows += index_rows("f5_sobol999_m6", res, ["S1"])
    write(
        os.path.join(data, "salib_rbd_fast_reference.csv"),
        "case,statistic,j,k,value",
        rows,
        ["SALib.analyze.rbd_fast.analyze point estimates; see data/README.md"],
    )

    # delta
    rows = []
    stats = ["delta_balanced", "delta_balanced_conf", "delta_raw", "delta_raw_conf",
             "delta_step", "delta_step_conf", "S1", "S1_conf"]
    u = sobol_points(3, 1, 600)
    x = -np.pi + 2 * np.pi * u
    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}
    res = salib_delta.analyze(problem, x, ishigami(u), num_resamples=20, conf_level=0.95, seed=7)
    rows += index_rows("ishigami_sobol600_r20_seed7", res, stats)
    x = sobol_points(5, 1, 500)
    res = salib_delta.analyze(unit_problem(5), x, f5(x), num_resamples=10, conf_level=0.9, seed=3, y_resamples=400)
    rows += index_rows("f5_sobol500_r10_seed3_yres400", res, stats)
    write(
        os.path.join(data, "salib_delta_reference.csv"),
        "case,statistic,j,k,value",
        rows,
        ["SALib.analyze.delta.analyze values and confidence half-widths; nan where SALib gives NaN; "
         "see data/README.md"],
    )


if __name__ == "__main__":
    main()
