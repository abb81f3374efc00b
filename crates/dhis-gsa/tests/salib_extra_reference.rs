//! Distributions, groups, RBD-FAST and delta against SALib 1.6.0 on the same designs and
//! outputs. The reference files in `data/` are written by `tests/python/make_gsa_references.py`
//! (see `data/README.md`); the functions and designs below are the script's, evaluated with the
//! same floating-point operations.
//!
//! Each test prints the largest difference it measured (`cargo test -- --nocapture`).

use std::f64::consts::PI;

use dhis_gsa::testfn::ishigami;
use dhis_gsa::{
    BootstrapSettings, Distribution, Groups, IndexEstimate, Matrix, SobolSequence, delta_analyze, rbd_fast_analyze,
    saltelli, saltelli_groups, scale_samples, sobol_analyze,
};

const PPF: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/salib_dists_ppf.csv"));
const DISTS_DESIGN: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/salib_dists_design.csv"));
const GROUPS_DESIGN: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/salib_groups_design.csv"));
const GROUPS: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/salib_groups_reference.csv"));
const RBD_FAST: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/salib_rbd_fast_reference.csv"));
const DELTA: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/salib_delta_reference.csv"));

/// The factors of `salib_dists_design.csv`, as in the script's `DESIGN_DISTS`.
const DESIGN_DISTS: [(&str, &[f64]); 9] = [
    ("unif", &[0.5, 2.5]),
    ("logunif", &[1e-3, 10.0]),
    ("triang", &[1.0, 3.0, 0.3]),
    ("norm", &[10.0, 2.0]),
    ("truncnorm", &[-1.0, 2.0, 0.5, 1.0]),
    ("truncnorm", &[2.0, 6.0, 0.0, 1.0]),
    ("lognorm", &[0.0, 0.5]),
    ("weibull", &[1.5, 2.0, 0.5]),
    ("truncnorm", &[-6.0, -1.0, 0.0, 1.0]),
];

/// The grouped problem of `salib_groups_design.csv`, as the script's `GROUP_LABELS`/`GROUP_DISTS`.
const GROUP_LABELS: [&str; 5] = ["a", "b", "a", "c", "b"];
const GROUP_DISTS: [(&str, &[f64]); 5] = [
    ("norm", &[0.0, 1.0]),
    ("unif", &[-1.0, 1.0]),
    ("triang", &[0.0, 2.0, 0.5]),
    ("lognorm", &[0.0, 0.3]),
    ("truncnorm", &[0.0, 1.0, 0.2, 0.5]),
];

/// `x0 x1 + exp(2 x2) − 3 x3² x4 + sin(6 x4) x0`, as in the script and `salib_reference.rs`.
fn f5(x: &[f64]) -> f64 {
    x[0] * x[1] + (2.0 * x[2]).exp() - 3.0 * x[3] * x[3] * x[4] + (6.0 * x[4]).sin() * x[0]
}

fn ishigami_row(x: &[f64]) -> f64 {
    ishigami(&[x[0], x[1], x[2]])
}

fn data_lines(text: &str) -> impl Iterator<Item = Vec<&str>> {
    text.lines().filter(|l| !l.starts_with('#')).skip(1).map(|l| l.split(',').collect())
}

/// Difference relative to the magnitude of the computation, |got − want| / max(|want|, scale),
/// with `scale` the largest |parameter| of the distribution: a value such as
/// `x · std + mean` ≈ 0 carries the rounding of its terms, not of its result. 0 for equal
/// infinities.
fn rel_diff(got: f64, want: f64, scale: f64) -> f64 {
    if got == want { 0.0 } else { (got - want).abs() / want.abs().max(scale) }
}

fn magnitude(params: &[f64]) -> f64 {
    params.iter().fold(0.0, |m: f64, p| m.max(p.abs()))
}

fn dists(spec: &[(&str, &[f64])]) -> Vec<Distribution> {
    spec.iter().map(|(name, b)| Distribution::from_salib(name, b).unwrap()).collect()
}

fn design_matrix(text: &str) -> Matrix {
    let rows: Vec<Vec<f64>> = data_lines(text).map(|f| f.iter().map(|v| v.parse().unwrap()).collect()).collect();
    Matrix::from_row_major(rows.len(), rows[0].len(), rows.concat()).unwrap()
}

/// Largest relative difference ([`rel_diff`]) between two designs of the same shape, column `j`
/// following `spec[j]`.
fn max_rel_diff(got: &Matrix, want: &Matrix, spec: &[(&str, &[f64])]) -> f64 {
    assert_eq!((got.rows(), got.cols()), (want.rows(), want.cols()));
    let mut worst: f64 = 0.0;
    for (g, w) in got.iter_rows().zip(want.iter_rows()) {
        for ((&g, &w), (_, params)) in g.iter().zip(w).zip(spec) {
            worst = worst.max(rel_diff(g, w, magnitude(params)));
        }
    }
    worst
}

