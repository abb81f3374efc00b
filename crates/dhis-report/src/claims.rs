//! The paper's qualitative claims (Sections 4.1, 4.2 and 5) as checks against a results
//! folder. Each check states its criterion in numbers, so "holds" means the same thing every
//! time: a curve *falls* when it ends lower than it starts and no step between neighbouring
//! points rises by more than [`STEP_TOLERANCE`] of its spread.

use dhis_study::schema::metric;

use crate::ReportError;
use crate::labels::{MODES, table3};
use std::cell::Cell;

use crate::results::{Curve, Results, SERIES_FOLDER};

/// A step against the trend smaller than this fraction of the curve's spread is flat, not a
/// reversal: neighbouring points of a sweep differ by integration and peak-refinement noise.
pub const STEP_TOLERANCE: f64 = 0.005;

/// "Slightly" (Fig 11a): a relative change over the whole sweep below this.
pub const SLIGHT: f64 = 0.05;

/// "Negligible" (Fig 11c): a relative spread below this.
pub const NEGLIGIBLE: f64 = 0.02;

/// "Flattens" (Fig 7a): the mean slope over 8–13 cm² below this fraction of that over 1–8 cm².
pub const FLATTENS: f64 = 0.5;

/// The two ΔA_f windows of "φ_a flattens as ΔA_f rises" (Fig 7a): the mean slope over
/// [start, knee] against [knee, end], cm². The knee at 8 cm² splits Table 3's 1–13 cm² range
/// where the paper's curve visibly bends.
pub const DELTA_A_F_WINDOWS_CM2: [f64; 3] = [1.0, 8.0, 13.0];

/// One claim of the paper and what dhis measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Claim {
    /// Stable identifier, `C1`, …
    pub id: String,
    /// The paper's figure (and section) the claim comes from.
    pub figure: &'static str,
    /// The claim, in the paper's sense.
    pub statement: &'static str,
    /// What dhis measured, with the numbers the verdict rests on.
    pub measured: String,
    /// Whether the measurement supports the claim.
    pub holds: bool,
}

/// Four significant digits, the precision the verdicts are read at.
fn num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

fn spread(c: &Curve) -> f64 {
    let (lo, hi) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    hi - lo
}

/// Ends lower than it starts, with no step up beyond the tolerance.
fn falls(c: &Curve) -> bool {
    let tol = STEP_TOLERANCE * spread(c);
    c.last().unwrap().1 < c[0].1 && c.windows(2).all(|w| w[1].1 - w[0].1 <= tol)
}

/// Ends higher than it starts, with no step down beyond the tolerance.
fn rises(c: &Curve) -> bool {
    let tol = STEP_TOLERANCE * spread(c);
    c.last().unwrap().1 > c[0].1 && c.windows(2).all(|w| w[0].1 - w[1].1 <= tol)
}

/// "first → last unit (monotone | not monotone)".
fn course(c: &Curve, unit: &str, monotone: bool) -> String {
    let m = if monotone { "monotone" } else { "not monotone" };
    format!("{} → {} {unit} ({m})", num(c[0].1), num(c.last().unwrap().1))
}

/// Linear interpolation inside the sweep.
fn at(c: &Curve, x: f64) -> f64 {
    let i = c.partition_point(|p| p.0 < x).clamp(1, c.len() - 1);
    let ((x0, y0), (x1, y1)) = (c[i - 1], c[i]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

const HYDRAULIC: [&str; 2] = ["S-II", "S-III"];

/// The dotted name of a Table 3 parameter from its symbol.
fn param_named(symbol: &str) -> &'static str {
    table3().iter().find(|p| p.symbol == symbol).map(|p| p.name).unwrap_or_else(|| panic!("no parameter {symbol}"))
}

struct Checker<'a> {
    r: &'a Results,
    out: Vec<Claim>,
    /// Read Figures 11–12 from the series DHIS valve layout's folder instead of fig11, fig12.
    series: bool,
    /// Whether the claim being built read an S-III curve that the valve layout changes.
    touched: Cell<bool>,
    /// Per claim of `out`: whether it read such a curve.
    layout_dependent: Vec<bool>,
}

