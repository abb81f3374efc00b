//! The two DHIS valve layouts of docs/model.md §5 (parallel) and §12 (series): the same closed
//! forms, passivity, decay and vanishing-valve limits for both, and where they must agree.

use dhis_model::integrate::{IntegrateError, Span, integrate};
use dhis_model::{
    DhisValves, HandlingMetrics, Integrator, Manoeuvre, Model, N_STATES, Params, RunStatus, State, Suspension,
    VehicleOde, idx, run_handling,
};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn params(layout: DhisValves) -> Params {
    let mut p = Params::default();
    p.hydraulics.dhis_valves = layout;
    p
}

/// S-III with `layout`, R_g1 = R_g2 = `r_g1`, R_g3 = R_g4 = `r_g3`, and optionally τ_b,min.
fn dhis(layout: DhisValves, r_g1: f64, r_g3: f64, tau_min: Option<f64>) -> Model {
    let mut p = params(layout);
    p.set("hydraulics.r_g12_pa_s_per_m3", r_g1).unwrap();
    p.hydraulics.r_g3_pa_s_per_m3 = r_g3;
    p.hydraulics.r_g4_pa_s_per_m3 = r_g3;
    if let Some(t) = tau_min {
        p.hydraulics.branch_tau_min_s = t;
    }
    Model::new(&p, Suspension::Dhis).unwrap()
}

fn metrics(m: &Model, integrator: Integrator) -> HandlingMetrics {
    let run = run_handling(m, &Manoeuvre::default(), integrator, None, |_| {});
    assert_eq!(run.status, RunStatus::Ok);
    run.metrics.unwrap()
}

/// Roll moment and vertical force of the struts for a pose with the wheels fixed.
fn body_loads(m: &Model, zs: f64, phi: f64, settle: bool) -> (f64, f64) {
    let mut y = [0.0; N_STATES];
    y[idx::ZS] = zs;
    y[idx::PHI] = phi;
    if settle {
        m.settle_hydraulics(&mut y);
    }
    let (f, _) = m.strut_forces(&y).unwrap();
    let t = Params::default().vehicle.t_f_m;
    (f.iter().sum(), t * (f[0] - f[1] + f[2] - f[3]))
}

/// HIS roll stiffness 2 t² k_G (S_f + S_r)² with k_G = γ p0 / V for gas volume V (L).
fn his_roll(p: &Params, gas_volume_l: f64) -> f64 {
    let h = &p.hydraulics;
    let k_g = h.gamma * h.p0_mpa * 1e6 / (gas_volume_l * 1e-3);
    let s = (h.a_ft_cm2 + h.a_fb_cm2 + h.a_rt_cm2 + h.a_rb_cm2) * 1e-4;
    2.0 * p.vehicle.t_f_m.powi(2) * k_g * s * s
}

/// HIS heave stiffness 2 k_G (ΔA_f + ΔA_r)².
fn his_heave(p: &Params, gas_volume_l: f64) -> f64 {
    let h = &p.hydraulics;
    let k_g = h.gamma * h.p0_mpa * 1e6 / (gas_volume_l * 1e-3);
    let da = (h.a_ft_cm2 - h.a_fb_cm2 + h.a_rt_cm2 - h.a_rb_cm2) * 1e-4;
    2.0 * k_g * da * da
}

