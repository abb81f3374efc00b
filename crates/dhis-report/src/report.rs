//! `report.md` and `report.html` from one document model, so the two never say different
//! things. The HTML page embeds its figures (inline SVG, or PNG as a data URI) and needs
//! nothing beside it; the Markdown links the figure files next to it.

use std::fs;
use std::path::{Path, PathBuf};

use dhis_study::schema::metric;

use crate::ReportError;
use crate::claims::{Claim, check_claims};
use crate::figures::{Figure, Format, paper_figures, render};
use crate::labels::{self, MODES, table3};
use crate::results::Results;

/// What [`write_report`] wrote.
#[derive(Clone, Debug)]
pub struct ReportFiles {
    /// Every figure file, in figure order, each format.
    pub figures: Vec<PathBuf>,
    /// `report.md`.
    pub markdown: PathBuf,
    /// `report.html`.
    pub html: PathBuf,
    /// The claims as evaluated for the report.
    pub claims: Vec<Claim>,
}

enum Block {
    Heading(u8, String),
    Para(String),
    /// A figure: file name beside the report (per format), alt text.
    Image(Vec<(Format, String)>, String),
    Table(Vec<String>, Vec<Vec<String>>),
}

/// What each figure shows and what the paper says of it, for the report's captions.
fn caption(id: &str) -> &'static str {
    match id {
        "fig05" => {
            "Roll angle and left-front vertical tyre force of the three suspensions in the sine-wave steer at 50 km/h (paper defaults)."
        }
        "fig06" => {
            "Amplitudes of roll angle and left-front tyre force against the precharge pressure p0; S-I (no hydraulics) is the dashed reference."
        }
        "fig07" => "Amplitudes against the front chamber-area difference ΔA_f (λ_Af held).",
        "fig08" => "Amplitudes against the front chamber-area ratio λ_Af (ΔA_f held).",
        "fig09" => "Amplitudes against the accumulator valve coefficients R_g1 = R_g2.",
        "fig10" => {
            "Spread g(x) = |x_max − x_min| of the handling amplitudes over each parameter's Table 3 range; S-I does not depend on them (g = 0)."
        }
        "fig11" => {
            "ISO 2631-1 weighted rms acceleration at the CG on an ISO 8608 class C road at 50 km/h against p0 (a–c) and ΔA_f (d–f)."
        }
        "fig12" => "Weighted rms acceleration against λ_Af (a–c) and R_g1/R_g2 (d–f).",
        "fig13" => "Spread g(σ_aw) over each parameter's Table 3 range in the three ride modes.",
        _ => "",
    }
}

fn g_cell(v: f64) -> String {
    format!("{v:.4e}")
}

/// The g(x) table of a sensitivity study and each row's ranking, largest first.
fn g_table(r: &Results, study: &str, cases: &[(Option<&str>, &str)]) -> Result<Block, ReportError> {
    let mut header = vec!["metric".to_string(), "mode".into(), "suspension".into()];
    header.extend(table3().iter().map(|p| format!("g over {}", p.symbol)));
    header.push("ranking".into());
    let mut rows = Vec::new();
    for &(mode, metric) in cases {
        for s in ["S-II", "S-III"] {
            let gs: Vec<f64> =
                table3().iter().map(|p| r.g(study, s, mode, metric, p.name)).collect::<Result<_, _>>()?;
            let mut order: Vec<usize> = (0..gs.len()).collect();
            order.sort_by(|&a, &b| gs[b].total_cmp(&gs[a]));
            let ranking = order.iter().map(|&i| table3()[i].symbol).collect::<Vec<_>>().join(" > ");
            let mut row = vec![
                format!("{} ({})", labels::metric_symbol(metric), labels::metric_unit(metric)),
                mode.unwrap_or("handling").to_string(),
                s.to_string(),
            ];
            row.extend(gs.iter().map(|&g| g_cell(g)));
            row.push(ranking);
            rows.push(row);
        }
    }
    Ok(Block::Table(header, rows))
}

fn document(r: &Results, figures: &[Figure], formats: &[Format], claims: &[Claim]) -> Result<Vec<Block>, ReportError> {
    let mut doc = vec![
        Block::Heading(1, "dhis report: the paper's Figures 5–13".into()),
        Block::Para(format!(
            "Drawn by dhis {} from the results in {}. Each figure is the counterpart of the paper's figure of the same number; the claims table at the end checks the paper's qualitative statements against these numbers.",
            dhis_study::DHIS_VERSION,
            r.dir.display()
        )),
    ];
    for fig in figures {
        doc.push(Block::Heading(2, fig.title.clone()));
        doc.push(Block::Para(caption(fig.id).to_string()));
        doc.push(Block::Image(
            formats.iter().map(|&f| (f, format!("{}.{}", fig.id, f.ext()))).collect(),
            fig.title.clone(),
        ));
        if fig.id == "fig10" {
            doc.push(g_table(r, "fig10", &[(None, metric::ROLL_AMPLITUDE), (None, metric::FTZ1_AMPLITUDE)])?);
        }
        if fig.id == "fig13" {
            let cases: Vec<(Option<&str>, &str)> = MODES.iter().map(|m| (Some(*m), metric::SIGMA_AW)).collect();
            doc.push(g_table(r, "fig13", &cases)?);
        }
    }
    doc.push(Block::Heading(2, "The paper's claims".into()));
    let held = claims.iter().filter(|c| c.holds).count();
    doc.push(Block::Para(format!(
        "{held} of {} claims hold. The claims are the paper's, the numbers are dhis's; `dhis check-claims` prints this table and exits 1 when any claim does not hold.",
        claims.len()
    )));
    let rows = claims
        .iter()
        .map(|c| {
            let verdict = if c.holds { "holds" } else { "does not hold" };
            vec![c.id.clone(), c.statement.to_string(), c.figure.to_string(), c.measured.clone(), verdict.to_string()]
        })
        .collect();
    let header = ["#", "claim (the paper's)", "from", "measured (dhis)", "verdict"].map(String::from).to_vec();
    doc.push(Block::Table(header, rows));
    Ok(doc)
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|")
}

