//! Saltelli cross-sampling design for Sobol indices, in SALib's row order.

use std::fmt;

use crate::error::{GsaError, invalid};
use crate::matrix::Matrix;
use crate::sequence::{SOBOL_MAX_DIMS, SobolSequence};

/// What a Saltelli design row is, within its base sample.
///
/// The factor index held by `AB` and `BA` is **0-based** (the column that was swapped); the
/// display name is **1-based** as in Saltelli et al. (2010): `AB(0)` displays as `AB_1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// Row of matrix A.
    A,
    /// Row of matrix B.
    B,
    /// Row of A with the given factor's column taken from B.
    AB(usize),
    /// Row of B with the given factor's column taken from A (second-order designs only).
    BA(usize),
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::A => write!(f, "A"),
            Self::B => write!(f, "B"),
            Self::AB(j) => write!(f, "AB_{}", j + 1),
            Self::BA(j) => write!(f, "BA_{}", j + 1),
        }
    }
}

/// Identity of one row of a Saltelli design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SaltelliRow {
    /// Base sample `i` (0-based), the unit that failed-run handling and the bootstrap resample.
    pub base: usize,
    /// Which matrix the row comes from.
    pub role: Role,
}

/// A Saltelli design on [0, 1)^d: the points to evaluate and what each row is.
#[derive(Debug, Clone, PartialEq)]
pub struct SaltelliDesign {
    /// One row per model run, `n · (d + 2)` rows, or `n · (2d + 2)` with second order.
    pub points: Matrix,
    /// Identity of each row of `points`.
    pub rows: Vec<SaltelliRow>,
    /// Number of base samples.
    pub n: usize,
    /// Number of factors.
    pub d: usize,
    /// Whether the BA rows for second-order indices are present.
    pub second_order: bool,
    /// Sobol points skipped before the first base sample (see [`saltelli_skip`]).
    pub skip: u64,
}

/// Largest number of factors a Saltelli design supports: its base sequence has `2d` dimensions.
pub const SALTELLI_MAX_FACTORS: usize = SOBOL_MAX_DIMS / 2;

/// Rows per base sample: `d + 2`, or `2d + 2` with second order.
pub fn rows_per_base(d: usize, second_order: bool) -> usize {
    if second_order { 2 * d + 2 } else { d + 2 }
}

/// Sobol points skipped before the first base sample: the smallest power of two ≥ `n`, and at
/// least 16.
///
/// This is the default of SALib's `saltelli.sample` (SALib ≤ 1.5; still in 1.6 as deprecated),
/// so the design equals `SALib.sample.sobol.sample(problem, n, calc_second_order=…,
/// scramble=False, skip_values=saltelli_skip(n))` on the unit cube. Skipping drops the origin
/// (where A = B) and, with `n` a power of two, keeps base samples `skip..skip + n` a complete
/// (t, m, s)-net block.
pub fn saltelli_skip(n: usize) -> u64 {
    (n as u64).next_power_of_two().max(16)
}

/// Saltelli design with `n` base samples of `d` factors.
///
/// Base sample `i` is Sobol point `saltelli_skip(n) + i` of dimension `2d`: A is its first `d`
/// coordinates and B the last `d`. Rows are grouped by base sample exactly as SALib orders them:
/// `A_i, AB_i^1 … AB_i^d, [BA_i^1 … BA_i^d if second_order], B_i`. Use a power of two for `n`.
pub fn saltelli(n: usize, d: usize, second_order: bool) -> Result<SaltelliDesign, GsaError> {
    if n == 0 {
        return Err(invalid("n", n, "at least 1 (a power of two for Sobol balance)"));
    }
    if d == 0 || d > SALTELLI_MAX_FACTORS {
        return Err(invalid("d", d, "1..=128 (the base sequence has 2d ≤ 256 dimensions)"));
    }
    let skip = saltelli_skip(n);
    let base = SobolSequence::new(2 * d)?.points(skip, n)?;
    let block = rows_per_base(d, second_order);
    let mut points = Matrix::zeros(n * block, d);
    let mut rows = Vec::with_capacity(n * block);
    for i in 0..n {
        let (a, b) = base.row(i).split_at(d);
        let mut r = i * block;
        let mut push = |role: Role, values: &[f64], swap: Option<(usize, &[f64])>| {
            let row = points.row_mut(r);
            row.copy_from_slice(values);
            if let Some((j, other)) = swap {
                row[j] = other[j];
            }
            rows.push(SaltelliRow { base: i, role });
            r += 1;
        };
        push(Role::A, a, None);
        for j in 0..d {
            push(Role::AB(j), a, Some((j, b)));
        }
        if second_order {
            for j in 0..d {
                push(Role::BA(j), b, Some((j, a)));
            }
        }
        push(Role::B, b, None);
    }
    Ok(SaltelliDesign { points, rows, n, d, second_order, skip })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_follow_salib_layout() {
        let (n, d) = (4, 3);
        let s = saltelli(n, d, true).unwrap();
        assert_eq!(s.points.rows(), n * (2 * d + 2));
        let base = SobolSequence::new(2 * d).unwrap().points(16, n).unwrap();
        for (r, row) in s.rows.iter().enumerate() {
            let (a, b) = base.row(row.base).split_at(d);
            assert_eq!(row.base, r / (2 * d + 2));
            let want: Vec<f64> = match row.role {
                Role::A => a.to_vec(),
                Role::B => b.to_vec(),
                Role::AB(j) => (0..d).map(|k| if k == j { b[k] } else { a[k] }).collect(),
                Role::BA(j) => (0..d).map(|k| if k == j { a[k] } else { b[k] }).collect(),
            };
            assert_eq!(s.points.row(r), want.as_slice());
        }
        let names: Vec<String> = s.rows[..8].iter().map(|r| r.role.to_string()).collect();
        assert_eq!(names, ["A", "AB_1", "AB_2", "AB_3", "BA_1", "BA_2", "BA_3", "B"]);
        let first = saltelli(n, d, false).unwrap();
        let names: Vec<String> = first.rows[..5].iter().map(|r| r.role.to_string()).collect();
        assert_eq!(names, ["A", "AB_1", "AB_2", "AB_3", "B"]);
        assert_eq!(first.points.rows(), n * (d + 2));
    }

    #[test]
    fn skip_is_next_power_of_two_at_least_16() {
        assert_eq!(saltelli_skip(1), 16);
        assert_eq!(saltelli_skip(16), 16);
        assert_eq!(saltelli_skip(17), 32);
        assert_eq!(saltelli_skip(1024), 1024);
        assert_eq!(saltelli(1000, 2, false).unwrap().skip, 1024);
    }

    #[test]
    fn rejects_bad_sizes() {
        assert!(matches!(saltelli(0, 2, false), Err(GsaError::InvalidArgument { name: "n", .. })));
        assert!(matches!(saltelli(8, 0, false), Err(GsaError::InvalidArgument { name: "d", .. })));
        assert!(matches!(saltelli(8, 129, false), Err(GsaError::InvalidArgument { name: "d", .. })));
        assert!(saltelli(8, 128, true).is_ok());
    }
}
