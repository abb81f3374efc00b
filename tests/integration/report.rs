//! `dhis report` and `dhis check-claims` on one shared `dhis reproduce`: the files a CI job
//! publishes, their validity as images, and that docs/results.md shows what the code measures.

use std::fs;
use std::path::Path;

use dhis_report::{Results, paper_figures, parse_claims_markdown};

use crate::common::{dhis_env as dhis, paper_results, scratch};

const FIGURES: [&str; 9] = ["fig05", "fig06", "fig07", "fig08", "fig09", "fig10", "fig11", "fig12", "fig13"];

fn docs(path: &str) -> String {
    fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(path)).unwrap()
}

/// Width and height from the IHDR chunk of a PNG, after checking the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

fn report(out: &Path, format: &str) -> std::process::Output {
    let o =
        dhis(&["report", paper_results().to_str().unwrap(), "--out", out.to_str().unwrap(), "--format", format], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

#[test]
fn report_draws_every_paper_figure_as_valid_nonempty_png_and_svg() {
    let out = scratch("report_both");
    report(&out, "both");
    let sizes: Vec<(u32, u32)> =
        paper_figures(&Results::load(paper_results()).unwrap()).unwrap().iter().map(|f| f.size()).collect();
    assert_eq!(sizes.len(), FIGURES.len());
    for (fig, size) in FIGURES.iter().zip(sizes) {
        let png = fs::read(out.join(format!("{fig}.png"))).unwrap();
        assert_eq!(png_size(&png), size, "{fig}.png");
        // A blank or nearly blank image compresses to a few kB; every paper figure has curves,
        // axes and text.
        assert!(png.len() > 30_000, "{fig}.png is only {} bytes", png.len());
        let svg = fs::read_to_string(out.join(format!("{fig}.svg"))).unwrap();
        assert!(svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{fig}.svg");
        assert!(svg.contains(&format!("width=\"{}\"", size.0)), "{fig}.svg width");
        assert!(svg.contains("S-III DHIS") && svg.contains("S-II HIS"), "{fig}.svg legend");
        assert!(svg.matches("<text").count() > 20, "{fig}.svg axis text");
    }
    let names: Vec<String> =
        fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(!names.iter().any(|n| n.contains("partial")), "temporary files left: {names:?}");
    assert_eq!(names.iter().filter(|n| n.ends_with(".png")).count(), 9);
    assert_eq!(names.iter().filter(|n| n.ends_with(".svg")).count(), 9);
}

#[test]
fn report_md_links_every_figure_and_html_is_self_contained() {
    let out = scratch("report_links");
    let o = report(&out, "both");
    assert!(String::from_utf8_lossy(&o.stdout).contains("18 figures"), "{}", String::from_utf8_lossy(&o.stdout));
    let md = fs::read_to_string(out.join("report.md")).unwrap();
    for fig in FIGURES {
        assert!(md.contains(&format!("]({fig}.png)")), "report.md shows {fig}.png");
        assert!(md.contains(&format!("]({fig}.svg)")), "report.md links {fig}.svg");
    }
    // The g(x) tables of Figures 10 and 13 with their rankings: 2 metrics × 2 suspensions and
    // 3 modes × 2 suspensions.
    let g_rows = |prefix: &str| md.lines().filter(|l| l.starts_with(prefix) && l.contains(" > ")).count();
    assert_eq!(g_rows("| φ_a (deg) | handling |") + g_rows("| F_tz1a (N) | handling |"), 4);
    assert_eq!(g_rows("| σ_aw (m/s²) |"), 6);
    let claims = parse_claims_markdown(&md);
    assert!(claims.len() >= 19, "claims table in report.md: {}", claims.len());

    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), 9, "one inline SVG per figure");
    assert!(!html.contains("src=\"fig") && !html.contains("href=\"fig"), "report.html refers to a file beside it");
    assert_eq!(html.matches("<tr>").count(), 1 + 4 + 1 + 6 + 1 + claims.len());
}

#[test]
fn report_in_png_embeds_the_images_as_data_uris() {
    let out = scratch("report_png");
    report(&out, "png");
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 9);
    assert!(!out.join("fig05.svg").exists());
}

#[test]
fn check_claims_prints_a_parsable_table_and_exits_by_its_verdicts() {
    let o = dhis(&["check-claims", paper_results().to_str().unwrap()], &[]);
    let table = String::from_utf8_lossy(&o.stdout);
    let claims = parse_claims_markdown(&table);
    assert!(claims.len() >= 19, "{table}");
    let ids: Vec<String> = (1..=claims.len()).map(|i| format!("C{i}")).collect();
    assert_eq!(claims.iter().map(|c| c.0.clone()).collect::<Vec<_>>(), ids);
    let all_hold = claims.iter().all(|c| c.1);
    assert_eq!(o.status.code(), Some(if all_hold { 0 } else { 1 }), "{}", String::from_utf8_lossy(&o.stderr));
    let held = claims.iter().filter(|c| c.1).count();
    assert!(table.contains(&format!("{held} of {} claims hold.", claims.len())));
}

/// Guards docs/results.md against drift: its claims table is exactly what check-claims
/// measures now.
#[test]
fn docs_results_claims_table_is_what_check_claims_prints() {
    let o = dhis(&["check-claims", paper_results().to_str().unwrap()], &[]);
    let table = String::from_utf8_lossy(&o.stdout);
    let doc = docs("docs/results.md");
    let section = doc
        .split("<!-- claims:begin -->\n")
        .nth(1)
        .and_then(|s| s.split("<!-- claims:end -->").next())
        .expect("docs/results.md has a claims section between markers");
    assert_eq!(section.trim(), table.trim(), "regenerate with `just docs-figures`");
}

/// Guards docs/figures against drift: the committed figures are what `dhis report` draws from
/// the current model.
#[test]
fn docs_figures_are_what_report_draws_now() {
    let out = scratch("report_docs");
    report(&out, "svg");
    let doc = docs("docs/results.md");
    for fig in FIGURES {
        let committed = docs(&format!("docs/figures/{fig}.svg"));
        let drawn = fs::read_to_string(out.join(format!("{fig}.svg"))).unwrap();
        assert!(committed == drawn, "docs/figures/{fig}.svg is stale; regenerate with `just docs-figures`");
        assert!(doc.contains(&format!("](figures/{fig}.svg)")), "docs/results.md embeds {fig}");
    }
}

#[test]
fn report_and_check_claims_name_what_is_missing() {
    let o = dhis(&["report", "/nonexistent/results"], &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/nonexistent/results: not a folder"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    // A folder with one study missing: the error names the file and how to make it.
    let dir = scratch("report_partial");
    for fig in FIGURES.iter().filter(|f| **f != "fig07") {
        let (from, to) = (paper_results().join(fig), dir.join(fig));
        fs::create_dir_all(&to).unwrap();
        for e in fs::read_dir(&from).unwrap() {
            let e = e.unwrap();
            fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
    for cmd in ["report", "check-claims"] {
        let o = dhis(&[cmd, dir.to_str().unwrap()], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("fig07/runs.parquet: not found; `dhis reproduce --out"), "{cmd}: {err}");
        assert_eq!(o.status.code(), Some(2), "{cmd}: missing input is bad input: {err}");
    }
}
