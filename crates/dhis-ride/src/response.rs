//! Frequency response of a [`LinearModel`] from one eigendecomposition.
//!
//! With A = V Λ V⁻¹ and a road input z_g = e q, ż_g = jω e q, every output is a sum of
//! partial fractions: H_o(jω) = Σ_k R_ok / (jω − λ_k) + c_o + jω s_o, where
//! R_ok = (C V)_ok [V⁻¹ (B_z + λ_k B_ż) e]_k, c_o = (C B_ż e + D_z e)_o and s_o = (D_ż e)_o
//! (using jω/(jω − λ) = 1 + λ/(jω − λ)). The decomposition is done once; each frequency then
//! costs one reciprocal per eigenvalue, shared by all outputs of an input direction. For a real
//! input the residues of a conjugate pole pair are conjugate, so each pair is evaluated as one
//! real second-order term (2 Re R jω − 2 Re(R λ̄)) / ((jω − λ)(jω − λ̄)): one reciprocal per pair.
//!
//! The vehicle is left-right symmetric, so A splits into an even block (heave, pitch) and an
//! odd block (lateral, yaw, roll) in the mirror basis of [`LinearModel::parity_basis`]. Each
//! block is decomposed on its own (a quarter of the work of the whole), an even input (pure
//! bounce or pitch) excites only the even block's poles, and an output of the other parity is
//! exactly zero. The split is used only when the off-block coupling of the computed A is at
//! rounding level; otherwise, and when the eigenvectors are ill-conditioned, the response
//! falls back to the whole matrix or to one dense LU solve per frequency.

use std::ops::Range;

use faer::linalg::solvers::Solve;
use faer::{Mat, c64};

use crate::eigen;
use crate::linear::{LinearModel, Output};

/// Eigenvector condition number (Frobenius estimate) above which the dense path is used.
const MAX_CONDITION: f64 = 1e9;

/// Off-block coupling of the mirror-basis A, relative to its largest entry, still treated as
/// rounding (the finite differences leave about 1e-12).
const MAX_ASYMMETRY: f64 = 1e-9;

/// Why a frequency response cannot be formed.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum ResponseError {
    /// The eigenvalue iteration of A did not converge.
    #[error("eigendecomposition of the linearised model did not converge")]
    Eigen,
    /// A has an eigenvalue with non-negative real part: no stationary response exists.
    #[error("the linearised model is not asymptotically stable (eigenvalue {re:.4e} {im:+.4e}i)")]
    Unstable {
        /// Real part, 1/s.
        re: f64,
        /// Imaginary part, rad/s.
        im: f64,
    },
}

fn complex(m: &Mat<f64>) -> Mat<c64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0))
}

/// A model prepared for fast evaluation at many frequencies.
pub struct FrequencyResponse {
    lin: LinearModel,
    modal: Option<Modal>,
}

/// One diagonal block of A in the parity basis, decomposed, in the real form of
/// [`crate::eigen`]: position k holds a real eigenvalue (`lambda[k].im == 0`, real eigenvector
/// in column k of `v`) or starts a conjugate pair (`lambda[k].im > 0`; the eigenvector of
/// `lambda[k]` is column k + i column k + 1, `lambda[k + 1]` is the conjugate). Every complex
/// eigenvector has unit 2-norm.
struct Block {
    /// Rows of the block in the parity basis.
    range: Range<usize>,
    /// Mirror parity of the block's motions, when A was split.
    parity: Option<f64>,
    /// Eigenvalues, 1/s (real part) and rad/s (imaginary part).
    lambda: Vec<c64>,
    /// Right eigenvectors in the real form, by columns: component i of vector k at `k n + i`.
    v: Vec<f64>,
    /// Inverse of the real-form V, by rows: entry (k, i) at `k n + i`.
    v_inv: Vec<f64>,
}

struct Modal {
    blocks: Vec<Block>,
    /// C Pᵀ, B_z and B_ż in the parity basis (P B).
    c_p: Mat<f64>,
    b_z_p: Mat<f64>,
    b_zdot_p: Mat<f64>,
    lambda: Vec<c64>,
}

