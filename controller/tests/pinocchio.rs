//! Agreement with an independent rigid-body library: fixtures from Pinocchio 4.1 on
//! `models/sms20.urdf`, written by `scripts/gen_pinocchio_fixtures.py` (21 states: home at rest,
//! the regulation target at rest, home moving, 18 seeded random states, the last one fast).
//!
//! Error measures (all relative, tolerance `TOL` = 1e-10):
//! - M: per entry, |M_ij - P_ij| / sqrt(P_ii P_jj). M spans 1e-4 (wrist) to 1e3 (base mass), so
//!   a plain max-norm would not see the arm entries; sqrt(M_ii M_jj) bounds |M_ij| for an SPD M.
//! - vectors c, tau: max_i |x_i - p_i| / max_i |p_i| (inf-norm of the reference).
//! - Coriolis matrices: per entry, |C_ij - P_ij| / (sqrt(P_ii P_jj) |qd|_inf), the scale of
//!   C ~ (dM/dq) qd with M's entry scaling (the arm's lever arms are below 1 m).
//! - kinetic energy: |T - T_ref| / T_ref.
//!
//! States at rest have c = 0 and C = 0 exactly in both libraries; those are checked absolutely.

use controller::dynamics::christoffel::coriolis_matrix_christoffel;
use controller::dynamics::coriolis::coriolis_vector;
use controller::dynamics::crba::crba;
use controller::dynamics::energy::kinetic_energy;
use controller::dynamics::mass_matrix::mass_matrix_rnea;
use controller::dynamics::rnea::rnea;
use controller::models::SMS20;
use controller::Data;
use nalgebra::{SMatrix, SVector};
use serde::Deserialize;

const N: usize = 20;
const TOL: f64 = 1e-10;
type V = SVector<f64, N>;
type Mat = SMatrix<f64, N, N>;

