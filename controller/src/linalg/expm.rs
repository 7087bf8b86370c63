//! Matrix exponential by scaling and squaring with diagonal Pade approximants of degree 3, 5, 7,
//! 9 or 13, chosen by the 1-norm (Higham, "The scaling and squaring method for the matrix
//! exponential revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005, Algorithm 2.3).

mod parlett;
mod workspace;

use super::bartels_stewart::tri_sylvester_split;
use super::checks::{check_finite, check_finite_slice, check_shape};
use super::condition::norm1_estimate;
use super::dense;
use super::error::LinalgError;
use super::lu::inv_norm1_estimate;
use super::lu::{lu_factor_slice, lu_solve_slice};
use super::norms::norm1_slice;
use super::quasi_triangular as qt;
use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix};
use parlett::parlett_split;
pub use workspace::{ExpmVectors, ExpmWorkspace, EXPM_MATRICES};

/// Higham 2005, Table 2.3: largest `||A||_1` for which the degree-`m` Pade approximant has
/// backward error below the unit roundoff of IEEE double.
const THETA: [(usize, f64); 5] = [
    (3, 1.495585217958292e-2),
    (5, 2.539398330063230e-1),
    (7, 9.504178996162932e-1),
    (9, 2.097847961257068e0),
    (13, 5.371920351148152e0),
];

const B3: [f64; 4] = [120.0, 60.0, 12.0, 1.0];
const B5: [f64; 6] = [30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0];
const B7: [f64; 8] = [
    17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0,
];
const B9: [f64; 10] = [
    17643225600.0,
    8821612800.0,
    2075673600.0,
    302702400.0,
    30270240.0,
    2162160.0,
    110880.0,
    3960.0,
    90.0,
    1.0,
];
const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];

/// Largest number of squarings accepted (`||A||_1` up to about `5.4 * 2^64`).
pub const MAX_SQUARINGS: u32 = 64;

/// What the exponential did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpmReport {
    /// Pade degree `m` (3, 5, 7, 9 or 13).
    pub degree: usize,
    /// Number of squarings `s` (the iteration count of this method).
    pub squarings: u32,
    /// `||t A||_1`.
    pub norm1: f64,
    /// 1-norm condition estimate of the Pade denominator `q_m(A / 2^s)`: the accuracy of the
    /// single linear solve (close to 1 by construction of the degree choice); NaN when the
    /// workspace's `estimate_condition` is off.
    pub denominator_cond1: f64,
    /// Size of the leading block of a Parlett split ([`expm_quasi_triangular`]; 0: none).
    pub split: usize,
}

/// `out = exp(a)`.
pub fn expm<D: Dim>(
    ws: &mut ExpmWorkspace<D>,
    a: &OMatrix<f64, D, D>,
    out: &mut OMatrix<f64, D, D>,
) -> Result<ExpmReport, LinalgError>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    expm_scaled(ws, a, 1.0, out)
}

/// `out = exp(t a)`.
pub fn expm_scaled<D: Dim>(
    ws: &mut ExpmWorkspace<D>,
    a: &OMatrix<f64, D, D>,
    t: f64,
    out: &mut OMatrix<f64, D, D>,
) -> Result<ExpmReport, LinalgError>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    let n = ws.dim();
    check_input(n, a, t, out)?;
    let estimate = ws.estimate_condition;
    let (vectors, [m0, m1, m2, m3, m4, m5, m6, _, _]) = ws.parts();
    scaling_squaring(
        &mut vectors.buffers([m0, m1, m2, m3, m4, m5, m6]),
        a.as_slice(),
        n,
        t,
        out.as_mut_slice(),
        estimate,
        Structure::Dense,
    )
}

/// Shapes of the input and the output, finite input and time scale (both exponentials).
fn check_input<D: Dim>(
    n: usize,
    a: &OMatrix<f64, D, D>,
    t: f64,
    out: &OMatrix<f64, D, D>,
) -> Result<(), LinalgError>
where
    DefaultAllocator: Allocator<D, D>,
{
    check_shape(a, n, n, "expm input")?;
    check_shape(out, n, n, "expm output")?;
    check_finite(a, "expm input")?;
    if !t.is_finite() {
        return Err(LinalgError::NonFinite {
            what: "expm time scale t",
        });
    }
    Ok(())
}

