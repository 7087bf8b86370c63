//! Continuous algebraic Lyapunov equation by the Bartels-Stewart method on the real Schur form
//! (Bartels & Stewart, "Solution of the matrix equation AX + XB = C", CACM 15, 1972; Golub & Van
//! Loan, Matrix Computations, 4th ed., 7.6.3).
//!
//! Both forms are supported (see [`LyapunovForm`]): `A X + X A' = C` and `A' X + X A = C`, for
//! symmetric `C`; the solution `X` is symmetric. The Schur factorisation `A = U T U'` is kept in
//! the workspace, so several right-hand sides (or a slowly varying problem, as in the warm-started
//! Riccati solver) reuse one factorisation.

use super::bartels_stewart::tri_lyap;
use super::checks::{check_finite, check_shape, check_symmetric};
use super::dense;
use super::dense::filled;
use super::error::LinalgError;
use super::norms::fro_slice;
use super::schur::{real_part_range, real_schur_slice};
use nalgebra::{allocator::Allocator, Const, DefaultAllocator, Dim, OMatrix};

/// Which Lyapunov equation to solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LyapunovForm {
    /// `A X + X A' = C` (controllability-Gramian form; the finite-time `E` equation).
    Standard,
    /// `A' X + X A = C` (observability-Gramian form; the Newton-Kleinman step of the CARE).
    Transposed,
}

/// Outcome of a Lyapunov solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LyapunovReport {
    /// `||A X + X A' - C||_F / (2 ||A||_F ||X||_F + ||C||_F)` (or the transposed form).
    pub residual: f64,
    /// Triangular (Bartels-Stewart) solves used (1).
    pub iterations: usize,
    /// Francis QR sweeps of the Schur factorisation used.
    pub schur_sweeps: usize,
    /// Largest real part of the eigenvalues of `A` (from its Schur form).
    pub max_real_eig: f64,
    /// Smallest real part of the eigenvalues of `A`.
    pub min_real_eig: f64,
}

/// The stored real Schur factorisation `A = U T U'` of one `n x n` matrix, with the copies the
/// triangular solves read (`U'`, `T'`, `J T' J`, `J T J`): what persists between the solves
/// (the warm-started Riccati solver keeps one per closed loop, without scratch of its own).
pub struct SchurForm<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    pub(crate) a: OMatrix<f64, D, D>,
    pub(crate) u: OMatrix<f64, D, D>,
    /// `U'` (products with it are plain column-major gemms).
    pub(crate) ut: OMatrix<f64, D, D>,
    pub(crate) t: OMatrix<f64, D, D>,
    /// `T'` (rows of `T` as contiguous columns).
    tt: OMatrix<f64, D, D>,
    /// `J T' J` (upper quasi-triangular; `J` reverses the index order) and its transpose.
    t2: OMatrix<f64, D, D>,
    t2t: OMatrix<f64, D, D>,
    /// What the stored Schur factorisation found; `None` until one succeeds (and after one
    /// fails): the factorisation is a value the workspace holds, not a flag beside stale data.
    schur: Option<SchurSpectrum>,
}

/// A [`SchurForm`] with the scratch of its solves: the buffers of one `n x n` Lyapunov
/// problem. Derefs to its [`SchurForm`] (the factorisation's queries).
pub struct LyapunovWorkspace<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    form: SchurForm<D>,
    w: OMatrix<f64, D, D>,
    tmp: OMatrix<f64, D, D>,
    tmp2: OMatrix<f64, D, D>,
}

/// The spectrum-side figures of a stored real Schur form `A = U T U'`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SchurSpectrum {
    /// Francis QR sweeps the factorisation took.
    sweeps: usize,
    /// `max |T_ij|` (the scale of the triangular solves' singularity threshold).
    tmax: f64,
    /// Largest and smallest real part of the eigenvalues.
    max_real: f64,
    min_real: f64,
}

impl<const N: usize> SchurForm<Const<N>> {
    /// [`SchurForm::new`] of a fixed size, at compile time.
    pub const ZEROED: Self = SchurForm {
        a: filled(0.0),
        u: filled(0.0),
        ut: filled(0.0),
        t: filled(0.0),
        tt: filled(0.0),
        t2: filled(0.0),
        t2t: filled(0.0),
        schur: None,
    };
}

