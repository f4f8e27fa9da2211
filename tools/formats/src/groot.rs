//! Groot2's node palette: the `TreeNodesModel` XML that BehaviorTree.CPP's
//! `writeTreeNodesModelXML` writes, one element per node type (`<Action ID="Detect">`)
//! with its ports (`<input_port name= type= default=>doc</input_port>`).

use tines_engine::registry::Registered;
use tines_engine::Registry;

use crate::{bt_string, cpp_type, is_subtree, kind_element, port_element};

/// Which node types a palette describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Palette {
    /// Every type the registry knows, BehaviorTree.CPP's own built-ins included.
    All,
    /// Only the types BehaviorTree.CPP does not register itself (plugin nodes and
    /// tines' own built-ins), as `writeTreeNodesModelXML(factory, false)` does.
    NotInBtcpp,
}

/// A whole `<root BTCPP_format="4"><TreeNodesModel>...` document.
pub fn palette(reg: &Registry, which: Palette) -> String {
    let mut types: Vec<&Registered> = reg
        .iter()
        .filter(|r| which == Palette::All || !crate::BTCPP_BUILTINS.contains(&r.spec.name.as_str()))
        .collect();
    types.sort_by(|a, b| a.spec.name.cmp(&b.spec.name));
    let mut out =
        String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<root BTCPP_format=\"4\">\n");
    out.push_str(&models(reg, &types, 1));
    out.push_str("</root>\n");
    out
}

/// The `<TreeNodesModel>` element for `types`, indented `depth` levels.
pub(crate) fn models(reg: &Registry, types: &[&Registered], depth: usize) -> String {
    let pad = "  ".repeat(depth);
    let mut out = format!("{pad}<TreeNodesModel>\n");
    for r in types {
        let el = kind_element(r.spec.kind, is_subtree(reg, &r.spec.name));
        out.push_str(&format!("{pad}  <{el} ID=\"{}\"", attr(&r.spec.name)));
        if r.spec.ports.is_empty() && r.spec.doc.is_empty() {
            out.push_str("/>\n");
            continue;
        }
        out.push_str(">\n");
        for p in &r.spec.ports {
            out.push_str(&format!(
                "{pad}    <{} name=\"{}\" type=\"{}\"",
                port_element(p.dir),
                attr(&p.name),
                attr(cpp_type(p.ty))
            ));
            if let Some(d) = &p.default {
                out.push_str(&format!(" default=\"{}\"", attr(&bt_string(d))));
            }
            if p.doc.is_empty() {
                out.push_str("/>\n");
            } else {
                out.push_str(&format!(">{}</{}>\n", text(&p.doc), port_element(p.dir)));
            }
        }
        if !r.spec.doc.is_empty() {
            // Groot2 shows a node's description from this metadata field.
            out.push_str(&format!(
                "{pad}    <MetadataFields>\n{pad}      <Metadata description=\"{}\"/>\n{pad}    </MetadataFields>\n",
                attr(&r.spec.doc)
            ));
        }
        out.push_str(&format!("{pad}  </{el}>\n"));
    }
    out.push_str(&format!("{pad}</TreeNodesModel>\n"));
    out
}

/// Escapes an attribute value (double-quoted).
pub(crate) fn attr(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\n' => o.push_str("&#10;"),
            '\r' => o.push_str("&#13;"),
            '\t' => o.push_str("&#9;"),
            c => o.push(c),
        }
    }
    o
}

/// Escapes element text.
pub(crate) fn text(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