/// Pade degree and number of squarings for `||A||_1 = norm` (Higham 2005, Algorithm 2.3).
fn degree_and_scaling(norm: f64) -> Result<(usize, u32), LinalgError> {
    for &(m, th) in THETA.iter().take(4) {
        if norm <= th {
            return Ok((m, 0));
        }
    }
    let th13 = THETA[4].1;
    if norm <= th13 {
        return Ok((13, 0));
    }
    let e = libm::ceil(libm::log2(norm / th13));
    if !(e <= MAX_SQUARINGS as f64) {
        return Err(LinalgError::NoConvergence {
            what: "expm scaling (norm too large)",
            iterations: MAX_SQUARINGS as usize,
            residual: norm,
        });
    }
    Ok((13, if e > 0.0 { e as u32 } else { 0 }))
}

/// `out = exp(tau T)` for an upper quasi-triangular `t` (a real Schur form, 1x1 and 2x2
/// diagonal blocks, exact zeros below the subdiagonal): the same scaling and squaring with
/// the same Pade degree choice as [`expm_scaled`] (Higham 2005, Algorithm 2.3), with every
/// product a quasi-triangular one and the Pade denominator solved by block back
/// substitution, about a sixth of the dense flops. `out` is quasi-triangular with the block
/// structure of `t`. With `A = U T U'`, `exp(tau A) = U exp(tau T) U'`.
///
/// When the spectrum falls into a leading group and a trailing group well apart in real part
/// (the fast and slow modes of a closed loop), and that saves work, the exponential is split
/// by the block Parlett recurrence (Parlett 1976; Davies & Higham, SIAM J. Matrix Anal. Appl.
/// 25(2), 2003, with two blocks and no reordering): `F11 = exp(tau T11)` and `F22 = exp(tau T22)`
/// each by its own scaling and squaring (the slow block needs few squarings), and `F12` from
/// `T11 F12 - F12 T22 = F11 T12 - T12 F22`. The report's `split` says where (0: no split).
pub fn expm_quasi_triangular<D: Dim>(
    ws: &mut ExpmWorkspace<D>,
    t: &OMatrix<f64, D, D>,
    tau: f64,
    out: &mut OMatrix<f64, D, D>,
) -> Result<ExpmReport, LinalgError>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    check_input(ws.dim(), t, tau, out)?;
    let (vectors, mats) = ws.parts();
    quasi_triangular(vectors, mats, t.as_slice(), tau, out.as_mut_slice())
}

/// [`expm_quasi_triangular`] on column-major `n x n` slices (`t`, `out`, `n` that of
/// `vectors`), with its [`EXPM_MATRICES`] matrices in `mats`: memory of the caller's that is
/// free for the call, e.g. a solver's scratch. The same arithmetic. Out of line: its frame is
/// not stacked on its caller's (and the instruction counts' stages find it by name).
#[inline(never)]
pub fn expm_quasi_triangular_in<D: Dim>(
    vectors: &mut ExpmVectors<D>,
    mats: &mut [&mut [f64]; EXPM_MATRICES],
    t: &[f64],
    tau: f64,
    out: &mut [f64],
) -> Result<ExpmReport, LinalgError>
where
    DefaultAllocator: Allocator<D>,
{
    let nn = vectors.dim() * vectors.dim();
    let short = mats
        .iter()
        .map(|m| m.len())
        .chain([t.len(), out.len()])
        .min();
    if short.is_some_and(|len| len < nn) {
        return Err(LinalgError::DimensionMismatch {
            what: "expm_quasi_triangular_in: a slice shorter than n x n",
            expected: (nn, 1),
            got: (short.unwrap_or(0), 1),
        });
    }
    check_finite_slice(&t[..nn], "expm input")?;
    if !tau.is_finite() {
        return Err(LinalgError::NonFinite {
            what: "expm time scale t",
        });
    }
    let mats = mats.each_mut().map(|m| &mut m[..nn]);
    quasi_triangular(vectors, mats, &t[..nn], tau, &mut out[..nn])
}

