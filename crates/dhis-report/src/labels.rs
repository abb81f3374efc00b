//! How quantities are named on axes and in tables: symbol and unit, and the scale a parameter is
//! shown in so tick labels stay short.

/// Display of one Table 3 parameter.
#[derive(Clone, Copy, Debug)]
pub struct ParamLabel {
    /// Dotted name, also the runs.parquet column (`hydraulics.p0_mpa`).
    pub name: &'static str,
    /// Symbol as the paper writes it.
    pub symbol: &'static str,
    /// Unit as shown, including the display scale.
    pub unit: &'static str,
    /// Displayed value = stored value × scale.
    pub scale: f64,
}

impl ParamLabel {
    /// Axis title: symbol and unit.
    pub fn axis(&self) -> String {
        format!("{} ({})", self.symbol, self.unit)
    }
}

/// The four Table 3 parameters, in the paper's order.
pub const TABLE3_LABELS: [ParamLabel; 4] = [
    ParamLabel { name: "hydraulics.p0_mpa", symbol: "p_0", unit: "MPa", scale: 1.0 },
    ParamLabel { name: "hydraulics.delta_a_f_cm2", symbol: "ΔA_f", unit: "cm²", scale: 1.0 },
    ParamLabel { name: "hydraulics.lambda_a_f", symbol: "λ_Af", unit: "–", scale: 1.0 },
    ParamLabel { name: "hydraulics.r_g12_pa_s_per_m3", symbol: "R_g1/R_g2", unit: "10⁸ Pa·s/m³", scale: 1e-8 },
];

/// The label of a Table 3 parameter; panics on any other name, which would be a bug in the
/// figure list rather than bad input.
pub fn param(name: &str) -> ParamLabel {
    *TABLE3_LABELS.iter().find(|p| p.name == name).unwrap_or_else(|| panic!("no label for parameter {name}"))
}

/// Axis title of a metric column.
pub fn metric(column: &str) -> &'static str {
    match column {
        "roll_amplitude_deg" => "roll amplitude φ_a (deg)",
        "ftz1_amplitude_n" => "tyre-force amplitude F_tz1a (N)",
        "sigma_aw_m_s2" => "weighted rms acceleration σ_aw (m/s²)",
        "roll_deg" => "roll angle φ (deg)",
        "ftz1_n" => "left-front tyre force F_tz1 (N)",
        "t_s" => "time (s)",
        _ => panic!("no label for metric {column}"),
    }
}

/// Short symbol of a metric, for tables and claims.
pub fn metric_symbol(column: &str) -> &'static str {
    match column {
        "roll_amplitude_deg" => "φ_a",
        "ftz1_amplitude_n" => "F_tz1a",
        "sigma_aw_m_s2" => "σ_aw",
        _ => panic!("no symbol for metric {column}"),
    }
}

/// Unit of a metric as shown in tables.
pub fn metric_unit(column: &str) -> &'static str {
    match column {
        "roll_amplitude_deg" => "deg",
        "ftz1_amplitude_n" => "N",
        "sigma_aw_m_s2" => "m/s²",
        _ => panic!("no unit for metric {column}"),
    }
}

/// The suspensions the paper compares, in its order, with their long names.
pub const SUSPENSIONS: [(&str, &str); 3] = [("S-I", "springs and dampers"), ("S-II", "HIS"), ("S-III", "DHIS")];

/// The paper's three ride modes.
pub const MODES: [&str; 3] = ["bounce", "roll", "pitch"];