/// `(statistic, j, k, value)` rows of one case of a `case,statistic,j,k,value` file.
fn reference(text: &str, case: &str) -> Vec<(String, usize, Option<usize>, f64)> {
    let rows: Vec<_> = data_lines(text)
        .filter(|f| f[0] == case)
        .map(|f| (f[1].to_owned(), f[2].parse().unwrap(), f[3].parse().ok(), f[4].parse().unwrap()))
        .collect();
    assert!(!rows.is_empty(), "no reference rows for {case}");
    rows
}

#[test]
fn quantiles_match_salib_scale_samples() {
    let mut worst: (f64, String) = (0.0, String::new());
    let mut checked = 0;
    for f in data_lines(PPF) {
        let params: Vec<f64> = f[1..5].iter().filter(|v| !v.is_empty()).map(|v| v.parse().unwrap()).collect();
        let (u, want): (f64, f64) = (f[5].parse().unwrap(), f[6].parse().unwrap());
        let got = Distribution::from_salib(f[0], &params).unwrap().scale(u);
        let diff = rel_diff(got, want, magnitude(&params));
        assert!(diff <= 1e-12, "{} {params:?} u = {u}: {got} vs SALib {want} (relative {diff:e})", f[0]);
        if diff > worst.0 {
            worst = (diff, format!("{} {params:?} u = {u}", f[0]));
        }
        checked += 1;
    }
    assert_eq!(checked, 24 * 16);
    println!("quantiles: max relative difference {:e} at {}", worst.0, worst.1);
}

#[test]
fn scaled_saltelli_design_matches_salib() {
    let unit = saltelli(16, DESIGN_DISTS.len(), false).unwrap();
    let got = scale_samples(&unit.points, &dists(&DESIGN_DISTS)).unwrap();
    let diff = max_rel_diff(&got, &design_matrix(DISTS_DESIGN), &DESIGN_DISTS);
    assert!(diff <= 1e-12, "relative difference {diff:e}");
    println!("design with distributions: max relative difference {diff:e}");
}

#[test]
fn grouped_design_matches_salib() {
    let groups = Groups::from_labels(&GROUP_LABELS).unwrap();
    let unit = saltelli_groups(8, &groups, true).unwrap();
    assert_eq!(unit.effects(), 3);
    let got = scale_samples(&unit.points, &dists(&GROUP_DISTS)).unwrap();
    let diff = max_rel_diff(&got, &design_matrix(GROUPS_DESIGN), &GROUP_DISTS);
    assert!(diff <= 1e-12, "relative difference {diff:e}");
    println!("grouped design: max relative difference {diff:e}");
}

fn check_sobol(case: &str, y: &[f64], groups: usize, second_order: bool) -> f64 {
    let s =
        sobol_analyze(y, groups, second_order, &BootstrapSettings { resamples: 100, ..Default::default() }).unwrap();
    let mut worst: f64 = 0.0;
    for (stat, j, k, want) in reference(GROUPS, case) {
        let got = match (stat.as_str(), k) {
            ("S1", None) => s.s1[j].value,
            ("ST", None) => s.st[j].value,
            ("S2", Some(k)) => s.s2(j, k).unwrap().value,
            other => panic!("unexpected reference row {other:?}"),
        };
        let diff = (got - want).abs();
        assert!(diff <= 1e-12, "{case} {stat}[{j}, {k:?}]: {got} vs SALib {want}");
        worst = worst.max(diff);
    }
    worst
}

#[test]
fn grouped_sobol_indices_match_salib() {
    let groups = Groups::from_labels(&GROUP_LABELS).unwrap();
    let design = saltelli_groups(1024, &groups, true).unwrap();
    let y: Vec<f64> = design.points.iter_rows().map(f5).collect();
    let a = check_sobol("f5_groups_n1024_second_order", &y, groups.count(), true);

    let groups = Groups::from_labels(&["x1x3", "x2", "x1x3"]).unwrap();
    let design = saltelli_groups(4096, &groups, false).unwrap();
    let y: Vec<f64> = design.points.iter_rows().map(ishigami_row).collect();
    let b = check_sobol("ishigami_groups_n4096_first_order", &y, groups.count(), false);
    println!("grouped Sobol indices: max |difference| {:e}", a.max(b));
}

