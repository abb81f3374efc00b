//! Ride comfort checks of dhis-ride: a closed-form quarter car, symmetry, quadrature and
//! linearisation error bounds, and the frequency domain against a time-domain simulation of
//! the nonlinear model on a random road.

use dhis_model::integrate::{Span, integrate};
use dhis_model::{Excitation, Inputs, Integrator, Model, Params, Suspension, VehicleOde};
use dhis_ride::{
    Band, CosineRoad, FrequencyResponse, LinearModel, Mode, Output, Ride, RideGrid, RideSettings, RideSigma,
    RoadProfile, TimeWeighting, Weighting,
};
use faer::{Mat, c64};

fn model(s: Suspension) -> Model {
    Model::new(&Params::default(), s).unwrap()
}

fn sigma(s: Suspension, modes: &[Mode], settings: &RideSettings) -> Vec<RideSigma> {
    let m = model(s);
    let grid = RideGrid::new(settings, m.u).unwrap();
    Ride::new(&m).unwrap().sigma(&grid, modes)
}

struct QuarterCar {
    ms: f64,
    mu: f64,
    ks: f64,
    cs: f64,
    kt: f64,
    ct: f64,
}

const QC: QuarterCar = QuarterCar { ms: 327.5, mu: 63.0, ks: 36_000.0, cs: 2000.0, kt: 240_000.0, ct: 100.0 };

impl QuarterCar {
    /// States (z_s, z_u, ż_s, ż_u); road under wheel 1 only; output a_z in the AccZ row.
    fn linear(&self) -> LinearModel {
        let mut a = Mat::zeros(4, 4);
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a[(2, 0)] = -self.ks / self.ms;
        a[(2, 1)] = self.ks / self.ms;
        a[(2, 2)] = -self.cs / self.ms;
        a[(2, 3)] = self.cs / self.ms;
        a[(3, 0)] = self.ks / self.mu;
        a[(3, 1)] = -(self.ks + self.kt) / self.mu;
        a[(3, 2)] = self.cs / self.mu;
        a[(3, 3)] = -(self.cs + self.ct) / self.mu;
        let mut b_z = Mat::zeros(4, 4);
        b_z[(3, 0)] = self.kt / self.mu;
        let mut b_zdot = Mat::zeros(4, 4);
        b_zdot[(3, 0)] = self.ct / self.mu;
        let mut c = Mat::zeros(13, 4);
        for j in 0..4 {
            c[(Output::AccZ.row(), j)] = a[(2, j)];
        }
        use dhis_model::idx;
        let states = vec![idx::ZS, idx::ZU, idx::ZS_DOT, idx::ZU_DOT];
        LinearModel { states, a, b_z, b_zdot, c, d_z: Mat::zeros(13, 4), d_zdot: Mat::zeros(13, 4) }
    }

    /// Closed form a_z / z_g = s² (c_s s + k_s)(c_t s + k_t) / Δ(s).
    fn acc_transfer(&self, f: f64) -> c64 {
        let s = c64::new(0.0, 2.0 * std::f64::consts::PI * f);
        let spring = s * self.cs + self.ks;
        let tyre = s * self.ct + self.kt;
        let det = (s * s * self.ms + spring) * (s * s * self.mu + s * (self.cs + self.ct) + self.ks + self.kt)
            - spring * spring;
        s * s * spring * tyre / det
    }
}

#[test]
fn quarter_car_response_matches_its_closed_form() {
    let fr = FrequencyResponse::new(QC.linear()).unwrap();
    assert!(fr.is_modal());
    let t = fr.transfer(&[Output::AccZ.row()], [1.0, 0.0, 0.0, 0.0]);
    let freqs: Vec<f64> = (0..60).map(|k| 0.1 * 1.1f64.powi(k)).collect();
    let w: Vec<f64> = freqs.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
    let mut out = Vec::new();
    fr.evaluate_grid(&t, &w, &mut out);
    for (&f, h) in freqs.iter().zip(&out[0]) {
        let exact = QC.acc_transfer(f);
        assert!((h - exact).norm() < 1e-9 * exact.norm(), "{f} Hz: {h} vs {exact}");
        let dense = fr.dense(f)[(Output::AccZ.row(), 0)];
        assert!((dense - exact).norm() < 1e-9 * exact.norm());
    }
}

