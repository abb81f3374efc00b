//! Stratified Latin hypercube sampling on [0, 1)^d.

use crate::error::{GsaError, invalid};
use crate::matrix::Matrix;
use crate::rng::Xoshiro256StarStar;

/// `n` points in `d` dimensions such that every column has exactly one point in each of the `n`
/// strata `[k/n, (k+1)/n)`, at a uniformly random position inside its stratum (McKay, Beckman &
/// Conover 1979).
///
/// Deterministic in `(n, d, seed)`: column by column, a Fisher–Yates permutation of the strata
/// followed by `n` uniform offsets, all from one [`Xoshiro256StarStar`] seeded with `seed`.
pub fn lhs(n: usize, d: usize, seed: u64) -> Result<Matrix, GsaError> {
    if n == 0 {
        return Err(invalid("n", n, "at least 1"));
    }
    if d == 0 {
        return Err(invalid("d", d, "at least 1"));
    }
    let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
    let mut out = Matrix::zeros(n, d);
    let nf = n as f64;
    let mut strata: Vec<usize> = (0..n).collect();
    for j in 0..d {
        rng.shuffle(&mut strata);
        for (i, &k) in strata.iter().enumerate() {
            let upper = (k + 1) as f64 / nf;
            let x = (k as f64 + rng.next_f64()) / nf;
            // Rounding can carry k + u up to k + 1; keep the point inside its stratum.
            out.row_mut(i)[j] = if x < upper { x } else { upper.next_down() };
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_column_has_one_point_per_stratum() {
        for (n, d, seed) in [(1, 1, 0), (7, 3, 1), (100, 5, 42), (1000, 2, 9)] {
            let x = lhs(n, d, seed).unwrap();
            for j in 0..d {
                let mut col: Vec<f64> = (0..n).map(|i| x.get(i, j)).collect();
                col.sort_by(f64::total_cmp);
                for (k, &v) in col.iter().enumerate() {
                    assert!(k as f64 / n as f64 <= v && v < (k + 1) as f64 / n as f64, "n={n} col {j}: {v}");
                }
            }
        }
    }

    #[test]
    fn is_reproducible_and_seed_dependent() {
        assert_eq!(lhs(20, 3, 5).unwrap(), lhs(20, 3, 5).unwrap());
        assert_ne!(lhs(20, 3, 5).unwrap(), lhs(20, 3, 6).unwrap());
    }

    #[test]
    fn stream_is_pinned() {
        // Regression pin of the draw order: changing it changes every design of a given seed.
        let want = [
            0.5600144703427131,
            0.6166694813036576,
            0.9748976484417958,
            0.9204581270019211,
            0.33060130476070093,
            0.19444976991246643,
        ];
        assert_eq!(lhs(3, 2, 42).unwrap().as_slice(), want);
    }

    #[test]
    fn rejects_empty_designs() {
        assert!(matches!(lhs(0, 2, 0), Err(GsaError::InvalidArgument { name: "n", .. })));
        assert!(matches!(lhs(2, 0, 0), Err(GsaError::InvalidArgument { name: "d", .. })));
    }
}
