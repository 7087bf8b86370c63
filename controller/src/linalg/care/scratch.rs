//! The call's `n x n` scratch of the Riccati solver, carved out of the cold start's `h x h`
//! buffers when they are free (outside the sign iteration and the extraction of K+ and K-),
//! so that the workspace holds no scratch of its own beside them; between calls it lends them
//! ([`Lent`]).

use super::{Branch, CareAllocator, CareWorkspace};
use crate::linalg::lyapunov::SchurForm;
use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix};

/// The `n x n` scratch matrices of a call outside the sign function and the extraction, in
/// the `h x h` buffers those two use (`h = 2n`: four `n x n` matrices in each), which are free
/// then: `S = G G'` (only to build the Hamiltonian, so it must not share `z`) and `T3` in
/// `zlu`; the refinement's `Res(K)`, `Delta`, `T1` (`K A`) and `T2` (the gap's factor) in
/// `zinv`. Slices, column-major.
pub(super) struct Scratch<'a> {
    pub(super) s: &'a mut [f64],
    /// The closed loops' Lyapunov scratch (in `z`): the Schur factorisation's work array and
    /// the solves' `W` and product.
    pub(super) work: &'a mut [f64],
    pub(super) w: &'a mut [f64],
    pub(super) tmp: &'a mut [f64],
    pub(super) t3: &'a mut [f64],
    pub(super) res: &'a mut [f64],
    pub(super) delta: &'a mut [f64],
    pub(super) t1: &'a mut [f64],
    pub(super) t2: &'a mut [f64],
    /// `K G` (`n x m`, in `zlu`) and its transpose (in `z`): `m <= n`, checked by
    /// [`CareWorkspace::new`].
    pub(super) kg: &'a mut [f64],
    pub(super) kgt: &'a mut [f64],
}

impl<'a> Scratch<'a> {
    /// The matrices in `z`, `zlu` and `zinv` (each `4 n^2` long), for `m` inputs.
    pub(super) fn of(
        z: &'a mut [f64],
        zlu: &'a mut [f64],
        zinv: &'a mut [f64],
        n: usize,
        m: usize,
    ) -> Self {
        let nn = n * n;
        let (work, rest) = z.split_at_mut(nn);
        let (w, rest) = rest.split_at_mut(nn);
        let (tmp, rest) = rest.split_at_mut(nn);
        let kgt = &mut rest[..n * m];
        let (s, rest) = zlu.split_at_mut(nn);
        let (t3, rest) = rest.split_at_mut(nn);
        let kg = &mut rest[..n * m];
        let (res, rest) = zinv.split_at_mut(nn);
        let (delta, rest) = rest.split_at_mut(nn);
        let (t1, rest) = rest.split_at_mut(nn);
        let (t2, _) = rest.split_at_mut(nn);
        Scratch {
            s,
            work,
            w,
            tmp,
            t3,
            res,
            delta,
            t1,
            t2,
            kg,
            kgt,
        }
    }
}

/// `n x n` blocks of the scratch a [`CareWorkspace`] lends between its calls ([`Lent`]).
pub const LENT_BLOCKS: usize = 12;

/// What a successful call leaves for the caller's next computation (the finite-time gain):
/// read-only views of the solution, beside the workspace's scratch, free until its next call
/// (which overwrites it): the `h x h` buffers `z`, `zlu`, `zinv` as [`LENT_BLOCKS`] column-major
/// `n x n` slices.
pub struct Lent<'a, D: Dim, M: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D, M>,
{
    /// The closed loop `A - S K-` of the last call's `K-`, factored (`None` when the last call
    /// did not leave it: see [`CareWorkspace::current_closed_loop_minus`]).
    pub closed_loop_minus: Option<&'a SchurForm<D>>,
    /// `G` with `S = G G'` of the last call.
    pub g: &'a OMatrix<f64, D, M>,
    /// `K-` of the last call.
    pub k_minus: &'a OMatrix<f64, D, D>,
    pub scratch: [&'a mut [f64]; LENT_BLOCKS],
}

impl<D: Dim, M: Dim, H: Dim> CareWorkspace<D, M, H>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    /// The last call's `K-`, its closed loop and `G`, and the scratch ([`Lent`]).
    pub fn lend(&mut self) -> Lent<'_, D, M> {
        let nn = self.n() * self.n();
        let current = self.offers_closed_loop(Branch::Antistabilizing);
        let minus = &self.branches[Branch::Antistabilizing.index()];
        let mut blocks = self
            .z
            .as_mut_slice()
            .chunks_exact_mut(nn)
            .chain(self.zlu.as_mut_slice().chunks_exact_mut(nn))
            .chain(self.zinv.as_mut_slice().chunks_exact_mut(nn));
        Lent {
            closed_loop_minus: current.then_some(&self.closed_loop),
            g: &self.g,
            k_minus: &minus.k,
            scratch: core::array::from_fn(|_| blocks.next().unwrap_or_default()),
        }
    }
}
