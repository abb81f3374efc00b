//! Eigendecomposition of a small real nonsymmetric matrix (n ≤ [`MAX_N`]) on stack storage.
//!
//! A port of the classic real algorithm as in EISPACK and JAMA's `EigenvalueDecomposition`
//! (Martin and Wilkinson, Handbook for Automatic Computation, Vol. II): `orthes` reduces A to
//! upper Hessenberg form by Householder similarities and accumulates the orthogonal transform;
//! `hqr2` runs Francis double-shift QR on the real Hessenberg matrix (with Wilkinson's and
//! MATLAB's exceptional shifts) to the real quasi-triangular Schur form, back-substitutes for
//! the eigenvectors of that form and transforms them back.
//!
//! Why not faer's `Mat::eigen`: its general machinery (blocked Hessenberg reduction,
//! multishift QR, workspace queries, heap buffers) costs about 22 µs per 9 × 9 parity block of
//! the ride model, where the arithmetic is a few thousand flops; this port takes about 5 µs
//! per block. faer's solver stays the reference of the tests and the fallback above
//! [`MAX_N`].
//!
//! The result is in the real form: eigenvalue j is `wr[j] + i wi[j]`; a real eigenvalue
//! (`wi[j] == 0`) has the real eigenvector in column j of `v`; a conjugate pair occupies two
//! adjacent positions j, j + 1 with `wi[j] > 0`, `wi[j + 1] = −wi[j]`, and the eigenvector of
//! `wr[j] + i wi[j]` is `v[j] + i v[j + 1]` (its partner's is the conjugate). `v` is stored
//! by columns (`v[j][i]` is component i of vector j) so the QR sweeps update contiguous
//! memory. The eigenvectors are not normalised.

// The port keeps the Algol's index loops where they touch two rows or a row and a column at
// once, so it reads line by line against EISPACK/JAMA; the hot sweeps use slices.
#![allow(clippy::needless_range_loop)]

/// Largest matrix handled on the stack: the ride model has at most 21 − 3 = 18 states.
pub const MAX_N: usize = 18;

/// A square matrix on the stack, row-major (`m[row][col]`); only the leading n × n is used.
pub type Square = [[f64; MAX_N]; MAX_N];

/// The QR iteration did not converge within its iteration cap, or A was not finite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NoConvergence;

/// Eigenvalues and right eigenvectors of a real matrix in the real form (module docs).
#[derive(Clone, Debug)]
pub struct RealEigen {
    /// Real parts of the eigenvalues (units of A, e.g. 1/s for a state matrix).
    pub wr: [f64; MAX_N],
    /// Imaginary parts of the eigenvalues (units of A, e.g. rad/s); positive first in a pair.
    pub wi: [f64; MAX_N],
    /// Right eigenvectors in the real form, stored by columns: `v[j][i]` is component i of
    /// vector j.
    pub v: Square,
}

/// Iterations allowed per eigenvalue (or pair) before giving up: LAPACK's `dlahqr` allows
/// 30 · max(10, n); at n ≤ 18 a well-posed matrix needs 2–4.
fn iteration_cap(n: usize) -> usize {
    30 * n.max(10)
}

/// Eigen-decomposes the n × n matrix whose entries `a(i, j)` are given.
///
/// Errors with [`NoConvergence`] if an entry is not finite or the QR iteration exceeds its
/// cap; never panics for n ≤ [`MAX_N`] (`n` above it is a caller error and panics).
pub fn real_eigen(n: usize, a: impl Fn(usize, usize) -> f64) -> Result<RealEigen, NoConvergence> {
    real_eigen_capped(n, a, iteration_cap(n))
}

/// [`real_eigen`] with an explicit iteration cap per eigenvalue (the tests force a failure).
pub(crate) fn real_eigen_capped(
    n: usize,
    a: impl Fn(usize, usize) -> f64,
    max_iter: usize,
) -> Result<RealEigen, NoConvergence> {
    assert!(n <= MAX_N, "real_eigen: n = {n} above MAX_N = {MAX_N}");
    let mut h: Square = [[0.0; MAX_N]; MAX_N];
    let mut out = RealEigen { wr: [0.0; MAX_N], wi: [0.0; MAX_N], v: [[0.0; MAX_N]; MAX_N] };
    for (i, row) in h.iter_mut().enumerate().take(n) {
        for (j, x) in row.iter_mut().enumerate().take(n) {
            *x = a(i, j);
            if !x.is_finite() {
                return Err(NoConvergence);
            }
        }
    }
    if n == 0 {
        return Ok(out);
    }
    let scale = balance(n, &mut h);
    orthes(n, &mut h, &mut out.v);
    hqr2(n, &mut h, &mut out, max_iter)?;
    for col in out.v.iter_mut().take(n) {
        for (x, f) in col[..n].iter_mut().zip(&scale) {
            *x *= f;
        }
    }
    Ok(out)
}