fn markdown(doc: &[Block]) -> String {
    let mut s = String::new();
    for b in doc {
        match b {
            Block::Heading(level, text) => s += &format!("{} {text}\n\n", "#".repeat(*level as usize)),
            Block::Para(text) => s += &format!("{text}\n\n"),
            Block::Image(files, alt) => {
                let (_, first) = files.iter().find(|f| f.0 == Format::Png).unwrap_or(&files[0]);
                s += &format!("![{alt}]({first})\n\n");
                if files.len() > 1 {
                    let links: Vec<String> = files.iter().map(|(f, name)| format!("[{}]({name})", f.ext())).collect();
                    s += &format!("Files: {}\n\n", links.join(", "));
                }
            }
            Block::Table(header, rows) => {
                s += &format!("| {} |\n", header.iter().map(|h| md_cell(h)).collect::<Vec<_>>().join(" | "));
                s += &format!("|{}\n", "---|".repeat(header.len()));
                for row in rows {
                    s += &format!("| {} |\n", row.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | "));
                }
                s += "\n";
            }
        }
    }
    s
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Standard base64 (RFC 4648, with padding), for PNG data URIs.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (k, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if k <= chunk.len() {
                out.push(A[(n >> shift & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn html(doc: &[Block], dir: &Path) -> Result<String, ReportError> {
    let mut s = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>dhis report</title>\n<style>\nbody{font-family:\"DejaVu Sans\",sans-serif;max-width:1320px;margin:2em auto;padding:0 1em;color:#222}\ntable{border-collapse:collapse;margin:1em 0;font-size:14px}\nth,td{border:1px solid #bbb;padding:4px 8px;text-align:left;vertical-align:top}\nth{background:#f0f0f0}\nfigure{margin:1em 0}\nfigure svg,figure img{max-width:100%;height:auto}\n.fail{color:#b00;font-weight:bold}\n</style>\n</head>\n<body>\n",
    );
    for b in doc {
        match b {
            Block::Heading(level, text) => s += &format!("<h{level}>{}</h{level}>\n", esc(text)),
            Block::Para(text) => s += &format!("<p>{}</p>\n", esc(text)),
            Block::Image(files, alt) => {
                let (format, name) = files.iter().find(|f| f.0 == Format::Svg).unwrap_or(&files[0]);
                let path = dir.join(name);
                let read_err = |source| ReportError::Io { path: path.clone(), source };
                s += "<figure>\n";
                match format {
                    Format::Svg => {
                        let svg = fs::read_to_string(&path).map_err(read_err)?;
                        let body = svg.find("<svg").map(|i| &svg[i..]).unwrap_or(&svg);
                        s += body;
                    }
                    Format::Png => {
                        let bytes = fs::read(&path).map_err(read_err)?;
                        s += &format!("<img alt=\"{}\" src=\"data:image/png;base64,{}\">", esc(alt), base64(&bytes));
                    }
                }
                s += &format!("\n<figcaption>{}</figcaption>\n</figure>\n", esc(alt));
            }
            Block::Table(header, rows) => {
                s += "<table>\n<tr>";
                for h in header {
                    s += &format!("<th>{}</th>", esc(h));
                }
                s += "</tr>\n";
                for row in rows {
                    s += "<tr>";
                    for c in row {
                        let class = if c == "does not hold" { " class=\"fail\"" } else { "" };
                        s += &format!("<td{class}>{}</td>", esc(c));
                    }
                    s += "</tr>\n";
                }
                s += "</table>\n";
            }
        }
    }
    s += "</body>\n</html>\n";
    Ok(s)
}

fn write_atomic(path: &Path, text: &str) -> Result<(), ReportError> {
    Ok(dhis_study::write_atomic(path, text.as_bytes())?)
}

/// Draws every paper figure in each format into `out`, evaluates the claims and writes
/// `report.md` and `report.html` there. `formats` must not be empty. The Markdown shows the
/// PNG and the HTML inlines the SVG when both exist (each renders best there).
pub fn write_report(r: &Results, out: &Path, formats: &[Format]) -> Result<ReportFiles, ReportError> {
    assert!(!formats.is_empty(), "a report needs at least one figure format");
    fs::create_dir_all(out).map_err(|source| ReportError::Io { path: out.to_path_buf(), source })?;
    let figures = paper_figures(r)?;
    let mut files = Vec::new();
    for fig in &figures {
        for &format in formats {
            files.push(render(fig, out, format)?);
        }
    }
    let claims = check_claims(r)?;
    let doc = document(r, &figures, formats, &claims)?;
    let (md_path, html_path) = (out.join("report.md"), out.join("report.html"));
    write_atomic(&md_path, &markdown(&doc))?;
    write_atomic(&html_path, &html(&doc, out)?)?;
    Ok(ReportFiles { figures: files, markdown: md_path, html: html_path, claims })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_4648_test_vectors() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded, "{plain}");
        }
    }

    #[test]
    fn markdown_tables_escape_pipes_and_html_escapes_markup() {
        let doc = vec![Block::Table(vec!["a".into()], vec![vec!["|x| < 1".into()]])];
        assert!(markdown(&doc).contains("| \\|x\\| < 1 |"));
        assert!(html(&doc, Path::new(".")).unwrap().contains("<td>|x| &lt; 1</td>"));
    }
}