/// The response of selected outputs to one fixed input direction e (a wheel pattern).
#[derive(Clone, Debug)]
pub struct Transfer {
    /// Output rows (see `Output::row`).
    pub outputs: Vec<usize>,
    /// Positions in `outputs` that are not zero by symmetry.
    active: Vec<usize>,
    real_terms: Vec<RealTerm>,
    pair_terms: Vec<PairTerm>,
    constant: Vec<c64>,
    slope: Vec<c64>,
    dense_direction: Option<[f64; 4]>,
}

/// A real pole a with its real residue per active output: r / (jω − a).
#[derive(Clone, Debug)]
struct RealTerm {
    pole: f64,
    residue: Vec<f64>,
}

/// A conjugate pole pair (Re λ, |λ|²) with (p, q) per active output: (p + jωq) / D,
/// D = (|λ|² − ω²) − 2 Re λ ω j.
#[derive(Clone, Debug)]
struct PairTerm {
    re: f64,
    mag2: f64,
    pq: Vec<(f64, f64)>,
}

/// Inverse of the n × n matrix `m` (row-major) in place by Gauss–Jordan elimination with
/// partial pivoting: at 8–9 rows a general LU's set-up costs more than the n³ arithmetic.
/// `false` (and `m` garbage) if singular.
fn invert_in_place(n: usize, m: &mut [f64]) -> bool {
    let mut swaps = [0usize; eigen::MAX_N];
    let mut swaps_heap = Vec::new();
    let swaps: &mut [usize] = if n <= eigen::MAX_N {
        &mut swaps[..n]
    } else {
        swaps_heap.resize(n, 0);
        &mut swaps_heap
    };
    for k in 0..n {
        let mut pivot = k;
        for i in k + 1..n {
            if m[i * n + k].abs() > m[pivot * n + k].abs() {
                pivot = i;
            }
        }
        if m[pivot * n + k] == 0.0 || !m[pivot * n + k].is_finite() {
            return false;
        }
        swaps[k] = pivot;
        if pivot != k {
            for j in 0..n {
                m.swap(pivot * n + j, k * n + j);
            }
        }
        // Row k ← row k / pivot, with the identity's column k taking the eliminated slot.
        let d = 1.0 / m[k * n + k];
        m[k * n + k] = 1.0;
        for x in &mut m[k * n..(k + 1) * n] {
            *x *= d;
        }
        let (before, rest) = m.split_at_mut(k * n);
        let (row_k, after) = rest.split_at_mut(n);
        for row in before.chunks_exact_mut(n).chain(after.chunks_exact_mut(n)) {
            let f = row[k];
            if f != 0.0 {
                row[k] = 0.0;
                for (x, &p) in row.iter_mut().zip(row_k.iter()) {
                    *x -= f * p;
                }
            }
        }
    }
    // Row interchanges of A are column interchanges of A⁻¹, undone in reverse order.
    for k in (0..n).rev() {
        let p = swaps[k];
        if p != k {
            for row in m.chunks_exact_mut(n) {
                row.swap(k, p);
            }
        }
    }
    true
}

/// A decomposed block in the real form (see [`Block`]), with the Frobenius condition
/// estimate ‖V‖_F ‖V⁻¹‖_F of the complex eigenvector matrix.
struct Decomposition {
    lambda: Vec<c64>,
    v: Vec<f64>,
    v_inv: Vec<f64>,
    condition: f64,
}

/// Eigenvalues and real-form eigenvectors (by columns, flat) of the n × n matrix `a(i, j)`:
/// by the stack port of orthes + hqr2 for n ≤ [`eigen::MAX_N`] (every model-derived block;
/// faer's solver costs about 22 µs per 9 × 9 block at this size, the port about 5 µs), by
/// faer's solver above.
fn eigen_real_form(n: usize, a: impl Fn(usize, usize) -> f64) -> Result<(Vec<c64>, Vec<f64>), ResponseError> {
    if n <= eigen::MAX_N {
        let eig = eigen::real_eigen(n, a).map_err(|_| ResponseError::Eigen)?;
        let lambda = (0..n).map(|k| c64::new(eig.wr[k], eig.wi[k])).collect();
        let v = eig.v[..n].iter().flat_map(|col| col[..n].iter().copied()).collect();
        return Ok((lambda, v));
    }
    faer_real_form(&Mat::from_fn(n, n, a))
}

