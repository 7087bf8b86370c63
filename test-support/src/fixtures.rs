//! The committed fixtures (JSON files written by the scripts under `scripts/` from other
//! libraries: SciPy, Pinocchio), found by their path from the workspace root so every crate
//! names a fixture the same way, e.g. `controller/tests/data/care_fixtures.json`.

use nalgebra::DMatrix;
use serde_json::Value;
use std::path::PathBuf;

/// The absolute path of `rel`, a path relative to the workspace root.
pub fn path(rel: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join(rel)
}

/// The text of the fixture at `rel` (relative to the workspace root).
pub fn read(rel: &str) -> String {
    let p = path(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("fixture {}: {e}", p.display()))
}

/// The JSON fixture at `rel` (relative to the workspace root).
pub fn load_json(rel: &str) -> Value {
    serde_json::from_str(&read(rel)).unwrap_or_else(|e| panic!("fixture {rel}: bad JSON: {e}"))
}

/// A row-major JSON matrix `[[...], ...]`; `None` for JSON null (a solution that does not
/// exist). Panics on a ragged or non-numeric entry, naming it.
pub fn mat(v: &Value) -> Option<DMatrix<f64>> {
    let rows = v.as_array()?;
    let nc = rows.first().and_then(Value::as_array).map_or(0, Vec::len);
    let mut m = DMatrix::zeros(rows.len(), nc);
    for (i, r) in rows.iter().enumerate() {
        let r = r
            .as_array()
            .unwrap_or_else(|| panic!("matrix row {i} is not an array"));
        assert_eq!(
            r.len(),
            nc,
            "matrix row {i} has {} entries, row 0 {nc}",
            r.len()
        );
        for (j, x) in r.iter().enumerate() {
            m[(i, j)] = x
                .as_f64()
                .unwrap_or_else(|| panic!("matrix entry ({i}, {j}) is not a number: {x}"));
        }
    }
    Some(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_committed_fixture_and_its_matrices() {
        let fx = load_json("controller/tests/data/care_fixtures.json");
        let case = &fx["cases"][0];
        let (a, b) = (mat(&case["A"]).unwrap(), mat(&case["B"]).unwrap());
        assert_eq!(a.nrows(), a.ncols());
        assert_eq!(b.nrows(), a.nrows());
        assert!(mat(&Value::Null).is_none());
    }
}