impl<'a> Checker<'a> {
    fn new(r: &'a Results, series: bool) -> Self {
        Self { r, out: Vec::new(), series, touched: Cell::new(false), layout_dependent: Vec::new() }
    }

    fn push(&mut self, figure: &'static str, statement: &'static str, measured: String, holds: bool) {
        let id = format!("C{}", self.out.len() + 1);
        self.out.push(Claim { id, figure, statement, measured, holds });
        self.layout_dependent.push(self.touched.replace(false));
    }

    /// [`Results::curve`], with Figures 11–12 read from the series layout's folder when asked.
    /// Only S-III depends on the DHIS valves, so only its curves mark a claim layout-dependent.
    fn curve(
        &self,
        study: &str,
        axis: &str,
        suspension: &str,
        mode: Option<&str>,
        metric: &str,
    ) -> Result<Curve, ReportError> {
        let ride_sweep = matches!(study, "fig11" | "fig12");
        if ride_sweep && suspension == "S-III" {
            self.touched.set(true);
        }
        let study = if self.series && ride_sweep { SERIES_FOLDER } else { study };
        self.r.curve(study, axis, suspension, mode, metric)
    }

    /// A monotone trend of `metric` over one sweep for both hydraulic suspensions.
    fn trend(
        &mut self,
        figure: &'static str,
        statement: &'static str,
        (study, axis, mode, metric, unit): (&str, &str, Option<&str>, &str, &str),
        want_rise: bool,
        only: &[&str],
    ) -> Result<(), ReportError> {
        let mut parts = Vec::new();
        let mut holds = true;
        for s in only {
            let c = self.curve(study, axis, s, mode, metric)?;
            let ok = if want_rise { rises(&c) } else { falls(&c) };
            holds &= ok;
            parts.push(format!("{s} {}", course(&c, unit, ok)));
        }
        self.push(figure, statement, parts.join("; "), holds);
        Ok(())
    }

    /// σ_aw over one ride sweep has its minimum strictly inside the swept range.
    fn interior_minimum(
        &mut self,
        figure: &'static str,
        statement: &'static str,
        (study, axis, mode): (&str, &str, &str),
        only: &[&str],
    ) -> Result<(), ReportError> {
        let label = table3().into_iter().find(|p| p.name == axis).expect("a Table 3 parameter");
        let mut parts = Vec::new();
        let mut holds = true;
        for s in only {
            let c = self.curve(study, axis, s, Some(mode), metric::SIGMA_AW)?;
            let i = (0..c.len()).min_by(|&a, &b| c[a].1.total_cmp(&c[b].1)).expect("a non-empty curve");
            let interior = i > 0 && i + 1 < c.len();
            holds &= interior;
            parts.push(format!(
                "{s}: minimum {} m/s² at {} = {} {} ({})",
                num(c[i].1),
                label.symbol,
                num(c[i].0 * label.scale),
                label.unit,
                if interior { "interior" } else { "at an end of the sweep" }
            ));
        }
        self.push(figure, statement, parts.join("; "), holds);
        Ok(())
    }

    /// Which Table 3 parameter has the largest (or smallest) g, per suspension (and mode).
    fn extreme_g(
        &self,
        study: &str,
        suspension: &str,
        mode: Option<&str>,
        metric: &str,
        largest: bool,
    ) -> Result<(&'static str, f64, Vec<f64>), ReportError> {
        let gs: Vec<f64> =
            table3().iter().map(|p| self.r.g(study, suspension, mode, metric, p.name)).collect::<Result<_, _>>()?;
        let pick = (0..gs.len())
            .reduce(|a, b| if (largest && gs[b] > gs[a]) || (!largest && gs[b] < gs[a]) { b } else { a })
            .expect("four parameters");
        Ok((table3()[pick].symbol, gs[pick], gs))
    }

