//! Coriolis and centrifugal terms: the vector c(q, qd) by Algorithm 1 lines 12-17 (RNEA with
//! qdd = 0, Eq. 6) and the paper's Coriolis matrix C = c qd^+ = c qd^T / (qd^T qd) of Eq. (7),
//! with C = 0 at qd = 0.

use crate::dynamics::error::DynamicsError;
use crate::dynamics::rnea::rnea;
use crate::multibody::data::Data;
use crate::multibody::model::Model;
use nalgebra::{SMatrix, SVector};

/// c(q, qd) into `data.coriolis_vector`.
pub fn coriolis_vector<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> Result<(), DynamicsError> {
    rnea(model, data, q, qd, &SVector::zeros(), &[])?;
    data.coriolis_vector = data.tau;
    Ok(())
}

/// The paper's C = c qd^T / (qd^T qd) into `data.coriolis` (also fills `data.coriolis_vector`).
pub fn coriolis_matrix_pinv<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> Result<(), DynamicsError> {
    coriolis_vector(model, data, q, qd)?;
    let n2 = qd.norm_squared();
    if n2 > 0.0 && n2.is_finite() {
        rank_one(&mut data.coriolis, &data.coriolis_vector, qd, n2);
    } else {
        data.coriolis.as_mut_slice().fill(0.0);
    }
    if data.coriolis.as_slice().iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DynamicsError::Overflow)
    }
}

/// C = c (qd' / n2) in place, entry by entry as nalgebra's `c * (qd.transpose() / n2)` computes
/// it (C_ij = (1 c_i) (qd_j / n2), and 1 c_i = c_i exactly), bit for bit. Plain loops, not
/// inlined: the nalgebra product, unrolled for N = 20, kept a 20 x 20 temporary and its
/// spills on the Cortex-A53's step stack (the frame's size: flight-image/README.md, "Memory
/// budget", second pass).
#[inline(never)]
fn rank_one<const N: usize>(
    out: &mut SMatrix<f64, N, N>,
    c: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    n2: f64,
) {
    for (j, &qj) in qd.iter().enumerate() {
        let s = qj / n2;
        for (i, &ci) in c.iter().enumerate() {
            out[(i, j)] = ci * s;
        }
    }
}