#[test]
fn settled_static_stiffness_is_the_same_for_both_layouts() {
    // Settled, no oil flows, so no valve carries a pressure drop and the layout cannot matter:
    // both reach p_G(V − x; V10) = p_G(x; V20), one accumulator of V10 + V20.
    let p = Params::default();
    let v = &p.vehicle;
    let springs_roll = 2.0 * v.t_f_m.powi(2) * (v.k_sf_n_per_m + v.k_sr_n_per_m);
    let springs_heave = 2.0 * (v.k_sf_n_per_m + v.k_sr_n_per_m);
    let (phi, zs) = (1e-4, 1e-4);
    let mut settled = Vec::new();
    for layout in DhisValves::ALL {
        let m = Model::new(&params(layout), Suspension::Dhis).unwrap();
        let k_roll = -body_loads(&m, 0.0, phi, true).1 / phi;
        let k_heave = -body_loads(&m, zs, 0.0, true).0 / zs;
        assert!(rel(k_roll, springs_roll + his_roll(&p, 0.65)) < 5e-3, "{layout}: {k_roll}");
        assert!(rel(k_heave, springs_heave + his_heave(&p, 0.65)) < 5e-3, "{layout}: {k_heave}");
        settled.push((k_roll, k_heave));
    }
    assert!(rel(settled[0].0, settled[1].0) < 1e-9 && rel(settled[0].1, settled[1].1) < 1e-9, "{settled:?}");
    assert!(rel(springs_roll + his_roll(&p, 0.65), 9.13e4 + 1.64e5) < 2e-3);
}

#[test]
fn before_the_branch_moves_series_valves_show_g1_alone() {
    // x = 0: in series the circuit node is G1's pressure (plus the flow-free R_g1 drop), so the
    // whole V10 stiffness acts; in parallel the node sits R_g3/(R_g1 + R_g3) of the way from
    // G3's to G1's pressure.
    let p = Params::default();
    let v = &p.vehicle;
    let springs = 2.0 * v.t_f_m.powi(2) * (v.k_sf_n_per_m + v.k_sr_n_per_m);
    let phi = 1e-4;
    let k = |layout| -body_loads(&Model::new(&params(layout), Suspension::Dhis).unwrap(), 0.0, phi, false).1 / phi;
    assert!(rel(k(DhisValves::Series), springs + his_roll(&p, 0.35)) < 5e-3);
    assert!(rel(k(DhisValves::Parallel), springs + 0.5 * his_roll(&p, 0.35)) < 5e-3);
}

#[test]
fn the_layouts_coincide_without_r_g1_and_s_i_s_ii_ignore_the_setting() {
    // R_g1 = 0 removes the only valve whose place differs: the two models are the same.
    let a = metrics(&dhis(DhisValves::Parallel, 0.0, 1e8, None), Integrator::DEFAULT);
    let b = metrics(&dhis(DhisValves::Series, 0.0, 1e8, None), Integrator::DEFAULT);
    assert!(rel(a.roll_amplitude_deg, b.roll_amplitude_deg) < 1e-9, "{a:?} {b:?}");
    assert!(rel(a.ftz1_amplitude_n, b.ftz1_amplitude_n) < 1e-9, "{a:?} {b:?}");
    // At the defaults they differ: the layout is a real option for S-III.
    let a = metrics(&dhis(DhisValves::Parallel, 1e8, 1e8, None), Integrator::DEFAULT);
    let b = metrics(&dhis(DhisValves::Series, 1e8, 1e8, None), Integrator::DEFAULT);
    assert!(rel(a.roll_amplitude_deg, b.roll_amplitude_deg) > 1e-3, "{a:?} {b:?}");
    for s in [Suspension::SpringDamper, Suspension::His] {
        let run = |layout| {
            run_handling(
                &Model::new(&params(layout), s).unwrap(),
                &Manoeuvre::default(),
                Integrator::DEFAULT,
                None,
                |_| {},
            )
            .metrics
            .unwrap()
        };
        assert_eq!(run(DhisValves::Parallel), run(DhisValves::Series), "{s}");
    }
}