#[derive(Deserialize)]
struct Fixture {
    library: String,
    joint_names: Vec<String>,
    gravity: [f64; 3],
    states: Vec<State>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct State {
    label: String,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    M: Vec<Vec<f64>>,
    c: Vec<f64>,
    tau: Vec<f64>,
    C_pinocchio: Vec<Vec<f64>>,
    C_christoffel: Vec<Vec<f64>>,
    kinetic_energy: f64,
}

/// A fixture state in the controller's coordinates (mapped by joint name).
struct Case {
    label: String,
    q: V,
    qd: V,
    qdd: V,
    m: Mat,
    c: V,
    tau: V,
    c_pin: Mat,
    c_chr: Mat,
    ke: f64,
}

fn load() -> Vec<Case> {
    let text = include_str!("data/pinocchio_sms20.json");
    let fx: Fixture = serde_json::from_str(text).expect("fixture parses");
    assert!(fx.library.starts_with("pinocchio"), "{}", fx.library);
    assert_eq!(fx.gravity, [0.0; 3], "fixtures must be gravity-free");
    assert_eq!(fx.joint_names.len(), N);
    // Fixture coordinate k is our coordinate perm[k].
    let perm: Vec<usize> = fx
        .joint_names
        .iter()
        .map(|n| {
            SMS20
                .joint_index(n)
                .unwrap_or_else(|| panic!("fixture joint {n} not in the model"))
        })
        .collect();
    let vec = |x: &[f64]| {
        assert_eq!(x.len(), N);
        let mut v = V::zeros();
        for (k, &p) in perm.iter().enumerate() {
            v[p] = x[k];
        }
        v
    };
    let mat = |x: &[Vec<f64>]| {
        assert_eq!(x.len(), N);
        let mut m = Mat::zeros();
        for (a, &pa) in perm.iter().enumerate() {
            assert_eq!(x[a].len(), N);
            for (b, &pb) in perm.iter().enumerate() {
                m[(pa, pb)] = x[a][b];
            }
        }
        m
    };
    let cases: Vec<Case> = fx
        .states
        .iter()
        .map(|s| Case {
            label: s.label.clone(),
            q: vec(&s.q),
            qd: vec(&s.qd),
            qdd: vec(&s.qdd),
            m: mat(&s.M),
            c: vec(&s.c),
            tau: vec(&s.tau),
            c_pin: mat(&s.C_pinocchio),
            c_chr: mat(&s.C_christoffel),
            ke: s.kinetic_energy,
        })
        .collect();
    assert!(cases.len() >= 20, "expected ~20 fixture states");
    cases
}

/// max_ij |a_ij - b_ij| / (sqrt(M_ii M_jj) * s), with M the reference mass matrix.
fn mass_scaled_err(a: &Mat, b: &Mat, m: &Mat, s: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..N {
        for j in 0..N {
            let scale = (m[(i, i)] * m[(j, j)]).sqrt() * s;
            worst = worst.max((a[(i, j)] - b[(i, j)]).abs() / scale);
        }
    }
    worst
}

/// max_i |a_i - b_i| / max_i |b_i|; absolute when the reference is exactly zero.
fn vec_err(a: &V, b: &V) -> f64 {
    let scale = b.amax();
    let diff = (a - b).amax();
    if scale > 0.0 {
        diff / scale
    } else {
        diff
    }
}

/// Worst error of one quantity over the states, for the report.
struct Worst(&'static str, f64, String);

impl Worst {
    fn new(name: &'static str) -> Self {
        Worst(name, 0.0, String::new())
    }
    fn see(&mut self, e: f64, label: &str) {
        assert!(
            e <= TOL,
            "{} differs from Pinocchio at state {label}: relative error {e:.3e} > {TOL:.0e}",
            self.0
        );
        if e >= self.1 {
            self.1 = e;
            self.2 = label.to_string();
        }
    }
    fn report(&self) {
        eprintln!("{:<28} max rel err {:.2e} (at {})", self.0, self.1, self.2);
    }
}

#[test]
fn mass_matrix_agrees_with_pinocchio() {
    let mut data = Data::<N>::new();
    let (mut w_crba, mut w_alg1) = (Worst::new("M (CRBA)"), Worst::new("M (Algorithm 1)"));
    for case in load() {
        crba(&SMS20, &mut data, &case.q).unwrap();
        w_crba.see(
            mass_scaled_err(&data.mass, &case.m, &case.m, 1.0),
            &case.label,
        );
        mass_matrix_rnea(&SMS20, &mut data, &case.q).unwrap();
        w_alg1.see(
            mass_scaled_err(&data.mass, &case.m, &case.m, 1.0),
            &case.label,
        );
    }
    w_crba.report();
    w_alg1.report();
}

#[test]
fn coriolis_vector_and_inverse_dynamics_agree_with_pinocchio() {
    let mut data = Data::<N>::new();
    let (mut w_c, mut w_tau) = (Worst::new("c (RNEA, qdd = 0)"), Worst::new("tau (RNEA)"));
    for case in load() {
        coriolis_vector(&SMS20, &mut data, &case.q, &case.qd).unwrap();
        if case.qd.amax() == 0.0 {
            assert_eq!(case.c.amax(), 0.0, "{}: Pinocchio c at rest", case.label);
            assert_eq!(
                data.coriolis_vector.amax(),
                0.0,
                "{}: c at rest",
                case.label
            );
        }
        w_c.see(vec_err(&data.coriolis_vector, &case.c), &case.label);
        rnea(&SMS20, &mut data, &case.q, &case.qd, &case.qdd, &[]).unwrap();
        w_tau.see(vec_err(&data.tau, &case.tau), &case.label);
    }
    w_c.report();
    w_tau.report();
}

/// The Christoffel-symbol C is unique given M(q): C_ij = sum_k Gamma_ijk qd_k. The fixture's
/// `C_christoffel` builds it from Pinocchio's analytic derivatives (1/2 (Mdot + D - D^T),
/// D = d(M qd)/dq); Pinocchio's own `computeCoriolisMatrix` is also the Christoffel C (the
/// generator checks the two agree to ~1e-14), so ours must equal both, not just share the
/// properties C qd = c and C + C^T = Mdot that many other factorisations have too.
#[test]
fn christoffel_coriolis_matrix_agrees_with_pinocchio() {
    let mut data = Data::<N>::new();
    let mut w_chr = Worst::new("C Christoffel vs Gamma");
    let mut w_pin = Worst::new("C Christoffel vs Pinocchio");
    let mut w_sym = Worst::new("C + C^T vs Pinocchio's");
    let mut w_ref = Worst::new("Pinocchio C qd vs c");
    for case in load() {
        coriolis_matrix_christoffel(&SMS20, &mut data, &case.q, &case.qd).unwrap();
        let ours = data.coriolis;
        let s = case.qd.amax();
        if s == 0.0 {
            assert_eq!(ours.amax(), 0.0, "{}: C at rest", case.label);
            assert_eq!(
                case.c_pin.amax(),
                0.0,
                "{}: Pinocchio C at rest",
                case.label
            );
            continue;
        }
        w_chr.see(mass_scaled_err(&ours, &case.c_chr, &case.m, s), &case.label);
        w_pin.see(mass_scaled_err(&ours, &case.c_pin, &case.m, s), &case.label);
        // What holds for any Christoffel-consistent C: the symmetric part is Mdot / 2.
        let sym = |c: &Mat| c + c.transpose();
        w_sym.see(
            mass_scaled_err(&sym(&ours), &sym(&case.c_pin), &case.m, s),
            &case.label,
        );
        // The reference itself is consistent: C qd = c.
        w_ref.see(vec_err(&(case.c_pin * case.qd), &case.c), &case.label);
    }
    w_chr.report();
    w_pin.report();
    w_sym.report();
    w_ref.report();
}

#[test]
fn kinetic_energy_agrees_with_pinocchio() {
    let mut data = Data::<N>::new();
    let mut w_links = Worst::new("T (sum of link energies)");
    let mut w_quad = Worst::new("T (1/2 qd' M qd, CRBA)");
    for case in load() {
        let t = kinetic_energy(&SMS20, &mut data, &case.q, &case.qd).unwrap();
        crba(&SMS20, &mut data, &case.q).unwrap();
        let tq = 0.5 * case.qd.dot(&(data.mass * case.qd));
        if case.ke == 0.0 {
            assert_eq!(t, 0.0, "{}", case.label);
            assert_eq!(tq, 0.0, "{}", case.label);
            continue;
        }
        w_links.see((t - case.ke).abs() / case.ke, &case.label);
        w_quad.see((tq - case.ke).abs() / case.ke, &case.label);
    }
    w_links.report();
    w_quad.report();
}