/// The body of both quasi-triangular entry points (shapes, finiteness of `t` and `tau`
/// checked by them).
fn quasi_triangular<D: Dim>(
    ws: &mut ExpmVectors<D>,
    [m0, m1, m2, m3, m4, m5, m6, b1, b2]: [&mut [f64]; EXPM_MATRICES],
    ts: &[f64],
    tau: f64,
    o: &mut [f64],
) -> Result<ExpmReport, LinalgError>
where
    DefaultAllocator: Allocator<D>,
{
    let n = ws.dim();
    for j in 0..n {
        for i in (j + 2)..n {
            if ts[j * n + i] != 0.0 {
                return Err(LinalgError::NotQuasiTriangular {
                    what: "expm_quasi_triangular input",
                    row: i,
                    col: j,
                });
            }
        }
        if j + 2 < n && ts[j * n + j + 1] != 0.0 && ts[(j + 1) * n + j + 2] != 0.0 {
            return Err(LinalgError::NotQuasiTriangular {
                what: "expm_quasi_triangular input (consecutive subdiagonal entries)",
                row: j + 2,
                col: j + 1,
            });
        }
    }
    let split = if ws.allow_split {
        parlett_split(ts, n, tau, ws.x1.as_mut_slice(), ws.x2.as_mut_slice())
    } else {
        None
    };
    let estimate = ws.estimate_condition;
    let mut bufs = ws.buffers([m0, m1, m2, m3, m4, m5, m6]);
    let Some(m) = split else {
        return scaling_squaring(
            &mut bufs,
            ts,
            n,
            tau,
            o,
            estimate,
            Structure::QuasiTriangular,
        );
    };
    let p = n - m;
    // F11 into b2[..m^2], F22 into b2[m^2..m^2 + p^2] (T11, then T22, copied into b1).
    for j in 0..m {
        b1[j * m..j * m + m].copy_from_slice(&ts[j * n..j * n + m]);
    }
    let (f11, rest) = b2.split_at_mut(m * m);
    let qt = Structure::QuasiTriangular;
    let r11 = scaling_squaring(&mut bufs, &b1[..m * m], m, tau, f11, estimate, qt)?;
    for j in 0..p {
        b1[j * p..j * p + p].copy_from_slice(&ts[(m + j) * n + m..(m + j) * n + n]);
    }
    let f22 = &mut rest[..p * p];
    let r22 = scaling_squaring(&mut bufs, &b1[..p * p], p, tau, f22, estimate, qt)?;
    o.fill(0.0);
    for j in 0..m {
        o[j * n..j * n + m].copy_from_slice(&f11[j * m..j * m + m]);
    }
    for j in 0..p {
        o[(m + j) * n + m..(m + j) * n + n].copy_from_slice(&f22[j * p..j * p + p]);
    }
    // C = F11 T12 - T12 F22 in the place of F12, then T11 F12 - F12 T22 = C.
    let (_, o12) = o.split_at_mut(m * n);
    dense::gemm_strided(1.0, f11, 0, m, m, m, &ts[m * n..], n, p, 0.0, o12, n);
    dense::gemm_strided(-1.0, &ts[m * n..], 0, n, m, p, f22, p, p, 1.0, o12, n);
    // The Sylvester solve reads T's blocks and writes F12 where T12 is in `t`.
    tri_sylvester_split(ts, n, m, o).map_err(|_| LinalgError::SingularLyapunovOperator {
        what: "expm Parlett split: T11 and T22 share an eigenvalue",
    })?;
    check_finite_slice(o, "expm result (overflow)")?;
    Ok(ExpmReport {
        degree: r11.degree.max(r22.degree),
        squarings: r11.squarings.max(r22.squarings),
        norm1: norm1_slice(ts, n) * tau.abs(),
        denominator_cond1: r11.denominator_cond1.max(r22.denominator_cond1),
        split: m,
    })
}

/// The workspace's buffers as `m x m` column-major slices (`m <= n`).
struct Buffers<'a> {
    a: &'a mut [f64],
    a2: &'a mut [f64],
    a4: &'a mut [f64],
    a6: &'a mut [f64],
    u: &'a mut [f64],
    v: &'a mut [f64],
    tmp: &'a mut [f64],
    x1: &'a mut [f64],
    x2: &'a mut [f64],
    ext: &'a mut [usize],
    ipiv: &'a mut [usize],
}