/// Balances `h` by an exact diagonal similarity D⁻¹ H D with powers of two (EISPACK's
/// `balanc` without the permutations) and returns D: row and column norms of similar size
/// make the QR deflation tests and the rounding relative to the matrix, not its largest
/// entries (the state matrix mixes positions, velocities and pressures).
fn balance(n: usize, h: &mut Square) -> [f64; MAX_N] {
    const RADIX: f64 = 2.0;
    let mut scale = [1.0; MAX_N];
    // Each pass changes some scale by at least a factor 2, and the norms bound how far it
    // can go; the cap only guards against a cycle by rounding.
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..n).filter(|&j| j != i) {
                c += h[j][i].abs();
                r += h[i][j].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c >= g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                converged = false;
                scale[i] *= f;
                let g = 1.0 / f;
                for x in &mut h[i][..n] {
                    *x *= g;
                }
                for row in h.iter_mut().take(n) {
                    row[i] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    scale
}

/// Householder reduction of `h` to upper Hessenberg form, H ← Qᵀ H Q, with Q accumulated in
/// `v` by columns (Algol's `orthes` and `ortran`). Clears the Householder vectors left below the
/// subdiagonal so the rest can read `h` as a plain Hessenberg matrix.
fn orthes(n: usize, h: &mut Square, v: &mut Square) {
    let high = n - 1;
    let mut ort = [0.0; MAX_N];
    for m in 1..high {
        // Scaling the column guards the sum of squares against under- and overflow.
        let scale: f64 = (m..=high).map(|i| h[i][m - 1].abs()).sum();
        if scale == 0.0 {
            continue;
        }
        let mut hh = 0.0;
        for i in (m..=high).rev() {
            ort[i] = h[i][m - 1] / scale;
            hh += ort[i] * ort[i];
        }
        let g = if ort[m] > 0.0 { -hh.sqrt() } else { hh.sqrt() };
        hh -= ort[m] * g;
        ort[m] -= g;
        // H = (I − u uᵀ / hh) H (I − u uᵀ / hh).
        for j in m..n {
            let f = (m..=high).rev().map(|i| ort[i] * h[i][j]).sum::<f64>() / hh;
            for i in m..=high {
                h[i][j] -= f * ort[i];
            }
        }
        for row in h.iter_mut().take(high + 1) {
            let f = (m..=high).rev().map(|j| ort[j] * row[j]).sum::<f64>() / hh;
            for j in m..=high {
                row[j] -= f * ort[j];
            }
        }
        ort[m] *= scale;
        h[m][m - 1] = scale * g;
    }
    for (i, col) in v.iter_mut().enumerate().take(n) {
        col[..n].fill(0.0);
        col[i] = 1.0;
    }
    for m in (1..high).rev() {
        if h[m][m - 1] == 0.0 {
            continue;
        }
        for i in m + 1..=high {
            ort[i] = h[i][m - 1];
        }
        for col in v.iter_mut().take(high + 1).skip(m) {
            let g = (m..=high).map(|i| ort[i] * col[i]).sum::<f64>();
            // Double division avoids possible underflow.
            let g = (g / ort[m]) / h[m][m - 1];
            for i in m..=high {
                col[i] += g * ort[i];
            }
        }
    }
    for (i, row) in h.iter_mut().enumerate().take(n).skip(2) {
        row[..i - 1].fill(0.0);
    }
}

/// Complex division (xr + i xi) / (yr + i yi), scaled against overflow (Smith's method).
fn cdiv(xr: f64, xi: f64, yr: f64, yi: f64) -> (f64, f64) {
    if yr.abs() > yi.abs() {
        let r = yi / yr;
        let d = yr + r * yi;
        ((xr + r * xi) / d, (xi - r * xr) / d)
    } else {
        let r = yr / yi;
        let d = yi + r * yr;
        ((r * xr + xi) / d, (r * xi - xr) / d)
    }
}

/// Francis double-shift QR of the Hessenberg `h` to real Schur form, accumulating into
/// `out.v`, then the eigenvectors (Algol's `hqr2`). `h` is destroyed.
fn hqr2(nn: usize, h: &mut Square, out: &mut RealEigen, max_iter: usize) -> Result<(), NoConvergence> {
    let RealEigen { wr: d, wi: e, v } = out;
    let eps = f64::EPSILON;
    let mut exshift = 0.0;
    // r, s and z carry over between back-substitution rows (a 2 × 2 block's lower row sets
    // them for its upper row); the rest are scratch as in the Algol.
    let (mut r, mut s, mut z) = (0.0_f64, 0.0_f64, 0.0_f64);
    let (mut p, mut q, mut w, mut x, mut y);

    let mut norm = 0.0;
    for (i, row) in h.iter().enumerate().take(nn) {
        norm += row[i.saturating_sub(1)..nn].iter().map(|x| x.abs()).sum::<f64>();
    }
    if norm == 0.0 {
        // The zero matrix: every eigenvalue is zero and the identity holds the eigenvectors
        // (the deflation test below compares against eps · norm and would never fire).
        return Ok(());
    }

    // Deflate eigenvalues from the bottom; `top` is one past the active window.
    let mut top = nn;
    let mut iter = 0;
    while top > 0 {
        let n = top - 1;
        // Look for a single small subdiagonal element.
        let mut l = n;
        while l > 0 {
            s = h[l - 1][l - 1].abs() + h[l][l].abs();
            if s == 0.0 {
                s = norm;
            }
            if h[l][l - 1].abs() < eps * s {
                break;
            }
            l -= 1;
        }
        if l == n {
            // One root found.
            h[n][n] += exshift;
            d[n] = h[n][n];
            e[n] = 0.0;
            top -= 1;
            iter = 0;
        } else if l == n - 1 {
            // Two roots found.
            w = h[n][n - 1] * h[n - 1][n];
            p = (h[n - 1][n - 1] - h[n][n]) / 2.0;
            q = p * p + w;
            z = q.abs().sqrt();
            h[n][n] += exshift;
            h[n - 1][n - 1] += exshift;
            x = h[n][n];
            if q >= 0.0 {
                // A real pair: split the 2 × 2 block by a rotation.
                z = if p >= 0.0 { p + z } else { p - z };
                d[n - 1] = x + z;
                d[n] = d[n - 1];
                if z != 0.0 {
                    d[n] = x - w / z;
                }
                e[n - 1] = 0.0;
                e[n] = 0.0;
                x = h[n][n - 1];
                s = x.abs() + z.abs();
                p = x / s;
                q = z / s;
                r = (p * p + q * q).sqrt();
                p /= r;
                q /= r;
                for j in n - 1..nn {
                    z = h[n - 1][j];
                    h[n - 1][j] = q * z + p * h[n][j];
                    h[n][j] = q * h[n][j] - p * z;
                }
                for row in h.iter_mut().take(n + 1) {
                    z = row[n - 1];
                    row[n - 1] = q * z + p * row[n];
                    row[n] = q * row[n] - p * z;
                }
                let (left, right) = v.split_at_mut(n);
                for (a, b) in left[n - 1][..nn].iter_mut().zip(&mut right[0][..nn]) {
                    let t = *a;
                    *a = q * t + p * *b;
                    *b = q * *b - p * t;
                }
            } else {
                // A complex pair; the 2 × 2 block stays.
                d[n - 1] = x + p;
                d[n] = x + p;
                e[n - 1] = z;
                e[n] = -z;
            }
            top -= 2;
            iter = 0;
        } else {
            // No convergence yet: form the shift.
            x = h[n][n];
            y = h[n - 1][n - 1];
            w = h[n][n - 1] * h[n - 1][n];
            // Exceptional shifts break cycles: Wilkinson's ad hoc shift at 10 (and 50, 90 …),
            // MATLAB's at 30 (and 70, 110 …), as in JAMA for the first two.
            if iter % 40 == 10 {
                exshift += x;
                for i in 0..=n {
                    h[i][i] -= x;
                }
                s = h[n][n - 1].abs() + h[n - 1][n - 2].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            if iter % 40 == 30 {
                s = (y - x) / 2.0;
                s = s * s + w;
                if s > 0.0 {
                    s = s.sqrt();
                    if y < x {
                        s = -s;
                    }
                    s = x - w / ((y - x) / 2.0 + s);
                    for i in 0..=n {
                        h[i][i] -= s;
                    }
                    exshift += s;
                    x = 0.964;
                    y = x;
                    w = x;
                }
            }
            iter += 1;
            if iter > max_iter {
                return Err(NoConvergence);
            }

            // Look for two consecutive small subdiagonal elements.
            let mut m = n - 2;
            loop {
                z = h[m][m];
                r = x - z;
                s = y - z;
                p = (r * s - w) / h[m + 1][m] + h[m][m + 1];
                q = h[m + 1][m + 1] - z - r - s;
                r = h[m + 2][m + 1];
                s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                if h[m][m - 1].abs() * (q.abs() + r.abs())
                    < eps * (p.abs() * (h[m - 1][m - 1].abs() + z.abs() + h[m + 1][m + 1].abs()))
                {
                    break;
                }
                m -= 1;
            }
            for i in m + 2..=n {
                h[i][i - 2] = 0.0;
                if i > m + 2 {
                    h[i][i - 3] = 0.0;
                }
            }

            // Double QR step on rows l..=n and columns m..=n.
            for k in m..n {
                let notlast = k != n - 1;
                if k != m {
                    p = h[k][k - 1];
                    q = h[k + 1][k - 1];
                    r = if notlast { h[k + 2][k - 1] } else { 0.0 };
                    x = p.abs() + q.abs() + r.abs();
                    if x == 0.0 {
                        continue;
                    }
                    p /= x;
                    q /= x;
                    r /= x;
                }
                s = (p * p + q * q + r * r).sqrt();
                if p < 0.0 {
                    s = -s;
                }
                if s == 0.0 {
                    continue;
                }
                if k != m {
                    h[k][k - 1] = -s * x;
                } else if l != m {
                    h[k][k - 1] = -h[k][k - 1];
                }
                p += s;
                x = p / s;
                y = q / s;
                z = r / s;
                q /= p;
                r /= p;
                if notlast {
                    reflect3(h, v, k, n, nn, [x, y, z, q, r]);
                } else {
                    reflect2(h, v, k, n, nn, [x, y, q]);
                }
            }
        }
    }

    // Back-substitute for the eigenvectors of the quasi-triangular form (into h's columns).
    for n in (0..nn).rev() {
        p = d[n];
        q = e[n];
        if q == 0.0 {
            // Real vector.
            let mut l = n;
            h[n][n] = 1.0;
            for i in (0..n).rev() {
                w = h[i][i] - p;
                r = (l..=n).map(|j| h[i][j] * h[j][n]).sum();
                if e[i] < 0.0 {
                    z = w;
                    s = r;
                } else {
                    l = i;
                    if e[i] == 0.0 {
                        h[i][n] = if w != 0.0 { -r / w } else { -r / (eps * norm) };
                    } else {
                        // Solve the real 2 × 2 equations of a complex block above.
                        x = h[i][i + 1];
                        y = h[i + 1][i];
                        q = (d[i] - p) * (d[i] - p) + e[i] * e[i];
                        let t = (x * s - z * r) / q;
                        h[i][n] = t;
                        h[i + 1][n] = if x.abs() > z.abs() { (-r - w * t) / x } else { (-s - y * t) / z };
                    }
                    // Overflow control.
                    let t = h[i][n].abs();
                    if (eps * t) * t > 1.0 {
                        for row in h.iter_mut().take(n + 1).skip(i) {
                            row[n] /= t;
                        }
                    }
                }
            }
        } else if q < 0.0 {
            // Complex vector of the pair (n − 1, n): real part in column n − 1, imaginary
            // part in column n; the last component is i, so the block is triangular there.
            let mut l = n - 1;
            if h[n][n - 1].abs() > h[n - 1][n].abs() {
                h[n - 1][n - 1] = q / h[n][n - 1];
                h[n - 1][n] = -(h[n][n] - p) / h[n][n - 1];
            } else {
                (h[n - 1][n - 1], h[n - 1][n]) = cdiv(0.0, -h[n - 1][n], h[n - 1][n - 1] - p, q);
            }
            h[n][n - 1] = 0.0;
            h[n][n] = 1.0;
            for i in (0..n - 1).rev() {
                let (mut ra, mut sa) = (0.0, 0.0);
                for j in l..=n {
                    ra += h[i][j] * h[j][n - 1];
                    sa += h[i][j] * h[j][n];
                }
                w = h[i][i] - p;
                if e[i] < 0.0 {
                    z = w;
                    r = ra;
                    s = sa;
                } else {
                    l = i;
                    if e[i] == 0.0 {
                        (h[i][n - 1], h[i][n]) = cdiv(-ra, -sa, w, q);
                    } else {
                        // Solve the complex 2 × 2 equations of a complex block above.
                        x = h[i][i + 1];
                        y = h[i + 1][i];
                        let mut vr = (d[i] - p) * (d[i] - p) + e[i] * e[i] - q * q;
                        let vi = (d[i] - p) * 2.0 * q;
                        if vr == 0.0 && vi == 0.0 {
                            vr = eps * norm * (w.abs() + q.abs() + x.abs() + y.abs() + z.abs());
                        }
                        (h[i][n - 1], h[i][n]) = cdiv(x * r - z * ra + q * sa, x * s - z * sa - q * ra, vr, vi);
                        if x.abs() > z.abs() + q.abs() {
                            h[i + 1][n - 1] = (-ra - w * h[i][n - 1] + q * h[i][n]) / x;
                            h[i + 1][n] = (-sa - w * h[i][n] - q * h[i][n - 1]) / x;
                        } else {
                            (h[i + 1][n - 1], h[i + 1][n]) = cdiv(-r - y * h[i][n - 1], -s - y * h[i][n], z, q);
                        }
                    }
                    // Overflow control.
                    let t = h[i][n - 1].abs().max(h[i][n].abs());
                    if (eps * t) * t > 1.0 {
                        for row in h.iter_mut().take(n + 1).skip(i) {
                            row[n - 1] /= t;
                            row[n] /= t;
                        }
                    }
                }
            }
        }
    }

    // Back-transform: V ← V X, X the upper (quasi-)triangular eigenvectors in h. Column j
    // of the product needs columns 0..=j of V, so go from the last column down.
    for j in (0..nn).rev() {
        let (left, right) = v.split_at_mut(j);
        let col = &mut right[0][..nn];
        let xj = h[j][j];
        for c in col.iter_mut() {
            *c *= xj;
        }
        for (k, vk) in left.iter().enumerate() {
            let xk = h[k][j];
            for (c, a) in col.iter_mut().zip(&vk[..nn]) {
                *c += a * xk;
            }
        }
    }
    Ok(())
}

/// Applies the 3-row Householder reflector of one double-shift QR bulge step at rows and
/// columns k, k + 1, k + 2: to rows k..k+3 of `h` from column k on, to columns k..k+3 of `h`
/// down to row min(n, k + 3), and to columns k..k+3 of `v` (by columns). `c` holds
/// (x, y, z, q, r) of the Algol: the reflector is I − (x, y, z)ᵀ (1, q, r).
fn reflect3(h: &mut Square, v: &mut Square, k: usize, n: usize, nn: usize, c: [f64; 5]) {
    let [x, y, z, q, r] = c;
    // Row modification.
    let (top, rest) = h.split_at_mut(k + 1);
    let (mid, bottom) = rest.split_at_mut(1);
    let (h0, h1, h2) = (&mut top[k][k..nn], &mut mid[0][k..nn], &mut bottom[0][k..nn]);
    for ((a, b), d) in h0.iter_mut().zip(h1.iter_mut()).zip(h2.iter_mut()) {
        let p = *a + q * *b + r * *d;
        *a -= p * x;
        *b -= p * y;
        *d -= p * z;
    }
    // Column modification.
    for row in h.iter_mut().take(n.min(k + 3) + 1) {
        let cols = &mut row[k..k + 3];
        let p = x * cols[0] + y * cols[1] + z * cols[2];
        cols[0] -= p;
        cols[1] -= p * q;
        cols[2] -= p * r;
    }
    // Accumulate the transformation.
    let (left, rest) = v.split_at_mut(k + 1);
    let (mid, right) = rest.split_at_mut(1);
    let (v0, v1, v2) = (&mut left[k][..nn], &mut mid[0][..nn], &mut right[0][..nn]);
    for ((a, b), d) in v0.iter_mut().zip(v1.iter_mut()).zip(v2.iter_mut()) {
        let p = x * *a + y * *b + z * *d;
        *a -= p;
        *b -= p * q;
        *d -= p * r;
    }
}

/// The last, 2-row reflector of a double-shift QR sweep at rows and columns k, k + 1 = n:
/// I − (x, y)ᵀ (1, q); as [`reflect3`].
fn reflect2(h: &mut Square, v: &mut Square, k: usize, n: usize, nn: usize, c: [f64; 3]) {
    let [x, y, q] = c;
    let (top, rest) = h.split_at_mut(k + 1);
    let (h0, h1) = (&mut top[k][k..nn], &mut rest[0][k..nn]);
    for (a, b) in h0.iter_mut().zip(h1.iter_mut()) {
        let p = *a + q * *b;
        *a -= p * x;
        *b -= p * y;
    }
    for row in h.iter_mut().take(n + 1) {
        let cols = &mut row[k..k + 2];
        let p = x * cols[0] + y * cols[1];
        cols[0] -= p;
        cols[1] -= p * q;
    }
    let (left, right) = v.split_at_mut(k + 1);
    let (v0, v1) = (&mut left[k][..nn], &mut right[0][..nn]);
    for (a, b) in v0.iter_mut().zip(v1.iter_mut()) {
        let p = x * *a + y * *b;
        *a -= p;
        *b -= p * q;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::SplitMix64;
    use dhis_model::{Model, Suspension};
    use faer::{Mat, c64};

    /// A deterministic uniform generator on [−1, 1): the synthetic road's SplitMix64.
    struct Rng(SplitMix64);

    impl Rng {
        fn next(&mut self) -> f64 {
            2.0 * self.0.next_f64() - 1.0
        }
    }

    fn frobenius(a: &Mat<f64>) -> f64 {
        (0..a.nrows())
            .flat_map(|i| (0..a.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| a[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// The port's eigenvalues and complex eigenvectors (pairs expanded to both members).
    fn port(a: &Mat<f64>) -> (Vec<c64>, Vec<Vec<c64>>) {
        let n = a.nrows();
        let e = real_eigen(n, |i, j| a[(i, j)]).unwrap();
        let mut lambda = Vec::new();
        let mut vectors = Vec::new();
        let mut k = 0;
        while k < n {
            if e.wi[k] == 0.0 {
                lambda.push(c64::new(e.wr[k], 0.0));
                vectors.push((0..n).map(|i| c64::new(e.v[k][i], 0.0)).collect());
                k += 1;
            } else {
                assert!(e.wi[k] > 0.0 && e.wi[k + 1] == -e.wi[k] && e.wr[k + 1] == e.wr[k], "pair layout at {k}");
                let v: Vec<c64> = (0..n).map(|i| c64::new(e.v[k][i], e.v[k + 1][i])).collect();
                lambda.push(c64::new(e.wr[k], e.wi[k]));
                lambda.push(c64::new(e.wr[k], -e.wi[k]));
                vectors.push(v.iter().map(|x| x.conj()).collect());
                vectors.insert(vectors.len() - 1, v);
                k += 2;
            }
        }
        (lambda, vectors)
    }

    /// ‖A v − λ v‖ / (‖A‖_F ‖v‖) of every eigenpair of the port, and the eigenvalue distances
    /// to faer's `Mat::eigen` (each matched to its nearest unused faer eigenvalue), relative
    /// to `|λ|` (`per_eigenvalue`) or to ‖A‖_F.
    fn check(a: &Mat<f64>, what: &str, eig_tol: f64, per_eigenvalue: bool) {
        let n = a.nrows();
        let norm = frobenius(a);
        let (lambda, vectors) = port(a);
        assert_eq!(lambda.len(), n, "{what}");
        for (l, v) in lambda.iter().zip(&vectors) {
            let vn = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
            assert!(vn > 0.0 || n == 0, "{what}: zero eigenvector");
            let res = (0..n)
                .map(|i| ((0..n).map(|j| v[j] * a[(i, j)]).sum::<c64>() - l * v[i]).norm_sqr())
                .sum::<f64>()
                .sqrt();
            assert!(res <= 1e-10 * norm.max(f64::MIN_POSITIVE) * vn || res == 0.0, "{what}: residual {res:e} of {l}");
        }
        let reference: Vec<c64> = a.eigen().unwrap().S().column_vector().iter().copied().collect();
        let mut used = vec![false; n];
        for l in &lambda {
            let (j, d) = (0..n)
                .filter(|&j| !used[j])
                .map(|j| (j, (reference[j] - l).norm()))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap();
            used[j] = true;
            let scale = if per_eigenvalue { l.norm() } else { norm };
            assert!(d <= eig_tol * scale || d == 0.0, "{what}: {l} vs faer {} ({:e})", reference[j], d / scale);
        }
    }

    fn from_rows(rows: &[&[f64]]) -> Mat<f64> {
        Mat::from_fn(rows.len(), rows.len(), |i, j| rows[i][j])
    }

    /// The mirror-even and mirror-odd blocks of every suspension's state matrix, at the
    /// defaults and at both ends and the middle of every Table 3 range.
    fn ride_blocks() -> Vec<(String, Mat<f64>)> {
        let mut out = Vec::new();
        for (label, p) in &crate::test_sets::parameter_sets() {
            for s in Suspension::ALL {
                let lin = crate::LinearModel::new(&Model::new(p, s).unwrap()).unwrap();
                out.push((format!("{label} {s} whole"), lin.a.clone()));
                let basis = lin.parity_basis().unwrap();
                let a = basis.similar(&lin.a);
                let ne = basis.n_even;
                for (lo, hi) in [(0, ne), (ne, lin.n())] {
                    let block = Mat::from_fn(hi - lo, hi - lo, |i, j| a[(lo + i, lo + j)]);
                    out.push((format!("{label} {s} block {lo}..{hi}"), block));
                }
            }
        }
        out
    }

    #[test]
    fn ride_blocks_match_faer_eigenvalues_and_have_small_residuals() {
        for (what, a) in ride_blocks() {
            // Well-separated, well-conditioned poles: each agrees to 1e-10 of its own size.
            check(&a, &what, 1e-10, true);
        }
    }

    #[test]
    fn random_matrices_match_faer() {
        let mut rng = Rng(SplitMix64(7));
        for n in 1..=MAX_N {
            for _ in 0..20 {
                let a = Mat::from_fn(n, n, |_, _| rng.next());
                check(&a, &format!("random {n}"), 1e-10, false);
            }
        }
    }

    #[test]
    fn badly_scaled_matrices_match_faer() {
        // D A D⁻¹ with D over twelve decades (as the ride model mixes metres, m/s and Pa), and
        // a matrix with entries over as many decades: the balancing must undo the first.
        let mut rng = Rng(SplitMix64(11));
        for n in [3, 8, 9, 16, 18] {
            let d: Vec<f64> = (0..n).map(|i| 10f64.powf(12.0 * i as f64 / (n - 1) as f64 - 6.0)).collect();
            let base = Mat::from_fn(n, n, |_, _| rng.next());
            let a = Mat::from_fn(n, n, |i, j| d[i] * base[(i, j)] / d[j]);
            // The similarity leaves the eigenvalues of `base`; compare against faer on it.
            let (lambda, _) = port(&a);
            let reference: Vec<c64> = base.eigen().unwrap().S().column_vector().iter().copied().collect();
            for l in &lambda {
                let d = reference.iter().map(|r| (r - l).norm()).fold(f64::INFINITY, f64::min);
                assert!(d <= 1e-10 * frobenius(&base), "scaled {n}: {l} ({d:e})");
            }
            let graded = Mat::from_fn(n, n, |i, j| rng.next() * 2f64.powi(i as i32 - j as i32));
            check(&graded, &format!("graded {n}"), 1e-10, false);
        }
    }

    #[test]
    fn special_matrices() {
        // 1 × 1, zero, identity, 2 × 2 real and complex pairs, a rotation, triangular ones with
        // repeated eigenvalues (real spectrum), an exact Jordan block and a companion matrix.
        check(&from_rows(&[&[-3.5]]), "1x1", 1e-12, true);
        check(&Mat::zeros(1, 1), "zero 1x1", 0.0, false);
        check(&Mat::zeros(9, 9), "zero 9x9", 0.0, false);
        check(&Mat::identity(7, 7), "identity", 0.0, true);
        check(&from_rows(&[&[1.0, 2.0], &[3.0, 4.0]]), "2x2 real", 1e-12, true);
        check(&from_rows(&[&[-1.0, -5.0], &[2.0, -1.0]]), "2x2 complex", 1e-12, true);
        check(&from_rows(&[&[0.0, -1.0], &[1.0, 0.0]]), "rotation", 1e-12, true);
        check(&from_rows(&[&[2.0, 1.0], &[0.0, 2.0]]), "2x2 Jordan", 1e-12, true);
        // Semisimple repeated eigenvalues 2, 2 and −1, −1 (the zeros above the repeated
        // diagonal pairs keep them non-defective, so they are well determined).
        let triangular = from_rows(&[
            &[2.0, 0.0, 0.5, 3.0, -1.0],
            &[0.0, 2.0, 4.0, -2.0, 0.3],
            &[0.0, 0.0, -1.0, 0.0, 2.0],
            &[0.0, 0.0, 0.0, -1.0, 0.7],
            &[0.0, 0.0, 0.0, 0.0, 5.0],
        ]);
        check(&triangular, "triangular, repeated", 1e-12, false);
        check(&triangular.transpose().to_owned(), "lower triangular, repeated", 1e-12, false);
        let jordan = Mat::from_fn(4, 4, |i, j| {
            if i == j {
                -2.0
            } else if j == i + 1 {
                1.0
            } else {
                0.0
            }
        });
        check(&jordan, "Jordan 4", 1e-12, true);
        // (x + 1)(x + 2)(x + 3)(x + 4)(x + 5): roots −1 … −5, a real-only spectrum.
        let c = [120.0, 274.0, 225.0, 85.0, 15.0];
        let companion = Mat::from_fn(5, 5, |i, j| {
            if i + 1 == j {
                1.0
            } else if i == 4 {
                -c[j]
            } else {
                0.0
            }
        });
        check(&companion, "companion", 1e-10, false);
        let (lambda, _) = port(&companion);
        for k in 1..=5 {
            assert!(lambda.iter().any(|l| (l.re + k as f64).abs() < 1e-10 && l.im == 0.0), "root −{k}: {lambda:?}");
        }
        // A symmetric matrix with a repeated eigenvalue (1, 1, 3 in a rotated basis).
        let s = from_rows(&[&[2.0, 1.0, 0.0], &[1.0, 2.0, 0.0], &[0.0, 0.0, 1.0]]);
        check(&s, "symmetric repeated", 1e-12, true);
    }

    #[test]
    fn nearly_defective_matrices_have_small_residuals() {
        // A Jordan block perturbed by δ at the bottom left: its eigenvalues move by δ^(1/n),
        // so any two backward-stable solvers agree only to about eps^(1/n) relative; the
        // residuals must still be at rounding level.
        for (n, delta) in [(3, 1e-12), (4, 1e-9), (6, 1e-14)] {
            let a = Mat::from_fn(n, n, |i, j| {
                if i == j {
                    -1.0
                } else if j == i + 1 {
                    1.0
                } else if i == n - 1 && j == 0 {
                    delta
                } else {
                    0.0
                }
            });
            check(&a, &format!("near-Jordan {n}"), 1e-5, false);
            check(&a.transpose().to_owned(), &format!("near-Jordan {n} transposed"), 1e-5, false);
            // The trace is kept to rounding whatever the conditioning.
            let (lambda, _) = port(&a);
            let trace: f64 = lambda.iter().map(|l| l.re).sum();
            assert!((trace + n as f64).abs() < 1e-12 * n as f64, "near-Jordan {n}: trace {trace}");
        }
    }

    #[test]
    fn defective_lower_triangular_matrix_has_small_residuals() {
        // A 2 × 2 Jordan block of 2 inside a lower triangular matrix: the double eigenvalue is
        // determined only to about √eps, the residuals to rounding.
        let a = from_rows(&[&[2.0, 0.0, 0.0], &[1.0, 2.0, 0.0], &[0.5, -3.0, -1.0]]);
        check(&a, "defective lower triangular", 1e-7, true);
    }

    #[test]
    fn non_finite_input_and_the_iteration_cap_are_errors() {
        let a = from_rows(&[&[1.0, f64::NAN], &[0.0, 1.0]]);
        assert_eq!(real_eigen(2, |i, j| a[(i, j)]).unwrap_err(), NoConvergence);
        let b = from_rows(&[&[1.0, 2.0], &[f64::INFINITY, 1.0]]);
        assert!(real_eigen(2, |i, j| b[(i, j)]).is_err());
        // A random 9 × 9 needs several sweeps: a cap of one is a typed error, not a loop.
        let mut rng = Rng(SplitMix64(3));
        let c = Mat::from_fn(9, 9, |_, _| rng.next());
        assert_eq!(real_eigen_capped(9, |i, j| c[(i, j)], 1).unwrap_err(), NoConvergence);
        assert!(real_eigen_capped(9, |i, j| c[(i, j)], 200).is_ok());
        // The empty matrix is fine.
        assert!(real_eigen(0, |_, _| 0.0).is_ok());
    }
}
