//! Controllability and observability of the SDC pair by the Popov-Belevitch-Hautus test: the
//! paper's section 4.1 check (its Conditions 1 and 2), made sound for n = 40 states.
//!
//! The paper states the conditions through the Kalman matrices [B, A B, ..., A^(n-1) B] and
//! [C; C A; ...; C A^(n-1)] (Eq. 20). With n = 40 their blocks span hundreds of orders of
//! magnitude (A^39), so their numerical rank says nothing. The PBH test is the equivalent that
//! can be computed stably (Hautus 1969; Kailath, *Linear Systems*, 1980, sec. 2.4.3; Paige,
//! IEEE TAC 26, 1981): (A, B) is controllable if and only if `[A - lambda I, B]` has full row
//! rank n at every eigenvalue lambda of A, and (A, C) is observable if and only if
//! `[A - lambda I; C]` has full column rank (the same test on (A', C')). Its margin
//!
//! ```text
//! mu_c = min over lambda in eig(A) of sigma_min([A - lambda I, B]) / ||[A, B]||_2
//! ```
//!
//! (and `mu_o` likewise with `[A - lambda I; C]` and `||[A; C]||_2`) is the relative size of the
//! smallest perturbation of the pair that makes one of A's eigenvalues uncontrollable
//! (unobservable): `sigma_min` is the 2-norm distance of `[A - lambda I, B]` to the matrices of
//! lower rank (Eckart-Young). It bounds the distance to uncontrollability (Eising 1984: the same
//! minimum over every complex lambda) from above, and it is zero exactly when the pair loses the
//! property. Each singular value comes from a backward-stable SVD of the n x (n + m) matrix
//! itself (no normal equations, which would square its condition).
//!
//! Two numerical details:
//! - The eigenvalues of the SDC's A are far from simple: A = [[0, I], [0, -M^-1 C]] has 20 zero
//!   eigenvalues, in 2 x 2 Jordan blocks where -M^-1 C is singular (with the paper's C = c qd^+
//!   it has rank one: 39 of A's 40 eigenvalues are 0). A computed eigenvalue of a defective
//!   matrix is off by about sqrt(eps ||A||). That does not spoil the test: `sigma_min([A - lambda
//!   I, B])` moves by at most |d lambda| when lambda moves (Weyl), so an eigenvalue off by d
//!   changes the margin by at most d. The same bound lets eigenvalues closer than
//!   [`cluster_radius`] share one evaluation (one SVD for the 39 zeros), and a conjugate pair
//!   share one (real A, B: the singular values at conj(lambda) are the conjugate matrix's). The
//!   radius used is reported, so the margin is known to +- that radius (absolute).
//! - Numerical rank: the number of singular values above
//!   `max(rows, cols) * eps * sigma_max` of the matrix tested (LAPACK's and numpy's
//!   `matrix_rank` convention, [`RANK_TOLERANCE`]); the rank of the test is its minimum over the
//!   eigenvalues (n: controllable / observable to working precision).

use nalgebra::{Complex, DMatrix, Schur, SVD};

/// The rank tolerance, as stated in the output files: a singular value counts when it exceeds
/// `max(rows, cols) * eps * sigma_max` of the matrix tested.
pub const RANK_TOLERANCE: &str =
    "max(rows, cols) * eps * sigma_max of [A - lambda I, B] (resp. [A - lambda I; C])";

/// Iteration cap of the Schur and SVD iterations (nalgebra's `0` is "no cap").
const MAX_ITERATIONS: usize = 10_000;

/// One PBH test (controllability of (A, B) or observability of (A, C)) at every eigenvalue.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PbhTest {
    /// min over the eigenvalues lambda of `sigma_min` of the test matrix (absolute).
    pub sigma_min: f64,
    /// The normalisation: `||[A, B]||_2` (resp. `||[A; C]||_2`).
    pub norm: f64,
    /// The eigenvalue (cluster representative, imaginary part >= 0) where the minimum occurred.
    pub lambda: Complex<f64>,
    /// min over the eigenvalues of the numerical rank ([`RANK_TOLERANCE`]); n: full.
    pub rank: usize,
    /// n, the number of states (the full rank).
    pub states: usize,
}

impl PbhTest {
    /// The relative margin `sigma_min / norm` (0 when the pair is zero).
    pub fn margin(&self) -> f64 {
        if self.norm > 0.0 {
            self.sigma_min / self.norm
        } else {
            0.0
        }
    }

    /// Whether the test matrix had full rank n at every eigenvalue.
    pub fn full_rank(&self) -> bool {
        self.rank == self.states
    }
}

/// Both tests of a state-space triple at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PbhMargins {
    /// (A, B).
    pub controllability: PbhTest,
    /// (A, C), C = Q^1/2 in the paper's Condition 2.
    pub observability: PbhTest,
    /// Radius within which eigenvalues shared one evaluation: each margin's `sigma_min` is
    /// exact to within this (absolute).
    pub cluster_radius: f64,
}

/// Why the test could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum PbhError {
    /// A had no eigenvalues computed (shape, non-finite entries or no Schur convergence).
    Eigenvalues(String),
    /// An SVD did not converge at this eigenvalue.
    Svd { lambda: Complex<f64> },
    /// The shapes do not fit (A n x n, B n x m, C p x n).
    Shape(String),
    /// The SDC pair could not be formed at the state (the dynamics' error).
    Sdc(String),
}

impl std::fmt::Display for PbhError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PbhError::Eigenvalues(w) => write!(f, "PBH test: eigenvalues of A: {w}"),
            PbhError::Svd { lambda } => write!(
                f,
                "PBH test: SVD did not converge at lambda = {} + {}i",
                lambda.re, lambda.im
            ),
            PbhError::Shape(w) => write!(f, "PBH test: {w}"),
            PbhError::Sdc(w) => write!(f, "PBH test: SDC at this state: {w}"),
        }
    }
}