    /// "`want` has the largest/smallest g(metric) of the four" for each listed (metric, mode)
    /// and hydraulic suspension.
    fn ranks(
        &mut self,
        figure: &'static str,
        statement: &'static str,
        study: &str,
        cases: &[(&str, Option<&str>, &str)],
        want: &str,
        largest: bool,
    ) -> Result<(), ReportError> {
        let mut parts = Vec::new();
        let mut holds = true;
        for &(metric, mode, symbol) in cases {
            for s in HYDRAULIC {
                let (who, g, _) = self.extreme_g(study, s, mode, metric, largest)?;
                holds &= who == want;
                let g_want = self.r.g(study, s, mode, metric, param_named(want))?;
                let word = if largest { "largest" } else { "smallest" };
                if who == want {
                    parts.push(format!("{symbol} {s}: {who} {word} (g = {})", num(g)));
                } else {
                    parts.push(format!("{symbol} {s}: {who} {word} (g = {}; {want} g = {})", num(g), num(g_want)));
                }
            }
        }
        self.push(figure, statement, parts.join("; "), holds);
        Ok(())
    }
}

/// Evaluates every claim against the results.
pub fn check_claims(r: &Results) -> Result<Vec<Claim>, ReportError> {
    Ok(evaluate(Checker::new(r, false))?.out)
}

/// A claim whose evidence depends on the DHIS valve layout (docs/model.md §12), measured under
/// both layouts: the default parallel one (as in [`check_claims`]) and the series one.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LayoutClaim {
    /// The claim under the parallel layout, exactly as [`check_claims`] reports it.
    pub parallel: Claim,
    /// What dhis measured with the valves in series.
    pub series_measured: String,
    /// Whether the claim holds with the valves in series.
    pub series_holds: bool,
}

/// The claims that read an S-III curve of Figures 11–12, under both DHIS valve layouts; empty
/// when the folder holds no series-layout sweeps (`dhis reproduce` writes them).
pub fn check_layout_claims(r: &Results) -> Result<Vec<LayoutClaim>, ReportError> {
    if !r.has_series_layout() {
        return Ok(Vec::new());
    }
    let parallel = evaluate(Checker::new(r, false))?;
    let series = evaluate(Checker::new(r, true))?;
    Ok(parallel
        .out
        .into_iter()
        .zip(series.out)
        .zip(parallel.layout_dependent)
        .filter(|(_, dependent)| *dependent)
        .map(|((p, s), _)| LayoutClaim { parallel: p, series_measured: s.measured, series_holds: s.holds })
        .collect())
}

/// The layout-dependent claims as a Markdown table, parallel and series side by side.
pub fn layout_claims_markdown(claims: &[LayoutClaim]) -> String {
    let verdict = |h: bool| if h { "holds" } else { "**does not hold**" };
    let mut s = String::from(
        "| # | claim (the paper's) | from | parallel valves (dhis default) | verdict | series valves (eq. 16 literally) | verdict |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for c in claims {
        let p = &c.parallel;
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            p.id,
            escape(p.statement),
            p.figure,
            escape(&p.measured),
            verdict(p.holds),
            escape(&c.series_measured),
            verdict(c.series_holds)
        );
    }
    let held = |f: fn(&LayoutClaim) -> bool| claims.iter().filter(|c| f(c)).count();
    s += &format!(
        "\nOf these {} claims, {} hold with parallel valves and {} with series valves.\n",
        claims.len(),
        held(|c| c.parallel.holds),
        held(|c| c.series_holds)
    );
    s
}

