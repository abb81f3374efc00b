//! Physics checks of dhis-model against closed forms of docs/model.md §5, symmetry, convergence
//! and energy. Every tolerance is stated where it is used.

use dhis_model::integrate::{IntegrateError, Span, integrate};
use dhis_model::{
    GRAVITY, HandlingMetrics, Integrator, Manoeuvre, Model, N_STATES, Params, RunStatus, Sample, State, Steer,
    Suspension, VehicleOde, idx, run_handling,
};

fn model(p: &Params, s: Suspension) -> Model {
    Model::new(p, s).unwrap()
}

fn metrics(m: &Model, man: &Manoeuvre, integrator: Integrator) -> HandlingMetrics {
    let run = run_handling(m, man, integrator, None, |_| {});
    assert_eq!(run.status, RunStatus::Ok, "{}", m.suspension());
    run.metrics.unwrap()
}

fn samples(m: &Model, man: &Manoeuvre, integrator: Integrator, y0: Option<&State>) -> Vec<Sample> {
    let mut out = Vec::new();
    let run = run_handling(m, man, integrator, y0, |s| out.push(*s));
    assert!(!matches!(run.status, RunStatus::Failed(_)), "{:?}", run.status);
    out
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

const RK4_FINE: Integrator = Integrator::Rk4 { step_s: 1e-4 };

#[test]
fn static_tyre_load_is_4282_n_for_every_suspension() {
    for s in Suspension::ALL {
        let m = model(&Params::default(), s);
        assert!((m.fz0[0] - 4282.0).abs() < 0.1, "{s}: {}", m.fz0[0]);
        // The simulated load at rest, not only the constant.
        let first = samples(&m, &Manoeuvre::free(0.1), Integrator::DEFAULT, None)[0];
        assert!((first.tyre_vertical_n[0] - 4282.0).abs() < 0.1);
    }
}

#[test]
fn zero_steer_keeps_every_state_at_equilibrium() {
    for s in Suspension::ALL {
        let m = model(&Params::default(), s);
        let mut dy = [1.0; N_STATES];
        m.evaluate(0.0, &[0.0; N_STATES], &Default::default(), &mut dy).unwrap();
        for (i, d) in dy.iter().enumerate() {
            let expected = if i == idx::X { m.u } else { 0.0 };
            assert_eq!(*d, expected, "{s}: state {i}");
        }
        let mut worst: f64 = 0.0;
        let run = run_handling(&m, &Manoeuvre::free(3.0), Integrator::Rk4 { step_s: 1e-3 }, None, |smp| {
            worst = worst
                .max(smp.roll_rad.abs())
                .max(smp.heave_m.abs())
                .max((smp.tyre_vertical_n[0] - m.fz0[0]).abs() * 1e-3);
        });
        assert_eq!(run.status, RunStatus::Ok);
        assert!(worst < 1e-9, "{s}: {worst}");
    }
}

/// Body moment about the roll axis and vertical force for a pose with the wheels fixed.
fn body_loads(m: &Model, zs: f64, phi: f64, theta: f64, settle: bool) -> (f64, f64, f64) {
    let mut y = [0.0; N_STATES];
    y[idx::ZS] = zs;
    y[idx::PHI] = phi;
    y[idx::THETA] = theta;
    if settle {
        m.settle_hydraulics(&mut y);
    }
    let (f, _) = m.strut_forces(&y).unwrap();
    let p = Params::default();
    let (t, lf, lr) = (p.vehicle.t_f_m, p.vehicle.l_f_m, p.vehicle.l_r_m);
    let m_phi = t * (f[0] - f[1] + f[2] - f[3]);
    let m_theta = -lf * (f[0] + f[1]) + lr * (f[2] + f[3]);
    (f.iter().sum(), m_phi, m_theta)
}

/// Closed forms of docs/model.md §5 at the defaults, wheels fixed.
struct ClosedForm {
    k_phi_springs: f64,
    k_bounce_springs: f64,
}

fn closed_form(p: &Params) -> ClosedForm {
    let v = &p.vehicle;
    ClosedForm {
        k_phi_springs: 2.0 * v.t_f_m * v.t_f_m * (v.k_sf_n_per_m + v.k_sr_n_per_m),
        k_bounce_springs: 2.0 * (v.k_sf_n_per_m + v.k_sr_n_per_m),
    }
}

fn his_roll(p: &Params, gas_volume_l: f64) -> f64 {
    let h = &p.hydraulics;
    let k_g = h.gamma * h.p0_mpa * 1e6 / (gas_volume_l * 1e-3);
    let s = (h.a_ft_cm2 + h.a_fb_cm2 + h.a_rt_cm2 + h.a_rb_cm2) * 1e-4;
    2.0 * p.vehicle.t_f_m.powi(2) * k_g * s * s
}

#[test]
fn quasi_static_roll_stiffness_matches_the_closed_forms() {
    let p = Params::default();
    let cf = closed_form(&p);
    let phi = 1e-4;
    assert!(rel(cf.k_phi_springs, 9.13e4) < 1e-3);
    assert!(rel(his_roll(&p, 0.35), 3.05e5) < 1e-3, "{}", his_roll(&p, 0.35));

    let k = |s, settle| -body_loads(&model(&p, s), 0.0, phi, 0.0, settle).1 / phi;
    assert!(rel(k(Suspension::SpringDamper, false), cf.k_phi_springs) < 5e-3);
    assert!(rel(k(Suspension::His, false), cf.k_phi_springs + his_roll(&p, 0.35)) < 5e-3);
    // DHIS before its branch state moves: G1 is compressed, and the node pressure sits
    // R_g3/(R_g1 + R_g3) of the way from G3's to G1's, so half the HIS stiffness here.
    assert!(rel(k(Suspension::Dhis, false), cf.k_phi_springs + 0.5 * his_roll(&p, 0.35)) < 5e-3);
    // Settled: both accumulators act as one of V10 + V20.
    assert!(rel(k(Suspension::Dhis, true), cf.k_phi_springs + his_roll(&p, 0.65)) < 5e-3);
}

#[test]
fn dhis_settles_to_the_combined_accumulator_dynamically() {
    // Hold a roll pose with the wheels fixed and let the branch state relax by integration,
    // not by the closed-form settle: the moment must reach the V10 + V20 stiffness.
    let p = Params::default();
    let m = model(&p, Suspension::Dhis);
    let phi = 1e-4;
    struct Branch<'a>(&'a Model, f64);
    impl dhis_model::integrate::OdeSystem<2> for Branch<'_> {
        type Failure = ();
        fn rhs(&mut self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) -> Result<(), ()> {
            let mut y = [0.0; N_STATES];
            y[idx::PHI] = self.1;
            y[idx::XH] = x[0];
            y[idx::XH + 1] = x[1];
            let (_, hyd) = self.0.strut_forces(&y).map_err(|_| ())?;
            *dx = hyd.x_dot;
            Ok(())
        }
    }
    let span = Span { t0: 0.0, t_end: 1.0, sample_interval: 1.0, breakpoints: &[] };
    let mut last = [0.0; 2];
    integrate(Integrator::Dopri5 { rtol: 1e-8 }, &mut Branch(&m, phi), &[0.0; 2], &span, &[1e-6; 2], |_, x, _| {
        last = *x
    })
    .unwrap();
    let mut y = [0.0; N_STATES];
    y[idx::PHI] = phi;
    y[idx::XH] = last[0];
    y[idx::XH + 1] = last[1];
    let (f, _) = m.strut_forces(&y).unwrap();
    let k = -p.vehicle.t_f_m * (f[0] - f[1] + f[2] - f[3]) / phi;
    let expected = closed_form(&p).k_phi_springs + his_roll(&p, 0.65);
    assert!(rel(k, expected) < 5e-3, "{k} vs {expected}");
}

