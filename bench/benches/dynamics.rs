//! Dynamics of the 20-DoF robot at one fixed, non-trivial state (`bench::state`): the mass
//! matrix both ways, the Coriolis vector and both Coriolis matrices, inverse dynamics, forward
//! kinematics and the SDC pair A(x), B(x) with each Coriolis choice.
//!
//!     cargo bench -p bench --bench dynamics
//!
//! Medians are in target/criterion/dynamics/<name>/new/estimates.json; the Pinocchio
//! side-by-side is `python3 scripts/pinocchio_bench.py` at the same state.

use controller::dynamics::christoffel::coriolis_matrix_christoffel;
use controller::dynamics::coriolis::{coriolis_matrix_pinv, coriolis_vector};
use controller::dynamics::crba::crba;
use controller::dynamics::fk::forward_kinematics;
use controller::dynamics::mass_matrix::mass_matrix_rnea;
use controller::dynamics::rnea::rnea;
use controller::dynamics::sdc::sdc;
use controller::models::SMS20;
use controller::{CoriolisChoice, Data, Sdc};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;

fn dynamics(c: &mut Criterion) {
    let model = &SMS20;
    // Workspaces on the heap: Data<20> and Sdc<20, 40> are tens of kB.
    let mut data = Box::new(Data::<20>::new());
    let mut out = Box::new(Sdc::<20, 40>::new());
    let (q, qd, qdd) = bench::state();
    let mut g = c.benchmark_group("dynamics");

    g.bench_function("mass_matrix_algorithm1", |b| {
        b.iter(|| mass_matrix_rnea(model, &mut data, black_box(&q)).unwrap())
    });
    g.bench_function("mass_matrix_crba", |b| {
        b.iter(|| crba(model, &mut data, black_box(&q)).unwrap())
    });
    g.bench_function("coriolis_vector", |b| {
        b.iter(|| coriolis_vector(model, &mut data, black_box(&q), black_box(&qd)).unwrap())
    });
    g.bench_function("coriolis_matrix_paper", |b| {
        b.iter(|| coriolis_matrix_pinv(model, &mut data, black_box(&q), black_box(&qd)).unwrap())
    });
    g.bench_function("coriolis_matrix_christoffel", |b| {
        b.iter(|| {
            coriolis_matrix_christoffel(model, &mut data, black_box(&q), black_box(&qd)).unwrap()
        })
    });
    g.bench_function("rnea", |b| {
        b.iter(|| {
            rnea(
                model,
                &mut data,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
                &[],
            )
            .unwrap()
        })
    });
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| forward_kinematics(model, &mut data, black_box(&q)).unwrap())
    });
    for (name, choice) in [
        ("sdc_paper", CoriolisChoice::PseudoInverse),
        ("sdc_christoffel", CoriolisChoice::Christoffel),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                sdc(
                    model,
                    &mut data,
                    &mut out,
                    black_box(&q),
                    black_box(&qd),
                    choice,
                )
                .unwrap()
            })
        });
    }
    g.finish();
    black_box((&data.mass, &out.a));
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50);
    targets = dynamics
}
criterion_main!(benches);