/// faer's eigendecomposition of `a` converted to the real form: the fallback above
/// [`eigen::MAX_N`] and the tests' reference.
fn faer_real_form(a: &Mat<f64>) -> Result<(Vec<c64>, Vec<f64>), ResponseError> {
    let n = a.nrows();
    let eig = a.eigen().map_err(|_| ResponseError::Eigen)?;
    let (s, u) = (eig.S().column_vector(), eig.U());
    let mut lambda = vec![c64::new(0.0, 0.0); n];
    let mut v = vec![0.0; n * n];
    let mut k = 0;
    while k < n {
        if s[k].im == 0.0 || k + 1 == n {
            lambda[k] = c64::new(s[k].re, 0.0);
            for i in 0..n {
                v[k * n + i] = u[(i, k)].re;
            }
            k += 1;
        } else {
            // faer stores a pair as (λ, λ̄) with eigenvectors (u, ū); keep the member with the
            // positive imaginary part first, as the real form wants.
            let sign = if s[k].im > 0.0 { 1.0 } else { -1.0 };
            lambda[k] = c64::new(s[k].re, sign * s[k].im);
            lambda[k + 1] = lambda[k].conj();
            for i in 0..n {
                v[k * n + i] = u[(i, k)].re;
                v[(k + 1) * n + i] = sign * u[(i, k)].im;
            }
            k += 2;
        }
    }
    Ok((lambda, v))
}

/// Positions of the real form: (k, 1) for a real eigenvalue, (k, 2) for a pair.
fn positions(lambda: &[c64]) -> impl Iterator<Item = (usize, usize)> + '_ {
    let mut k = 0;
    std::iter::from_fn(move || {
        (k < lambda.len()).then(|| {
            let width = if lambda[k].im > 0.0 { 2 } else { 1 };
            k += width;
            (k - width, width)
        })
    })
}

/// Eigen-decomposes `a` in the real form (through `solver`), normalises every complex
/// eigenvector to unit 2-norm and inverts the real-form V.
fn decompose_with(
    n: usize,
    solver: impl FnOnce() -> Result<(Vec<c64>, Vec<f64>), ResponseError>,
) -> Result<Decomposition, ResponseError> {
    let (lambda, mut v) = solver()?;
    if let Some(l) = lambda.iter().find(|l| l.re >= 0.0) {
        return Err(ResponseError::Unstable { re: l.re, im: l.im });
    }
    // Unit vectors make the condition estimate independent of the solver's scaling (within
    // √n of the best column scaling, van der Sluis); a pair (u, w) is the one vector u + i w.
    for (k, width) in positions(&lambda) {
        let cols = &mut v[k * n..(k + width) * n];
        let norm2: f64 = cols.iter().map(|x| x * x).sum();
        if norm2 > 0.0 {
            let scale = 1.0 / norm2.sqrt();
            cols.iter_mut().for_each(|x| *x *= scale);
        }
    }
    // V by columns is Vᵀ by rows; invert that and transpose back: (Vᵀ)⁻¹ = (V⁻¹)ᵀ.
    let mut inv_t = v.clone();
    if !invert_in_place(n, &mut inv_t) {
        return Err(ResponseError::Eigen);
    }
    let v_inv: Vec<f64> = (0..n * n).map(|x| inv_t[(x % n) * n + x / n]).collect();
    // Complex V = V_real T with T = [[1, 1], [i, −i]] on each pair, so the rows of the
    // complex V⁻¹ for a pair are (r_k ∓ i r_{k+1}) / 2: their squared norms sum to half those
    // of the real rows. The complex columns are unit, so ‖V‖_F² = n.
    let inv2: f64 = positions(&lambda)
        .map(|(k, width)| {
            let weight = if width == 2 { 0.5 } else { 1.0 };
            weight * v_inv[k * n..(k + width) * n].iter().map(|x| x * x).sum::<f64>()
        })
        .sum();
    let condition = (n as f64 * inv2).sqrt();
    Ok(Decomposition { lambda, v, v_inv, condition })
}