#[test]
fn his_bounce_stiffness_matches_its_closed_form() {
    let p = Params::default();
    let cf = closed_form(&p);
    let h = &p.hydraulics;
    let k_g = h.gamma * h.p0_mpa * 1e6 / (h.v10_l * 1e-3);
    let delta = (h.a_ft_cm2 - h.a_fb_cm2 + h.a_rt_cm2 - h.a_rb_cm2) * 1e-4;
    let k_his = 2.0 * k_g * delta * delta;
    assert!(rel(k_his, 1.02e4) < 5e-3, "{k_his}");
    assert!(rel(cf.k_bounce_springs, 1.5e5) < 1e-9);
    let z = 1e-4;
    let k = |s| -body_loads(&model(&p, s), z, 0.0, 0.0, false).0 / z;
    assert!(rel(k(Suspension::SpringDamper), cf.k_bounce_springs) < 5e-3);
    assert!(rel(k(Suspension::His) - cf.k_bounce_springs, k_his) < 5e-3);
    // The added bounce stiffness grows with ΔA²: doubling ΔA_f and ΔA_r quadruples it.
    let mut p2 = p.clone();
    p2.set("hydraulics.delta_a_f_cm2", 8.0).unwrap();
    p2.hydraulics.a_rt_cm2 = 32.0;
    p2.hydraulics.a_rb_cm2 = 24.0;
    let k2 = -body_loads(&model(&p2, Suspension::His), z, 0.0, 0.0, false).0 / z - cf.k_bounce_springs;
    assert!(rel(k2, 4.0 * k_his) < 5e-3, "{k2}");
}

