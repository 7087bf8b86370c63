//! The SDC pair's state-dependent blocks, written in place by plain loops (`sdc.rs`,
//! `coriolis.rs`: no nalgebra temporaries on the step's stack), equal bit for bit the nalgebra
//! products they replace: C = c (qd' / |qd|^2), -M^-1 C for the Christoffel C, and
//! -(M^-1 c) qd' / |qd|^2 for the pseudo-inverse C, formed here with nalgebra from the same
//! `Data` (M^-1, c, C), at random states of the 20-DoF robot.

mod common;

use common::Rng;
use controller::dynamics::sdc::{sdc, CoriolisChoice, Sdc};
use controller::models::SMS20;
use controller::Data;
use nalgebra::{SMatrix, SVector};

type V = SVector<f64, 20>;

fn bits(m: &[f64]) -> Vec<u64> {
    m.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn in_place_blocks_are_the_nalgebra_products_bit_for_bit() {
    let mut rng = Rng::new(14);
    let mut data = Box::new(Data::<20>::new());
    let mut out = Box::new(Sdc::<20, 40>::new());
    for _ in 0..20 {
        let (q, qd): (V, V) = (rng.vector(1.5), rng.vector(1.0));
        let n2 = qd.norm_squared();
        for choice in [CoriolisChoice::PseudoInverse, CoriolisChoice::Christoffel] {
            sdc(&SMS20, &mut data, &mut out, &q, &qd, choice).unwrap();
            let mut expected = SMatrix::<f64, 20, 20>::zeros();
            match choice {
                CoriolisChoice::PseudoInverse => {
                    // The Coriolis matrix itself, and the block built from M^-1 c.
                    let c = data.coriolis_vector * (qd.transpose() / n2);
                    assert_eq!(bits(data.coriolis.as_slice()), bits(c.as_slice()));
                    let y = data.mass_inv * data.coriolis_vector;
                    expected.gemm(-1.0 / n2, &y, &qd.transpose(), 0.0);
                }
                CoriolisChoice::Christoffel => {
                    expected.gemm(-1.0, &data.mass_inv, &data.coriolis, 0.0);
                }
            }
            let block = out.a.fixed_view::<20, 20>(20, 20).into_owned();
            assert_eq!(
                bits(block.as_slice()),
                bits(expected.as_slice()),
                "{choice:?}"
            );
            // The constant blocks and B = [0; M^-1] as before.
            assert_eq!(
                out.a.fixed_view::<20, 20>(0, 20).into_owned(),
                SMatrix::<f64, 20, 20>::identity()
            );
            assert_eq!(
                out.b.fixed_view::<20, 20>(20, 0).into_owned(),
                data.mass_inv
            );
        }
    }
}
