//! Mass matrix by the paper's method, Algorithm 1 with Eq. (5): n calls of the inverse dynamics
//! (Algorithm 2) with qd = 0 and qdd = e_i give the columns M(:, i). Kept as the reference
//! implementation of the paper; `crba` is the fast path.

use crate::dynamics::error::DynamicsError;
use crate::dynamics::rnea::rnea;
use crate::multibody::data::Data;
use crate::multibody::model::Model;
use nalgebra::SVector;

/// M(q) into `data.mass`, column by column from RNEA.
pub fn mass_matrix_rnea<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &SVector<f64, N>,
) -> Result<(), DynamicsError> {
    let zero = SVector::<f64, N>::zeros();
    for i in 0..N {
        data.scratch_q.fill(0.0);
        data.scratch_q[i] = 1.0;
        let unit = data.scratch_q;
        rnea(model, data, q, &zero, &unit, &[])?;
        let col = data.tau;
        data.mass.set_column(i, &col);
    }
    Ok(())
}