fn evaluate(mut k: Checker<'_>) -> Result<Checker<'_>, ReportError> {
    let r = k.r;
    let [p0, daf, laf, rg] = table3().map(|p| p.name);

    // Section 4.1, Figure 5: the three suspensions at the defaults.
    // S-I, S-II, S-III at the defaults.
    let defaults = |metric| -> Result<Vec<f64>, ReportError> {
        ["S-I", "S-II", "S-III"].iter().map(|s| r.baseline("fig05", s, metric)).collect()
    };
    let phi = defaults(metric::ROLL_AMPLITUDE)?;
    k.push(
        "Fig 5a, §4.1",
        "At the defaults the roll amplitude orders S-I > S-III > S-II (DHIS stiffens roll less than HIS)",
        format!("φ_a: S-I {} deg, S-III {} deg, S-II {} deg", num(phi[0]), num(phi[2]), num(phi[1])),
        phi[0] > phi[2] && phi[2] > phi[1],
    );
    let f = defaults(metric::FTZ1_AMPLITUDE)?;
    k.push(
        "Fig 5b, §4.1",
        "Both hydraulic systems reduce the left-front tyre-force amplitude F_tz1a below S-I",
        format!("F_tz1a: S-I {} N, S-II {} N, S-III {} N", num(f[0]), num(f[1]), num(f[2])),
        f[1] < f[0] && f[2] < f[0],
    );

    // Section 4.1.1–4.1.4, Figures 6–9.
    k.trend(
        "Fig 6a, §4.1.1",
        "φ_a falls as p0 rises",
        ("fig06", p0, None, metric::ROLL_AMPLITUDE, "deg"),
        false,
        &HYDRAULIC,
    )?;
    let mut parts = Vec::new();
    let mut holds = true;
    for (metric, symbol, unit) in [(metric::ROLL_AMPLITUDE, "φ_a", "deg"), (metric::FTZ1_AMPLITUDE, "F_tz1a", "N")] {
        let (c2, c3) = (k.curve("fig06", p0, "S-II", None, metric)?, k.curve("fig06", p0, "S-III", None, metric)?);
        let above = c2.iter().zip(&c3).filter(|(a, b)| b.1 > a.1).count();
        holds &= above == c2.len();
        let least = c2.iter().zip(&c3).map(|(a, b)| b.1 - a.1).fold(f64::INFINITY, f64::min);
        parts.push(format!(
            "{symbol}: S-III above S-II at {above} of {} p0 points (least margin {} {unit})",
            c2.len(),
            num(least)
        ));
    }
    k.push("Fig 6, §4.1.1", "DHIS gives larger φ_a and F_tz1a than HIS at every p0", parts.join("; "), holds);
    k.trend(
        "Fig 7a, §4.1.2",
        "φ_a falls as ΔA_f rises",
        ("fig07", daf, None, metric::ROLL_AMPLITUDE, "deg"),
        false,
        &HYDRAULIC,
    )?;
    let mut parts = Vec::new();
    let mut holds = true;
    for s in HYDRAULIC {
        let c = k.curve("fig07", daf, s, None, metric::ROLL_AMPLITUDE)?;
        let [start, knee, end] = DELTA_A_F_WINDOWS_CM2;
        let early = (at(&c, knee) - at(&c, start)).abs() / (knee - start);
        let late = (at(&c, end) - at(&c, knee)).abs() / (end - knee);
        holds &= late < FLATTENS * early;
        parts.push(format!(
            "{s}: mean |slope| {} deg/cm² over 8–13 vs {} over 1–8 (ratio {})",
            num(late),
            num(early),
            num(late / early)
        ));
    }
    k.push(
        "Fig 7a, §4.1.2",
        "The fall of φ_a with ΔA_f flattens between 8 and 13 cm² (mean slope there under half of that over 1–8 cm²)",
        parts.join("; "),
        holds,
    );
    k.trend(
        "Fig 7b, §4.1.2",
        "F_tz1a rises with ΔA_f",
        ("fig07", daf, None, metric::FTZ1_AMPLITUDE, "N"),
        true,
        &HYDRAULIC,
    )?;
    k.trend(
        "Fig 8a, §4.1.3",
        "φ_a falls as λ_Af rises",
        ("fig08", laf, None, metric::ROLL_AMPLITUDE, "deg"),
        false,
        &HYDRAULIC,
    )?;
    k.trend(
        "Fig 8b, §4.1.3",
        "F_tz1a rises with λ_Af",
        ("fig08", laf, None, metric::FTZ1_AMPLITUDE, "N"),
        true,
        &HYDRAULIC,
    )?;
    k.ranks(
        "Figs 9–10, §4.1.4",
        "R_g1/R_g2 barely affects handling: it has the smallest g(x) of the four parameters for φ_a and F_tz1a",
        "fig10",
        &[(metric::ROLL_AMPLITUDE, None, "φ_a"), (metric::FTZ1_AMPLITUDE, None, "F_tz1a")],
        "R_g1/R_g2",
        false,
    )?;
    k.ranks(
        "Fig 10, §4.1; §5 (3)",
        "ΔA_f has the largest g(x) of the four parameters for handling (φ_a and F_tz1a)",
        "fig10",
        &[(metric::ROLL_AMPLITUDE, None, "φ_a"), (metric::FTZ1_AMPLITUDE, None, "F_tz1a")],
        "ΔA_f",
        true,
    )?;

    // Section 4.2, Figures 11–13 (road class C, 50 km/h).
    let ride = |study, axis, mode| (study, axis, Some(mode), metric::SIGMA_AW, "m/s²");
    let mut parts = Vec::new();
    let mut holds = true;
    let mut rel = [0.0; 2];
    for (j, s) in HYDRAULIC.into_iter().enumerate() {
        let c = k.curve("fig11", p0, s, Some("bounce"), metric::SIGMA_AW)?;
        rel[j] = (c.last().unwrap().1 - c[0].1) / c[0].1;
        let ok = rises(&c) && rel[j] < SLIGHT;
        holds &= ok;
        parts.push(format!("{s} {} (+{} %)", course(&c, "m/s²", rises(&c)), num(100.0 * rel[j])));
    }
    k.push(
        "Fig 11a, §4.2.1",
        "Pure bounce: σ_aw rises slightly with p0 (monotone, by less than 5 % over 0–4 MPa)",
        parts.join("; "),
        holds,
    );
    let mut parts = Vec::new();
    let mut holds = true;
    for (j, s) in HYDRAULIC.into_iter().enumerate() {
        let c = k.curve("fig11", daf, s, Some("bounce"), metric::SIGMA_AW)?;
        let d = (c.last().unwrap().1 - c[0].1) / c[0].1;
        let ok = rises(&c) && d > rel[j];
        holds &= ok;
        parts.push(format!(
            "{s} {} (+{} % vs +{} % over p0)",
            course(&c, "m/s²", rises(&c)),
            num(100.0 * d),
            num(100.0 * rel[j])
        ));
    }
    k.push(
        "Fig 11d, §4.2.2",
        "Pure bounce: σ_aw rises clearly with ΔA_f (monotone, by more than over the p0 sweep)",
        parts.join("; "),
        holds,
    );
    k.trend(
        "Fig 11b, §4.2.1",
        "Pure roll: σ_aw rises with p0 for S-II and S-III",
        ride("fig11", p0, "roll"),
        true,
        &HYDRAULIC,
    )?;
    let (c2, c3) = (
        k.curve("fig11", p0, "S-II", Some("roll"), metric::SIGMA_AW)?,
        k.curve("fig11", p0, "S-III", Some("roll"), metric::SIGMA_AW)?,
    );
    let below = c2.iter().zip(&c3).filter(|(a, b)| b.1 < a.1).count();
    let worst = c2
        .iter()
        .zip(&c3)
        .map(|(a, b)| (b.1 - a.1, a.0))
        .fold((f64::NEG_INFINITY, 0.0), |m, v| if v.0 > m.0 { v } else { m });
    k.push(
        "Fig 11b, §4.2.1",
        "Pure roll: S-III (DHIS) stays below S-II (HIS) over the p0 sweep",
        format!(
            "S-III below S-II at {below} of {} p0 points; closest approach S-III − S-II = {} m/s² at p0 = {} MPa",
            c2.len(),
            num(worst.0),
            num(worst.1)
        ),
        below == c2.len(),
    );
    let mut parts = Vec::new();
    let mut holds = true;
    for s in HYDRAULIC {
        let c = k.curve("fig11", p0, s, Some("pitch"), metric::SIGMA_AW)?;
        let rel = spread(&c) / c[0].1;
        holds &= rel < NEGLIGIBLE;
        parts.push(format!("{s}: spread {} % of σ_aw at p0 = 0", num(100.0 * rel)));
    }
    k.push(
        "Fig 11c, §4.2.1",
        "Pure pitch: p0 has a negligible effect on σ_aw (spread under 2 %)",
        parts.join("; "),
        holds,
    );
    k.interior_minimum(
        "Fig 11f, §4.2.2",
        "Pure pitch: σ_aw against ΔA_f has an interior minimum",
        ("fig11", daf, "pitch"),
        &HYDRAULIC,
    )?;
    k.trend(
        "Fig 12e, §4.2.4",
        "Pure roll: σ_aw of S-II falls as R_g1/R_g2 rises",
        ride("fig12", rg, "roll"),
        false,
        &["S-II"],
    )?;
    k.interior_minimum(
        "Fig 12e, §4.2.4",
        "Pure roll: σ_aw of S-III has an optimal (interior minimum) R_g1/R_g2",
        ("fig12", rg, "roll"),
        &["S-III"],
    )?;
    k.ranks(
        "Fig 13b, §4.2; §5 (3)",
        "Pure roll: ΔA_f has the largest g(σ_aw) of the four parameters",
        "fig13",
        &[(metric::SIGMA_AW, Some("roll"), "σ_aw")],
        "ΔA_f",
        true,
    )?;
    let mut narrower = 0;
    let mut total = 0;
    let mut exceptions = Vec::new();
    for mode in MODES {
        for p in table3() {
            let (g2, g3) = (
                r.g("fig13", "S-II", Some(mode), metric::SIGMA_AW, p.name)?,
                r.g("fig13", "S-III", Some(mode), metric::SIGMA_AW, p.name)?,
            );
            total += 1;
            if g3 < g2 {
                narrower += 1;
            } else {
                exceptions.push(format!("{mode}/{}: S-III {} vs S-II {}", p.symbol, num(g3), num(g2)));
            }
        }
    }
    let mut measured = format!("S-III narrower in {narrower} of {total} (mode, parameter) pairs");
    if !exceptions.is_empty() {
        measured += &format!("; not in {}", exceptions.join(", "));
    }
    k.push(
        "Fig 13, §4.2",
        "The g(x) spread of σ_aw is narrower for S-III (DHIS) than for S-II (HIS), in every mode and for every parameter",
        measured,
        narrower == total,
    );
    Ok(k)
}

fn escape(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The claims as a Markdown table: claim, figure, what dhis measured, verdict.
pub fn claims_markdown(claims: &[Claim]) -> String {
    let mut s = String::from("| # | claim (the paper's) | from | measured (dhis) | verdict |\n|---|---|---|---|---|\n");
    for c in claims {
        let verdict = if c.holds { "holds" } else { "**does not hold**" };
        s += &format!("| {} | {} | {} | {} | {verdict} |\n", c.id, escape(c.statement), c.figure, escape(&c.measured));
    }
    let held = claims.iter().filter(|c| c.holds).count();
    s += &format!("\n{held} of {} claims hold.\n", claims.len());
    s
}

/// Reads a table written by [`claims_markdown`] back into (id, holds) pairs, in order; lines
/// that are not claim rows are ignored.
pub fn parse_claims_markdown(text: &str) -> Vec<(String, bool)> {
    text.lines()
        .filter_map(|line| {
            let cells = split_row(line)?;
            let id = cells.first()?.trim();
            if !(id.starts_with('C') && id[1..].chars().all(|c| c.is_ascii_digit()) && id.len() > 1) || cells.len() != 5
            {
                return None;
            }
            let verdict = cells[4].trim().trim_matches('*');
            Some((id.to_string(), verdict == "holds"))
        })
        .collect()
}

/// The cells of a Markdown table row, honouring `\|` escapes.
fn split_row(line: &str) -> Option<Vec<String>> {
    let inner = line.trim().strip_prefix('|')?.strip_suffix('|')?;
    let mut cells = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                cells.last_mut().expect("one cell").push('|');
                chars.next();
            }
            '|' => cells.push(String::new()),
            _ => cells.last_mut().expect("one cell").push(c),
        }
    }
    Some(cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trends_tolerate_noise_below_the_step_tolerance_only() {
        let falling: Curve = (0..10).map(|i| (i as f64, 10.0 - i as f64)).collect();
        assert!(falls(&falling) && !rises(&falling));
        let mut noisy = falling.clone();
        noisy[5].1 += 1.0 + 0.004 * 9.0; // a step up of 0.4 % of the spread after the fall of 1
        assert!(falls(&noisy));
        noisy[5].1 += 0.02 * 9.0;
        assert!(!falls(&noisy));
    }

    #[test]
    fn interpolation_is_exact_on_a_line() {
        let c: Curve = (0..5).map(|i| (i as f64 * 3.0, 2.0 * i as f64 * 3.0 + 1.0)).collect();
        assert!((at(&c, 8.0) - 17.0).abs() < 1e-12);
        assert!((at(&c, 0.0) - 1.0).abs() < 1e-12);
        assert!((at(&c, 12.0) - 25.0).abs() < 1e-12);
    }

    #[test]
    fn four_significant_digits() {
        assert_eq!(num(1.494_93), "1.495");
        assert_eq!(num(648.83), "648.8");
        assert_eq!(num(0.004_123_4), "0.004123");
        assert_eq!(num(12_345.6), "12346");
    }

    #[test]
    fn the_markdown_table_reads_back_including_escaped_pipes() {
        let claims = vec![
            Claim {
                id: "C1".into(),
                figure: "Fig 5a",
                statement: "a |claim|",
                measured: "g = |x|".into(),
                holds: true,
            },
            Claim { id: "C2".into(), figure: "Fig 10", statement: "b", measured: "2".into(), holds: false },
        ];
        let md = claims_markdown(&claims);
        assert_eq!(parse_claims_markdown(&md), vec![("C1".to_string(), true), ("C2".to_string(), false)]);
        assert!(md.contains("1 of 2 claims hold."));
        assert_eq!(split_row("| C1 | a \\|claim\\| | x | y | holds |").unwrap()[1], " a |claim| ");
    }
}

