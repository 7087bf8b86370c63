//! The relative residual of the Riccati equation `A'K + K A - K S K + Q = 0`:
//! `||A'K + KA - KSK + Q||_F / (||A'K||_F + ||KA||_F + ||KSK||_F + ||Q||_F)` (`||A'K||_F =
//! ||KA||_F` for symmetric `K`), with `S = G G'`, on the nonzero blocks only when the data has
//! the SDC structure of a mechanical system (`A = [[0, I], [0, A22]]`, `G = [0; G2]`).

use super::weights::Weight;
use super::{Branch, CareAllocator, CareWorkspace, Scratch};
use crate::linalg::checks::{check_finite, check_shape};
use crate::linalg::dense;
use crate::linalg::error::LinalgError;
use crate::linalg::norms::{fro_slice, norm1_slice};
use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix};

impl<D: Dim, M: Dim, H: Dim> CareWorkspace<D, M, H>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    /// Relative residual of `k` for the data of the current call; leaves the residual matrix
    /// in `res` and `(K G)'` in `kgt`.
    pub(super) fn residual_of(
        &mut self,
        branch: Branch,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
    ) -> f64 {
        let n = self.n();
        let k = &self.branches[branch.index()].k;
        let Scratch {
            res, t1, kg, kgt, ..
        } = Scratch::of(
            self.z.as_mut_slice(),
            self.zlu.as_mut_slice(),
            self.zinv.as_mut_slice(),
            n,
            self.g.ncols(),
        );
        let m = self.g.ncols();
        let p = self.half;
        if p > 0 && 2 * p == n {
            // A = [[0, I], [0, A22]]: K A = [0, K[:, ..p] + K[:, p..] A22]; G = [0; G2]:
            // K G = K[:, p..] G2.
            let ks = k.as_slice();
            t1[..p * n].fill(0.0);
            t1[p * n..].copy_from_slice(&ks[..p * n]);
            dense::gemm_strided(
                1.0,
                &ks[p * n..],
                0,
                n,
                n,
                p,
                &a.as_slice()[p * n + p..],
                n,
                p,
                1.0,
                &mut t1[p * n..],
                n,
            );
            dense::gemm_strided(
                1.0,
                &ks[p * n..],
                0,
                n,
                n,
                p,
                &self.g.as_slice()[p..],
                n,
                m,
                0.0,
                kg,
                n,
            );
        } else {
            dense::mul(k.as_slice(), n, n, a.as_slice(), n, t1); // K A
            dense::mul(k.as_slice(), n, n, self.g.as_slice(), m, kg); // K G
        }
        dense::transpose(kg, n, m, kgt);
        dense::mul_sym(kg, n, m, kgt, res); // K S K
        for v in res.iter_mut() {
            *v = -*v;
        }
        let ksk = fro_slice(res);
        let ka = fro_slice(t1);
        let qn = q.norm_fro();
        {
            let p = &*t1;
            for j in 0..n {
                for i in 0..n {
                    res[j * n + i] += p[j * n + i] + p[i * n + j] + q.at(i, j);
                }
            }
        }
        let num = fro_slice(res);
        let den = 2.0 * ka + ksk + qn;
        if !num.is_finite() {
            f64::INFINITY
        } else if den > 0.0 {
            num / den
        } else {
            num
        }
    }

    /// Relative residual of an arbitrary symmetric `k` for `a`, `q` and the `S` of the last call.
    pub fn relative_residual(
        &mut self,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        k: &OMatrix<f64, D, D>,
    ) -> Result<f64, LinalgError> {
        let n = self.n();
        check_shape(a, n, n, "CARE A")?;
        q.check_dim(n)?;
        check_shape(k, n, n, "CARE K")?;
        check_finite(k, "CARE K")?;
        // `k` goes into the K+ slot for `residual_of`; the stored K+ waits in `t3`.
        let plus = Branch::Stabilizing.index();
        Scratch::of(
            self.z.as_mut_slice(),
            self.zlu.as_mut_slice(),
            self.zinv.as_mut_slice(),
            n,
            self.g.ncols(),
        )
        .t3
        .copy_from_slice(self.branches[plus].k.as_slice());
        self.branches[plus].k.copy_from(k);
        // `a` need not be the last call's A: check its structure.
        let half = self.half;
        self.half = sdc_half(a.as_slice(), self.g.as_slice(), n, self.g.ncols());
        let r = self.residual_of(Branch::Stabilizing, a, q);
        self.half = half;
        let t3 = Scratch::of(
            self.z.as_mut_slice(),
            self.zlu.as_mut_slice(),
            self.zinv.as_mut_slice(),
            n,
            self.g.ncols(),
        )
        .t3;
        self.branches[plus].k.as_mut_slice().copy_from_slice(t3);
        Ok(r)
    }
}

/// `p` when `n = 2p`, `A = [[0, I_p], [0, *]]` and `G = [0; *]` exactly (column-major `a`,
/// `n x n`, and `g`, `n x m`), else 0.
pub(super) fn sdc_half(a: &[f64], g: &[f64], n: usize, m: usize) -> usize {
    let p = n / 2;
    if p == 0 || 2 * p != n || a.len() < n * n || g.len() < n * m {
        return 0;
    }
    // Exact zeros (and ones) by sums of magnitudes, which vectorise and propagate a NaN.
    let zero = |x: &[f64]| x.iter().map(|v| v.abs()).sum::<f64>() == 0.0;
    if !zero(&a[..p * n]) {
        return 0;
    }
    for j in 0..p {
        let c = &a[(p + j) * n..(p + j) * n + p];
        if !(zero(&c[..j]) && c[j] == 1.0 && zero(&c[j + 1..])) {
            return 0;
        }
    }
    for j in 0..m {
        if !zero(&g[j * n..j * n + p]) {
            return 0;
        }
    }
    p
}

/// 1-norm of a square matrix (re-exported helper for reports).
pub fn care_residual_norm1<D: Dim>(m: &OMatrix<f64, D, D>) -> f64
where
    DefaultAllocator: Allocator<D, D>,
{
    norm1_slice(m.as_slice(), m.nrows())
}
