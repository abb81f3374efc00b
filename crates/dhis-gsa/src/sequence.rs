//! Sobol low-discrepancy sequence with the Joe–Kuo direction numbers `new-joe-kuo-6.21201`.
//!
//! 32-bit generator in Gray-code order (Antonov & Saleev 1979), the order used by
//! `scipy.stats.qmc.Sobol(d, scramble=False)` and so by SALib: point `i` is the XOR of the
//! direction numbers selected by the bits of `i ^ (i >> 1)`. Point 0 is the origin; this module
//! never skips it, [`crate::saltelli`] decides what to skip. Coordinates are exact dyadic
//! fractions `k / 2^32` in [0, 1).

use crate::error::{GsaError, invalid};
use crate::matrix::Matrix;

/// Dimensions covered by the embedded direction numbers.
pub const SOBOL_MAX_DIMS: usize = 256;

/// Bits of the generator: it has 2^32 points per dimension.
const BITS: usize = 32;

/// Joe & Kuo's table for dimensions 2..=256 in their `d s a m_i` format (dimension 1 is implicit);
/// provenance in `data/README.md`.
const DIRECTION_NUMBERS: &str =
    include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/sobol_joe_kuo_6_21201_256.txt"));

/// An unscrambled Sobol sequence of fixed dimension, with random access to its points.
#[derive(Debug, Clone)]
pub struct SobolSequence {
    /// `v[j][k]`: direction number of dimension `j` for bit `k` (`v_{k+1}` in Bratley & Fox).
    v: Vec<[u32; BITS]>,
}

impl SobolSequence {
    /// The first `dims` dimensions of the sequence (1 ≤ `dims` ≤ [`SOBOL_MAX_DIMS`]).
    pub fn new(dims: usize) -> Result<Self, GsaError> {
        if dims == 0 {
            return Err(invalid("dims", dims, "at least 1"));
        }
        if dims > SOBOL_MAX_DIMS {
            return Err(GsaError::TooManyDimensions { requested: dims, available: SOBOL_MAX_DIMS });
        }
        let mut v = Vec::with_capacity(dims);
        // Dimension 1: m_k = 1 for every k, i.e. the van der Corput sequence in base 2.
        v.push(std::array::from_fn(|k| 1u32 << (BITS - 1 - k)));
        for line in table_lines().take(dims - 1) {
            let (s, a, m) = parse_line(line).expect("embedded direction numbers are well formed (checked by tests)");
            v.push(direction_numbers(s, a, &m));
        }
        Ok(Self { v })
    }

    /// Dimension of each point.
    pub fn dims(&self) -> usize {
        self.v.len()
    }

    /// Point number `index` (0-based; point 0 is the origin), `index < 2^32`.
    pub fn point(&self, index: u64) -> Result<Vec<f64>, GsaError> {
        Ok(self.point_bits(index)?.into_iter().map(to_unit).collect())
    }

    /// `n` consecutive points starting at point number `skip`, one per row.
    pub fn points(&self, skip: u64, n: usize) -> Result<Matrix, GsaError> {
        let end = skip.checked_add(n as u64).filter(|&e| e <= 1u64 << BITS);
        if end.is_none() {
            return Err(GsaError::SequenceExhausted { index: 1u64 << BITS });
        }
        let mut out = Matrix::zeros(n, self.dims());
        if n == 0 {
            return Ok(out);
        }
        let mut x = self.point_bits(skip)?;
        for i in 0..n {
            if i > 0 {
                // gray(k) ^ gray(k - 1) has only the lowest set bit of k.
                let bit = (skip + i as u64).trailing_zeros() as usize;
                for (xj, vj) in x.iter_mut().zip(&self.v) {
                    *xj ^= vj[bit];
                }
            }
            for (o, &xj) in out.row_mut(i).iter_mut().zip(&x) {
                *o = to_unit(xj);
            }
        }
        Ok(out)
    }

    /// Integer coordinates (value × 2^32) of point `index`.
    fn point_bits(&self, index: u64) -> Result<Vec<u32>, GsaError> {
        if index >= 1u64 << BITS {
            return Err(GsaError::SequenceExhausted { index });
        }
        let gray = index ^ (index >> 1);
        Ok(self.v.iter().map(|vj| (0..BITS).filter(|&k| gray >> k & 1 == 1).fold(0u32, |acc, k| acc ^ vj[k])).collect())
    }
}