/// The verdicts a project expects (`check-claims --expect FILE`): every claim is expected to
/// hold unless the file lists it with `holds = false` and the reason.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expectations {
    /// The claims whose expected verdict is recorded.
    #[serde(default)]
    pub claim: Vec<Expected>,
}

/// One recorded verdict.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expected {
    /// Claim id, `C11`.
    pub id: String,
    /// Whether the claim is expected to hold.
    pub holds: bool,
    /// Why (required when it is expected not to hold).
    #[serde(default)]
    pub reason: String,
}

/// Why an expectations file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ExpectError {
    /// Not valid TOML of the expected shape.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong, with line and column.
        message: String,
    },
    /// A claim id the check does not know.
    #[error("{path}: claim `{id}` is not one of C1–C{n}")]
    Unknown {
        /// The file.
        path: String,
        /// The id.
        id: String,
        /// Claims there are.
        n: usize,
    },
    /// A claim expected not to hold without a reason.
    #[error("{path}: claim `{id}` is expected not to hold but gives no `reason`")]
    NoReason {
        /// The file.
        path: String,
        /// The id.
        id: String,
    },
    /// A claim listed twice.
    #[error("{path}: claim `{id}` is listed twice")]
    Twice {
        /// The file.
        path: String,
        /// The id.
        id: String,
    },
}

