//! The counterparts of the paper's Figures 5–13: first described as data ([`Figure`]), then
//! drawn with plotters to SVG or PNG. Text is laid out and rasterised with the bundled DejaVu
//! Sans, so figures look the same on a machine without any system fonts.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use dhis_study::schema::{col, metric, signal};

use crate::ReportError;
use crate::labels::{self, MODES, table3};
use crate::results::{Curve, Results};

/// Image format of a figure file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics.
    Svg,
    /// Portable network graphics.
    Png,
}

impl Format {
    /// File extension.
    pub fn ext(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
        }
    }
}

/// One drawn line.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text (a suspension).
    pub label: String,
    /// Points in display units.
    pub points: Curve,
    /// Drawn dashed: a reference the others are compared with (S-I where it does not depend on
    /// the swept parameter).
    pub reference: bool,
}

/// One bar per group at each category.
#[derive(Clone, Debug)]
pub struct BarGroup {
    /// Legend text (a suspension).
    pub label: String,
    /// One value per category.
    pub values: Vec<f64>,
}

/// What a panel shows.
#[derive(Clone, Debug)]
pub enum Content {
    /// Curves against a continuous x.
    Lines(Vec<Series>),
    /// Grouped bars over named categories.
    Bars {
        /// Category names on the x axis.
        categories: Vec<String>,
        /// The bar groups (one colour each).
        groups: Vec<BarGroup>,
    },
}

/// One chart of a figure.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Caption above the chart, "(a) …".
    pub title: String,
    /// x-axis title with unit.
    pub x_label: String,
    /// y-axis title with unit.
    pub y_label: String,
    /// The data.
    pub content: Content,
}

/// A figure: panels on a grid, one file per format.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem and anchor, `fig05`.
    pub id: &'static str,
    /// Title drawn on the figure.
    pub title: String,
    /// (rows, columns) of panels.
    pub grid: (usize, usize),
    /// Panels, row by row.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// Pixel size: panels of 640 × 430 plus the title band, readable at 100 %.
    pub fn size(&self) -> (u32, u32) {
        let (rows, cols) = self.grid;
        (640 * cols as u32, 430 * rows as u32 + 50)
    }
}

const FONT: &str = "sans-serif";

fn colour(label: &str) -> RGBColor {
    match label {
        "S-I" => RGBColor(60, 60, 60),
        "S-II" => RGBColor(31, 119, 180),
        "S-III" => RGBColor(214, 39, 40),
        _ => RGBColor(44, 160, 44),
    }
}

fn legend_name(label: &str) -> String {
    labels::SUSPENSIONS.iter().find(|s| s.0 == label).map(|s| format!("{} {}", s.0, s.1)).unwrap_or(label.to_string())
}

/// Builds every paper figure from a results folder.
pub fn paper_figures(r: &Results) -> Result<Vec<Figure>, ReportError> {
    let mut out = vec![fig05(r)?];
    for (id, study, axis) in [
        ("fig06", "fig06", table3()[0]),
        ("fig07", "fig07", table3()[1]),
        ("fig08", "fig08", table3()[2]),
        ("fig09", "fig09", table3()[3]),
    ] {
        out.push(handling_sweep(r, id, study, axis)?);
    }
    out.push(fig10(r)?);
    out.push(ride_sweep(r, "fig11", [table3()[0], table3()[1]])?);
    out.push(ride_sweep(r, "fig12", [table3()[2], table3()[3]])?);
    out.push(fig13(r)?);
    Ok(out)
}

fn letter(i: usize) -> char {
    (b'a' + i as u8) as char
}

fn fig05(r: &Results) -> Result<Figure, ReportError> {
    let mut panels = Vec::new();
    for (i, (column, what)) in
        [(signal::ROLL, "roll angle of the sprung mass"), (signal::FTZ1, "left-front vertical tyre force")]
            .into_iter()
            .enumerate()
    {
        let series = labels::SUSPENSIONS
            .iter()
            .map(|(s, _)| Ok(Series { label: s.to_string(), points: r.timeseries(s, column)?, reference: false }))
            .collect::<Result<Vec<_>, ReportError>>()?;
        panels.push(Panel {
            title: format!("({}) {what}", letter(i)),
            x_label: labels::metric_axis(col::T).to_string(),
            y_label: labels::metric_axis(column).to_string(),
            content: Content::Lines(series),
        });
    }
    Ok(Figure { id: "fig05", title: "Figure 5: sine-wave steer at 50 km/h".into(), grid: (1, 2), panels })
}

