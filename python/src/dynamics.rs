//! `Dynamics`: the controller's dynamics of any URDF the CLI accepts (`sms-sim dynamics
//! --model`: a tree of 0 to 64 revolute and prismatic joints): the mass matrix M (CRBA), the
//! Coriolis vector c, the paper's Coriolis matrix C = c qd^+ (Eq. 7) and the Christoffel one,
//! the SDC pair A(x), B(x) (Eq. 12), and the plant's articulated-body forward dynamics (ABA,
//! not M^-1). Coordinates in the order of `joint_names` (depth-first from the root link,
//! siblings in document order).
//!
//! The flight code's sizes are const generics, so a model is one of 65 compiled sizes, chosen
//! at load time ([`with_pair`]).

use crate::arrays::{out_dmatrix, out_vector, vector_dyn};
use crate::errors::{ModelError, ScenarioError};
use crate::single_task::lock;
use controller::dynamics::christoffel::coriolis_matrix_christoffel;
use controller::dynamics::coriolis::coriolis_matrix_pinv;
use controller::dynamics::crba::crba;
use controller::dynamics::sdc::{sdc, Sdc};
use controller::{CoriolisChoice, Data, Model};
use nalgebra::{DMatrix, SMatrix, SVector, Vector3};
use plant_sim::aba::{aba_with_gravity, AbaWorkspace};
use plant_sim::model_loader::{to_joint_model, DEFAULT_URDF, MAX_HOST_DOF};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Mutex;

/// The dynamics of one model size, behind a size-free interface.
trait Ops: Send {
    fn dof(&self) -> usize;
    fn names(&self) -> Vec<String>;
    fn mass(&mut self, q: &[f64]) -> Result<DMatrix<f64>, String>;
    /// (c, C = c qd^+).
    fn coriolis(&mut self, q: &[f64], qd: &[f64]) -> Result<(Vec<f64>, DMatrix<f64>), String>;
    fn christoffel(&mut self, q: &[f64], qd: &[f64]) -> Result<DMatrix<f64>, String>;
    fn sdc(
        &mut self,
        q: &[f64],
        qd: &[f64],
        choice: CoriolisChoice,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>), String>;
    fn aba(&mut self, q: &[f64], qd: &[f64], tau: &[f64], g: [f64; 3]) -> Result<Vec<f64>, String>;
}

struct Sized<const N: usize, const NX: usize> {
    model: Model<N>,
    data: Box<Data<N>>,
    sdc: Box<Sdc<N, NX>>,
    aba: Box<AbaWorkspace<N>>,
}

fn dm<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

fn sv<const N: usize>(v: &[f64]) -> SVector<f64, N> {
    SVector::from_column_slice(v)
}

impl<const N: usize, const NX: usize> Ops for Sized<N, NX> {
    fn dof(&self) -> usize {
        N
    }
    fn names(&self) -> Vec<String> {
        self.model
            .joints
            .iter()
            .map(|j| j.name.to_string())
            .collect()
    }
    fn mass(&mut self, q: &[f64]) -> Result<DMatrix<f64>, String> {
        crba(&self.model, &mut self.data, &sv(q)).map_err(|e| e.to_string())?;
        Ok(dm(&self.data.mass))
    }
    fn coriolis(&mut self, q: &[f64], qd: &[f64]) -> Result<(Vec<f64>, DMatrix<f64>), String> {
        coriolis_matrix_pinv(&self.model, &mut self.data, &sv(q), &sv(qd))
            .map_err(|e| e.to_string())?;
        let c = self.data.coriolis_vector.iter().copied().collect();
        Ok((c, dm(&self.data.coriolis)))
    }
    fn christoffel(&mut self, q: &[f64], qd: &[f64]) -> Result<DMatrix<f64>, String> {
        coriolis_matrix_christoffel(&self.model, &mut self.data, &sv(q), &sv(qd))
            .map_err(|e| e.to_string())?;
        Ok(dm(&self.data.coriolis))
    }
    fn sdc(
        &mut self,
        q: &[f64],
        qd: &[f64],
        choice: CoriolisChoice,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>), String> {
        sdc(
            &self.model,
            &mut self.data,
            &mut self.sdc,
            &sv(q),
            &sv(qd),
            choice,
        )
        .map_err(|e| e.to_string())?;
        Ok((dm(&self.sdc.a), dm(&self.sdc.b)))
    }
    fn aba(&mut self, q: &[f64], qd: &[f64], tau: &[f64], g: [f64; 3]) -> Result<Vec<f64>, String> {
        let gravity = Vector3::from(g);
        aba_with_gravity(
            &self.model,
            &mut self.aba,
            &sv(q),
            &sv(qd),
            &sv(tau),
            &gravity,
        )
        .map(|a| a.iter().copied().collect())
        .map_err(|e| format!("{e:?}"))
    }
}

