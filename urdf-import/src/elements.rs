//! Readers of single URDF elements and attributes (numbers, vectors, origins, inertials, link
//! references), each error naming the element and the field; and the physical-inertia check.

use crate::math::{rotate_inertia, rpy_to_matrix, Pose};
use crate::{err, ImportError, InertiaCheck, InertialRaw};
use roxmltree::Node;
use std::collections::HashMap;

pub(crate) fn required_attr(node: Node, tag: &str, attr: &str) -> Result<String, ImportError> {
    node.attribute(attr).map(str::to_string).ok_or_else(|| {
        err(
            format!("<{tag}> at byte {}", node.range().start),
            attr,
            "is missing",
        )
    })
}

pub(crate) fn link_ref(
    node: Node,
    tag: &str,
    element: &str,
    links: &HashMap<String, usize>,
) -> Result<usize, ImportError> {
    let field = format!("<{tag} link>");
    let n = node
        .children()
        .find(|n| n.has_tag_name(tag))
        .ok_or_else(|| err(element, &field, "is missing"))?;
    let name = n
        .attribute("link")
        .ok_or_else(|| err(element, &field, "is missing"))?;
    links.get(name).copied().ok_or_else(|| {
        err(
            element,
            &field,
            format!("names link '{name}', which is not defined"),
        )
    })
}

pub(crate) fn parse_number(text: &str, element: &str, field: &str) -> Result<f64, ImportError> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| err(element, field, format!("value '{text}' is not a number")))?;
    if !v.is_finite() {
        return Err(err(
            element,
            field,
            format!("value '{text}' is not a finite number"),
        ));
    }
    Ok(v)
}

pub(crate) fn parse_vec3(
    node: Node,
    attr: &str,
    element: &str,
    field: &str,
) -> Result<Option<[f64; 3]>, ImportError> {
    let Some(text) = node.attribute(attr) else {
        return Ok(None);
    };
    let parts: Vec<&str> = text.split_whitespace().collect();
    if parts.len() != 3 {
        return Err(err(
            element,
            field,
            format!("value '{text}' must have 3 numbers, has {}", parts.len()),
        ));
    }
    let mut v = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        v[k] = parse_number(p, element, field)?;
    }
    Ok(Some(v))
}

pub(crate) fn parse_origin(node: Node, element: &str) -> Result<Pose, ImportError> {
    let p = parse_vec3(node, "xyz", element, "<origin xyz>")?.unwrap_or([0.0; 3]);
    let rpy = parse_vec3(node, "rpy", element, "<origin rpy>")?.unwrap_or([0.0; 3]);
    Ok(Pose {
        r: rpy_to_matrix(&rpy),
        p,
    })
}

pub(crate) fn parse_inertial(
    node: Node,
    element: &str,
    check: InertiaCheck,
    warnings: &mut Vec<String>,
) -> Result<InertialRaw, ImportError> {
    let origin = match node.children().find(|n| n.has_tag_name("origin")) {
        Some(o) => parse_origin(o, element)?,
        None => Pose::IDENTITY,
    };
    let mass_node = node
        .children()
        .find(|n| n.has_tag_name("mass"))
        .ok_or_else(|| err(element, "<inertial><mass>", "is missing"))?;
    let mass_text = mass_node
        .attribute("value")
        .ok_or_else(|| err(element, "<mass value>", "is missing"))?;
    let mass = parse_number(mass_text, element, "<mass value>")?;
    if mass < 0.0 {
        return Err(err(
            element,
            "<mass value>",
            format!("value {mass} is negative"),
        ));
    }
    let inode = node
        .children()
        .find(|n| n.has_tag_name("inertia"))
        .ok_or_else(|| err(element, "<inertial><inertia>", "is missing"))?;
    let get = |a: &str| -> Result<f64, ImportError> {
        let field = format!("<inertia {a}>");
        let t = inode
            .attribute(a)
            .ok_or_else(|| err(element, &field, "is missing"))?;
        parse_number(t, element, &field)
    };
    let (ixx, ixy, ixz, iyy, iyz, izz) = (
        get("ixx")?,
        get("ixy")?,
        get("ixz")?,
        get("iyy")?,
        get("iyz")?,
        get("izz")?,
    );
    let i = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]];
    if let Some(problem) = non_physical(&i) {
        match check {
            InertiaCheck::Reject => return Err(err(element, "<inertia>", format!("{problem} (no rigid body has it; the host tools accept it with a warning under --allow-non-physical-inertia)"))),
            InertiaCheck::Warn => warnings.push(format!("{element} <inertia>: {problem}, kept as written (--allow-non-physical-inertia)")),
        }
    }
    Ok(InertialRaw {
        mass,
        com: origin.p,
        inertia_com: rotate_inertia(&origin.r, &i),
    })
}

/// Why no rigid body has the rotational inertia `i` (about its centre of mass), or `None`. A
/// rigid body's I is tr(S) 1 - S for its second moment of mass S (positive semi-definite), so I
/// is physical exactly when S = tr(I)/2 1 - I is positive semi-definite; that implies I is, and
/// its principal moments satisfy the triangle inequality. Round-off of the file's digits is
/// allowed at 1e-9 of the trace.
pub(crate) fn non_physical(i: &[[f64; 3]; 3]) -> Option<&'static str> {
    let tr = i[0][0] + i[1][1] + i[2][2];
    let half = 0.5 * tr;
    let s = [0, 1, 2].map(|a| [0, 1, 2].map(|b| if a == b { half } else { 0.0 } - i[a][b]));
    if !positive_semi_definite(i, 1e-9 * tr.abs()) {
        Some("is not positive semi-definite")
    } else if !positive_semi_definite(&s, 1e-9 * tr.abs()) {
        Some("violates the triangle inequality of the principal moments")
    } else {
        None
    }
}

/// Every principal minor of the symmetric `m` is >= -tol (scaled to the minor's degree).
pub(crate) fn positive_semi_definite(m: &[[f64; 3]; 3], tol: f64) -> bool {
    let minor = |a: usize, b: usize| m[a][a] * m[b][b] - m[a][b] * m[a][b];
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[1][2])
        - m[0][1] * (m[0][1] * m[2][2] - m[1][2] * m[0][2])
        + m[0][2] * (m[0][1] * m[1][2] - m[1][1] * m[0][2]);
    let scale = tol.max(f64::MIN_POSITIVE) / 1e-9;
    (0..3).all(|k| m[k][k] >= -tol)
        && [(0, 1), (1, 2), (0, 2)]
            .iter()
            .all(|&(a, b)| minor(a, b) >= -tol * scale)
        && det >= -tol * scale * scale
}
