//! Helpers shared by the `linalg_*` integration tests (the fixtures and the random generator
//! come from `test_support`).
#![allow(dead_code, unused_imports)]

use nalgebra::{DMatrix, Dyn};

pub use test_support::fixtures::{load_json, mat};
pub use test_support::Rng;

pub fn rel_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

pub fn dyn_n(n: usize) -> Dyn {
    Dyn(n)
}

/// Spectrum real parts by nalgebra's eigenvalue routine (used as the independent check).
pub fn real_parts(a: &DMatrix<f64>) -> Vec<f64> {
    a.clone()
        .complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .collect()
}

/// Run `f` on a thread with a large stack (fixed-size 40x40 workspaces are big).
pub fn with_big_stack<F: FnOnce() + Send + 'static>(f: F) {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(f)
        .expect("spawn")
        .join()
        .expect("test thread panicked");
}

/// The robot's SDC structure: A = [[0, I], [0, -Minv C]], B = [[0], [Minv]], diagonal Q, R.
pub fn robot_like(
    m: usize,
    rng: &mut Rng,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let x = rng.matrix(m, m, 1.0);
    let mut mm = &x * x.transpose() / m as f64;
    for i in 0..m {
        mm[(i, i)] += 1.0 + rng.sym(1.0).abs() * 2.0;
    }
    let cc = rng.matrix(m, m, 1.0) * 0.3;
    let minv = mm.try_inverse().expect("SPD");
    let n = 2 * m;
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, m);
    let mc = -&minv * cc;
    for i in 0..m {
        a[(i, m + i)] = 1.0;
        for j in 0..m {
            a[(m + i, m + j)] = mc[(i, j)];
            b[(m + i, j)] = minv[(i, j)];
        }
    }
    let mut q = DMatrix::zeros(n, n);
    for i in 0..n {
        q[(i, i)] = if i < m {
            10.0 + 40.0 * rng.sym(1.0).abs()
        } else {
            1.0 + rng.sym(1.0).abs()
        };
    }
    let mut r = DMatrix::zeros(m, m);
    for i in 0..m {
        r[(i, i)] = 0.05 + 0.5 * rng.sym(1.0).abs();
    }
    (a, b, q, r)
}
