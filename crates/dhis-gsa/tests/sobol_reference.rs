//! The Sobol sequence against scipy's: `data/sobol_scipy_reference.csv` holds points of
//! `scipy.stats.qmc.Sobol(d=256, scramble=False, bits=32)` at chosen indices, as integers
//! (coordinate × 2^32); see `data/README.md`.

use dhis_gsa::{SOBOL_MAX_DIMS, SobolSequence};

const TABLE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/sobol_scipy_reference.csv"));

#[test]
fn all_256_dimensions_match_scipy_at_every_reference_index() {
    let sobol = SobolSequence::new(SOBOL_MAX_DIMS).unwrap();
    let mut checked = 0;
    for line in TABLE.lines().filter(|l| !l.starts_with('#') && !l.starts_with("index")) {
        let mut fields = line.split(',');
        let index: u64 = fields.next().unwrap().parse().unwrap();
        let want: Vec<f64> = fields.map(|v| v.parse::<u32>().unwrap() as f64 / 4_294_967_296.0).collect();
        assert_eq!(want.len(), SOBOL_MAX_DIMS);
        let got = sobol.point(index).unwrap();
        for (dim, (g, w)) in got.iter().zip(&want).enumerate() {
            assert_eq!(g, w, "point {index}, dimension {}", dim + 1);
        }
        checked += 1;
    }
    assert_eq!(checked, 22);
}

#[test]
fn sequential_generation_matches_the_first_reference_rows() {
    let sobol = SobolSequence::new(SOBOL_MAX_DIMS).unwrap();
    let block = sobol.points(0, 10).unwrap();
    for line in TABLE.lines().filter(|l| !l.starts_with('#') && !l.starts_with("index")) {
        let mut fields = line.split(',');
        let index: usize = fields.next().unwrap().parse().unwrap();
        if index < 10 {
            let want: Vec<f64> = fields.map(|v| v.parse::<u32>().unwrap() as f64 / 4_294_967_296.0).collect();
            assert_eq!(block.row(index), want.as_slice(), "point {index}");
        }
    }
}