/// [`decompose_with`] the solver of [`eigen_real_form`], or faer's for the tests' reference.
fn decompose(n: usize, a: impl Fn(usize, usize) -> f64, solver: Solver) -> Result<Decomposition, ResponseError> {
    match solver {
        Solver::Port => decompose_with(n, || eigen_real_form(n, a)),
        Solver::Faer => decompose_with(n, || faer_real_form(&Mat::from_fn(n, n, a))),
    }
}

/// Which eigensolver decomposes the blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Solver {
    /// The stack port of orthes + hqr2 (faer's above [`eigen::MAX_N`]).
    Port,
    /// faer's `Mat::eigen` throughout: the tests' independent reference.
    #[cfg_attr(not(test), allow(dead_code))]
    Faer,
}

/// re += c₀ x₀, im += c₁ x₁ elementwise. A function of its own so the slices are distinct
/// arguments: the compiler then knows they do not alias and vectorises the loop (inlined into
/// one function with slices split from one buffer, it stayed scalar).
#[inline(never)]
fn add_scaled(re: &mut [f64], im: &mut [f64], x: [&[f64]; 2], c: [f64; 2]) {
    let n = re.len();
    let (im, x0, x1) = (&mut im[..n], &x[0][..n], &x[1][..n]);
    for j in 0..n {
        re[j] += c[0] * x0[j];
        im[j] += c[1] * x1[j];
    }
}

/// re += p g_re + q wg_re, im += p g_im + q wg_im elementwise, for the reasons of
/// [`add_scaled`]; one pass instead of two saves a load and a store of the accumulators.
#[inline(never)]
fn add_pair(re: &mut [f64], im: &mut [f64], x: [&[f64]; 4], c: [f64; 2]) {
    let n = re.len();
    let (im, g_re, g_im, wg_re, wg_im) = (&mut im[..n], &x[0][..n], &x[1][..n], &x[2][..n], &x[3][..n]);
    let [p, q] = c;
    for j in 0..n {
        re[j] += p * g_re[j] + q * wg_re[j];
        im[j] += p * g_im[j] + q * wg_im[j];
    }
}

/// Parity of a wheel pattern under the mirror (wheels 1↔2, 3↔4), if it has one.
fn pattern_parity(e: [f64; 4]) -> Option<f64> {
    let mirrored = [e[1], e[0], e[3], e[2]];
    if mirrored == e {
        Some(1.0)
    } else if mirrored.iter().zip(&e).all(|(m, v)| *m == -v) {
        Some(-1.0)
    } else {
        None
    }
}

impl FrequencyResponse {
    /// Decomposes the state matrix once (per parity block when the model is symmetric).
    pub fn new(lin: LinearModel) -> Result<Self, ResponseError> {
        Self::with_solver(lin, Solver::Port)
    }

    /// [`FrequencyResponse::new`] with every block decomposed by faer's `Mat::eigen`: the
    /// tests' independent reference for the port.
    #[cfg(test)]
    pub(crate) fn with_faer(lin: LinearModel) -> Result<Self, ResponseError> {
        Self::with_solver(lin, Solver::Faer)
    }

