//! Modal analysis (docs/model.md §13) against closed forms: the quarter car, the roll mode from
//! the closed-form roll stiffness and inertia of §5 and §7, and the mirror symmetry of the wheel
//! hop modes.

use dhis_model::{GRAVITY, Model, Params, Suspension};
use dhis_ride::{Dof, NaturalMode, Symmetry, natural_modes};

fn modes(p: &Params, s: Suspension) -> Vec<NaturalMode> {
    natural_modes(&Model::new(p, s).unwrap()).unwrap()
}

#[test]
fn bounce_and_wheel_hop_of_a_symmetric_undamped_car_are_the_quarter_car() {
    // Equal axles and no damping: the bounce subspace (all four corners alike) is invariant and
    // is a quarter car with m_s/4 on k_s over m_u on k_t. Its frequencies solve
    // m m_u ω⁴ − (m (k_s + k_t) + m_u k_s) ω² + k_s k_t = 0.
    let mut p = Params::default();
    let v = &mut p.vehicle;
    (v.l_f_m, v.l_r_m, v.k_sr_n_per_m, v.m_ur_kg) = (1.34, 1.34, v.k_sf_n_per_m, v.m_uf_kg);
    (v.c_sf_n_s_per_m, v.c_sr_n_s_per_m, v.c_tf_n_s_per_m, v.c_tr_n_s_per_m) = (0.0, 0.0, 0.0, 0.0);
    let (m, mu, ks, kt) = (v.m_s_kg / 4.0, v.m_uf_kg, v.k_sf_n_per_m, v.k_tf_n_per_m);
    let (a, b, c) = (m * mu, -(m * (ks + kt) + mu * ks), ks * kt);
    let disc = (b * b - 4.0 * a * c).sqrt();
    let hz = |w2: f64| w2.sqrt() / (2.0 * std::f64::consts::PI);
    let (low, high) = (hz((-b - disc) / (2.0 * a)), hz((-b + disc) / (2.0 * a)));
    let all = modes(&p, Suspension::SpringDamper);
    let bounce = all.iter().find(|m| m.dominant == Dof::Bounce).unwrap();
    assert!((bounce.frequency_hz - low).abs() < 1e-6 * low, "{} vs {low}", bounce.frequency_hz);
    assert!(bounce.damping_ratio.abs() < 1e-6 && bounce.symmetry == Symmetry::Symmetric);
    // The in-phase hop of all four wheels: symmetric, and equal shares at every corner.
    let hop = all
        .iter()
        .filter(|m| m.symmetry == Symmetry::Symmetric && m.frequency_hz > 5.0)
        .find(|m| (m.share(Dof::HopFl) - m.share(Dof::HopRl)).abs() < 1e-6)
        .unwrap();
    assert!((hop.frequency_hz - high).abs() < 1e-6 * high, "{} vs {high}", hop.frequency_hz);
    assert!(low > 1.0 && low < 2.0 && high > 9.0 && high < 12.0, "{low} {high}");
}

/// Roll frequency bracket from the closed forms: roll stiffness of §5 (springs, plus HIS) in
/// series with the tyres' 2 t² (k_tf + k_tr), less the gravity term m_s g h, over the roll inertia
/// about the roll axis I_xx + m_s h² (the body held laterally) or I_xx + m_s h² − (m_s h)²/M
/// (laterally free). The tyres' lateral forces hold the car between the two.
fn roll_bracket_hz(p: &Params, hydraulic: f64) -> (f64, f64) {
    let v = &p.vehicle;
    let t2 = v.t_f_m * v.t_f_m;
    let k_susp = 2.0 * t2 * (v.k_sf_n_per_m + v.k_sr_n_per_m) + hydraulic;
    let k_tyre = 2.0 * t2 * (v.k_tf_n_per_m + v.k_tr_n_per_m);
    let k = k_susp * k_tyre / (k_susp + k_tyre) - v.m_s_kg * GRAVITY * v.h_os_m;
    let i_axis = v.i_xx_kg_m2 + v.m_s_kg * v.h_os_m * v.h_os_m;
    let mass = v.m_s_kg + 2.0 * v.m_uf_kg + 2.0 * v.m_ur_kg;
    let i_free = i_axis - (v.m_s_kg * v.h_os_m).powi(2) / mass;
    let hz = |i: f64| (k / i).sqrt() / (2.0 * std::f64::consts::PI);
    (hz(i_axis), hz(i_free))
}

#[test]
fn roll_mode_lies_in_the_closed_form_bracket_for_s_i_and_s_ii() {
    let p = Params::default();
    let h = &p.hydraulics;
    let k_g = h.gamma * h.p0_mpa * 1e6 / (h.v10_l * 1e-3);
    let s = (h.a_ft_cm2 + h.a_fb_cm2 + h.a_rt_cm2 + h.a_rb_cm2) * 1e-4;
    let his = 2.0 * p.vehicle.t_f_m.powi(2) * k_g * s * s;
    for (susp, added) in [(Suspension::SpringDamper, 0.0), (Suspension::His, his)] {
        let roll = modes(&p, susp).into_iter().find(|m| m.dominant == Dof::Roll).unwrap();
        let (held, free) = roll_bracket_hz(&p, added);
        assert!(
            roll.frequency_hz > held && roll.frequency_hz < free,
            "{susp}: {} not in ({held}, {free})",
            roll.frequency_hz
        );
        assert_eq!(roll.symmetry, Symmetry::Antisymmetric);
    }
    // HIS raises the roll mode and only the roll mode's stiffness: bounce barely moves.
    let (s1, s2) = (modes(&p, Suspension::SpringDamper), modes(&p, Suspension::His));
    let f = |all: &[NaturalMode], d| all.iter().find(|m| m.dominant == d).unwrap().frequency_hz;
    assert!(f(&s2, Dof::Roll) > 1.8 * f(&s1, Dof::Roll));
    assert!((f(&s2, Dof::Bounce) / f(&s1, Dof::Bounce) - 1.0).abs() < 0.03);
}

#[test]
fn wheel_hop_modes_are_mirror_symmetric_pairs() {
    for s in Suspension::ALL {
        let hops: Vec<NaturalMode> = modes(&Params::default(), s)
            .into_iter()
            .filter(|m| matches!(m.dominant, Dof::HopFl | Dof::HopFr | Dof::HopRl | Dof::HopRr))
            .collect();
        assert_eq!(hops.len(), 4, "{s}");
        let sym = hops.iter().filter(|m| m.symmetry == Symmetry::Symmetric).count();
        let anti = hops.iter().filter(|m| m.symmetry == Symmetry::Antisymmetric).count();
        assert_eq!((sym, anti), (2, 2), "{s}");
        for m in &hops {
            // Left and right wheels of an axle carry the same share of every hop mode.
            for (l, r) in [(Dof::HopFl, Dof::HopFr), (Dof::HopRl, Dof::HopRr)] {
                assert!((m.share(l) - m.share(r)).abs() < 1e-6, "{s}: {m:?}");
            }
            assert!(m.frequency_hz > 9.0 && m.frequency_hz < 14.0 && m.damping_ratio > 0.0, "{s}: {m:?}");
        }
    }
}