impl Expectations {
    /// Parses an expectations file and checks it against the claims that exist.
    pub fn parse(path: &str, text: &str, claims: &[Claim]) -> Result<Self, ExpectError> {
        let e: Expectations = toml::from_str(text).map_err(|err| ExpectError::Parse {
            path: path.to_string(),
            message: err.message().trim().replace('\n', " "),
        })?;
        let mut seen: Vec<&str> = Vec::new();
        for x in &e.claim {
            if !claims.iter().any(|c| c.id == x.id) {
                return Err(ExpectError::Unknown { path: path.into(), id: x.id.clone(), n: claims.len() });
            }
            if seen.contains(&x.id.as_str()) {
                return Err(ExpectError::Twice { path: path.into(), id: x.id.clone() });
            }
            if !x.holds && x.reason.trim().is_empty() {
                return Err(ExpectError::NoReason { path: path.into(), id: x.id.clone() });
            }
            seen.push(&x.id);
        }
        Ok(e)
    }

    /// The expected verdict of a claim and its reason.
    pub fn of(&self, id: &str) -> (bool, &str) {
        self.claim.iter().find(|x| x.id == id).map_or((true, ""), |x| (x.holds, x.reason.as_str()))
    }
}

/// A claim with its expected verdict.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Verdict {
    /// The claim as measured.
    #[serde(flatten)]
    pub claim: Claim,
    /// The verdict expected (true when no expectations are given).
    pub expected: bool,
    /// Why it is expected not to hold.
    pub reason: String,
    /// Whether the measured verdict is the expected one.
    pub as_expected: bool,
}