impl<const N: usize> LyapunovWorkspace<Const<N>> {
    /// [`LyapunovWorkspace::new`] of a fixed size, at compile time.
    pub const ZEROED: Self = LyapunovWorkspace {
        form: SchurForm::ZEROED,
        w: filled(0.0),
        tmp: filled(0.0),
        tmp2: filled(0.0),
    };
}

impl<D: Dim> SchurForm<D>
where
    DefaultAllocator: Allocator<D, D>,
{
    pub fn new(n: D) -> Self {
        let z = || OMatrix::<f64, D, D>::zeros_generic(n, n);
        SchurForm {
            a: z(),
            u: z(),
            ut: z(),
            t: z(),
            tt: z(),
            t2: z(),
            t2t: z(),
            schur: None,
        }
    }

    pub fn dim(&self) -> usize {
        self.a.nrows()
    }

    /// Whether a Schur factorisation is stored.
    pub fn is_factored(&self) -> bool {
        self.schur.is_some()
    }

    /// QR sweeps of the stored Schur factorisation (`None`: none stored).
    pub fn schur_sweeps(&self) -> Option<usize> {
        self.schur.map(|s| s.sweeps)
    }

    /// Largest real part of the eigenvalues of the factored matrix (spectral abscissa; `None`:
    /// no factorisation stored).
    pub fn max_real_eig(&self) -> Option<f64> {
        self.schur.map(|s| s.max_real)
    }

    /// Smallest real part of the eigenvalues of the factored matrix (`None`: none stored).
    pub fn min_real_eig(&self) -> Option<f64> {
        self.schur.map(|s| s.min_real)
    }

    /// The stored factorisation's figures, or [`LinalgError::NotReady`] (a solve before
    /// [`LyapunovWorkspace::factor`]).
    fn spectrum(&self) -> Result<SchurSpectrum, LinalgError> {
        self.schur.ok_or(LinalgError::NotReady {
            what: "Lyapunov: no stored Schur factorisation (factor first)",
        })
    }

    /// The factored matrix, its Schur vectors `U` and quasi-triangular `T` (`A = U T U'`).
    pub fn schur(&self) -> (&OMatrix<f64, D, D>, &OMatrix<f64, D, D>) {
        (&self.u, &self.t)
    }

    /// Factor the matrix already stored in `self.a`; `work` (`n x n`) is the QR sweeps'
    /// scratch.
    pub(crate) fn refactor_stored(&mut self, work: &mut [f64]) -> Result<(), LinalgError> {
        let n = self.dim();
        self.schur = None;
        if n == 0 {
            // The empty spectrum: max over no eigenvalue is -inf, min +inf.
            self.schur = Some(SchurSpectrum {
                sweeps: 0,
                tmax: 0.0,
                max_real: f64::NEG_INFINITY,
                min_real: f64::INFINITY,
            });
            return Ok(());
        }
        self.t.copy_from(&self.a);
        let sweeps = real_schur_slice(
            self.t.as_mut_slice(),
            self.u.as_mut_slice(),
            n,
            30 * n.max(10),
            work,
        )
        .map_err(|_| LinalgError::SchurFailed {
            what: "Lyapunov matrix A",
        })?;
        check_finite(&self.t, "Schur form")?;
        self.u.transpose_to(&mut self.ut);
        self.t.transpose_to(&mut self.tt);
        // t2 = J T' J and t2t = J T J (J reverses the index order), each in one pass.
        let (ts, tts) = (self.t.as_slice(), self.tt.as_slice());
        for (d, s) in self.t2.as_mut_slice().iter_mut().zip(tts.iter().rev()) {
            *d = *s;
        }
        for (d, s) in self.t2t.as_mut_slice().iter_mut().zip(ts.iter().rev()) {
            *d = *s;
        }
        let ts = self.t.as_slice();
        let tmax = ts.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let (min_real, max_real) = real_part_range(ts, n);
        self.schur = Some(SchurSpectrum {
            sweeps,
            tmax,
            max_real,
            min_real,
        });
        Ok(())
    }

    /// The solve without checks or residual (the caller guarantees shapes and finiteness):
    /// `c`, `x` and the scratch `w`, `tmp` are `n x n` column-major.
    pub(crate) fn solve_raw(
        &self,
        form: LyapunovForm,
        c: &[f64],
        x: &mut [f64],
        w: &mut [f64],
        tmp: &mut [f64],
    ) -> Result<(), LinalgError> {
        let tmax = self.spectrum()?.tmax;
        // W = U' C U.
        let n = self.dim();
        dense::mul(c, n, n, self.u.as_slice(), n, tmp);
        dense::mul_sym(self.ut.as_slice(), n, n, tmp, w);
        Self::tri_solve_into(
            form,
            self.t.as_slice(),
            self.tt.as_slice(),
            self.t2.as_slice(),
            self.t2t.as_slice(),
            tmax,
            self.dim(),
            w,
        )?;
        // X = U Y U' = U (U Y)'.
        dense::mul(self.u.as_slice(), n, n, w, n, tmp);
        dense::mul_sym(tmp, n, n, self.ut.as_slice(), x);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(LinalgError::NonFinite {
                what: "Lyapunov solution X",
            });
        }
        Ok(())
    }

    /// Solve the Lyapunov equation of the factored matrix in its Schur basis: `w` holds
    /// `W = U' C U` (symmetric) on entry and `Y = U' X U` on exit, where `T Y + Y T' = W`
    /// (`Standard`) or `T' Y + Y T = W` (`Transposed`). One triangular (Bartels-Stewart) solve,
    /// no dense products; errors when the operator is singular to working precision.
    pub fn solve_schur_basis(
        &self,
        form: LyapunovForm,
        w: &mut OMatrix<f64, D, D>,
    ) -> Result<(), LinalgError> {
        let tmax = self.spectrum()?.tmax;
        let n = self.dim();
        check_shape(w, n, n, "Lyapunov right-hand side (Schur basis)")?;
        Self::tri_solve_into(
            form,
            self.t.as_slice(),
            self.tt.as_slice(),
            self.t2.as_slice(),
            self.t2t.as_slice(),
            tmax,
            n,
            w.as_mut_slice(),
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn tri_solve_into(
        form: LyapunovForm,
        t: &[f64],
        tt: &[f64],
        t2: &[f64],
        t2t: &[f64],
        tmax: f64,
        n: usize,
        w: &mut [f64],
    ) -> Result<(), LinalgError> {
        let smin = (8.0 * f64::EPSILON * tmax).max(f64::MIN_POSITIVE);
        let ok = match form {
            // A' X + X A = C  ->  T' Y + Y T = W.
            LyapunovForm::Transposed => tri_lyap(t, tt, w, n, smin),
            // A X + X A' = C  ->  T Y + Y T' = W  ->  T2' (JYJ) + (JYJ) T2 = JWJ, T2 = J T' J.
            LyapunovForm::Standard => {
                w[..n * n].reverse();
                let r = tri_lyap(t2, t2t, w, n, smin);
                w[..n * n].reverse();
                r
            }
        };
        ok.map_err(|_| LinalgError::SingularLyapunovOperator {
            what: "Lyapunov matrix A",
        })
    }
}

impl<D: Dim> core::ops::Deref for LyapunovWorkspace<D>
where
    DefaultAllocator: Allocator<D, D>,
{
    type Target = SchurForm<D>;
    fn deref(&self) -> &SchurForm<D> {
        &self.form
    }
}

impl<D: Dim> LyapunovWorkspace<D>
where
    DefaultAllocator: Allocator<D, D>,
{
    pub fn new(n: D) -> Self {
        let z = || OMatrix::<f64, D, D>::zeros_generic(n, n);
        LyapunovWorkspace {
            form: SchurForm::new(n),
            w: z(),
            tmp: z(),
            tmp2: z(),
        }
    }

    /// Compute and store the real Schur form of `a` (Hessenberg + Francis double-shift QR,
    /// at most `30 n` sweeps; see `schur.rs`).
    pub fn factor(&mut self, a: &OMatrix<f64, D, D>) -> Result<(), LinalgError> {
        let n = self.dim();
        self.form.schur = None;
        check_shape(a, n, n, "Lyapunov matrix A")?;
        check_finite(a, "Lyapunov matrix A")?;
        self.form.a.copy_from(a);
        self.form.refactor_stored(self.tmp2.as_mut_slice())
    }

    /// Solve the Lyapunov equation of the factored matrix for a symmetric `c` into `x`,
    /// with its residual.
    pub fn solve_factored(
        &mut self,
        form: LyapunovForm,
        c: &OMatrix<f64, D, D>,
        x: &mut OMatrix<f64, D, D>,
    ) -> Result<LyapunovReport, LinalgError> {
        let n = self.dim();
        check_shape(c, n, n, "Lyapunov right-hand side C")?;
        check_shape(x, n, n, "Lyapunov solution X")?;
        check_finite(c, "Lyapunov right-hand side C")?;
        check_symmetric(c, 1e-10, "Lyapunov right-hand side C")?;
        self.form.solve_raw(
            form,
            c.as_slice(),
            x.as_mut_slice(),
            self.w.as_mut_slice(),
            self.tmp.as_mut_slice(),
        )?;
        let residual = self.residual(form, c, x);
        let spectrum = self.spectrum()?;
        Ok(LyapunovReport {
            residual,
            iterations: 1,
            schur_sweeps: spectrum.sweeps,
            max_real_eig: spectrum.max_real,
            min_real_eig: spectrum.min_real,
        })
    }

    /// Relative residual of `x` for the stored matrix (uses `tmp`).
    pub(crate) fn residual(
        &mut self,
        form: LyapunovForm,
        c: &OMatrix<f64, D, D>,
        x: &OMatrix<f64, D, D>,
    ) -> f64 {
        let n = self.dim();
        let a = &self.form.a;
        match form {
            LyapunovForm::Standard => a.mul_to(x, &mut self.tmp), // A X
            LyapunovForm::Transposed => x.mul_to(a, &mut self.tmp), // X A
        }
        let p = self.tmp.as_slice();
        let cs = c.as_slice();
        let r = self.tmp2.as_mut_slice();
        for j in 0..n {
            for i in 0..n {
                r[j * n + i] = p[j * n + i] + p[i * n + j] - cs[j * n + i];
            }
        }
        let num = fro_slice(r);
        let den = 2.0 * fro_slice(a.as_slice()) * fro_slice(x.as_slice()) + fro_slice(cs);
        if den > 0.0 {
            num / den
        } else {
            num
        }
    }
}

/// Factor `a` and solve its Lyapunov equation (`form`) for symmetric `c` into `x`.
pub fn lyapunov<D: Dim>(
    ws: &mut LyapunovWorkspace<D>,
    a: &OMatrix<f64, D, D>,
    c: &OMatrix<f64, D, D>,
    form: LyapunovForm,
    x: &mut OMatrix<f64, D, D>,
) -> Result<LyapunovReport, LinalgError>
where
    DefaultAllocator: Allocator<D, D>,
{
    check_shape(c, ws.dim(), ws.dim(), "Lyapunov right-hand side C")?;
    check_finite(c, "Lyapunov right-hand side C")?;
    check_symmetric(c, 1e-10, "Lyapunov right-hand side C")?;
    ws.factor(a)?;
    ws.solve_factored(form, c, x)
}

#[cfg(test)]
mod tests {
    use crate::linalg::bartels_stewart::{sylvester_2x2, sylvester_kronecker};

    /// The 2x2 closed form agrees with pivoted elimination of the Kronecker system, and declines
    /// the nearly singular problems.
    #[test]
    fn closed_form_2x2_equals_kronecker_elimination() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (mut solved, mut declined) = (0, 0);
        for trial in 0..2000 {
            let scale = [1e-3, 1.0, 300.0][trial % 3];
            let mut m = || {
                [
                    [rnd() * scale, rnd() * scale],
                    [rnd() * scale, rnd() * scale],
                ]
            };
            let (tk, tl, r) = (m(), m(), m());
            let reference = sylvester_kronecker(&tk, 2, &tl, 2, &r, 0.0).unwrap();
            match sylvester_2x2(&tk, &tl, &r) {
                Some(x) => {
                    solved += 1;
                    let xmax = reference
                        .iter()
                        .flatten()
                        .fold(0.0f64, |a, v| a.max(v.abs()));
                    for c in 0..2 {
                        for i in 0..2 {
                            let d = (x[c][i] - reference[c][i]).abs();
                            assert!(d <= 1e-12 * xmax, "trial {trial}: {x:?} vs {reference:?}");
                        }
                    }
                }
                None => declined += 1,
            }
        }
        assert!(solved > 1000, "closed form used for {solved} of 2000");
        // A singular operator (Tl = -Tk', so lambda_i + mu_j = 0) is declined, never divided by.
        let tk = [[1.0, 2.0], [-3.0, 0.5]];
        let tl = [[-1.0, 3.0], [-2.0, -0.5]];
        assert!(sylvester_2x2(&tk, &tl, &[[1.0, 0.0], [0.0, 1.0]]).is_none());
        let _ = declined;
    }
}
