//! How quantities are named on axes and in tables. Symbols and units come from the parameter
//! registry and the result schema; this module only chooses how they are shown (display units,
//! the scale a parameter is shown in so tick labels stay short).

use dhis_model::{TABLE3, registry};
use dhis_study::schema::{self, metric, signal};

/// Display of one Table 3 parameter.
#[derive(Clone, Copy, Debug)]
pub struct ParamLabel {
    /// Dotted name, also the runs.parquet column (`hydraulics.p0_mpa`).
    pub name: &'static str,
    /// Symbol as the paper writes it (`_` starts a subscript).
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

/// A schema unit as a person reads it.
pub fn display_unit(unit: &'static str) -> &'static str {
    match unit {
        "cm^2" => "cm²",
        "m/s^2" => "m/s²",
        "rad/s^2" => "rad/s²",
        "Pa s/m^3" => "Pa·s/m³",
        "kg m^2" => "kg·m²",
        "N s/m" => "N·s/m",
        "m^3" => "m³",
        "1" => "–",
        other => other,
    }
}

/// The four Table 3 parameters, in the paper's order.
pub fn table3() -> [ParamLabel; 4] {
    TABLE3.map(|t| {
        let (symbol, unit) = registry::find(t.name).map_or((t.name, ""), |p| (p.symbol(), p.unit()));
        // Valve coefficients span 0–4.6e8: shown in units of 10⁸ so ticks read 0, 1, 2, …
        let (unit, scale) = if unit == "Pa s/m^3" { ("10⁸ Pa·s/m³", 1e-8) } else { (display_unit(unit), 1.0) };
        ParamLabel { name: t.name, symbol, unit, scale }
    })
}

/// Axis title of a metric or time-series column.
pub fn metric_axis(column: &str) -> String {
    let word = match column {
        metric::ROLL_AMPLITUDE => "roll amplitude",
        metric::FTZ1_AMPLITUDE => "tyre-force amplitude",
        metric::SIGMA_AW => "weighted rms acceleration",
        signal::ROLL => return "roll angle φ (deg)".to_string(),
        signal::FTZ1 => return "left-front tyre force F_tz1 (N)".to_string(),
        signal::STEER => return "road-wheel steer angle δ (deg)".to_string(),
        schema::col::T => return "time (s)".to_string(),
        _ => "",
    };
    format!("{word} {} ({})", metric_symbol(column), metric_unit(column)).trim_start().to_string()
}

/// Short symbol of a metric, for tables and claims.
pub fn metric_symbol(column: &str) -> &'static str {
    schema::find_metric(column).map_or("?", |m| m.symbol)
}

/// Unit of a metric as shown in tables.
pub fn metric_unit(column: &str) -> &'static str {
    schema::find_metric(column).map_or("", |m| display_unit(m.unit))
}

/// The suspensions the paper compares, in its order, with their long names.
pub const SUSPENSIONS: [(&str, &str); 3] = [("S-I", "springs and dampers"), ("S-II", "HIS"), ("S-III", "DHIS")];

/// The paper's three ride modes.
pub const MODES: [&str; 3] = ["bounce", "roll", "pitch"];