/// S-II and S-III against the parameter, S-I dashed (it has no hydraulics, so it is flat).
fn sweep_series(
    r: &Results,
    study: &str,
    axis: labels::ParamLabel,
    mode: Option<&str>,
    metric: &str,
) -> Result<Vec<Series>, ReportError> {
    labels::SUSPENSIONS
        .iter()
        .map(|(s, _)| {
            let points =
                r.curve(study, axis.name, s, mode, metric)?.into_iter().map(|(x, y)| (x * axis.scale, y)).collect();
            Ok(Series { label: s.to_string(), points, reference: *s == "S-I" })
        })
        .collect()
}

fn handling_sweep(r: &Results, id: &'static str, study: &str, axis: labels::ParamLabel) -> Result<Figure, ReportError> {
    let mut panels = Vec::new();
    for (i, (metric, what)) in [
        (metric::ROLL_AMPLITUDE, "roll angle of the sprung mass"),
        (metric::FTZ1_AMPLITUDE, "left-front vertical tyre force"),
    ]
    .into_iter()
    .enumerate()
    {
        panels.push(Panel {
            title: format!("({}) {what}", letter(i)),
            x_label: axis.axis(),
            y_label: labels::metric_axis(metric).to_string(),
            content: Content::Lines(sweep_series(r, study, axis, None, metric)?),
        });
    }
    let n = &id[3..];
    Ok(Figure {
        id,
        title: format!("Figure {}: influence of {}", n.trim_start_matches('0'), axis.symbol),
        grid: (1, 2),
        panels,
    })
}

fn ride_sweep(r: &Results, id: &'static str, axes: [labels::ParamLabel; 2]) -> Result<Figure, ReportError> {
    let mut panels = Vec::new();
    for axis in axes {
        for mode in MODES {
            panels.push(Panel {
                title: format!("({}) pure {mode}", letter(panels.len())),
                x_label: axis.axis(),
                y_label: labels::metric_axis(metric::SIGMA_AW).to_string(),
                content: Content::Lines(sweep_series(r, id, axis, Some(mode), metric::SIGMA_AW)?),
            });
        }
    }
    let title = format!(
        "Figure {}: σ_aw against {} and {}, ISO 8608 class C at 50 km/h",
        &id[3..],
        axes[0].symbol,
        axes[1].symbol
    );
    Ok(Figure { id, title, grid: (2, 3), panels })
}

/// g(x) per parameter, one bar per hydraulic suspension (S-I does not depend on any of the
/// four parameters; its g is 0).
fn g_bars(r: &Results, study: &str, mode: Option<&str>, metric: &str) -> Result<Content, ReportError> {
    let groups = ["S-II", "S-III"]
        .into_iter()
        .map(|s| {
            let values = table3().iter().map(|p| r.g(study, s, mode, metric, p.name)).collect::<Result<_, _>>()?;
            Ok(BarGroup { label: s.to_string(), values })
        })
        .collect::<Result<Vec<_>, ReportError>>()?;
    Ok(Content::Bars { categories: table3().iter().map(|p| p.symbol.to_string()).collect(), groups })
}

fn fig10(r: &Results) -> Result<Figure, ReportError> {
    let mut panels = Vec::new();
    for (i, metric) in [metric::ROLL_AMPLITUDE, metric::FTZ1_AMPLITUDE].into_iter().enumerate() {
        panels.push(Panel {
            title: format!("({}) g({})", letter(i), labels::metric_symbol(metric)),
            x_label: "parameter swept over its Table 3 range".into(),
            y_label: format!("g({}) ({})", labels::metric_symbol(metric), labels::metric_unit(metric)),
            content: g_bars(r, "fig10", None, metric)?,
        });
    }
    Ok(Figure {
        id: "fig10",
        title: "Figure 10: handling sensitivity g(x) = |x_max − x_min|".into(),
        grid: (1, 2),
        panels,
    })
}