#[test]
fn his_pitch_coupling_vanishes_when_area_moments_balance() {
    let mut p = Params::default();
    // ΔA_f l_f = ΔA_r l_r with ΔA_f = 4 cm²: ΔA_r = 4 · 1.15 / 1.53.
    let delta_r = 4.0 * p.vehicle.l_f_m / p.vehicle.l_r_m;
    p.hydraulics.a_rb_cm2 = p.hydraulics.a_rt_cm2 - delta_r;
    let theta = 1e-3;
    let his = model(&p, Suspension::His);
    let spring = model(&p, Suspension::SpringDamper);
    let (fz_h, _, my_h) = body_loads(&his, 0.0, 0.0, theta, false);
    let (fz_s, _, my_s) = body_loads(&spring, 0.0, 0.0, theta, false);
    assert!((fz_h - fz_s).abs() < 1e-9 * fz_s.abs().max(1.0), "{fz_h} {fz_s}");
    assert!((my_h - my_s).abs() < 1e-9 * my_s.abs(), "{my_h} {my_s}");
    // With the default (unbalanced) areas, pitch does load the circuits.
    let (_, _, my_d) = body_loads(&model(&Params::default(), Suspension::His), 0.0, 0.0, theta, false);
    assert!((my_d - my_s).abs() > 1e-3 * my_s.abs());
}

#[test]
fn zero_precharge_runs_and_adds_no_stiffness() {
    let mut p = Params::default();
    p.hydraulics.p0_mpa = 0.0;
    let cf = closed_form(&p);
    for s in [Suspension::His, Suspension::Dhis] {
        let m = model(&p, s);
        let k = -body_loads(&m, 0.0, 1e-4, 0.0, true).1 / 1e-4;
        assert!(rel(k, cf.k_phi_springs) < 5e-3, "{s}: {k}");
        let run = run_handling(&m, &Manoeuvre::default(), Integrator::DEFAULT, None, |_| {});
        // Valve damping alone drives the chamber pressures below zero: a warning, not a crash.
        assert!(matches!(run.status, RunStatus::Ok | RunStatus::Warning(_)), "{:?}", run.status);
        let phi_a = run.metrics.unwrap().roll_amplitude_deg;
        let phi_a_si = metrics(&model(&p, Suspension::SpringDamper), &Manoeuvre::default(), Integrator::DEFAULT)
            .roll_amplitude_deg;
        // Same stiffness, a little valve damping: roll within a few percent of S-I, not above.
        assert!(phi_a <= phi_a_si * 1.001 && phi_a > 0.9 * phi_a_si, "{s}: {phi_a} vs {phi_a_si}");
    }
}