#[test]
fn quarter_car_weighted_rms_matches_a_fine_independent_quadrature() {
    let settings = RideSettings::default();
    let u = 50.0 / 3.6;
    let grid = RideGrid::new(&settings, u).unwrap();
    let got = Ride::from_linear(QC.linear(), 0.0).unwrap().sigma(&grid, &[Mode::Bounce])[0];
    // Composite Simpson in ln f over 0.5–80 Hz with 200 000 intervals on the closed form.
    let road = RoadProfile::default();
    let (lo, hi) = (0.5f64.ln(), 80f64.ln());
    let n = 200_000;
    let h = (hi - lo) / n as f64;
    let integrand = |x: f64| {
        let f = x.exp();
        Weighting::Wk.magnitude(f).powi(2) * QC.acc_transfer(f).norm_sqr() * road.temporal_psd(f, u).unwrap() * f
    };
    let mut sum = integrand(lo) + integrand(hi);
    for i in 1..n {
        sum += integrand(lo + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    let exact = (sum * h / 3.0).sqrt();
    assert!((got.z_m_s2 - exact).abs() < 1e-3 * exact, "{} vs {exact}", got.z_m_s2);
    assert!(got.y_m_s2 == 0.0 && got.x_m_s2 == 0.0);
}

#[test]
fn symmetric_inputs_give_no_antisymmetric_response_and_back() {
    // The physics, on the unsplit A by dense solves: the mirror-odd outputs of an even input
    // (and the even outputs of an odd one) vanish to rounding.
    for s in Suspension::ALL {
        let fr = FrequencyResponse::new(LinearModel::new(&model(s)).unwrap()).unwrap();
        for f in [0.7, 1.5, 4.0, 11.0, 40.0] {
            let d = fr.dense(f);
            let resp = |o: Output, e: [f64; 4]| (0..4).map(|w| d[(o.row(), w)] * e[w]).sum::<c64>().norm();
            for e in [[1.0; 4], [1.0, 1.0, -1.0, -1.0]] {
                let scale = resp(Output::AccZ, e).max(resp(Output::AccX, e));
                assert!(resp(Output::AccY, e) < 1e-9 * scale && resp(Output::RollAcc, e) < 1e-9 * scale, "{s} {f}");
            }
            let e = [1.0, -1.0, 1.0, -1.0];
            let scale = resp(Output::AccY, e);
            assert!(resp(Output::AccZ, e) < 1e-9 * scale && resp(Output::PitchAcc, e) < 1e-9 * scale, "{s} {f}");
        }
    }
    // And the parity split keeps the odd block out of even inputs entirely.
    for s in Suspension::ALL {
        let r = sigma(s, &Mode::PAPER, &RideSettings::default());
        let (bounce, roll, pitch) = (r[0], r[1], r[2]);
        for sym in [bounce, pitch] {
            assert!(sym.y_m_s2 < 1e-9 * sym.z_m_s2 && sym.roll_rad_s2 < 1e-9 * sym.z_m_s2, "{s}: {sym:?}");
        }
        assert!(roll.z_m_s2 < 1e-9 * roll.y_m_s2 && roll.pitch_rad_s2 < 1e-9 * roll.y_m_s2, "{s}: {roll:?}");
        assert!(roll.x_m_s2 < 1e-9 * roll.y_m_s2);
    }
}

#[test]
fn doubling_the_frequency_grid_changes_sigma_by_less_than_0_1_percent() {
    let coarse = RideSettings::default();
    let fine = RideSettings { frequencies: 800, ..coarse };
    for s in Suspension::ALL {
        let modes = [Mode::Bounce, Mode::Roll, Mode::Pitch, Mode::Road];
        for (a, b) in sigma(s, &modes, &coarse).iter().zip(sigma(s, &modes, &fine)) {
            assert!((a.total_m_s2 - b.total_m_s2).abs() < 1e-3 * b.total_m_s2, "{s} {}: {a:?} {b:?}", a.mode);
        }
    }
}

#[test]
fn modal_response_agrees_with_dense_solves_for_every_output() {
    for s in Suspension::ALL {
        let m = model(s);
        let fr = FrequencyResponse::new(LinearModel::new(&m).unwrap()).unwrap();
        assert!(fr.is_modal() && fr.is_split_by_parity(), "{s}");
        let rows: Vec<usize> = Output::ALL.iter().map(|o| o.row()).collect();
        for e in [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0, -1.0, 1.0, -1.0]] {
            let t = fr.transfer(&rows, e);
            let freqs = [0.5, 1.3, 2.0, 7.0, 11.0, 30.0, 80.0];
            let w: Vec<f64> = freqs.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
            let mut out = Vec::new();
            fr.evaluate_grid(&t, &w, &mut out);
            for (j, &f) in freqs.iter().enumerate() {
                let d = fr.dense(f);
                for (i, &o) in rows.iter().enumerate() {
                    let expected: c64 = (0..4).map(|w| d[(o, w)] * e[w]).sum();
                    let scale = (0..4).map(|w| d[(o, w)].norm()).fold(0.0, f64::max);
                    assert!((out[i][j] - expected).norm() <= 1e-9 * scale, "{s} {f} Hz output {o}");
                }
            }
        }
    }
}

#[test]
fn linearisation_error_is_bounded_by_halving_the_step_and_by_analytic_entries() {
    let p = Params::default();
    for s in Suspension::ALL {
        let m = model(s);
        let lin = LinearModel::new(&m).unwrap();
        let half = LinearModel::with_step(&m, dhis_ride::linear::FD_STEP / 2.0).unwrap();
        let scale = (0..lin.n())
            .flat_map(|i| (0..lin.n()).map(move |j| (i, j)))
            .map(|(i, j)| lin.a[(i, j)].abs())
            .fold(0.0, f64::max);
        for i in 0..lin.n() {
            for j in 0..lin.n() {
                // Central differences: halving h shrinks the O(h²) error fourfold, so the change
                // bounds the error of the coarser estimate (4/3 of it).
                assert!((lin.a[(i, j)] - half.a[(i, j)]).abs() < 1e-9 * scale, "{s} A[{i},{j}]");
            }
        }
        // Analytic entries: wheel 1 vertical stiffness and the tyre input, per unit mass.
        let zu = lin.position(dhis_model::idx::ZU).unwrap();
        let zu_acc = lin.position(dhis_model::idx::ZU_DOT).unwrap();
        let v = &p.vehicle;
        let h = &p.hydraulics;
        let k_hyd = match s {
            Suspension::SpringDamper => 0.0,
            // S-II: one accumulator; S-III dynamic branch: the node follows G3 through R_g3 at
            // equal valves, so instantaneously half of G1's stiffness reaches the chamber.
            Suspension::His => 1.4 * h.p0_mpa * 1e6 / (h.v10_l * 1e-3),
            Suspension::Dhis => 0.5 * 1.4 * h.p0_mpa * 1e6 / (h.v10_l * 1e-3),
        } * ((h.a_ft_cm2 * 1e-4).powi(2) + (h.a_fb_cm2 * 1e-4).powi(2));
        let expected = -(v.k_sf_n_per_m + v.k_tf_n_per_m + k_hyd) / v.m_uf_kg;
        assert!(
            (lin.a[(zu_acc, zu)] - expected).abs() < 1e-7 * expected.abs(),
            "{s}: {} vs {expected}",
            lin.a[(zu_acc, zu)]
        );
        assert!((lin.b_z[(zu_acc, 0)] - v.k_tf_n_per_m / v.m_uf_kg).abs() < 1e-7 * v.k_tf_n_per_m / v.m_uf_kg);
        assert!((lin.b_zdot[(zu_acc, 0)] - v.c_tf_n_s_per_m / v.m_uf_kg).abs() < 1e-7 * v.c_tf_n_s_per_m / v.m_uf_kg);
    }
}

/// A road signal tabulated at half the RK4 step, looked up exactly at the stage times.
struct TabulatedRoad {
    table: Vec<(f64, f64)>,
    dt: f64,
    pattern: [f64; 4],
}

impl Excitation for TabulatedRoad {
    fn at(&self, t: f64) -> Inputs {
        let (q, qd) = self.table[(t / self.dt).round() as usize];
        Inputs { steer_rad: 0.0, road_m: self.pattern.map(|e| e * q), road_rate_m_s: self.pattern.map(|e| e * qd) }
    }
}

/// Weighted rms of (a_x, a_y, a_z) from a time-domain run of the nonlinear model on a
/// sum-of-cosines class-C road: 5 s settling, then exactly one 20 s period of the lines.
fn time_domain_sigma(s: Suspension, mode: Mode) -> [f64; 3] {
    let m = model(s);
    let (h, settle, window) = (1e-3, 5.0, 20.0);
    let band = Band::default();
    let road = CosineRoad::new(&RoadProfile::default(), m.u, &band, 1.0 / window, 2026).unwrap();
    let n_half = ((settle + window) / (h / 2.0)).round() as usize + 1;
    let excitation =
        TabulatedRoad { table: road.tabulate(h / 2.0, n_half), dt: h / 2.0, pattern: mode.pattern().unwrap() };
    let mut ode = VehicleOde { model: &m, excitation };
    let span = Span { t0: 0.0, t_end: settle + window, sample_interval: h, breakpoints: &[] };
    let mut filters = [Weighting::Wd, Weighting::Wd, Weighting::Wk].map(|w| TimeWeighting::new(w, h));
    let mut sums = [0.0; 3];
    let mut count = 0usize;
    integrate(
        Integrator::Rk4 { step_s: h },
        &mut ode,
        &[0.0; dhis_model::N_STATES],
        &span,
        &m.state_scales(),
        |t, y, dy| {
            let a = m.cg_acceleration(y, dy);
            let weighted: Vec<f64> = filters.iter_mut().zip(a).map(|(f, v)| f.step(v)).collect();
            // Samples t in (settle, settle + window]: exactly one window.
            if t > settle + 0.5 * h {
                for k in 0..3 {
                    sums[k] += weighted[k] * weighted[k];
                }
                count += 1;
            }
        },
    )
    .unwrap();
    assert_eq!(count, 20_000);
    sums.map(|s| (s / count as f64).sqrt())
}

#[test]
fn time_domain_simulation_on_a_random_road_agrees_with_the_frequency_domain() {
    for s in [Suspension::SpringDamper, Suspension::Dhis] {
        let freq = sigma(s, &[Mode::Bounce, Mode::Roll], &RideSettings::default());
        let bounce = time_domain_sigma(s, Mode::Bounce);
        let roll = time_domain_sigma(s, Mode::Roll);
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        assert!(rel(bounce[2], freq[0].z_m_s2) < 0.03, "{s} bounce a_z: time {} vs freq {}", bounce[2], freq[0].z_m_s2);
        assert!(rel(roll[1], freq[1].y_m_s2) < 0.03, "{s} roll a_y: time {} vs freq {}", roll[1], freq[1].y_m_s2);
    }
}

#[test]
fn pure_roll_comfort_orders_his_above_dhis_above_springs() {
    let r = |s| sigma(s, &[Mode::Roll], &RideSettings::default())[0].total_m_s2;
    let (s1, s2, s3) = (r(Suspension::SpringDamper), r(Suspension::His), r(Suspension::Dhis));
    assert!(s2 > s3 && s3 > s1, "S-I {s1}, S-II {s2}, S-III {s3}");
}