fn fig13(r: &Results) -> Result<Figure, ReportError> {
    let mut panels = Vec::new();
    for (i, mode) in MODES.into_iter().enumerate() {
        panels.push(Panel {
            title: format!("({}) pure {mode}", letter(i)),
            x_label: "parameter swept over its Table 3 range".into(),
            y_label: "g(σ_aw) (m/s²)".into(),
            content: g_bars(r, "fig13", Some(mode), metric::SIGMA_AW)?,
        });
    }
    Ok(Figure { id: "fig13", title: "Figure 13: ride sensitivity g(σ_aw)".into(), grid: (1, 3), panels })
}

static FONTS: Once = Once::new();

/// Makes the bundled font the one plotters lays out and rasterises "sans-serif" with.
fn register_fonts() {
    FONTS.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../fonts/DejaVuSans.ttf");
        if plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_err() {
            panic!("the bundled DejaVuSans.ttf is not a valid font");
        }
    });
}

/// Draws a figure to `dir/<id>.<ext>`, writing a temporary file first and renaming it, so a
/// figure file is either complete or absent. Returns the path.
pub fn render(fig: &Figure, dir: &Path, format: Format) -> Result<PathBuf, ReportError> {
    register_fonts();
    let path = dir.join(format!("{}.{}", fig.id, format.ext()));
    let tmp = dir.join(format!(".{}.partial.{}", fig.id, format.ext()));
    let draw_err = |message: String| ReportError::Draw { path: path.clone(), message };
    match format {
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area();
                draw(&root, fig).map_err(|e| draw_err(e.to_string()))?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            fs::write(&tmp, svg).map_err(|source| ReportError::Io { path: tmp.clone(), source })?;
        }
        Format::Png => {
            let root = BitMapBackend::new(&tmp, fig.size()).into_drawing_area();
            draw(&root, fig).map_err(|e| draw_err(e.to_string()))?;
            root.present().map_err(|e| draw_err(e.to_string()))?;
        }
    }
    fs::rename(&tmp, &path).map_err(|source| ReportError::Io { path: path.clone(), source })?;
    Ok(path)
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let body = root.titled(&fig.title, (FONT, 26))?;
    for (area, panel) in body.split_evenly(fig.grid).iter().zip(&fig.panels) {
        match &panel.content {
            Content::Lines(series) => draw_lines(area, panel, series)?,
            Content::Bars { categories, groups } => draw_bars(area, panel, categories, groups)?,
        }
    }
    Ok(())
}

/// (lo, hi) padded by 5 %, widened around a constant so a flat line sits mid-panel.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    if span <= 1e-12 * hi.abs().max(1.0) {
        let d = 0.05 * hi.abs().max(1e-3);
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// Most tick labels per axis; plotters then steps by 1, 2 or 5 × 10^k.
const TICKS: usize = 6;

/// Tick text with the decimals a step of at least span / [`TICKS`] needs.
fn tick(v: f64, span: f64) -> String {
    let decimals = (-(span / TICKS as f64).log10().floor()).clamp(0.0, 6.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() { s[1..].to_string() } else { s }
}

/// The corner whose quarter of the panel holds the fewest points, for the legend, with the
/// number of points there.
fn legend_corner(series: &[Series], x: (f64, f64), y: (f64, f64)) -> (SeriesLabelPosition, usize) {
    let frac = |v: f64, (lo, hi): (f64, f64)| (v - lo) / (hi - lo);
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let count = |right: bool, upper: bool| {
        series
            .iter()
            .flat_map(|s| &s.points)
            .filter(|&&(px, py)| {
                let (fx, fy) = (frac(px, x), frac(py, y));
                (if right { fx > 0.55 } else { fx < 0.45 }) && (if upper { fy > 0.7 } else { fy < 0.3 })
            })
            .count()
    };
    corners
        .into_iter()
        .map(|(pos, r, u)| (pos, count(r, u)))
        .min_by_key(|c| c.1)
        .unwrap_or((SeriesLabelPosition::UpperRight, 0))
}

fn draw_lines<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel, series: &[Series]) -> DrawResult<DB> {
    let pts = || series.iter().flat_map(|s| &s.points);
    let (x0, x1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (y0, mut y1) =
        padded(pts().fold(f64::INFINITY, |a, p| a.min(p.1)), pts().fold(f64::NEG_INFINITY, |a, p| a.max(p.1)));
    // No empty corner: make room for the legend above the data instead of covering it.
    let mut corner = legend_corner(series, (x0, x1), (y0, y1));
    if corner.1 > 0 {
        y1 += 0.3 * (y1 - y0);
        corner = (SeriesLabelPosition::UpperRight, 0);
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 20))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(75)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .x_labels(TICKS)
        .y_labels(TICKS)
        .x_label_formatter(&|v| tick(*v, xs))
        .y_label_formatter(&|v| tick(*v, ys))
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;
    for s in series {
        let style = colour(&s.label).stroke_width(2);
        let anno = if s.reference {
            chart.draw_series(DashedLineSeries::new(s.points.iter().copied(), 10, 6, style))?
        } else {
            chart.draw_series(LineSeries::new(s.points.iter().copied(), style))?
        };
        let reference = s.reference;
        anno.label(legend_name(&s.label)).legend(move |(x, y)| {
            let path = vec![(x, y), (x + 24, y)];
            if reference {
                DashedPathElement::new(path, 6, 4, style).into_dyn()
            } else {
                PathElement::new(path, style).into_dyn()
            }
        });
    }
    chart
        .configure_series_labels()
        .position(corner.0)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150))
        .label_font((FONT, 15))
        .draw()?;
    Ok(())
}

