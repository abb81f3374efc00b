//! Saltelli cross-sampling design for Sobol indices, in SALib's row order.

use std::fmt;

use crate::error::{GsaError, invalid};
use crate::matrix::Matrix;
use crate::sequence::{SOBOL_MAX_DIMS, SobolSequence};

/// What a Saltelli design row is, within its base sample.
///
/// The index held by `AB` and `BA` is **0-based**: the factor whose column was swapped, or in a
/// grouped design ([`saltelli_groups`]) the group whose columns were all swapped. The display
/// name is **1-based** as in Saltelli et al. (2010): `AB(0)` displays as `AB_1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// Row of matrix A.
    A,
    /// Row of matrix B.
    B,
    /// Row of A with the given factor's (or group's) columns taken from B.
    AB(usize),
    /// Row of B with the given factor's (or group's) columns taken from A (second-order designs
    /// only).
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
    /// One row per model run, `n · (k + 2)` rows, or `n · (2k + 2)` with second order, where
    /// `k` = [`SaltelliDesign::effects`] (the number of factors, or of groups).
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
    /// The factor groups of a grouped design ([`saltelli_groups`]); `None` for one effect per
    /// factor ([`saltelli`]).
    pub groups: Option<Groups>,
}

impl SaltelliDesign {
    /// Number of effects the design estimates: its groups, or its factors if ungrouped. This is
    /// the `d` to pass to [`crate::sobol_analyze`], [`crate::sobol_retain`] and
    /// [`rows_per_base`] for this design.
    pub fn effects(&self) -> usize {
        self.groups.as_ref().map_or(self.d, Groups::count)
    }
}

/// A partition of the factors into groups, SALib's `problem["groups"]`.
///
/// Built from one label per factor; groups are numbered in order of first appearance, as
/// SALib's `compute_groups_matrix` numbers them (`pandas.unique`): labels `["b", "a", "b"]`
/// give group 0 = `b` = {0, 2} and group 1 = `a` = {1}. Grouped Sobol indices are then
/// estimated per group: S1 of a group is the closed first-order index of its factors together,
/// ST its total index.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Groups {
    names: Vec<String>,
    of_factor: Vec<usize>,
}

impl Groups {
    /// Groups from one label per factor (`labels[j]` names factor `j`'s group).
    ///
    /// # Errors
    /// [`GsaError::InvalidArgument`] (`groups`) for fewer than 2 distinct labels: SALib's
    /// sampler ignores a single group (and so makes a design per factor), while its analysis
    /// would treat it as one, so a single group has no consistent meaning.
    pub fn from_labels<S: AsRef<str>>(labels: &[S]) -> Result<Self, GsaError> {
        let mut names: Vec<String> = Vec::new();
        let mut of_factor = Vec::with_capacity(labels.len());
        for label in labels {
            let label = label.as_ref();
            let g = match names.iter().position(|n| n == label) {
                Some(g) => g,
                None => {
                    names.push(label.to_owned());
                    names.len() - 1
                }
            };
            of_factor.push(g);
        }
        if names.len() < 2 {
            return Err(invalid("groups", names.len(), "at least 2 distinct group labels"));
        }
        Ok(Self { names, of_factor })
    }

    /// Number of groups.
    pub fn count(&self) -> usize {
        self.names.len()
    }

    /// Number of factors.
    pub fn factors(&self) -> usize {
        self.of_factor.len()
    }

    /// Group labels, in group order (first appearance).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The group (0-based) of factor `factor`.
    ///
    /// # Panics
    /// If `factor >= self.factors()`.
    pub fn group_of(&self, factor: usize) -> usize {
        self.of_factor[factor]
    }

    /// The factors (0-based, ascending) of group `group`; empty for an out-of-range group.
    pub fn members(&self, group: usize) -> Vec<usize> {
        self.of_factor.iter().enumerate().filter(|&(_, &g)| g == group).map(|(j, _)| j).collect()
    }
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
    if d == 0 || d > SALTELLI_MAX_FACTORS {
        return Err(invalid("d", d, "1..=128 (the base sequence has 2d ≤ 256 dimensions)"));
    }
    let of_factor: Vec<usize> = (0..d).collect();
    build(n, &of_factor, d, second_order, None)
}