    /// [`FrequencyResponse::new`] with the blocks decomposed by `solver`.
    fn with_solver(lin: LinearModel, solver: Solver) -> Result<Self, ResponseError> {
        let n = lin.n();
        let split = lin.parity_basis().and_then(|basis| {
            let a_p = basis.similar(&lin.a);
            let ne = basis.n_even;
            let mut scale: f64 = 0.0;
            let mut coupling: f64 = 0.0;
            for i in 0..n {
                for j in 0..n {
                    scale = scale.max(a_p[(i, j)].abs());
                    if (i < ne) != (j < ne) {
                        coupling = coupling.max(a_p[(i, j)].abs());
                    }
                }
            }
            (coupling <= MAX_ASYMMETRY * scale && ne > 0 && ne < n).then_some((basis, a_p))
        });
        let (a_p, c_p, b_z_p, b_zdot_p, ranges) = match split {
            Some((basis, a_p)) => {
                let ne = basis.n_even;
                let (c, bz, bzd) = (basis.right(&lin.c), basis.left(&lin.b_z), basis.left(&lin.b_zdot));
                (a_p, c, bz, bzd, vec![(0..ne, Some(1.0)), (ne..n, Some(-1.0))])
            }
            None => (lin.a.clone(), lin.c.clone(), lin.b_z.clone(), lin.b_zdot.clone(), vec![(0..n, None)]),
        };
        let mut blocks = Vec::with_capacity(ranges.len());
        let mut condition: f64 = 0.0;
        for (range, parity) in ranges {
            let r0 = range.start;
            let Decomposition { lambda, v, v_inv, condition: c } =
                decompose(range.len(), |i, j| a_p[(r0 + i, r0 + j)], solver)?;
            condition = condition.max(c);
            blocks.push(Block { range, parity, lambda, v, v_inv });
        }
        let lambda = blocks.iter().flat_map(|b| b.lambda.iter().copied()).collect();
        let modal = (condition.is_finite() && condition < MAX_CONDITION).then_some(Modal {
            blocks,
            c_p,
            b_z_p,
            b_zdot_p,
            lambda,
        });
        Ok(Self { lin, modal })
    }

    /// The linear model behind the response.
    pub fn linear(&self) -> &LinearModel {
        &self.lin
    }

    /// Eigenvalues of A (empty on the dense fallback path).
    pub fn eigenvalues(&self) -> &[c64] {
        self.modal.as_ref().map_or(&[], |m| &m.lambda)
    }

    /// Whether the modal (fast) path is in use.
    pub fn is_modal(&self) -> bool {
        self.modal.is_some()
    }

    /// Whether A was split into its mirror-even and mirror-odd blocks.
    pub fn is_split_by_parity(&self) -> bool {
        self.modal.as_ref().is_some_and(|m| m.blocks.len() == 2)
    }

