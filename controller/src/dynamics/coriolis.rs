//! Coriolis and centrifugal terms: the vector c(q, qd) by Algorithm 1 lines 12-17 (RNEA with
//! qdd = 0, Eq. 6) and the paper's Coriolis matrix C = c qd^+ = c qd^T / (qd^T qd) of Eq. (7),
//! with C = 0 at qd = 0.

use crate::dynamics::error::DynamicsError;
use crate::dynamics::rnea::rnea;
use crate::multibody::data::Data;
use crate::multibody::model::Model;
use nalgebra::SVector;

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
        data.coriolis = data.coriolis_vector * (qd.transpose() / n2);
    } else {
        data.coriolis.as_mut_slice().fill(0.0);
    }
    if data.coriolis.as_slice().iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DynamicsError::Overflow)
    }
}
