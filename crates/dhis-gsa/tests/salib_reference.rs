//! Point estimates against SALib's on the same designs: `data/salib_reference.csv` holds SALib
//! 1.6.0 results and `data/salib_morris_design.csv` a Morris design sampled by SALib; see
//! `data/README.md` for how they were produced.

use dhis_gsa::testfn::ishigami;
use dhis_gsa::{
    BootstrapSettings, FailurePolicy, Matrix, morris_analyze, rows_per_base, saltelli, sobol_analyze, sobol_retain,
};

const REFERENCE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/salib_reference.csv"));
const MORRIS_DESIGN: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/salib_morris_design.csv"));

/// Agreement required: both sides evaluate the same formulas in `f64`, so only summation order
/// and last-bit differences of `sin`/`exp` remain.
const TOLERANCE: f64 = 1e-12;

/// `x0 x1 + exp(2 x2) − 3 x3² x4 + sin(6 x4) x0` on the unit cube, as in the fixture script.
fn f5(x: &[f64]) -> f64 {
    x[0] * x[1] + (2.0 * x[2]).exp() - 3.0 * x[3] * x[3] * x[4] + (6.0 * x[4]).sin() * x[0]
}

/// `(statistic, j, k, value)` rows of one case.
fn reference(case: &str) -> Vec<(String, usize, Option<usize>, f64)> {
    let rows: Vec<_> = REFERENCE
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("case,"))
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[0] == case)
        .map(|f| (f[1].to_owned(), f[2].parse().unwrap(), f[3].parse().ok(), f[4].parse().unwrap()))
        .collect();
    assert!(!rows.is_empty(), "no reference rows for {case}");
    rows
}

fn check_sobol(case: &str, y: &[f64], d: usize, second_order: bool) {
    let s = sobol_analyze(y, d, second_order, &BootstrapSettings { resamples: 100, ..Default::default() }).unwrap();
    for (stat, j, k, want) in reference(case) {
        let got = match (stat.as_str(), k) {
            ("S1", None) => s.s1[j].value,
            ("ST", None) => s.st[j].value,
            ("S2", Some(k)) => s.s2(j, k).unwrap().value,
            other => panic!("unexpected reference row {other:?}"),
        };
        assert!((got - want).abs() < TOLERANCE, "{case} {stat}[{j}, {k:?}]: {got} vs SALib {want}");
    }
}

#[test]
fn sobol_indices_match_salib_on_ishigami_second_order() {
    let design = saltelli(1024, 3, true).unwrap();
    let y: Vec<f64> = design.points.iter_rows().map(|x| ishigami(&[x[0], x[1], x[2]])).collect();
    check_sobol("ishigami_n1024_second_order", &y, 3, true);

    let block = rows_per_base(3, true);
    let mut failed = vec![false; y.len()];
    failed[3 * block + 2] = true;
    failed[7 * block] = true;
    let kept = sobol_retain(&y, &failed, 3, true, FailurePolicy::Drop).unwrap();
    assert_eq!(kept.dropped, [3, 7]);
    check_sobol("ishigami_n1024_second_order_drop_3_7", &kept.y, 3, true);
}

#[test]
fn sobol_indices_match_salib_on_five_factors_first_order() {
    let design = saltelli(2048, 5, false).unwrap();
    let y: Vec<f64> = design.points.iter_rows().map(f5).collect();
    check_sobol("f5_n2048_first_order", &y, 5, false);
}

#[test]
fn morris_measures_match_salib_on_a_salib_design() {
    let (d, levels) = (5, 4);
    let mut unit = Vec::new();
    for line in MORRIS_DESIGN.lines().filter(|l| !l.starts_with('#') && !l.starts_with("trajectory")) {
        unit.extend(line.split(',').skip(2).map(|v| v.parse::<u32>().unwrap() as f64 / (levels - 1) as f64));
    }
    let x = Matrix::from_row_major(unit.len() / d, d, unit).unwrap();
    assert_eq!(x.rows(), 40 * (d + 1));
    let y: Vec<f64> = x.iter_rows().map(f5).collect();
    // SALib was given the physical design; only the sign of each step matters, so the unit
    // design must give the same measures.
    let s = morris_analyze(&x, &y, levels, &BootstrapSettings::default()).unwrap();
    for (stat, j, _, want) in reference("morris_r40_d5_p4") {
        let got = match stat.as_str() {
            "mu" => s.mu[j],
            "mu_star" => s.mu_star[j],
            "sigma" => s.sigma[j],
            other => panic!("unexpected statistic {other}"),
        };
        assert!((got - want).abs() < TOLERANCE * want.abs().max(1.0), "{stat}[{j}]: {got} vs SALib {want}");
    }
}