#[test]
fn series_branch_valve_going_to_zero_is_continuous() {
    // Series: τ_b = R_g3 / (γ p0 (1/V10 + 1/V20)). At 0.3 ms the dynamic branch is stiff but
    // affordable; its quasi-static limit (R_eff = R_g1 + R_g3 V20²/(V10 + V20)²) must agree.
    let k_sum = 1.4 * 2e6 * (1.0 / 0.35e-3 + 1.0 / 0.30e-3);
    let r = 0.3e-3 * k_sum;
    let dynamic = dhis(DhisValves::Series, 1e8, r, Some(0.0));
    let reduced = dhis(DhisValves::Series, 1e8, r, None);
    assert!(dynamic.hydraulic().unwrap().has_dynamic_branch());
    assert!(!reduced.hydraulic().unwrap().has_dynamic_branch());
    let a = metrics(&dynamic, Integrator::Dopri5 { rtol: 1e-6 });
    let b = metrics(&reduced, Integrator::Dopri5 { rtol: 1e-6 });
    assert!(rel(a.roll_amplitude_deg, b.roll_amplitude_deg) < 1e-3, "{a:?} {b:?}");
    assert!(rel(a.ftz1_amplitude_n, b.ftz1_amplitude_n) < 1e-3, "{a:?} {b:?}");
    // No jump across the 2 ms switch, and R_g3 = 0 against 1 Pa·s/m³.
    let r_switch = 2e-3 * k_sum;
    let below = metrics(&dhis(DhisValves::Series, 1e8, r_switch * 0.999, None), Integrator::DEFAULT);
    let above = metrics(&dhis(DhisValves::Series, 1e8, r_switch * 1.001, None), Integrator::DEFAULT);
    assert!(rel(below.roll_amplitude_deg, above.roll_amplitude_deg) < 1e-3, "{below:?} {above:?}");
    assert!(rel(below.ftz1_amplitude_n, above.ftz1_amplitude_n) < 1e-3, "{below:?} {above:?}");
    let zero = metrics(&dhis(DhisValves::Series, 1e8, 0.0, None), Integrator::DEFAULT);
    let one = metrics(&dhis(DhisValves::Series, 1e8, 1.0, None), Integrator::DEFAULT);
    assert!(rel(zero.roll_amplitude_deg, one.roll_amplitude_deg) < 1e-3);
    // R_g1 → 0 needs no limit at all (R_g1 multiplies a flow, not a state), and R_g1 = R_g3 = 0
    // is the same combined accumulator in both layouts.
    let zero_p = metrics(&dhis(DhisValves::Parallel, 0.0, 0.0, None), Integrator::DEFAULT);
    let zero_s = metrics(&dhis(DhisValves::Series, 0.0, 0.0, None), Integrator::DEFAULT);
    assert!(rel(zero_p.roll_amplitude_deg, zero_s.roll_amplitude_deg) < 1e-9, "{zero_p:?} {zero_s:?}");
}

#[test]
fn series_table_3_valve_range_is_smooth_and_stable_for_both_integrators() {
    let mut previous: Option<f64> = None;
    for k in 0..=12 {
        let r_g1 = 4.6e8 * f64::from(k) / 12.0;
        let m = dhis(DhisValves::Series, r_g1, 1e8, None);
        let rk4 = metrics(&m, Integrator::Rk4 { step_s: 1e-3 });
        let adaptive = metrics(&m, Integrator::DEFAULT);
        assert!(rel(adaptive.roll_amplitude_deg, rk4.roll_amplitude_deg) < 1e-4, "R_g1 {r_g1}");
        if let Some(prev) = previous {
            assert!(rel(rk4.roll_amplitude_deg, prev) < 0.02, "R_g1 {r_g1}: {prev} -> {}", rk4.roll_amplitude_deg);
        }
        previous = Some(rk4.roll_amplitude_deg);
    }
}

fn free_response(m: &Model, y0: &State, seconds: f64) -> Vec<(State, f64)> {
    let mut trace = Vec::new();
    let span = Span { t0: 0.0, t_end: seconds, sample_interval: 1e-3, breakpoints: &[] };
    let mut ode = VehicleOde { model: m, excitation: dhis_model::manoeuvre::Steering::None };
    let r: Result<_, IntegrateError<_>> =
        integrate(Integrator::Rk4 { step_s: 2.5e-4 }, &mut ode, y0, &span, &m.state_scales(), |_, y, _| {
            trace.push((*y, m.energy(y, &[0.0; 4])))
        });
    r.unwrap();
    trace
}

