//! The source paper's published final-time errors (Scalvini et al., Acta Astronautica 2024,
//! Appendix A, Tables B.4 to B.6), printed beside a run's own final errors.
//!
//! Values are as printed: base position in metres, base attitude and arm joints in degrees, in
//! the order of the generalized coordinates (base q1..q6, right arm q1..q7, left arm q1..q7).

/// One published table of final positioning errors at t = 10 s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperTable {
    /// "B.4", "B.5" or "B.6".
    pub id: &'static str,
    /// The table's title as printed.
    pub title: &'static str,
    /// Final errors, 20 entries: metres for base q1..q3, degrees for every other coordinate.
    pub values: [f64; 20],
}

impl PaperTable {
    /// The published value of coordinate `i` in SI units (m or rad), for comparing with a run.
    pub fn si(&self, i: usize) -> f64 {
        if i < 3 {
            self.values[i]
        } else {
            self.values[i].to_radians()
        }
    }
}

/// Table B.4: finite-time SDRE, nominal robot (Table 3 weights as printed: F = 20 Q).
pub const TABLE_B4: PaperTable = PaperTable {
    id: "B.4",
    title: "Finite Time SDRE positioning error at final time t = 10 (s)",
    values: [
        -0.003, 0.001, 0.005, -0.036, -0.046, 0.093, // base: m, m, m, deg, deg, deg
        -0.012, -0.029, -0.009, -0.002, -0.001, -0.002, -0.002, // right arm, deg
        -0.011, 0.024, 0.011, 0.001, -0.001, 0.003, 0.001, // left arm, deg
    ],
};

/// Table B.5: finite-time SDRE, depleted fuel (base mass and inertia 30 % lower).
pub const TABLE_B5: PaperTable = PaperTable {
    id: "B.5",
    title: "Finite Time SDRE (Depleted Fuel) positioning error at final time t = 10 (s)",
    values: [
        -0.002, -0.004, 0.004, -0.063, -0.085, 0.071, // base: m, m, m, deg, deg, deg
        -0.023, -0.044, -0.015, -0.006, -0.001, -0.002, -0.005, // right arm, deg
        -0.019, 0.021, 0.012, 0.004, -0.001, 0.003, 0.001, // left arm, deg
    ],
};

/// Table B.6: LQR with A, B frozen at the initial state, same Q and R.
pub const TABLE_B6: PaperTable = PaperTable {
    id: "B.6",
    title: "LQR positioning error at final time t = 10 (s)",
    values: [
        0.034, 0.007, 0.0405, 0.037, -2.683, 0.295, // base: m, m, m, deg, deg, deg
        -3.510, -1.758, -0.694, -1.765, -0.083, -0.074, -0.075, // right arm, deg
        -3.480, 1.822, 0.456, -1.908, 0.096, 0.088, -0.075, // left arm, deg
    ],
};

/// All published tables.
pub const TABLES: [&PaperTable; 3] = [&TABLE_B4, &TABLE_B5, &TABLE_B6];

/// The table with this id ("B.4", "B.5", "B.6"; a leading "Table " is accepted).
pub fn table(id: &str) -> Option<&'static PaperTable> {
    let id = id.trim();
    let id = id.strip_prefix("Table").map(str::trim).unwrap_or(id);
    TABLES.iter().copied().find(|t| t.id == id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_are_found_by_id() {
        assert_eq!(table("B.4").unwrap().values[5], 0.093);
        assert_eq!(table("Table B.6").unwrap().values[2], 0.0405);
        assert!(table("B.7").is_none());
        assert!((TABLE_B5.si(3) - (-0.063f64).to_radians()).abs() < 1e-15);
    }
}
