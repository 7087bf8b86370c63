//! The document and its `<robot>` element: well-formed XML, no unexpanded xacro, a named robot.
//! Shared by the model's parser ([`crate::parse_urdf`]) and the viewers' ([`crate::parse_visuals`]),
//! so that both refuse the same files with the same words.

use crate::{err, ImportError};
use roxmltree::{Document, Node};

/// The document of `text`, or why it is not one (unexpanded xacro named as such).
pub(crate) fn open_document(text: &str) -> Result<Document<'_>, ImportError> {
    Document::parse(text).map_err(|e| {
        if text.contains("<xacro:") {
            err(
                "document",
                "",
                format!("is an unexpanded xacro file, not URDF ({e}): expand it first, `xacro FILE.xacro > FILE.urdf`"),
            )
        } else {
            err("document", "", format!("not well-formed XML: {e}"))
        }
    })
}

/// The document's `<robot>` element and its name; unexpanded xacro is an error.
pub(crate) fn robot_element<'a, 'input>(
    doc: &'a Document<'input>,
) -> Result<(Node<'a, 'input>, String), ImportError> {
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(err(
            "document",
            "",
            format!(
                "root element is <{}>, expected <robot>",
                robot.tag_name().name()
            ),
        ));
    }
    reject_xacro(doc)?;
    let name = robot
        .attribute("name")
        .ok_or_else(|| {
            let empty = if robot.children().any(|n| n.has_tag_name("link")) {
                ""
            } else {
                ", and the file has no <link> either (an empty xacro expansion?)"
            };
            err(
                "<robot>",
                "name",
                format!("is missing (a URDF robot has a name){empty}"),
            )
        })?
        .to_string();
    Ok((robot, name))
}

/// Unexpanded xacro: any element in the xacro namespace, or a `${...}` expression in an attribute.
fn reject_xacro(doc: &Document) -> Result<(), ImportError> {
    for node in doc.descendants().filter(|n| n.is_element()) {
        let line = doc.text_pos_at(node.range().start).row;
        let tag = node.tag_name();
        if tag.namespace().is_some_and(|ns| ns.contains("xacro")) {
            return Err(err(
                format!("<xacro:{}> at line {line}", tag.name()),
                "",
                "is a xacro macro element: this file is unexpanded xacro, not URDF; expand it first, `xacro FILE.xacro > FILE.urdf`",
            ));
        }
        if let Some(a) = node.attributes().find(|a| a.value().contains("${")) {
            return Err(err(
                format!("<{}> at line {line}", tag.name()),
                a.name(),
                format!(
                    "value '{}' is a xacro expression: expand the file first, `xacro FILE.xacro > FILE.urdf`",
                    a.value()
                ),
            ));
        }
    }
    Ok(())
}
