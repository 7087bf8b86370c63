//! Names and kinds of a model's generalized coordinates and the paper's joint groups (base
//! position, base attitude, right arm, left arm): how every output (CSV columns, tables, figure
//! panels) names and groups the coordinates.

use controller::{JointKind, Model};

/// Names and kinds of the generalized coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Joints {
    pub names: Vec<String>,
    pub revolute: Vec<bool>,
}

impl Joints {
    pub fn from_model<const N: usize>(m: &Model<N>) -> Self {
        Joints {
            names: m.joints.iter().map(|j| j.name.to_string()).collect(),
            revolute: m
                .joints
                .iter()
                .map(|j| j.kind == JointKind::Revolute)
                .collect(),
        }
    }
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// SI unit of coordinate i: "m" or "rad".
    pub fn si_unit(&self, i: usize) -> &'static str {
        if self.revolute[i] {
            "rad"
        } else {
            "m"
        }
    }
    /// Unit the tables and figures show: "m" or "deg".
    pub fn shown_unit(&self, i: usize) -> &'static str {
        if self.revolute[i] {
            "deg"
        } else {
            "m"
        }
    }
    /// An SI value of coordinate i (or of its rate, its acceleration) in the shown unit.
    pub fn shown(&self, i: usize, v: f64) -> f64 {
        if self.revolute[i] {
            v.to_degrees()
        } else {
            v
        }
    }
    /// Whether these are the paper's 20 coordinates in the paper's order (so its tables apply).
    pub fn is_paper_robot(&self) -> bool {
        let names: Vec<&str> = controller::models::SMS20
            .joints
            .iter()
            .map(|j| j.name)
            .collect();
        self.names
            .iter()
            .map(String::as_str)
            .eq(names.iter().copied())
    }
}

/// A set of coordinates shown together (one panel of a figure, one block of a table).
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// "base position", "base attitude", "right arm", "left arm", ...
    pub title: &'static str,
    /// File-name friendly key: "base_position", ...
    pub key: &'static str,
    pub indices: Vec<usize>,
}

/// The paper's joint groups, by name: `base_p*` base position, `base_r*` base attitude, `r_*`
/// right arm, `l_*` left arm; any other coordinate goes to "other joints". Empty groups dropped.
pub fn groups(j: &Joints) -> Vec<Group> {
    type Rule = (&'static str, &'static str, fn(&str, bool) -> bool);
    let kinds: [Rule; 5] = [
        ("base position", "base_position", |n, rev| {
            n.starts_with("base") && !rev
        }),
        ("base attitude", "base_attitude", |n, rev| {
            n.starts_with("base") && rev
        }),
        ("right arm", "right_arm", |n, _| n.starts_with("r_")),
        ("left arm", "left_arm", |n, _| n.starts_with("l_")),
        ("other joints", "other", |_, _| true),
    ];
    let mut out: Vec<Group> = kinds
        .iter()
        .map(|(t, k, _)| Group {
            title: t,
            key: k,
            indices: Vec::new(),
        })
        .collect();
    for (i, name) in j.names.iter().enumerate() {
        let g = kinds
            .iter()
            .position(|(_, _, f)| f(name, j.revolute[i]))
            .unwrap_or(kinds.len() - 1);
        out[g].indices.push(i);
    }
    out.retain(|g| !g.indices.is_empty());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_of_the_paper_robot() {
        let j = Joints::from_model(&controller::models::SMS20);
        let g = groups(&j);
        let sizes: Vec<(&str, usize)> = g.iter().map(|g| (g.key, g.indices.len())).collect();
        assert_eq!(
            sizes,
            vec![
                ("base_position", 3),
                ("base_attitude", 3),
                ("right_arm", 7),
                ("left_arm", 7)
            ]
        );
        assert!(j.is_paper_robot());
    }
}