fn sized<const N: usize, const NX: usize>(
    desc: &urdf_import::Description,
) -> Result<Box<dyn Ops>, String> {
    Ok(Box::new(Sized::<N, NX> {
        model: to_joint_model::<N>(desc)?,
        data: Box::new(Data::new()),
        sdc: Box::new(Sdc::new()),
        aba: Box::new(AbaWorkspace::new()),
    }))
}

/// `sized::<N, 2 N>(desc)` for the run-time joint count `$n` (0 to [`MAX_HOST_DOF`]).
macro_rules! with_pair {
    ($n:expr, $desc:expr; $(($k:literal, $kx:literal))*) => {
        match $n {
            $( $k => Some(sized::<$k, $kx>($desc)), )*
            _ => None,
        }
    };
}

fn load(desc: &urdf_import::Description) -> Result<Box<dyn Ops>, String> {
    let n = desc.joints.len();
    with_pair!(n, desc; (0, 0) (1, 2) (2, 4) (3, 6) (4, 8) (5, 10) (6, 12) (7, 14) (8, 16) (9, 18) (10, 20) (11, 22) (12, 24) (13, 26) (14, 28) (15, 30) (16, 32) (17, 34) (18, 36) (19, 38) (20, 40) (21, 42) (22, 44) (23, 46) (24, 48) (25, 50) (26, 52) (27, 54) (28, 56) (29, 58) (30, 60) (31, 62) (32, 64) (33, 66) (34, 68) (35, 70) (36, 72) (37, 74) (38, 76) (39, 78) (40, 80) (41, 82) (42, 84) (43, 86) (44, 88) (45, 90) (46, 92) (47, 94) (48, 96) (49, 98) (50, 100) (51, 102) (52, 104) (53, 106) (54, 108) (55, 110) (56, 112) (57, 114) (58, 116) (59, 118) (60, 120) (61, 122) (62, 124) (63, 126) (64, 128)).unwrap_or_else(|| {
        Err(format!(
            "model '{}' has {n} joints; the dynamics support 0 to {MAX_HOST_DOF}",
            desc.name
        ))
    })
}

/// The dynamics of a robot model (a URDF file; the built-in robot when none is given).
#[pyclass(frozen, module = "sms_sdre")]
pub struct Dynamics {
    ops: Mutex<Box<dyn Ops>>,
    dof: usize,
    names: Vec<String>,
}

impl Dynamics {
    fn args(
        &self,
        q: &Bound<'_, PyAny>,
        qd: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let q = vector_dyn("q", q, self.dof)?;
        let qd = match qd {
            Some(v) => vector_dyn("qd", v, self.dof)?,
            None => vec![0.0; self.dof],
        };
        Ok((q, qd))
    }
}

fn model_err(e: String) -> PyErr {
    ModelError::new_err(e)
}