#[test]
fn grouped_ishigami_matches_closed_form() {
    // x3 acts only through its interaction with x1, so the group {x1, x3} has closed
    // first-order index S1 + S3 + S13 = ST1 = (V1 + V13) / V = 0.5576 and total index the same,
    // and {x2} has 0.4424 for both.
    let pi4 = PI.powi(4);
    let pi8 = PI.powi(8);
    let (a, b) = (7.0, 0.1);
    let v = a * a / 8.0 + b * pi4 / 5.0 + b * b * pi8 / 18.0 + 0.5;
    let v13 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2) + b * b * pi8 * (1.0 / 18.0 - 1.0 / 50.0);
    let exact = [v13 / v, a * a / 8.0 / v];
    let groups = Groups::from_labels(&["x1x3", "x2", "x1x3"]).unwrap();
    let design = saltelli_groups(1 << 14, &groups, true).unwrap();
    let y: Vec<f64> = design.points.iter_rows().map(ishigami_row).collect();
    let s = sobol_analyze(&y, 2, true, &BootstrapSettings { resamples: 500, level: 0.95, seed: 5 }).unwrap();
    let within = |name: &str, e: &IndexEstimate, want: f64| {
        assert!((e.value - want).abs() < 0.01, "{name}: {e:?}, exact {want}");
        assert!(e.low <= want && want <= e.high, "{name}: {want} outside the percentile interval, {e:?}");
    };
    for (g, &want) in exact.iter().enumerate() {
        within(&format!("S1 of group {g}"), &s.s1[g], want);
        within(&format!("ST of group {g}"), &s.st[g], want);
    }
    // No interaction between the groups.
    within("S2 of the groups", s.s2(0, 1).unwrap(), 0.0);
}

#[test]
fn rbd_fast_matches_salib() {
    let mut worst: f64 = 0.0;
    for (case, d, n, m, f) in
        [("ishigami_sobol1000_m10", 3, 1000, 10, ishigami_row as fn(&[f64]) -> f64), ("f5_sobol999_m6", 5, 999, 6, f5)]
    {
        let x = SobolSequence::new(d).unwrap().points(1, n).unwrap();
        let y: Vec<f64> = x.iter_rows().map(f).collect();
        let s = rbd_fast_analyze(&x, &y, m, &BootstrapSettings { resamples: 100, ..Default::default() }).unwrap();
        for (stat, j, _, want) in reference(RBD_FAST, case) {
            assert_eq!(stat, "S1");
            let diff = (s.s1[j].value - want).abs();
            assert!(diff <= 1e-9, "{case} S1[{j}]: {} vs SALib {want}", s.s1[j].value);
            worst = worst.max(diff);
        }
    }
    println!("RBD-FAST: max |difference| {worst:e}");
}

#[test]
fn delta_matches_salib_with_the_same_seed() {
    let mut worst: f64 = 0.0;
    // Ishigami on the physical cube [−π, π]³, so that the step resampling (x ≤ 0) is active.
    let unit = SobolSequence::new(3).unwrap().points(1, 600).unwrap();
    let x = Matrix::from_row_major(600, 3, unit.as_slice().iter().map(|u| -PI + 2.0 * PI * u).collect()).unwrap();
    let y: Vec<f64> = unit.iter_rows().map(ishigami_row).collect();
    let s = delta_analyze(&x, &y, None, &BootstrapSettings { resamples: 20, level: 0.95, seed: 7 }).unwrap();
    worst = worst.max(compare_delta("ishigami_sobol600_r20_seed7", &s));

    let x = SobolSequence::new(5).unwrap().points(1, 500).unwrap();
    let y: Vec<f64> = x.iter_rows().map(f5).collect();
    let s = delta_analyze(&x, &y, Some(400), &BootstrapSettings { resamples: 10, level: 0.9, seed: 3 }).unwrap();
    assert_eq!(s.y_resamples, 400);
    worst = worst.max(compare_delta("f5_sobol500_r10_seed3_yres400", &s));
    println!("delta: max |difference| over values and conf {worst:e}");
}

fn compare_delta(case: &str, s: &dhis_gsa::DeltaIndices) -> f64 {
    let mut worst: f64 = 0.0;
    for (stat, j, _, want) in reference(DELTA, case) {
        let (base, conf) = match stat.strip_suffix("_conf") {
            Some(base) => (base, true),
            None => (stat.as_str(), false),
        };
        let estimate = match base {
            "delta_balanced" => Some(s.delta_balanced[j]),
            "delta_raw" => Some(s.delta_raw[j]),
            "delta_step" => s.delta_step[j],
            "S1" => Some(s.s1[j]),
            other => panic!("unexpected statistic {other}"),
        };
        match estimate {
            None => assert!(want.is_nan(), "{case} {stat}[{j}]: dhis has no estimate, SALib {want}"),
            Some(e) => {
                let got = if conf { e.conf } else { e.value };
                let diff = (got - want).abs();
                assert!(diff <= 1e-9, "{case} {stat}[{j}]: {got} vs SALib {want}");
                worst = worst.max(diff);
            }
        }
    }
    worst
}