    /// Prepares the response of `outputs` to the wheel pattern `e` (road input e q(t)).
    pub fn transfer(&self, outputs: &[usize], e: [f64; 4]) -> Transfer {
        let lin = &self.lin;
        let dot = |m: &Mat<f64>, o: usize| (0..4).map(|w| m[(o, w)] * e[w]).sum::<f64>();
        // (C B_ż e)_o, the direct part that the jω/(jω − λ) split leaves behind.
        let bzd_e: Vec<f64> = (0..lin.n()).map(|i| dot(&lin.b_zdot, i)).collect();
        let cbzd = |o: usize| (0..lin.n()).map(|i| lin.c[(o, i)] * bzd_e[i]).sum::<f64>();
        let Some(m) = &self.modal else {
            return Transfer {
                outputs: outputs.to_vec(),
                active: Vec::new(),
                real_terms: Vec::new(),
                pair_terms: Vec::new(),
                constant: outputs.iter().map(|&o| c64::new(cbzd(o) + dot(&lin.d_z, o), 0.0)).collect(),
                slope: outputs.iter().map(|&o| c64::new(0.0, dot(&lin.d_zdot, o))).collect(),
                dense_direction: Some(e),
            };
        };
        let input_parity = if m.blocks.len() == 2 { pattern_parity(e) } else { None };
        // An output of the other parity than the input is exactly zero.
        let zero_by_symmetry = |o: usize| {
            let parity = Output::ALL.iter().find(|x| x.row() == o).and_then(|x| x.parity());
            matches!((input_parity, parity), (Some(a), Some(b)) if a != b)
        };
        let active: Vec<usize> = (0..outputs.len()).filter(|&i| !zero_by_symmetry(outputs[i])).collect();
        let mut real_terms = Vec::new();
        let mut pair_terms = Vec::new();
        // An input of known parity excites only the block of that parity.
        for b in m.blocks.iter().filter(|b| input_parity.is_none() || b.parity == input_parity) {
            let nb = b.range.len();
            // V⁻¹ P B e in the real form.
            let input = |bm: &Mat<f64>| -> Vec<f64> {
                let be: Vec<f64> = b.range.clone().map(|i| (0..4).map(|w| bm[(i, w)] * e[w]).sum()).collect();
                b.v_inv.chunks_exact(nb).map(|row| row.iter().zip(&be).map(|(x, y)| x * y).sum()).collect()
            };
            let (yz, yzd) = (input(&m.b_z_p), input(&m.b_zdot_p));
            // C Pᵀ V per active output, real form.
            let cv: Vec<Vec<f64>> = active
                .iter()
                .map(|&i| {
                    let row = outputs[i];
                    let c: Vec<f64> = b.range.clone().map(|j| m.c_p[(row, j)]).collect();
                    b.v.chunks_exact(nb).map(|col| col.iter().zip(&c).map(|(x, y)| x * y).sum()).collect()
                })
                .collect();
            let mut k = 0;
            while k < nb {
                let l = b.lambda[k];
                if l.im > 0.0 {
                    // The pair's upper member: its row of the complex V⁻¹ is (r_k − i r_{k+1}) / 2
                    // and its eigenvector column k + i column k + 1. The partner's residue is the
                    // conjugate because A, B, C and e are real.
                    let w_k = c64::new(yz[k], -yz[k + 1]) * 0.5 + l * c64::new(yzd[k], -yzd[k + 1]) * 0.5;
                    let pq = cv
                        .iter()
                        .map(|c| {
                            let r = c64::new(c[k], c[k + 1]) * w_k;
                            (-2.0 * (r * l.conj()).re, 2.0 * r.re)
                        })
                        .collect();
                    pair_terms.push(PairTerm { re: l.re, mag2: l.norm_sqr(), pq });
                    k += 2;
                } else {
                    let w_k = yz[k] + l.re * yzd[k];
                    let residue = cv.iter().map(|c| c[k] * w_k).collect();
                    real_terms.push(RealTerm { pole: l.re, residue });
                    k += 1;
                }
            }
        }
        let zero = c64::new(0.0, 0.0);
        let constant =
            (0..outputs.len())
                .map(|i| {
                    if active.contains(&i) { c64::new(cbzd(outputs[i]) + dot(&lin.d_z, outputs[i]), 0.0) } else { zero }
                })
                .collect();
        let slope = (0..outputs.len())
            .map(|i| if active.contains(&i) { c64::new(0.0, dot(&lin.d_zdot, outputs[i])) } else { zero })
            .collect();
        Transfer { outputs: outputs.to_vec(), active, real_terms, pair_terms, constant, slope, dense_direction: None }
    }

    /// Responses of `t`'s outputs at every angular frequency of `w_rad_s`: `out[i][j]` is output
    /// `t.outputs[i]` at `w_rad_s[j]`. Terms outermost and frequencies innermost, so the inner
    /// loops are long, branch-free and vectorise.
    pub fn evaluate_grid(&self, t: &Transfer, w_rad_s: &[f64], out: &mut Vec<Vec<c64>>) {
        let nf = w_rad_s.len();
        out.resize_with(t.outputs.len(), Vec::new);
        for (i, row) in out.iter_mut().enumerate() {
            row.clear();
            row.extend(w_rad_s.iter().map(|&w| t.constant[i] + t.slope[i] * w));
        }
        if let Some(e) = t.dense_direction {
            for (j, &w) in w_rad_s.iter().enumerate() {
                let h = self.dense(w / (2.0 * std::f64::consts::PI));
                for (i, &o) in t.outputs.iter().enumerate() {
                    out[i][j] = (0..4).map(|k| h[(o, k)] * e[k]).sum();
                }
            }
            return;
        }
        let mut g = vec![c64::new(0.0, 0.0); nf];
        for RealTerm { pole: a, residue: r } in &t.real_terms {
            for (gj, &w) in g.iter_mut().zip(w_rad_s) {
                let d = 1.0 / (a * a + w * w);
                *gj = c64::new(-a * d, -w * d);
            }
            for (&i, &ri) in t.active.iter().zip(r) {
                for (o, gj) in out[i].iter_mut().zip(&g) {
                    *o += gj * ri;
                }
            }
        }
        for PairTerm { re: a, mag2, pq } in &t.pair_terms {
            for (gj, &w) in g.iter_mut().zip(w_rad_s) {
                let (dr, di) = (mag2 - w * w, -2.0 * a * w);
                let inv = 1.0 / (dr * dr + di * di);
                *gj = c64::new(dr * inv, -di * inv);
            }
            for (&i, &(p, q)) in t.active.iter().zip(pq) {
                for ((o, gj), &w) in out[i].iter_mut().zip(&g).zip(w_rad_s) {
                    *o += c64::new(p, q * w) * gj;
                }
            }
        }
    }