fn draw_bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    categories: &[String],
    groups: &[BarGroup],
) -> DrawResult<DB> {
    let k = categories.len();
    let top = groups.iter().flat_map(|g| &g.values).fold(0.0f64, |a, &v| a.max(v));
    let top = if top > 0.0 { top * 1.12 } else { 1.0 };
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 20))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(75)
        .build_cartesian_2d(-0.5..k as f64 - 0.5, 0.0..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .x_labels(0)
        .y_labels(TICKS)
        .y_label_formatter(&|v| tick(*v, top))
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;
    let width = 0.7 / groups.len() as f64;
    for (j, g) in groups.iter().enumerate() {
        let c = colour(&g.label);
        let left = |i: usize| i as f64 - 0.35 + j as f64 * width;
        chart
            .draw_series(
                g.values
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| Rectangle::new([(left(i), 0.0), (left(i) + width, v)], c.filled())),
            )?
            .label(legend_name(&g.label))
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], c.filled()));
    }
    // Category names under their bars, drawn on the panel (the plotting area clips): plotters
    // has no key-point placement for f64 axes that still formats labels.
    let (bx, by) = area.get_base_pixel();
    let label = TextStyle::from((FONT, 16).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    for (i, name) in categories.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64, 0.0));
        area.draw(&Text::new(name.as_str(), (px - bx, py - by + 8), label.clone()))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150))
        .label_font((FONT, 15))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_carry_the_decimals_the_span_needs() {
        assert_eq!(tick(0.25, 1.0), "0.2");
        assert_eq!(tick(0.3137, 0.05), "0.314");
        assert_eq!(tick(600.0, 400.0), "600");
        assert_eq!(tick(-0.0001, 1.0), "0.0");
    }

    #[test]
    fn a_flat_curve_gets_a_nonzero_axis_range() {
        let (lo, hi) = padded(1.2918, 1.2918);
        assert!(lo < 1.2918 && hi > 1.2918 && (hi - lo) > 0.1);
    }

    #[test]
    fn legend_goes_to_the_emptiest_corner() {
        // A falling line leaves the upper right and lower left empty, a rising one the upper
        // left and lower right; upper corners are preferred.
        let s = Series {
            label: "S-II".into(),
            points: (0..=10).map(|i| (i as f64, 10.0 - i as f64)).collect(),
            reference: false,
        };
        assert!(matches!(legend_corner(&[s], (0.0, 10.0), (0.0, 10.0)), (SeriesLabelPosition::UpperRight, 0)));
        let s =
            Series { label: "S-II".into(), points: (0..=10).map(|i| (i as f64, i as f64)).collect(), reference: false };
        assert!(matches!(legend_corner(&[s], (0.0, 10.0), (0.0, 10.0)), (SeriesLabelPosition::UpperLeft, 0)));
        let wave = Series {
            label: "S-I".into(),
            points: (0..=100).map(|i| (i as f64 / 10.0, 5.0 + 5.0 * (i as f64).sin())).collect(),
            reference: false,
        };
        assert!(legend_corner(&[wave], (0.0, 10.0), (0.0, 10.0)).1 > 0, "a wave leaves no corner empty");
    }
}