/// `x / 2^32`, exact in `f64`.
fn to_unit(x: u32) -> f64 {
    f64::from(x) / (1u64 << BITS) as f64
}

/// Data lines of the embedded table (dimension 2 first), without comments and header.
fn table_lines() -> impl Iterator<Item = &'static str> {
    DIRECTION_NUMBERS.lines().filter(|l| !l.starts_with('#') && !l.starts_with("d ") && !l.trim().is_empty())
}

/// Parses `d s a m_1 … m_s` into `(s, a, m)`.
fn parse_line(line: &str) -> Option<(usize, u32, Vec<u32>)> {
    let mut fields = line.split_ascii_whitespace().map(|f| f.parse::<u32>().ok());
    let _dimension = fields.next()??;
    let s = fields.next()?? as usize;
    let a = fields.next()??;
    let m = fields.collect::<Option<Vec<u32>>>()?;
    ((1..BITS).contains(&s) && m.len() == s).then_some((s, a, m))
}

/// Direction numbers `v_k = m_k · 2^(32−k)` for k = 1..=32, extending the initial `m` by the
/// recurrence of Bratley & Fox (1988) eq. (2) for the primitive polynomial of degree `s` whose
/// interior coefficients are the bits of `a` (most significant first).
fn direction_numbers(s: usize, a: u32, m_init: &[u32]) -> [u32; BITS] {
    let mut m = [0u64; BITS];
    for (mk, &mi) in m.iter_mut().zip(m_init) {
        *mk = u64::from(mi);
    }
    for k in s..BITS {
        let mut next = m[k - s] ^ (m[k - s] << s);
        for i in 1..s {
            if (a >> (s - 1 - i)) & 1 == 1 {
                next ^= m[k - i] << i;
            }
        }
        m[k] = next;
    }
    std::array::from_fn(|k| (m[k] << (BITS - 1 - k)) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_covers_256_dimensions_with_valid_entries() {
        let lines: Vec<_> = table_lines().collect();
        assert_eq!(lines.len(), SOBOL_MAX_DIMS - 1);
        for (i, line) in lines.iter().enumerate() {
            let d: usize = line.split_ascii_whitespace().next().unwrap().parse().unwrap();
            assert_eq!(d, i + 2);
            let (s, a, m) = parse_line(line).unwrap();
            assert!(a < 1 << (s - 1), "{line}");
            for (k, &mk) in m.iter().enumerate() {
                assert!(mk % 2 == 1 && mk < 1 << (k + 1), "{line}");
            }
        }
    }

    #[test]
    fn first_points_of_dimension_one_are_van_der_corput_in_gray_order() {
        let s = SobolSequence::new(1).unwrap();
        let x: Vec<f64> = (0..4).map(|i| s.point(i).unwrap()[0]).collect();
        assert_eq!(x, [0.0, 0.5, 0.75, 0.25]);
    }

    #[test]
    fn sequential_points_equal_random_access() {
        let s = SobolSequence::new(40).unwrap();
        let block = s.points(1000, 77).unwrap();
        for i in 0..77 {
            assert_eq!(block.row(i), s.point(1000 + i as u64).unwrap().as_slice());
        }
        let last = s.points((1 << 32) - 2, 2).unwrap();
        assert_eq!(last.row(1), s.point((1 << 32) - 1).unwrap().as_slice());
    }

    #[test]
    fn rejects_out_of_range_dimensions_and_indices() {
        assert!(matches!(SobolSequence::new(0), Err(GsaError::InvalidArgument { name: "dims", .. })));
        assert_eq!(
            SobolSequence::new(257).unwrap_err(),
            GsaError::TooManyDimensions { requested: 257, available: 256 }
        );
        let s = SobolSequence::new(2).unwrap();
        assert_eq!(s.point(1 << 32), Err(GsaError::SequenceExhausted { index: 1 << 32 }));
        assert!(s.points((1 << 32) - 1, 2).is_err());
        assert_eq!(s.points(5, 0).unwrap().rows(), 0);
    }
}