/// The matrices a scaling and squaring works on.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Structure {
    /// General: dense products, LU for the Pade denominator.
    Dense,
    /// Upper quasi-triangular (a real Schur form): products and solves that skip the zeros.
    QuasiTriangular,
}

/// `out = exp(tau T)` for the `m x m` `t` (contiguous, checked by the caller) by scaling and
/// squaring with the Pade degree of Higham 2005, Algorithm 2.3; with `QuasiTriangular`, every
/// product and the denominator's solve keep the quasi-triangular structure of `t`.
fn scaling_squaring(
    w: &mut Buffers,
    t: &[f64],
    m: usize,
    tau: f64,
    out: &mut [f64],
    estimate: bool,
    structure: Structure,
) -> Result<ExpmReport, LinalgError> {
    let mm = m * m;
    let ext = &mut w.ext[..m];
    if structure == Structure::QuasiTriangular {
        qt::extents(t, m, ext);
    }
    let ext = &*ext;
    let (a, a2, a4, a6) = (
        &mut w.a[..mm],
        &mut w.a2[..mm],
        &mut w.a4[..mm],
        &mut w.a6[..mm],
    );
    let (u, v, tmp) = (&mut w.u[..mm], &mut w.v[..mm], &mut w.tmp[..mm]);
    let out = &mut out[..mm];
    for (x, y) in a.iter_mut().zip(t) {
        *x = tau * y;
    }
    let norm = norm1_slice(a, m);
    if !norm.is_finite() {
        return Err(LinalgError::NonFinite {
            what: "expm input (t A overflows)",
        });
    }
    if norm == 0.0 {
        identity(out, m, 1.0);
        return Ok(ExpmReport {
            degree: 0,
            squarings: 0,
            norm1: 0.0,
            denominator_cond1: 1.0,
            split: 0,
        });
    }
    let (degree, s) = degree_and_scaling(norm)?;
    if s > 0 {
        let f = libm::pow(2.0, -(s as f64));
        a.iter_mut().for_each(|x| *x *= f);
    }
    let mul = |x: &[f64], y: &[f64], z: &mut [f64]| match structure {
        Structure::Dense => dense::mul(x, m, m, y, m, z),
        Structure::QuasiTriangular => qt::mul(x, y, z, m, ext),
    };
    mul(a, a, a2);
    match degree {
        3 | 5 | 7 | 9 => pade_low_degree(degree, m, [a, a2, a4, a6], u, v, tmp, &mul),
        _ => pade_13(m, [a, a2, a4, a6], u, v, tmp, &mul),
    }
    let (den_norm, inv_est) = pade_solve(
        [&mut *tmp, &mut *out, &mut w.x1[..m], &mut w.x2[..m]],
        &*v,
        &*u,
        &mut w.ipiv[..m],
        ext,
        m,
        estimate,
        structure,
    )?;
    square(out, a2, s, &mul);
    check_finite_slice(out, "expm result (overflow)")?;
    Ok(ExpmReport {
        degree,
        squarings: s,
        norm1: norm,
        denominator_cond1: den_norm * inv_est,
        split: 0,
    })
}

/// Numerator and denominator parts of the Pade approximant of degree 3, 5, 7 or 9 (Higham
/// 2005, Eq. 2.2): `U = A sum_k b_{2k+1} A^{2k}`, `V = sum_k b_{2k} A^{2k}`, given `a2 = A^2`
/// (`a4`, `a6` are scratch).
fn pade_low_degree(
    degree: usize,
    m: usize,
    [a, a2, a4, a6]: [&mut [f64]; 4],
    u: &mut [f64],
    v: &mut [f64],
    tmp: &mut [f64],
    mul: &impl Fn(&[f64], &[f64], &mut [f64]),
) {
    let b: &[f64] = match degree {
        3 => &B3,
        5 => &B5,
        7 => &B7,
        _ => &B9,
    };
    identity(tmp, m, b[1]);
    identity(v, m, b[0]);
    a4.copy_from_slice(a2);
    let mut k = 2;
    while k < b.len() {
        dense::axpy(v, b[k], a4);
        if k + 1 < b.len() {
            dense::axpy(tmp, b[k + 1], a4);
        }
        k += 2;
        if k < b.len() {
            mul(a4, a2, a6);
            a4.copy_from_slice(a6);
        }
    }
    mul(a, tmp, u);
}

