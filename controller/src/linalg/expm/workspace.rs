//! The buffers of the exponential: [`ExpmVectors`] (vectors and options) and the matrices of
//! [`ExpmWorkspace`], or the caller's ([`super::expm_quasi_triangular_in`]).

use super::Buffers;
use crate::linalg::dense::filled;
use nalgebra::{allocator::Allocator, Const, DefaultAllocator, Dim, OMatrix, OVector};

/// The vectors and options of an `n x n` exponential: what [`expm_quasi_triangular_in`]
/// needs beside its nine `n x n` matrices, which it takes from the caller.
pub struct ExpmVectors<D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    pub(super) ipiv: OVector<usize, D>,
    pub(super) x1: OVector<f64, D>,
    pub(super) x2: OVector<f64, D>,
    /// Column extents of the quasi-triangular input (see `quasi_triangular.rs`).
    pub(super) ext: OVector<usize, D>,
    /// Estimate the condition of the Pade denominator (default `true`). Off, the report's
    /// `denominator_cond1` is NaN: the degree choice bounds it anyway (Higham 2005, 2.5), so a
    /// caller that only needs the exponential saves the estimate's triangular solves.
    pub estimate_condition: bool,
    /// Allow the block Parlett split of [`expm_quasi_triangular`] (default `true`; off, one
    /// scaling and squaring for the whole matrix).
    pub allow_split: bool,
}

/// `n x n` matrices of one exponential: the powers and Pade terms, and the blocks of a split.
pub const EXPM_MATRICES: usize = 9;

/// Buffers of one `n x n` exponential: [`ExpmVectors`] (derefs to them, the options) and
/// [`EXPM_MATRICES`] matrices.
pub struct ExpmWorkspace<D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    vectors: ExpmVectors<D>,
    /// a, a2, a4, a6, u, v, tmp, then the split's two blocks.
    mats: [OMatrix<f64, D, D>; EXPM_MATRICES],
}

impl<D: Dim> ExpmVectors<D>
where
    DefaultAllocator: Allocator<D>,
{
    pub fn new(n: D) -> Self {
        ExpmVectors {
            ipiv: OVector::from_element_generic(n, nalgebra::Const::<1>, 0usize),
            x1: OVector::zeros_generic(n, nalgebra::Const::<1>),
            x2: OVector::zeros_generic(n, nalgebra::Const::<1>),
            ext: OVector::from_element_generic(n, nalgebra::Const::<1>, 0usize),
            estimate_condition: true,
            allow_split: true,
        }
    }

    /// `n`.
    pub fn dim(&self) -> usize {
        self.x1.nrows()
    }

    /// The buffers of one scaling and squaring (`mats`: seven `n x n` slices).
    pub(super) fn buffers<'a>(&'a mut self, mats: [&'a mut [f64]; 7]) -> Buffers<'a> {
        let [a, a2, a4, a6, u, v, tmp] = mats;
        Buffers {
            a,
            a2,
            a4,
            a6,
            u,
            v,
            tmp,
            x1: self.x1.as_mut_slice(),
            x2: self.x2.as_mut_slice(),
            ext: self.ext.as_mut_slice(),
            ipiv: self.ipiv.as_mut_slice(),
        }
    }
}

impl<D: Dim> ExpmWorkspace<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    pub fn new(n: D) -> Self {
        let z = || OMatrix::<f64, D, D>::zeros_generic(n, n);
        ExpmWorkspace {
            vectors: ExpmVectors::new(n),
            mats: [z(), z(), z(), z(), z(), z(), z(), z(), z()],
        }
    }

    /// The vectors and the nine matrices as slices.
    pub(super) fn parts(&mut self) -> (&mut ExpmVectors<D>, [&mut [f64]; EXPM_MATRICES]) {
        let [a, a2, a4, a6, u, v, tmp, b1, b2] = &mut self.mats;
        let mats = [a, a2, a4, a6, u, v, tmp, b1, b2].map(|m| m.as_mut_slice());
        (&mut self.vectors, mats)
    }
}

impl<const N: usize> ExpmVectors<Const<N>> {
    /// Every buffer zero and both options off, at compile time.
    pub const ZEROED: Self = ExpmVectors {
        ipiv: filled(0),
        x1: filled(0.0),
        x2: filled(0.0),
        ext: filled(0),
        estimate_condition: false,
        allow_split: false,
    };
}

impl<const N: usize> ExpmWorkspace<Const<N>> {
    /// Every buffer zero and both options off, at compile time (the all-zero value an
    /// unconfigured controller's slot takes by a copy of constant memory); the owner sets the
    /// options it wants ([`Self::new`]'s defaults are both on).
    pub const ZEROED: Self = ExpmWorkspace {
        vectors: ExpmVectors::ZEROED,
        mats: [filled(0.0); EXPM_MATRICES],
    };
}

impl<D: Dim> core::ops::Deref for ExpmWorkspace<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    type Target = ExpmVectors<D>;
    fn deref(&self) -> &ExpmVectors<D> {
        &self.vectors
    }
}

impl<D: Dim> core::ops::DerefMut for ExpmWorkspace<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    fn deref_mut(&mut self) -> &mut ExpmVectors<D> {
        &mut self.vectors
    }
}
