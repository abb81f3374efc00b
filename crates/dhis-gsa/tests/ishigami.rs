//! Saltelli design + Sobol estimators on the Ishigami function against its closed-form indices.

use std::f64::consts::PI;

use dhis_gsa::testfn::{ISHIGAMI_A, ISHIGAMI_B, ishigami};
use dhis_gsa::{BootstrapSettings, IndexEstimate, saltelli, sobol_analyze};

/// Closed-form Ishigami variances for x_i ~ U(−π, π) (Ishigami & Homma 1990; Sobol' & Levitan
/// 1999): V = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2, V1 = (1 + bπ⁴/5)²/2, V2 = a²/8, V3 = 0,
/// V13 = b²π⁸ (1/18 − 1/50) = 8b²π⁸/225, and no other interaction.
struct Analytic {
    s1: [f64; 3],
    st: [f64; 3],
    s13: f64,
}

fn analytic(a: f64, b: f64) -> Analytic {
    let pi4 = PI.powi(4);
    let pi8 = PI.powi(8);
    let v = a * a / 8.0 + b * pi4 / 5.0 + b * b * pi8 / 18.0 + 0.5;
    let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * pi8 * (1.0 / 18.0 - 1.0 / 50.0);
    Analytic { s1: [v1 / v, v2 / v, 0.0], st: [(v1 + v13) / v, v2 / v, v13 / v], s13: v13 / v }
}

fn assert_close(name: &str, e: &IndexEstimate, exact: f64) {
    assert!((e.value - exact).abs() < 0.005, "{name}: {e:?}, exact {exact}");
    assert!(e.value - e.conf <= exact && exact <= e.value + e.conf, "{name}: {exact} outside value ± conf, {e:?}");
    assert!(e.low <= exact && exact <= e.high, "{name}: {exact} outside the percentile interval, {e:?}");
}

#[test]
fn analytic_values_match_the_published_rounding() {
    let x = analytic(ISHIGAMI_A, ISHIGAMI_B);
    let round4 = |v: f64| (v * 1e4).round() / 1e4;
    assert_eq!(x.s1.map(round4), [0.3139, 0.4424, 0.0]);
    assert_eq!(x.st.map(round4), [0.5576, 0.4424, 0.2437]);
}

#[test]
fn first_and_total_order_at_n_2_pow_14_contain_the_analytic_values() {
    let exact = analytic(ISHIGAMI_A, ISHIGAMI_B);
    let design = saltelli(1 << 14, 3, false).unwrap();
    let y: Vec<f64> = design.points.iter_rows().map(|x| ishigami(&[x[0], x[1], x[2]])).collect();
    let s = sobol_analyze(&y, 3, false, &BootstrapSettings { resamples: 1000, level: 0.95, seed: 2024 }).unwrap();
    for i in 0..3 {
        assert_close(&format!("S1_{}", i + 1), &s.s1[i], exact.s1[i]);
        assert_close(&format!("ST_{}", i + 1), &s.st[i], exact.st[i]);
    }
}

#[test]
fn second_order_at_n_2_pow_14_contains_the_analytic_values() {
    let exact = analytic(ISHIGAMI_A, ISHIGAMI_B);
    let design = saltelli(1 << 14, 3, true).unwrap();
    let y: Vec<f64> = design.points.iter_rows().map(|x| ishigami(&[x[0], x[1], x[2]])).collect();
    let s = sobol_analyze(&y, 3, true, &BootstrapSettings { resamples: 1000, level: 0.95, seed: 7 }).unwrap();
    assert_close("S2_12", s.s2(0, 1).unwrap(), 0.0);
    assert_close("S2_13", s.s2(0, 2).unwrap(), exact.s13);
    assert_close("S2_23", s.s2(1, 2).unwrap(), 0.0);
    for i in 0..3 {
        assert_close(&format!("S1_{}", i + 1), &s.s1[i], exact.s1[i]);
        assert_close(&format!("ST_{}", i + 1), &s.st[i], exact.st[i]);
    }
}
