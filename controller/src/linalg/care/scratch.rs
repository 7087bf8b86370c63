//! The call's `n x n` scratch of the Riccati solver, carved out of the cold start's `h x h`
//! buffers when they are free (outside the sign iteration and the extraction of K+ and K-),
//! so that the workspace holds no scratch of its own beside them.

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
}

impl<'a> Scratch<'a> {
    /// The matrices in `z`, `zlu` and `zinv` (each `4 n^2` long).
    pub(super) fn of(z: &'a mut [f64], zlu: &'a mut [f64], zinv: &'a mut [f64], n: usize) -> Self {
        let nn = n * n;
        let (work, rest) = z.split_at_mut(nn);
        let (w, rest) = rest.split_at_mut(nn);
        let (tmp, _) = rest.split_at_mut(nn);
        let (s, rest) = zlu.split_at_mut(nn);
        let (t3, _) = rest.split_at_mut(nn);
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
        }
    }
}
