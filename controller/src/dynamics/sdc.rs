//! State-dependent coefficient matrices of the paper's Eq. (12), for x = [q; qd]:
//! A(x) = [[0, I], [0, -M^-1 C]], B(x) = [[0], [M^-1]], from M(q) by the CRBA and C(q, qd) by
//! the chosen factorisation.

use crate::dynamics::christoffel::coriolis_matrix_christoffel;
use crate::dynamics::coriolis::coriolis_matrix_pinv;
use crate::dynamics::crba::crba;
use crate::dynamics::error::DynamicsError;
use crate::linalg::filled;
use crate::multibody::data::Data;
use crate::multibody::model::Model;
use nalgebra::{SMatrix, SVector};

/// Which Coriolis matrix enters A(x).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CoriolisChoice {
    /// The paper's C = c qd^+ (Eq. 7).
    PseudoInverse,
    /// The Christoffel-consistent C (Mdot = C + C^T).
    Christoffel,
}

/// The SDC pair, `NX = 2 N` states.
pub struct Sdc<const N: usize, const NX: usize> {
    pub a: SMatrix<f64, NX, NX>,
    pub b: SMatrix<f64, NX, N>,
}

impl<const N: usize, const NX: usize> Sdc<N, NX> {
    const SIZES_MATCH: () = assert!(NX == 2 * N, "the SDC needs NX = 2 N");

    /// The constant blocks (the zeros and the identity) are set here once; [`sdc`] rewrites only
    /// the state-dependent blocks -M^-1 C and M^-1.
    pub fn new() -> Self {
        let mut sdc = Self::ZEROED;
        sdc.set_constant_blocks();
        sdc
    }

    /// All zero, at compile time (the buffers of an unconfigured controller; not an SDC pair
    /// until [`Self::set_constant_blocks`]).
    pub const ZEROED: Self = {
        let () = Self::SIZES_MATCH;
        Sdc {
            a: filled(0.0),
            b: filled(0.0),
        }
    };

    /// The constant blocks of A: zero, the identity above right.
    pub fn set_constant_blocks(&mut self) {
        self.a.fill(0.0);
        self.a.fixed_view_mut::<N, N>(0, N).fill_with_identity();
    }
}

impl<const N: usize, const NX: usize> Default for Sdc<N, NX> {
    fn default() -> Self {
        Self::new()
    }
}

/// Fill `data.mass`, `data.mass_inv`, `data.coriolis` and the SDC pair at x = [q; qd].
pub fn sdc<const N: usize, const NX: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    out: &mut Sdc<N, NX>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    choice: CoriolisChoice,
) -> Result<(), DynamicsError> {
    let () = Sdc::<N, NX>::SIZES_MATCH;
    crba(model, data, q)?;
    match choice {
        CoriolisChoice::PseudoInverse => coriolis_matrix_pinv(model, data, q, qd)?,
        CoriolisChoice::Christoffel => coriolis_matrix_christoffel(model, data, q, qd)?,
    }
    data.chol
        .factor(&data.mass)
        .map_err(|_| DynamicsError::MassMatrixNotPositiveDefinite)?;
    data.chol
        .inverse_to(&mut data.mass_inv)
        .map_err(|_| DynamicsError::Overflow)?;
    match choice {
        // C = c qd' / (qd' qd) is rank one: -M^-1 C = -(M^-1 c) qd' / (qd' qd), no N^3 product.
        CoriolisChoice::PseudoInverse => {
            let n2 = qd.norm_squared();
            if n2 > 0.0 {
                minus_rank_one(out, &data.mass_inv, &data.coriolis_vector, qd, n2);
            } else {
                out.a.fixed_view_mut::<N, N>(N, N).fill(0.0);
            }
        }
        CoriolisChoice::Christoffel => minus_product(out, &data.mass_inv, &data.coriolis),
    }
    out.b.fixed_view_mut::<N, N>(N, 0).copy_from(&data.mass_inv);
    if out
        .a
        .fixed_view::<N, N>(N, N)
        .iter()
        .chain(data.mass_inv.as_slice())
        .all(|x| x.is_finite())
    {
        Ok(())
    } else {
        Err(DynamicsError::Overflow)
    }
}

/// The lower-right block of A for the rank-one C: -(M^-1 c) qd' / (qd' qd), written in place,
/// with nalgebra's operations in nalgebra's order (`M^-1 * c` and `gemm(-1 / n2, y, qd', 0)`:
/// y_i = sum_j M^-1_ij c_j accumulated over j, then a_ij = (alpha y_i) qd_j), bit for bit.
/// Plain loops because the nalgebra calls, unrolled for N = 20 on the Cortex-A53, kept a
/// frame of spills and a product temporary on the step's stack (their sizes:
/// flight-image/README.md, "Memory budget", second pass).
#[inline(never)]
fn minus_rank_one<const N: usize, const NX: usize>(
    out: &mut Sdc<N, NX>,
    mass_inv: &SMatrix<f64, N, N>,
    c: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    n2: f64,
) {
    let mut y = [0.0f64; N];
    for (j, &cj) in c.iter().enumerate() {
        let col = mass_inv.column(j);
        for (yi, &m) in y.iter_mut().zip(col.iter()) {
            *yi = if j == 0 { m * cj } else { m * cj + *yi };
        }
    }
    let alpha = -1.0 / n2;
    for (j, &qj) in qd.iter().enumerate() {
        for (i, &yi) in y.iter().enumerate() {
            out.a[(N + i, N + j)] = alpha * yi * qj;
        }
    }
}

/// The lower-right block of A for a full C: -M^-1 C, written in place, with the operations of
/// nalgebra's `gemm(-1, M^-1, C, 0)` (column j: a_ij = sum over k of (-1 m_ik) c_kj,
/// accumulated from k = 0 up, the first term alone), bit for bit. Plain loops, not inlined:
/// the unrolled 20 x 20 x 20 nalgebra product kept a frame of spills (its size:
/// flight-image/README.md, "Memory budget", second pass).
#[inline(never)]
fn minus_product<const N: usize, const NX: usize>(
    out: &mut Sdc<N, NX>,
    mass_inv: &SMatrix<f64, N, N>,
    coriolis: &SMatrix<f64, N, N>,
) {
    for j in 0..N {
        let mut col = [0.0f64; N];
        for k in 0..N {
            let ckj = coriolis[(k, j)];
            for (i, y) in col.iter_mut().enumerate() {
                let term = -1.0 * mass_inv[(i, k)] * ckj;
                *y = if k == 0 { term } else { term + *y };
            }
        }
        for (i, &y) in col.iter().enumerate() {
            out.a[(N + i, N + j)] = y;
        }
    }
}