/// Grouped Saltelli design with `n` base samples of `groups.factors()` factors: SALib's
/// `sobol.sample` for a problem with `groups`.
///
/// As [`saltelli`], with one `AB` (and `BA`) row per **group** instead of per factor: `AB_g`
/// is row A with the columns of every factor of group `g` taken from B. Rows per base sample:
/// `A, AB_1 … AB_G, [BA_1 … BA_G], B` (G = `groups.count()`), and the base sequence still has
/// `2d` dimensions for the `d` factors. Equal to `SALib.sample.sobol.sample(problem, n,
/// calc_second_order=…, scramble=False, skip_values=saltelli_skip(n))` with `problem["groups"]`
/// the labels of `groups`. Analyse it with [`crate::sobol_analyze`] and `d = groups.count()`.
pub fn saltelli_groups(n: usize, groups: &Groups, second_order: bool) -> Result<SaltelliDesign, GsaError> {
    let d = groups.factors();
    if d > SALTELLI_MAX_FACTORS {
        return Err(invalid("groups", d, "at most 128 factors (the base sequence has 2d ≤ 256 dimensions)"));
    }
    build(n, &groups.of_factor, groups.count(), second_order, Some(groups.clone()))
}

/// The design of `of_factor.len()` factors where factor `j` belongs to effect `of_factor[j]`.
fn build(
    n: usize,
    of_factor: &[usize],
    effects: usize,
    second_order: bool,
    groups: Option<Groups>,
) -> Result<SaltelliDesign, GsaError> {
    if n == 0 {
        return Err(invalid("n", n, "at least 1 (a power of two for Sobol balance)"));
    }
    let d = of_factor.len();
    let skip = saltelli_skip(n);
    let base = SobolSequence::new(2 * d)?.points(skip, n)?;
    let block = rows_per_base(effects, second_order);
    let mut points = Matrix::zeros(n * block, d);
    let mut rows = Vec::with_capacity(n * block);
    for i in 0..n {
        let (a, b) = base.row(i).split_at(d);
        let mut r = i * block;
        let mut push = |role: Role, values: &[f64], swap: Option<(usize, &[f64])>| {
            let row = points.row_mut(r);
            row.copy_from_slice(values);
            if let Some((g, other)) = swap {
                for (j, x) in row.iter_mut().enumerate() {
                    if of_factor[j] == g {
                        *x = other[j];
                    }
                }
            }
            rows.push(SaltelliRow { base: i, role });
            r += 1;
        };
        push(Role::A, a, None);
        for g in 0..effects {
            push(Role::AB(g), a, Some((g, b)));
        }
        if second_order {
            for g in 0..effects {
                push(Role::BA(g), b, Some((g, a)));
            }
        }
        push(Role::B, b, None);
    }
    Ok(SaltelliDesign { points, rows, n, d, second_order, skip, groups })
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
    fn grouped_rows_swap_whole_groups() {
        let groups = Groups::from_labels(&["b", "a", "b", "c"]).unwrap();
        assert_eq!((groups.count(), groups.factors()), (3, 4));
        assert_eq!(groups.names(), ["b", "a", "c"]);
        assert_eq!((groups.group_of(2), groups.members(0)), (0, vec![0, 2]));
        let s = saltelli_groups(4, &groups, true).unwrap();
        assert_eq!(s.effects(), 3);
        assert_eq!(s.points.rows(), 4 * rows_per_base(3, true));
        let base = SobolSequence::new(8).unwrap().points(16, 4).unwrap();
        for (r, row) in s.rows.iter().enumerate() {
            let (a, b) = base.row(row.base).split_at(4);
            let want: Vec<f64> = match row.role {
                Role::A => a.to_vec(),
                Role::B => b.to_vec(),
                Role::AB(g) => (0..4).map(|k| if groups.group_of(k) == g { b[k] } else { a[k] }).collect(),
                Role::BA(g) => (0..4).map(|k| if groups.group_of(k) == g { a[k] } else { b[k] }).collect(),
            };
            assert_eq!(s.points.row(r), want.as_slice(), "row {r} {}", row.role);
        }
        // One group per factor, in factor order, is the ungrouped design.
        let singletons = Groups::from_labels(&["x", "y", "z"]).unwrap();
        assert_eq!(saltelli_groups(8, &singletons, false).unwrap().points, saltelli(8, 3, false).unwrap().points);
        assert!(matches!(Groups::from_labels(&["g", "g"]), Err(GsaError::InvalidArgument { name: "groups", .. })));
        assert!(matches!(Groups::from_labels::<&str>(&[]), Err(GsaError::InvalidArgument { name: "groups", .. })));
    }

    #[test]
    fn rejects_bad_sizes() {
        assert!(matches!(saltelli(0, 2, false), Err(GsaError::InvalidArgument { name: "n", .. })));
        assert!(matches!(saltelli(8, 0, false), Err(GsaError::InvalidArgument { name: "d", .. })));
        assert!(matches!(saltelli(8, 129, false), Err(GsaError::InvalidArgument { name: "d", .. })));
        assert!(saltelli(8, 128, true).is_ok());
    }
}