/// The claims against their expected verdicts.
pub fn verdicts(claims: &[Claim], expect: Option<&Expectations>) -> Vec<Verdict> {
    claims
        .iter()
        .map(|c| {
            let (expected, reason) = expect.map_or((true, ""), |e| e.of(&c.id));
            Verdict { claim: c.clone(), expected, reason: reason.to_string(), as_expected: c.holds == expected }
        })
        .collect()
}

/// The verdicts as JSON: claims, expected verdicts, and the counts.
pub fn verdicts_json(v: &[Verdict]) -> serde_json::Value {
    serde_json::json!({
        "claims": v,
        "hold": v.iter().filter(|x| x.claim.holds).count(),
        "total": v.len(),
        "unexpected": v.iter().filter(|x| !x.as_expected).map(|x| x.claim.id.clone()).collect::<Vec<_>>(),
    })
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The verdicts as JUnit XML: a test case per claim, failing when its verdict is not the
/// expected one.
pub fn verdicts_junit(v: &[Verdict]) -> String {
    let failures = v.iter().filter(|x| !x.as_expected).count();
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"dhis check-claims\" tests=\"{}\" failures=\"{failures}\">\n  <testsuite name=\"paper claims\" tests=\"{}\" failures=\"{failures}\">\n",
        v.len(),
        v.len()
    );
    for x in v {
        let name = format!("{} {} ({})", x.claim.id, x.claim.statement, x.claim.figure);
        if x.as_expected {
            s += &format!("    <testcase classname=\"dhis.claims\" name=\"{}\"/>\n", xml(&name));
        } else {
            let msg = format!(
                "expected it {} but it {}: {}",
                if x.expected { "to hold" } else { "not to hold" },
                if x.claim.holds { "holds" } else { "does not hold" },
                x.claim.measured
            );
            s += &format!(
                "    <testcase classname=\"dhis.claims\" name=\"{}\"><failure message=\"{}\">{}</failure></testcase>\n",
                xml(&name),
                xml(&msg),
                xml(&msg)
            );
        }
    }
    s += "  </testsuite>\n</testsuites>\n";
    s
}