/// `U` and `V` of the degree-13 Pade approximant (Higham 2005, Eq. 2.5, the form with three
/// products beyond `A^2`), given `a2 = A^2`.
fn pade_13(
    m: usize,
    [a, a2, a4, a6]: [&mut [f64]; 4],
    u: &mut [f64],
    v: &mut [f64],
    tmp: &mut [f64],
    mul: &impl Fn(&[f64], &[f64], &mut [f64]),
) {
    let b = &B13;
    mul(a2, a2, a4);
    mul(a4, a2, a6);
    for (((x, p6), p4), p2) in tmp.iter_mut().zip(&*a6).zip(&*a4).zip(&*a2) {
        *x = b[13] * p6 + b[11] * p4 + b[9] * p2;
    }
    mul(a6, tmp, v);
    for (((x, p6), p4), p2) in v.iter_mut().zip(&*a6).zip(&*a4).zip(&*a2) {
        *x += b[7] * p6 + b[5] * p4 + b[3] * p2;
    }
    for i in 0..m {
        v[i * m + i] += b[1];
    }
    mul(a, v, u);
    for (((x, p6), p4), p2) in tmp.iter_mut().zip(&*a6).zip(&*a4).zip(&*a2) {
        *x = b[12] * p6 + b[10] * p4 + b[8] * p2;
    }
    mul(a6, tmp, v);
    for (((x, p6), p4), p2) in v.iter_mut().zip(&*a6).zip(&*a4).zip(&*a2) {
        *x += b[6] * p6 + b[4] * p4 + b[2] * p2;
    }
    for i in 0..m {
        v[i * m + i] += b[0];
    }
}

/// Solve `(V - U) X = (V + U)` into `out` (`tmp` receives the denominator and its factors,
/// `x1`, `x2` are the estimator's vectors). Returns `||V - U||_1` and the estimate of
/// `||(V - U)^-1||_1` (NaN unless `estimate`).
#[allow(clippy::too_many_arguments)]
fn pade_solve(
    [tmp, out, x1, x2]: [&mut [f64]; 4],
    v: &[f64],
    u: &[f64],
    ipiv: &mut [usize],
    ext: &[usize],
    m: usize,
    estimate: bool,
    structure: Structure,
) -> Result<(f64, f64), LinalgError> {
    // Solve (V - U) X = (V + U).
    for (((d, x), vv), uu) in tmp.iter_mut().zip(out.iter_mut()).zip(v).zip(u) {
        *d = vv - uu;
        *x = vv + uu;
    }
    let den_norm = norm1_slice(tmp, m);
    let singular = |index| LinalgError::Singular {
        what: "expm Pade denominator",
        index,
        rcond: 0.0,
    };
    let inv_est = match structure {
        Structure::Dense => {
            lu_factor_slice(tmp, m, ipiv).map_err(singular)?;
            let est = if estimate {
                inv_norm1_estimate(tmp, m, ipiv, x1, x2).0
            } else {
                f64::NAN
            };
            lu_solve_slice(tmp, m, ipiv, out);
            est
        }
        Structure::QuasiTriangular => {
            qt::solve(tmp, out, m, ext).map_err(singular)?;
            let den = &*tmp;
            if estimate {
                norm1_estimate(
                    m,
                    x1,
                    x2,
                    |x| {
                        let _ = qt::solve_vec(den, x, m, ext);
                    },
                    |x| {
                        let _ = qt::solve_transpose_vec(den, x, m, ext);
                    },
                )
                .0
            } else {
                f64::NAN
            }
        }
    };
    Ok((den_norm, inv_est))
}

/// `out <- out^(2^s)`, ping-ponging between `out` and `a2` (one copy at the end when `s` is
/// odd).
fn square(out: &mut [f64], a2: &mut [f64], s: u32, mul: &impl Fn(&[f64], &[f64], &mut [f64])) {
    for i in 0..s {
        if i % 2 == 0 {
            mul(out, out, a2);
        } else {
            mul(a2, a2, out);
        }
    }
    if s % 2 == 1 {
        out.copy_from_slice(a2);
    }
}

/// `x = c I` (`m x m`).
fn identity(x: &mut [f64], m: usize, c: f64) {
    x.fill(0.0);
    for i in 0..m {
        x[i * m + i] = c;
    }
}