    /// Weighted energies Σ_j weight_i[j] |H_i(jω_j)|² of every output i of `t` over the grid
    /// `w_rad_s` (rad/s), `weight(i)` giving output i's weights (one per frequency); the
    /// integrand of a ride σ² without forming the responses.
    ///
    /// The same partial fractions as [`FrequencyResponse::evaluate_grid`], with real and
    /// imaginary parts in separate arrays and each term's 1/D shared by the outputs, so the
    /// inner loops are plain multiply-adds over frequency that vectorise; the zero-by-symmetry
    /// outputs are skipped. Evaluating 3 modes this way costs about a third of forming the
    /// complex responses and their magnitudes.
    pub fn weighted_energy<'w>(&self, t: &Transfer, w_rad_s: &[f64], weight: impl Fn(usize) -> &'w [f64]) -> Vec<f64> {
        let mut energy = vec![0.0; t.outputs.len()];
        if t.dense_direction.is_some() {
            let mut out = Vec::new();
            self.evaluate_grid(t, w_rad_s, &mut out);
            for (i, row) in out.iter().enumerate() {
                energy[i] = row.iter().zip(weight(i)).map(|(h, w)| h.norm_sqr() * w).sum();
            }
            return energy;
        }
        let nf = w_rad_s.len();
        let na = t.active.len();
        // re, im per active output, then the term scratch g (1/D) and ω g.
        let mut buf = vec![0.0; (2 * na + 4) * nf];
        let (acc, scratch) = buf.split_at_mut(2 * na * nf);
        let (g_re, rest) = scratch.split_at_mut(nf);
        let (g_im, rest) = rest.split_at_mut(nf);
        let (wg_re, wg_im) = rest.split_at_mut(nf);
        for (a, &i) in t.active.iter().enumerate() {
            let (re, im) = acc[2 * a * nf..2 * (a + 1) * nf].split_at_mut(nf);
            let (c, sl) = (t.constant[i], t.slope[i]);
            for ((r, m), &w) in re.iter_mut().zip(im.iter_mut()).zip(w_rad_s) {
                *r = c.re + sl.re * w;
                *m = c.im + sl.im * w;
            }
        }
        for RealTerm { pole: p, residue } in &t.real_terms {
            // 1 / (jω − p) = (−p − jω) / (p² + ω²).
            for ((gr, gi), &w) in g_re.iter_mut().zip(g_im.iter_mut()).zip(w_rad_s) {
                let d = 1.0 / (p * p + w * w);
                *gr = -p * d;
                *gi = -w * d;
            }
            for (a, &r) in residue.iter().enumerate() {
                let (re, im) = acc[2 * a * nf..2 * (a + 1) * nf].split_at_mut(nf);
                add_scaled(re, im, [g_re, g_im], [r, r]);
            }
        }
        for PairTerm { re: a, mag2, pq } in &t.pair_terms {
            // (p + jωq) / D with D = (|λ|² − ω²) − 2 Re λ ω j: g = 1/D shared, then
            // p g + q (jω g) per output.
            for ((((gr, gi), wr), wi), &w) in
                g_re.iter_mut().zip(g_im.iter_mut()).zip(wg_re.iter_mut()).zip(wg_im.iter_mut()).zip(w_rad_s)
            {
                let (dr, di) = (mag2 - w * w, -2.0 * a * w);
                let inv = 1.0 / (dr * dr + di * di);
                *gr = dr * inv;
                *gi = -di * inv;
                // jω g = −ω g_im + j ω g_re.
                *wr = -w * *gi;
                *wi = w * *gr;
            }
            for (k, &(p, q)) in pq.iter().enumerate() {
                let (re, im) = acc[2 * k * nf..2 * (k + 1) * nf].split_at_mut(nf);
                add_pair(re, im, [g_re, g_im, wg_re, wg_im], [p, q]);
            }
        }
        for (a, &i) in t.active.iter().enumerate() {
            let (re, im) = acc[2 * a * nf..2 * (a + 1) * nf].split_at(nf);
            energy[i] = re.iter().zip(im).zip(weight(i)).map(|((x, y), w)| (x * x + y * y) * w).sum();
        }
        energy
    }

    /// The full wheel-to-output transfer matrix at `f_hz` (13 × 4) by a dense complex solve of
    /// (jωI − A) X = B_z + jω B_ż on the unsplit A. Independent of the eigendecomposition: the
    /// tests compare the two, and it serves as the fallback.
    pub fn dense(&self, f_hz: f64) -> Mat<c64> {
        let lin = &self.lin;
        let n = lin.n();
        let jw = c64::new(0.0, 2.0 * std::f64::consts::PI * f_hz);
        let shifted =
            Mat::from_fn(n, n, |i, j| if i == j { jw } else { c64::new(0.0, 0.0) } - c64::new(lin.a[(i, j)], 0.0));
        let rhs = Mat::from_fn(n, 4, |i, w| c64::new(lin.b_z[(i, w)], 0.0) + jw * lin.b_zdot[(i, w)]);
        let x = shifted.partial_piv_lu().solve(&rhs);
        let direct = Mat::from_fn(lin.c.nrows(), 4, |o, w| c64::new(lin.d_z[(o, w)], 0.0) + jw * lin.d_zdot[(o, w)]);
        &complex(&lin.c) * &x + direct
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dhis_model::{Model, Params, Suspension};

    #[test]
    fn weighted_energy_matches_dense_solves() {
        // Σ_j w_j |H(jω_j)|² from the partial fractions against one LU solve per frequency on
        // the unsplit A (independent of any eigendecomposition), with uneven weights.
        let rows: Vec<usize> = Output::ALL.iter().map(|o| o.row()).collect();
        let f_hz: Vec<f64> = (0..60).map(|i| 0.5 * 1.09f64.powi(i)).collect();
        let w_rad_s: Vec<f64> = f_hz.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
        let weights: Vec<Vec<f64>> =
            (0..rows.len()).map(|i| (0..f_hz.len()).map(|j| 1.0 + ((i * 7 + j * 3) % 5) as f64).collect()).collect();
        for s in Suspension::ALL {
            let fr =
                FrequencyResponse::new(LinearModel::new(&Model::new(&Params::default(), s).unwrap()).unwrap()).unwrap();
            let dense: Vec<Mat<c64>> = f_hz.iter().map(|&f| fr.dense(f)).collect();
            for e in [[1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 1.0, -1.0], [1.0, 1.0, -1.0, -1.0], [0.0, 1.0, 0.0, 0.0]] {
                let t = fr.transfer(&rows, e);
                let energy = fr.weighted_energy(&t, &w_rad_s, |i| &weights[i]);
                for (i, &o) in rows.iter().enumerate() {
                    let reference: f64 = dense
                        .iter()
                        .zip(&weights[i])
                        .map(|(d, w)| (0..4).map(|k| d[(o, k)] * e[k]).sum::<c64>().norm_sqr() * w)
                        .sum();
                    let scale: f64 = dense
                        .iter()
                        .zip(&weights[i])
                        .map(|(d, w)| (0..4).map(|k| d[(o, k)].norm()).fold(0.0, f64::max).powi(2) * w)
                        .sum();
                    assert!((energy[i] - reference).abs() <= 1e-9 * scale, "{s} {e:?} output {o}");
                }
            }
        }
    }
}