/// The verdicts as Markdown: the claims table with the expected verdict when expectations are
/// given, and a line naming any claim whose verdict changed.
pub fn verdicts_markdown(v: &[Verdict], with_expectations: bool) -> String {
    let claims: Vec<Claim> = v.iter().map(|x| x.claim.clone()).collect();
    if !with_expectations {
        return claims_markdown(&claims);
    }
    let mut s = String::from(
        "| # | claim (the paper's) | from | measured (dhis) | verdict | expected |\n|---|---|---|---|---|---|\n",
    );
    for x in v {
        let verdict = if x.claim.holds { "holds" } else { "**does not hold**" };
        let expected = match (x.as_expected, x.expected) {
            (true, true) => "holds".to_string(),
            (true, false) => format!("does not hold: {}", escape(&x.reason)),
            (false, e) => format!("**changed** (expected it {})", if e { "to hold" } else { "not to hold" }),
        };
        s += &format!(
            "| {} | {} | {} | {} | {verdict} | {expected} |\n",
            x.claim.id,
            escape(x.claim.statement),
            x.claim.figure,
            escape(&x.claim.measured)
        );
    }
    let held = v.iter().filter(|x| x.claim.holds).count();
    let changed: Vec<&str> = v.iter().filter(|x| !x.as_expected).map(|x| x.claim.id.as_str()).collect();
    s += &format!("\n{held} of {} claims hold; ", v.len());
    s += &if changed.is_empty() {
        "every verdict is the expected one.\n".to_string()
    } else {
        format!("verdicts changed: {}.\n", changed.join(", "))
    };
    s
}