#[pymethods]
impl Dynamics {
    /// Load `urdf` (a path; None: the built-in models/sms20.urdf). Raises ScenarioError for a
    /// file the importer refuses (the message names the element and value), ModelError for a
    /// model of more than 64 joints.
    #[new]
    #[pyo3(signature = (urdf=None))]
    fn new(urdf: Option<PathBuf>) -> PyResult<Self> {
        let desc = match &urdf {
            Some(p) => urdf_import::load_urdf(p).map_err(ScenarioError::new_err)?,
            None => urdf_import::parse_urdf(DEFAULT_URDF)
                .map_err(|e| ScenarioError::new_err(format!("built-in model: {e}")))?,
        };
        let ops = load(&desc).map_err(model_err)?;
        Ok(Dynamics {
            dof: ops.dof(),
            names: ops.names(),
            ops: Mutex::new(ops),
        })
    }

    /// Number of joints (coordinates) n.
    #[getter]
    fn dof(&self) -> usize {
        self.dof
    }

    /// The coordinate names, in the order of q.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.names.clone()
    }

    /// The joint-space mass matrix M(q) (n x n), by the CRBA.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let (q, _) = self.args(q, None)?;
        let m = lock(&self.ops).mass(&q).map_err(model_err)?;
        Ok(out_dmatrix(py, &m))
    }

    /// The Coriolis and centrifugal vector c(q, qd) (n): M qdd + c = tau.
    fn coriolis_vector<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let (q, qd) = self.args(q, Some(qd))?;
        let (c, _) = lock(&self.ops).coriolis(&q, &qd).map_err(model_err)?;
        Ok(out_vector(py, &c))
    }

    /// A Coriolis matrix C(q, qd) (n x n) with C qd = c: the paper's C = c qd^T / (qd^T qd)
    /// (Eq. 7; 0 at qd = 0) by default, the Christoffel-consistent one (Mdot = C + C^T) with
    /// `christoffel=True`.
    #[pyo3(signature = (q, qd, christoffel=false))]
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        christoffel: bool,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let (q, qd) = self.args(q, Some(qd))?;
        let mut ops = lock(&self.ops);
        let c = if christoffel {
            ops.christoffel(&q, &qd)
        } else {
            ops.coriolis(&q, &qd).map(|(_, c)| c)
        }
        .map_err(model_err)?;
        Ok(out_dmatrix(py, &c))
    }

    /// The SDC pair (A, B) of Eq. 12 at x = [q; qd]: A = [[0, I], [0, -M^-1 C]] (2n x 2n),
    /// B = [[0], [M^-1]] (2n x n), with the paper's C or (`christoffel=True`) the
    /// Christoffel one.
    #[pyo3(signature = (q, qd, christoffel=false))]
    #[allow(clippy::type_complexity)]
    fn sdc<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        christoffel: bool,
    ) -> PyResult<(
        Bound<'py, numpy::PyArray2<f64>>,
        Bound<'py, numpy::PyArray2<f64>>,
    )> {
        let (q, qd) = self.args(q, Some(qd))?;
        let choice = if christoffel {
            CoriolisChoice::Christoffel
        } else {
            CoriolisChoice::PseudoInverse
        };
        let (a, b) = lock(&self.ops).sdc(&q, &qd, choice).map_err(model_err)?;
        Ok((out_dmatrix(py, &a), out_dmatrix(py, &b)))
    }

    /// Forward dynamics qdd(q, qd, tau) (n) by the plant's articulated-body algorithm (not
    /// M^-1), in the uniform gravity field `gravity` (m/s^2 in the inertial frame; default
    /// none: orbit).
    #[pyo3(signature = (q, qd, tau, gravity=(0.0, 0.0, 0.0)))]
    fn aba<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        gravity: (f64, f64, f64),
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let (q, qd) = self.args(q, Some(qd))?;
        let tau = vector_dyn("tau", tau, self.dof)?;
        let qdd = lock(&self.ops)
            .aba(&q, &qd, &tau, [gravity.0, gravity.1, gravity.2])
            .map_err(model_err)?;
        Ok(out_vector(py, &qdd))
    }
}