#[test]
fn cavitation_is_a_warning_with_the_lowest_pressure() {
    let mut p = Params::default();
    p.hydraulics.p0_mpa = 0.0;
    let run = run_handling(&model(&p, Suspension::His), &Manoeuvre::default(), Integrator::DEFAULT, None, |_| {});
    let m = run.metrics.unwrap();
    assert!(m.min_chamber_pressure_mpa.unwrap() < 0.0);
    match run.status {
        RunStatus::Warning(msg) => assert!(msg.contains("cavitation"), "{msg}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn exhausted_gas_fails_the_run_with_its_reason() {
    let mut p = Params::default();
    // Without precharge the gas offers no resistance, so the roll of the sine steer pushes
    // more oil (≈ t φ S ≈ 1e-4 m³) into G1 than its 0.05 L hold.
    p.hydraulics.v10_l = 0.05;
    p.hydraulics.p0_mpa = 0.0;
    for integ in [Integrator::Rk4 { step_s: 1e-3 }, Integrator::DEFAULT] {
        let run = run_handling(&model(&p, Suspension::His), &Manoeuvre::default(), integ, None, |_| {});
        assert!(run.metrics.is_none());
        match &run.status {
            RunStatus::Failed(msg) => {
                assert!(msg.starts_with("gas volume of accumulator G"), "{msg}")
            }
            other => panic!("{integ}: {other:?}"),
        }
    }
}

#[test]
fn mirrored_steer_mirrors_roll_and_swaps_left_and_right() {
    let mut left = Manoeuvre::default();
    left.sample_interval_s = 5e-3;
    let mut right = left.clone();
    if let Steer::Sine(s) = &mut right.steer {
        s.handwheel_amplitude_deg = -s.handwheel_amplitude_deg;
    }
    for s in Suspension::ALL {
        let m = model(&Params::default(), s);
        for (integ, tol) in [(Integrator::Rk4 { step_s: 1e-3 }, 1e-9), (Integrator::Dopri5 { rtol: 1e-7 }, 1e-5)] {
            let a = samples(&m, &left, integ, None);
            let b = samples(&m, &right, integ, None);
            assert_eq!(a.len(), b.len());
            let phi_scale = a.iter().map(|x| x.roll_rad.abs()).fold(0.0, f64::max);
            for (x, y) in a.iter().zip(&b) {
                assert!((x.roll_rad + y.roll_rad).abs() <= tol * phi_scale, "{s} {integ} t={}", x.t_s);
                for (i, j) in [(0, 1), (1, 0), (2, 3), (3, 2)] {
                    assert!(
                        (x.tyre_vertical_n[i] - y.tyre_vertical_n[j]).abs() <= tol * 4282.0,
                        "{s} {integ} t={}",
                        x.t_s
                    );
                }
                assert!((x.lateral_acc_m_s2 + y.lateral_acc_m_s2).abs() <= tol * 10.0);
            }
        }
    }
}

#[test]
fn rk4_converges_with_order_four() {
    for s in Suspension::ALL {
        let m = model(&Params::default(), s);
        let mut man = Manoeuvre::default();
        man.sample_interval_s = 0.02;
        let roll = |h: f64| {
            samples(&m, &man, Integrator::Rk4 { step_s: h }, None).iter().map(|x| x.roll_rad).collect::<Vec<_>>()
        };
        let reference = roll(2.5e-4);
        let err = |h: f64| roll(h).iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let (e4, e2, e1) = (err(4e-3), err(2e-3), err(1e-3));
        for (coarse, fine) in [(e4, e2), (e2, e1)] {
            let order = (coarse / fine).log2();
            assert!((3.6..4.4).contains(&order), "{s}: order {order} ({e4:e}, {e2:e}, {e1:e})");
        }
    }
}

#[test]
fn adaptive_agrees_with_rk4_at_0_1_ms_within_ten_times_its_tolerance() {
    // The stated tolerance of `Integrator::Dopri5 { rtol }`: handling metrics within 10 rtol
    // (relative) of the RK4 0.1 ms reference.
    let mut fine = Manoeuvre::default();
    fine.sample_interval_s = 1e-4;
    for s in Suspension::ALL {
        let m = model(&Params::default(), s);
        let reference = metrics(&m, &fine, RK4_FINE);
        for rtol in [1e-4, 1e-5, 1e-6] {
            let got = metrics(&m, &Manoeuvre::default(), Integrator::Dopri5 { rtol });
            assert!(rel(got.roll_amplitude_deg, reference.roll_amplitude_deg) < 10.0 * rtol, "{s} {rtol}");
            assert!(rel(got.ftz1_amplitude_n, reference.ftz1_amplitude_n) < 10.0 * rtol, "{s} {rtol}");
        }
    }
}

/// Guards docs/model.md §8: the adaptive integrator's metrics depend neither on the sample
/// grid nor on whether a time series is kept. The first step used to be the sample interval
/// when that was below 1 ms, so a 0.1 ms time series moved every metric by rounding.
#[test]
fn handling_metrics_do_not_depend_on_the_sample_grid() {
    for s in Suspension::ALL {
        let m = model(&Params::default(), s);
        let alone = dhis_model::run_handling_metrics(&m, &Manoeuvre::default(), Integrator::DEFAULT, None);
        assert_eq!(alone.status, RunStatus::Ok, "{s}");
        for interval in [5e-3, 0.04, 1e-4, 1e-5] {
            let mut man = Manoeuvre::default();
            man.sample_interval_s = interval;
            let mut n = 0usize;
            let sampled = run_handling(&m, &man, Integrator::DEFAULT, None, |_| n += 1);
            assert_eq!(n, (8.0 / interval).round() as usize + 1, "{s}: {interval}");
            assert_eq!(sampled, alone, "{s}: sampled every {interval} s");
        }
    }
}

fn dhis_with(r_g1: f64, r_g3: f64, tau_min: Option<f64>) -> Model {
    let mut p = Params::default();
    p.set("hydraulics.r_g12_pa_s_per_m3", r_g1).unwrap();
    p.hydraulics.r_g3_pa_s_per_m3 = r_g3;
    p.hydraulics.r_g4_pa_s_per_m3 = r_g3;
    if let Some(t) = tau_min {
        p.hydraulics.branch_tau_min_s = t;
    }
    model(&p, Suspension::Dhis)
}

#[test]
fn vanishing_branch_valves_give_the_same_results() {
    let zero = metrics(&dhis_with(0.0, 0.0, None), &Manoeuvre::default(), Integrator::DEFAULT);
    let one = metrics(&dhis_with(1.0, 1.0, None), &Manoeuvre::default(), Integrator::DEFAULT);
    assert!(rel(one.roll_amplitude_deg, zero.roll_amplitude_deg) < 1e-3);
    assert!(rel(one.ftz1_amplitude_n, zero.ftz1_amplitude_n) < 1e-3);
    // And the limit is the combined accumulator: softer than HIS, stiffer than S-I.
    let his = metrics(&model(&Params::default(), Suspension::His), &Manoeuvre::default(), Integrator::DEFAULT);
    assert!(zero.roll_amplitude_deg > his.roll_amplitude_deg);
}

#[test]
fn quasi_static_branch_matches_the_dynamic_branch_it_replaces() {
    // k_sum = γ p0 (1/V10 + 1/V20); R_sum = τ k_sum. At τ = 0.3 ms the dynamic branch is stiff
    // but still affordable for the adaptive integrator; the reduction must agree with it.
    let k_sum = 1.4 * 2e6 * (1.0 / 0.35e-3 + 1.0 / 0.30e-3);
    let r = 0.5 * 0.3e-3 * k_sum;
    let dynamic = dhis_with(r, r, Some(0.0));
    let reduced = dhis_with(r, r, None);
    assert!(dynamic.hydraulic().unwrap().has_dynamic_branch());
    assert!(!reduced.hydraulic().unwrap().has_dynamic_branch());
    let a = metrics(&dynamic, &Manoeuvre::default(), Integrator::Dopri5 { rtol: 1e-6 });
    let b = metrics(&reduced, &Manoeuvre::default(), Integrator::Dopri5 { rtol: 1e-6 });
    assert!(rel(a.roll_amplitude_deg, b.roll_amplitude_deg) < 1e-3, "{a:?} {b:?}");
    assert!(rel(a.ftz1_amplitude_n, b.ftz1_amplitude_n) < 1e-3, "{a:?} {b:?}");
    // Either side of the switch at τ_min = 2 ms the metrics do not jump.
    let r_switch = 0.5 * 2e-3 * k_sum;
    let below =
        metrics(&dhis_with(r_switch * 0.999, r_switch * 0.999, None), &Manoeuvre::default(), Integrator::DEFAULT);
    let above =
        metrics(&dhis_with(r_switch * 1.001, r_switch * 1.001, None), &Manoeuvre::default(), Integrator::DEFAULT);
    assert!(rel(below.roll_amplitude_deg, above.roll_amplitude_deg) < 1e-3, "{below:?} {above:?}");
    assert!(rel(below.ftz1_amplitude_n, above.ftz1_amplitude_n) < 1e-3, "{below:?} {above:?}");
}

#[test]
fn table_3_branch_valve_range_is_stable_for_both_integrators() {
    let mut previous: Option<f64> = None;
    for k in 0..=12 {
        let r_g1 = 4.6e8 * f64::from(k) / 12.0;
        let m = dhis_with(r_g1, 1e8, None);
        let rk4 = metrics(&m, &Manoeuvre::default(), Integrator::Rk4 { step_s: 1e-3 });
        let adaptive = metrics(&m, &Manoeuvre::default(), Integrator::DEFAULT);
        assert!(rel(adaptive.roll_amplitude_deg, rk4.roll_amplitude_deg) < 1e-4, "R_g1 {r_g1}");
        if let Some(prev) = previous {
            // Neighbouring points 0.38e8 apart: a smooth curve, no jumps.
            assert!(rel(rk4.roll_amplitude_deg, prev) < 0.02, "R_g1 {r_g1}: {prev} -> {}", rk4.roll_amplitude_deg);
        }
        previous = Some(rk4.roll_amplitude_deg);
    }
}

fn free_response(s: Suspension, y0: &State, seconds: f64) -> (Model, Vec<(State, f64)>) {
    let m = model(&Params::default(), s);
    let mut trace = Vec::new();
    let span = Span { t0: 0.0, t_end: seconds, sample_interval: 1e-3, breakpoints: &[] };
    let mut ode = VehicleOde { model: &m, excitation: dhis_model::manoeuvre::Steering::None };
    let r: Result<_, IntegrateError<_>> =
        integrate(Integrator::Rk4 { step_s: 2.5e-4 }, &mut ode, y0, &span, &m.state_scales(), |_, y, _| {
            trace.push((*y, m.energy(y, &[0.0; 4])))
        });
    r.unwrap();
    (m, trace)
}

#[test]
fn stored_energy_never_increases_after_a_heave_and_pitch_kick() {
    let mut y0 = [0.0; N_STATES];
    y0[idx::ZS_DOT] = 0.3;
    y0[idx::THETA_DOT] = 0.2;
    for s in Suspension::ALL {
        let (_, trace) = free_response(s, &y0, 4.0);
        let e0 = trace[0].1;
        assert!(e0 > 50.0, "{e0}");
        for w in trace.windows(2) {
            assert!(w[1].1 <= w[0].1 + 1e-9 * e0, "{s}: energy rose from {} to {}", w[0].1, w[1].1);
            // No lateral motion is excited.
            assert!(w[1].0[idx::PHI].abs() < 1e-12 && w[1].0[idx::V].abs() < 1e-12, "{s}");
        }
        let last = trace.last().unwrap().1;
        assert!(last < 1e-3 * e0, "{s}: {last} of {e0} left after 4 s");
    }
}

#[test]
fn every_state_decays_after_a_roll_kick() {
    let mut y0 = [0.0; N_STATES];
    y0[idx::PHI_DOT] = 0.2;
    for s in Suspension::ALL {
        let (m, trace) = free_response(s, &y0, 10.0);
        let (y_end, _) = trace.last().unwrap();
        // Position and heading integrate the motion and have no restoring force; all others
        // (velocities, body and wheel displacements, branch states) return to equilibrium.
        let scales = m.state_scales();
        for i in (0..N_STATES).filter(|&i| ![idx::X, idx::Y, idx::PSI].contains(&i)) {
            assert!(y_end[i].abs() < 1e-4 * scales[i], "{s}: state {i} = {}", y_end[i]);
        }
        let peak = trace.iter().map(|(y, _)| y[idx::PHI].abs()).fold(0.0, f64::max);
        assert!(peak > 1e-3, "{s}: the kick rolled the body ({peak})");
    }
}

#[test]
fn figure_5_ordering_of_roll_and_tyre_force() {
    let p = Params::default();
    let m = |s| metrics(&model(&p, s), &Manoeuvre::default(), Integrator::DEFAULT);
    let (s1, s2, s3) = (m(Suspension::SpringDamper), m(Suspension::His), m(Suspension::Dhis));
    assert!(s1.roll_amplitude_deg > s3.roll_amplitude_deg && s3.roll_amplitude_deg > s2.roll_amplitude_deg);
    assert!(s1.ftz1_amplitude_n > s2.ftz1_amplitude_n && s1.ftz1_amplitude_n > s3.ftz1_amplitude_n);
    // The load transfer is mostly the lateral acceleration, which barely changes (paper §4.1.1).
    assert!(rel(s2.lateral_acc_peak_m_s2, s1.lateral_acc_peak_m_s2) < 0.05);
    // Steady-state roll gradient of S-I as a sanity bound: φ/a_y ≈ m_s h / (K_φ − m_s g h)
    // with the tyres in series; the peak roll sits near it.
    let v = &p.vehicle;
    let k_s = 2.0 * v.t_f_m.powi(2) * (v.k_sf_n_per_m + v.k_sr_n_per_m);
    let k_t = 2.0 * v.t_f_m.powi(2) * (v.k_tf_n_per_m + v.k_tr_n_per_m);
    let k_eff = 1.0 / (1.0 / k_s + 1.0 / k_t);
    let gradient = v.m_s_kg * v.h_os_m / (k_eff - v.m_s_kg * GRAVITY * v.h_os_m);
    let quasi_static = (gradient * s1.lateral_acc_peak_m_s2).to_degrees();
    assert!(rel(s1.roll_peak_deg, quasi_static) < 0.25, "{} vs {quasi_static}", s1.roll_peak_deg);
}

#[test]
fn drive_force_is_zero_at_rest_and_pays_for_the_tyre_drag_in_a_steer() {
    let m = model(&Params::default(), Suspension::Dhis);
    let y = [0.0; N_STATES];
    assert_eq!(m.drive_force(&y, &[0.0; N_STATES], 0.0, [m.fz0[0], m.fz0[1]]), 0.0);
    let run = samples(&m, &Manoeuvre::default(), Integrator::DEFAULT, None);
    // Slip angles turn part of every lateral force into drag, so holding u costs a positive
    // mean force while steering (1 s to 7 s) and nothing before the steer starts.
    let during: Vec<f64> = run.iter().filter(|s| s.t_s > 1.0 && s.t_s < 7.0).map(|s| s.drive_force_n).collect();
    let mean = during.iter().sum::<f64>() / during.len() as f64;
    assert!(mean > 1.0, "{mean}");
    assert!(run.iter().filter(|s| s.t_s < 1.0).all(|s| s.drive_force_n == 0.0));
}
