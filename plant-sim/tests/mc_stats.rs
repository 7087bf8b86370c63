//! The campaign statistics against numpy and scipy (fixture `plant-sim/tests/data/mc_stats.json`,
//! written by `scripts/gen_mc_stats_fixture.py`): nearest-rank percentiles at the campaign's
//! levels, mean and sample standard deviation, one-sided Clopper-Pearson lower bounds.

use plant_sim::stats::binomial::clopper_pearson_lower;
use plant_sim::stats::{mean_sd, percentile};
use serde_json::Value;

fn fixture() -> Value {
    test_support::fixtures::load_json("plant-sim/tests/data/mc_stats.json")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn percentiles_mean_and_sd_match_numpy() {
    let fx = fixture();
    for case in fx["samples"].as_array().unwrap() {
        let mut x = floats(&case["values"]);
        x.sort_by(f64::total_cmp);
        for (p, want) in floats(&case["levels"])
            .into_iter()
            .zip(floats(&case["percentiles"]))
        {
            let got = percentile(&x, p).unwrap();
            // The same sample value, bit for bit: nearest rank picks an element.
            assert_eq!(got, want, "n = {}, p = {p}", x.len());
        }
        let (mean, sd) = mean_sd(&floats(&case["values"])).unwrap();
        let (m, s) = (case["mean"].as_f64().unwrap(), case["sd"].as_f64().unwrap());
        assert!(
            (mean - m).abs() <= 1e-14 * (1.0 + m.abs()),
            "mean {mean} vs {m}"
        );
        assert!((sd - s).abs() <= 1e-13 * (1.0 + s), "sd {sd} vs {s}");
    }
}

#[test]
fn clopper_pearson_bounds_match_scipy() {
    let fx = fixture();
    let cases = fx["clopper_pearson"].as_array().unwrap();
    assert!(cases.len() > 50);
    for c in cases {
        let (k, n) = (c["passes"].as_u64().unwrap(), c["runs"].as_u64().unwrap());
        let conf = c["confidence"].as_f64().unwrap();
        let want = c["lower"].as_f64().unwrap();
        let got = clopper_pearson_lower(k, n, conf);
        assert!(
            (got - want).abs() <= 1e-12 + 1e-10 * want,
            "k {k} n {n} c {conf}: {got} vs scipy {want}"
        );
    }
}