/// The radius within which computed eigenvalues of `a` share one PBH evaluation:
/// `sqrt(eps) * max(1, ||A||_F)`, above the scatter sqrt(eps ||A||) of a computed defective
/// eigenvalue of Jordan size 2 (the SDC's), and small against the margins (an evaluation at a
/// representative is within this of the one at each member).
pub fn cluster_radius(a: &DMatrix<f64>) -> f64 {
    f64::EPSILON.sqrt() * a.norm().max(1.0)
}

/// Eigenvalues of `a`, one per cluster of radius `radius` (imaginary parts folded to >= 0,
/// and set to 0 when within `radius` of the real axis: the evaluation is then real).
pub fn eigenvalue_representatives(
    a: &DMatrix<f64>,
    radius: f64,
) -> Result<Vec<Complex<f64>>, PbhError> {
    if !a.is_square() {
        return Err(PbhError::Shape(format!(
            "A is {} x {}, not square",
            a.nrows(),
            a.ncols()
        )));
    }
    if !a.iter().all(|v| v.is_finite()) {
        return Err(PbhError::Eigenvalues("A has a non-finite entry".into()));
    }
    let schur = Schur::try_new(a.clone(), f64::EPSILON, MAX_ITERATIONS)
        .ok_or_else(|| PbhError::Eigenvalues("the Schur iteration did not converge".into()))?;
    let mut reps: Vec<Complex<f64>> = Vec::new();
    for l in schur.complex_eigenvalues().iter() {
        let im = if l.im.abs() <= radius {
            0.0
        } else {
            l.im.abs()
        };
        let l = Complex::new(l.re, im);
        if !reps.iter().any(|r| (r - l).norm() <= radius) {
            reps.push(l);
        }
    }
    Ok(reps)
}

/// Controllability of (A, B) at the eigenvalue representatives `lambdas`
/// ([`eigenvalue_representatives`]).
pub fn controllability_test(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    lambdas: &[Complex<f64>],
) -> Result<PbhTest, PbhError> {
    let n = a.nrows();
    if !a.is_square() || b.nrows() != n {
        return Err(PbhError::Shape(format!(
            "A {} x {} and B {} x {} do not fit",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    let ab = DMatrix::from_fn(n, n + b.ncols(), |i, j| {
        if j < n {
            a[(i, j)]
        } else {
            b[(i, j - n)]
        }
    });
    let norm = spectral_norm(&ab)?;
    let mut best = PbhTest {
        sigma_min: f64::INFINITY,
        norm,
        lambda: Complex::new(0.0, 0.0),
        rank: n,
        states: n,
    };
    for &l in lambdas {
        let (sigma_min, rank) = shifted_singular_values(&ab, n, l)?;
        best.rank = best.rank.min(rank);
        if sigma_min < best.sigma_min {
            best.sigma_min = sigma_min;
            best.lambda = l;
        }
    }
    if lambdas.is_empty() {
        best.sigma_min = 0.0;
    }
    Ok(best)
}

/// Observability of (A, C): the controllability test of (A', C') (same eigenvalues; the test
/// matrix `[A' - lambda I, C']` is the transpose of `[A - lambda I; C]`).
pub fn observability_test(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    lambdas: &[Complex<f64>],
) -> Result<PbhTest, PbhError> {
    controllability_test(&a.transpose(), &c.transpose(), lambdas)
}

/// Both tests of (A, B, C) at every eigenvalue of A.
pub fn pbh_margins(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<PbhMargins, PbhError> {
    let radius = cluster_radius(a);
    let lambdas = eigenvalue_representatives(a, radius)?;
    Ok(PbhMargins {
        controllability: controllability_test(a, b, &lambdas)?,
        observability: observability_test(a, c, &lambdas)?,
        cluster_radius: radius,
    })
}

/// `sigma_min` and the numerical rank of `[A - lambda I, B]` (`ab` = [A, B], n rows), real
/// arithmetic for a real lambda.
fn shifted_singular_values(
    ab: &DMatrix<f64>,
    n: usize,
    lambda: Complex<f64>,
) -> Result<(f64, usize), PbhError> {
    let sv = if lambda.im == 0.0 {
        let mut m = ab.clone();
        for i in 0..n {
            m[(i, i)] -= lambda.re;
        }
        singular_values(m)
    } else {
        let mut m = ab.map(|v| Complex::new(v, 0.0));
        for i in 0..n {
            m[(i, i)] -= lambda;
        }
        singular_values(m)
    }
    .ok_or(PbhError::Svd { lambda })?;
    let max = sv.iter().copied().fold(0.0f64, f64::max);
    let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
    let tol = ab.nrows().max(ab.ncols()) as f64 * f64::EPSILON * max;
    let rank = sv.iter().filter(|s| **s > tol).count();
    Ok((min, rank))
}

/// Singular values of `m` (no vectors), `None` when the SVD does not converge.
fn singular_values<T: nalgebra::ComplexField<RealField = f64>>(m: DMatrix<T>) -> Option<Vec<f64>> {
    SVD::try_new(m, false, false, f64::EPSILON, MAX_ITERATIONS)
        .map(|s| s.singular_values.iter().copied().collect())
}

/// `||m||_2`, the largest singular value.
fn spectral_norm(m: &DMatrix<f64>) -> Result<f64, PbhError> {
    let sv = singular_values(m.clone()).ok_or(PbhError::Svd {
        lambda: Complex::new(0.0, 0.0),
    })?;
    Ok(sv.iter().copied().fold(0.0f64, f64::max))
}