#[test]
fn energy_decays_with_no_input_for_both_layouts() {
    let mut kick = [0.0; N_STATES];
    kick[idx::ZS_DOT] = 0.3;
    kick[idx::THETA_DOT] = 0.2;
    for layout in DhisValves::ALL {
        // The defaults, and a stiff-ish series branch near the quasi-static switch.
        for (r_g1, r_g3) in [(1e8, 1e8), (4.6e8, 1e8), (0.0, 1e8)] {
            let m = dhis(layout, r_g1, r_g3, None);
            let trace = free_response(&m, &kick, 4.0);
            let e0 = trace[0].1;
            for w in trace.windows(2) {
                assert!(w[1].1 <= w[0].1 + 1e-9 * e0, "{layout} {r_g1}: energy rose from {} to {}", w[0].1, w[1].1);
            }
            let last = trace.last().unwrap().1;
            assert!(last < 1e-3 * e0, "{layout} {r_g1}: {last} of {e0} left after 4 s");
        }
        // After a roll kick every state but X, Y, ψ returns to equilibrium.
        let mut roll = [0.0; N_STATES];
        roll[idx::PHI_DOT] = 0.2;
        let m = dhis(layout, 1e8, 1e8, None);
        let trace = free_response(&m, &roll, 10.0);
        let (y_end, _) = trace.last().unwrap();
        let scales = m.state_scales();
        for i in (0..N_STATES).filter(|&i| ![idx::X, idx::Y, idx::PSI].contains(&i)) {
            assert!(y_end[i].abs() < 1e-4 * scales[i], "{layout}: state {i} = {}", y_end[i]);
        }
    }
}

/// The shipped series study: S-I and S-II rows equal those of fig11 and fig12 to the bit, every
/// row records its layout, and S-III differs.
#[test]
fn series_study_changes_s_iii_only_and_records_its_layout() {
    use dhis_study::io::Frame;
    use dhis_study::schema::{col, metric};
    let dir = crate::common::paper_results();
    let key = |f: &Frame, i: usize| {
        let text = |c: &str| f.text(c).unwrap()[i].clone();
        (text(col::SUSPENSION), text(col::AXIS), text(col::MODE), f.float(&text(col::AXIS).unwrap()).unwrap()[i])
    };
    let series = Frame::read(&dir.join("fig11_12_series/runs.parquet"), None).unwrap();
    assert!(series.text("hydraulics.dhis_valves").unwrap().iter().all(|v| v.as_deref() == Some("series")));
    let sigma = series.float(metric::SIGMA_AW).unwrap();
    let mut compared = [0usize; 2];
    for fig in ["fig11", "fig12"] {
        let f = Frame::read(&dir.join(fig).join("runs.parquet"), None).unwrap();
        assert!(f.text("hydraulics.dhis_valves").unwrap().iter().all(|v| v.as_deref() == Some("parallel")));
        let s = f.float(metric::SIGMA_AW).unwrap();
        for (i, s_i) in s.iter().enumerate() {
            let k = key(&f, i);
            let j = (0..series.len()).find(|&j| key(&series, j) == k).expect("the same sweep point in series");
            if k.0.as_deref() == Some("S-III") {
                compared[1] += usize::from(*s_i != sigma[j]);
            } else {
                assert_eq!(s_i.map(f64::to_bits), sigma[j].map(f64::to_bits), "{fig} {k:?}");
                compared[0] += 1;
            }
        }
    }
    assert_eq!(compared[0], 2 * 2 * 2 * 41 * 3, "S-I and S-II rows compared");
    assert!(compared[1] > 400, "S-III rows that differ: {}", compared[1]);
}
