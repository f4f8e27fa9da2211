//! BehaviorTree.CPP v4 XML to tines YAML.
//!
//! Each `<BehaviorTree ID=...>` becomes a tree, `main_tree_to_execute` becomes `main`,
//! `<include path=...>` an include, and each element a node: `<Sequence>`,
//! `<Action ID="Foo">` and `<Foo>` alike. A node's kind (leaf, decorator, control) and
//! its ports' types come from the registry (built-ins and loaded plugins) or from the
//! file's own `<TreeNodesModel>`; attribute values are typed by the port they fill, so
//! `msec="200"` becomes `msec: 200` and `goal="1;2;3"` a list. Errors point into the XML
//! file, as `file:line:col`.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use roxmltree::{Document, Node};
use tines_engine::diag::nearest;
use tines_engine::{Diagnostic, NodeKind, Registry, ValueType, CONDITION_PORTS};

use crate::xml_out::PLUGINS_COMMENT;

/// What is known of a node type from a `<TreeNodesModel>` in the file itself.
struct Model {
    kind: NodeKind,
    ports: HashMap<String, ValueType>,
}

/// Converts the XML text of `path` to the text of a tines tree file.
pub fn to_yaml(path: &Path, text: &str, reg: &Registry) -> Result<String, Vec<Diagnostic>> {
    let doc = match Document::parse(text) {
        Ok(d) => d,
        Err(e) => {
            let p = e.pos();
            return Err(vec![Diagnostic {
                file: path.to_path_buf(),
                line: p.row,
                col: p.col,
                message: format!("not well-formed XML: {e}"),
            }]);
        }
    };
    let mut c = Converter {
        path,
        reg,
        doc: Some(&doc),
        models: HashMap::new(),
        errors: Vec::new(),
    };
    let out = c.document(&doc);
    if c.errors.is_empty() {
        Ok(out)
    } else {
        Err(c.errors)
    }
}

/// A node read from XML, ready to be written as YAML.
struct YNode {
    ty: String,
    kind: NodeKind,
    /// (key, YAML text of the value), `name` first.
    ports: Vec<(String, String)>,
    children: Vec<YNode>,
}

struct Converter<'a, 'd> {
    path: &'a Path,
    reg: &'a Registry,
    doc: Option<&'d Document<'d>>,
    models: HashMap<String, Model>,
    errors: Vec<Diagnostic>,
}

impl<'d> Converter<'_, 'd> {
    fn error(&mut self, at: usize, message: impl Into<String>) {
        let p = self
            .doc
            .map(|d| d.text_pos_at(at))
            .unwrap_or(roxmltree::TextPos::new(1, 1));
        self.errors.push(Diagnostic {
            file: self.path.to_path_buf(),
            line: p.row,
            col: p.col,
            message: message.into(),
        });
    }

    fn document(&mut self, doc: &'d Document<'d>) -> String {
        let root = doc.root_element();
        if root.tag_name().name() != "root" {
            self.error(
                root.range().start,
                format!("the document element is <{}>; BehaviorTree.CPP files start with <root BTCPP_format=\"4\">", root.tag_name().name()),
            );
            return String::new();
        }
        match root.attribute("BTCPP_format") {
            Some("4") => {}
            Some(v) => self.error(
                attr_pos(root, "BTCPP_format"),
                format!("BTCPP_format=\"{v}\": only version 4 is read (BehaviorTree.CPP ships a converter from version 3)"),
            ),
            None => self.error(
                root.range().start,
                "<root> has no BTCPP_format attribute; add BTCPP_format=\"4\" (version 3 files differ and are not read)",
            ),
        }
        for a in root.attributes() {
            if !matches!(a.name(), "BTCPP_format" | "main_tree_to_execute") {
                self.error(a.range().start, format!("unknown attribute `{}` of <root> (expected BTCPP_format, main_tree_to_execute)", a.name()));
            }
        }
        // Models first: a tree may use a node type declared further down.
        for el in root.children().filter(|n| n.is_element()) {
            if el.tag_name().name() == "TreeNodesModel" {
                self.read_models(el);
            }
        }
        let mut includes = Vec::new();
        let mut plugins = Vec::new();
        let mut trees: Vec<(String, YNode)> = Vec::new();
        for n in root.children() {
            if n.is_comment() {
                if let Some(rest) = n
                    .text()
                    .and_then(|t| t.trim().strip_prefix(PLUGINS_COMMENT))
                {
                    plugins.extend(rest.split_whitespace().map(str::to_owned));
                }
                continue;
            }
            if n.is_text() {
                if n.text().is_some_and(|t| !t.trim().is_empty()) {
                    self.error(
                        n.range().start,
                        "text outside any element; only elements belong in <root>",
                    );
                }
                continue;
            }
            if !n.is_element() {
                continue;
            }
            match n.tag_name().name() {
                "TreeNodesModel" => {}
                "include" => match n.attribute("path") {
                    Some(p) => {
                        // The included file is converted on its own; it keeps its name
                        // with the YAML ending.
                        let yaml = p.strip_suffix(".xml").map_or_else(|| p.to_owned(), |s| format!("{s}.yaml"));
                        includes.push(yaml);
                    }
                    None => self.error(n.range().start, "<include> needs a `path` attribute"),
                },
                "BehaviorTree" => {
                    let Some(id) = n.attribute("ID") else {
                        self.error(n.range().start, "<BehaviorTree> needs an `ID` attribute: the tree's name");
                        continue;
                    };
                    for a in n.attributes() {
                        if a.name() != "ID" && !a.name().starts_with('_') {
                            self.error(a.range().start, format!("unknown attribute `{}` of <BehaviorTree> (expected ID)", a.name()));
                        }
                    }
                    let kids: Vec<Node> = self.element_children(n);
                    if kids.len() != 1 {
                        self.error(
                            n.range().start,
                            format!("<BehaviorTree ID=\"{id}\"> has {} root nodes; a tree has exactly one", kids.len()),
                        );
                        continue;
                    }
                    if trees.iter().any(|(t, _)| t == id) {
                        self.error(attr_pos(n, "ID"), format!("a tree named `{id}` is defined twice"));
                        continue;
                    }
                    if let Some(body) = self.node(kids[0]) {
                        trees.push((id.to_owned(), body));
                    }
                }
                other => self.error(
                    n.range().start,
                    format!("unexpected <{other}> in <root> (expected BehaviorTree, TreeNodesModel, include)"),
                ),
            }
        }
        let mut out = format!(
            "# Converted by `tines convert` from {}\n",
            self.path.display()
        );
        if let Some(m) = root.attribute("main_tree_to_execute") {
            if !trees.iter().any(|(t, _)| t == m) && includes.is_empty() {
                self.error(
                    attr_pos(root, "main_tree_to_execute"),
                    format!("main_tree_to_execute names `{m}`, which is not defined here"),
                );
            }
            let _ = writeln!(out, "main: {}", key(m));
        }
        if !includes.is_empty() {
            let _ = writeln!(
                out,
                "include: [{}]",
                includes
                    .iter()
                    .map(|s| quote(s))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        if !plugins.is_empty() {
            let _ = writeln!(
                out,
                "plugins: [{}]",
                plugins
                    .iter()
                    .map(|s| quote(s))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        out.push_str("trees:\n");
        for (name, body) in &trees {
            let _ = writeln!(out, "  {}:", key(name));
            write_node(body, &mut out, 4, &" ".repeat(4));
        }
        out
    }

    fn element_children(&mut self, n: Node<'d, 'd>) -> Vec<Node<'d, 'd>> {
        let mut v = Vec::new();
        for c in n.children() {
            if c.is_element() {
                v.push(c);
            } else if c.is_text() && c.text().is_some_and(|t| !t.trim().is_empty()) {
                self.error(
                    c.range().start,
                    format!(
                        "text inside <{}>; nodes hold only other nodes",
                        n.tag_name().name()
                    ),
                );
            }
        }
        v
    }

    fn read_models(&mut self, el: Node<'d, 'd>) {
        for m in el.children().filter(|n| n.is_element()) {
            let kind = match m.tag_name().name() {
                "Action" => NodeKind::Action,
                "Condition" => NodeKind::Condition,
                "Control" => NodeKind::Control,
                "Decorator" | "SubTree" => NodeKind::Decorator,
                other => {
                    self.error(m.range().start, format!("unexpected <{other}> in <TreeNodesModel> (expected Action, Condition, Control, Decorator, SubTree)"));
                    continue;
                }
            };
            let Some(id) = m.attribute("ID") else {
                self.error(
                    m.range().start,
                    format!(
                        "<{}> in <TreeNodesModel> needs an `ID`",
                        m.tag_name().name()
                    ),
                );
                continue;
            };
            let mut ports = HashMap::new();
            for p in m.children().filter(|n| n.is_element()) {
                if !matches!(
                    p.tag_name().name(),
                    "input_port" | "output_port" | "inout_port"
                ) {
                    continue; // MetadataFields and the like
                }
                if let Some(name) = p.attribute("name") {
                    ports.insert(
                        name.to_owned(),
                        cpp_to_type(p.attribute("type").unwrap_or("")),
                    );
                }
            }
            self.models.insert(id.to_owned(), Model { kind, ports });
        }
    }

    /// One node element and everything under it.
    fn node(&mut self, el: Node<'d, 'd>) -> Option<YNode> {
        let tag = el.tag_name().name();
        let explicit = match tag {
            "Action" => Some(NodeKind::Action),
            "Condition" => Some(NodeKind::Condition),
            "Control" => Some(NodeKind::Control),
            "Decorator" => Some(NodeKind::Decorator),
            _ => None,
        };
        let subtree = tag == "SubTree";
        let ty = if explicit.is_some() {
            match el.attribute("ID") {
                Some(id) => id.to_owned(),
                None => {
                    self.error(
                        el.range().start,
                        format!("<{tag}> needs an `ID` attribute naming its node type"),
                    );
                    return None;
                }
            }
        } else {
            tag.to_owned()
        };
        let kids = self.element_children(el);
        let registered = self.reg.get(&ty);
        let kind = if subtree {
            NodeKind::Decorator
        } else if let Some(r) = registered {
            r.spec.kind
        } else if let Some(m) = self.models.get(&ty) {
            m.kind
        } else if let Some(k) = explicit {
            k
        } else if kids.is_empty() {
            NodeKind::Action
        } else {
            let hint = nearest(
                &ty,
                self.reg
                    .names()
                    .chain(self.models.keys().map(String::as_str)),
            )
            .map(|n| format!("; did you mean `{n}`?"))
            .unwrap_or_default();
            self.error(
                el.range().start,
                format!("unknown node type `{ty}` with children: declare it in a <TreeNodesModel>, or load the plugin that provides it (--config){hint}"),
            );
            return None;
        };
        let mut ports = Vec::new();
        for a in el.attributes() {
            let name = a.name();
            if explicit.is_some() && name == "ID" {
                continue;
            }
            if subtree && name == "ID" {
                ports.push(("tree".to_owned(), quote(a.value())));
                continue;
            }
            if name == "name" {
                ports.insert(0, ("name".to_owned(), quote(a.value())));
                continue;
            }
            if CONDITION_PORTS.contains(&name) {
                ports.push((name.to_owned(), quote(a.value())));
                continue;
            }
            if subtree {
                let v = if name == "_autoremap" {
                    bool_text(a.value())
                } else {
                    None
                };
                ports.push((name.to_owned(), v.unwrap_or_else(|| guess(a.value()))));
                continue;
            }
            let ty_of = match registered {
                Some(r) => match r.spec.ports.iter().find(|p| p.name == name) {
                    Some(p) => Some(p.ty),
                    None => {
                        let known: Vec<&str> =
                            r.spec.ports.iter().map(|p| p.name.as_str()).collect();
                        let hint = nearest(name, known.iter().copied().chain(CONDITION_PORTS))
                            .map(|n| format!("; did you mean `{n}`?"))
                            .unwrap_or_default();
                        self.error(
                            a.range().start,
                            format!(
                                "unknown port `{name}` of {ty} ({}){hint}",
                                if known.is_empty() {
                                    "it has no ports".to_owned()
                                } else {
                                    format!("its ports are {}", known.join(", "))
                                }
                            ),
                        );
                        continue;
                    }
                },
                None => self
                    .models
                    .get(&ty)
                    .and_then(|m| m.ports.get(name).copied()),
            };
            ports.push((name.to_owned(), typed(a.value(), ty_of)));
        }
        match kind {
            NodeKind::Action | NodeKind::Condition if !kids.is_empty() => {
                self.error(
                    el.range().start,
                    format!("{ty} is a leaf, but has {} child node(s)", kids.len()),
                );
                return None;
            }
            _ if subtree && !kids.is_empty() => {
                self.error(
                    el.range().start,
                    "a <SubTree> holds no child nodes: its tree is named by `ID`",
                );
                return None;
            }
            NodeKind::Decorator if !subtree && kids.len() != 1 => {
                self.error(
                    el.range().start,
                    format!(
                        "{ty} is a decorator and takes exactly one child, but has {}",
                        kids.len()
                    ),
                );
                return None;
            }
            _ => {}
        }
        let mut children = Vec::new();
        for k in kids {
            children.push(self.node(k)?);
        }
        Some(YNode {
            ty: if subtree { "SubTree".into() } else { ty },
            kind,
            ports,
            children,
        })
    }
}

fn attr_pos(n: Node, name: &str) -> usize {
    n.attributes()
        .find(|a| a.name() == name)
        .map_or(n.range().start, |a| a.range().start)
}

/// Writes `n` whose first line starts after `first` (which already holds the indent and
/// any `- `); continuation lines are indented `indent` columns.
fn write_node(n: &YNode, out: &mut String, indent: usize, first: &str) {
    let pad = " ".repeat(indent);
    let flow_ports = || {
        n.ports
            .iter()
            .map(|(k, v)| format!("{}: {v}", key(k)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match n.kind {
        NodeKind::Action | NodeKind::Condition => {
            let _ = writeln!(out, "{first}{}: {{ {} }}", n.ty, flow_ports());
            if n.ports.is_empty() {
                // `Type: {  }` reads oddly; `{}` says "no ports".
                let l = out.trim_end_matches('\n').len();
                out.truncate(l - 4);
                out.push_str("{}\n");
            }
        }
        NodeKind::Control => {
            let _ = writeln!(out, "{first}{}:", n.ty);
            let inner = if n.ports.is_empty() {
                indent + 2
            } else {
                for (k, v) in &n.ports {
                    let _ = writeln!(out, "{pad}  {}: {v}", key(k));
                }
                let _ = writeln!(out, "{pad}  children:");
                indent + 4
            };
            for c in &n.children {
                write_node(c, out, inner + 2, &format!("{}- ", " ".repeat(inner)));
            }
        }
        NodeKind::Decorator => {
            if n.ty == "SubTree" || n.children.is_empty() {
                let _ = writeln!(out, "{first}{}: {{ {} }}", n.ty, flow_ports());
                return;
            }
            let _ = writeln!(out, "{first}{}:", n.ty);
            let mut inner = indent + 2;
            if !n.ports.is_empty() {
                for (k, v) in &n.ports {
                    let _ = writeln!(out, "{pad}  {}: {v}", key(k));
                }
                let _ = writeln!(out, "{pad}  child:");
                inner += 2;
            }
            for c in &n.children {
                write_node(c, out, inner, &" ".repeat(inner));
            }
        }
    }
}

/// BehaviorTree.CPP's C++ type name to a tines port type.
fn cpp_to_type(t: &str) -> ValueType {
    match t {
        "bool" => ValueType::Bool,
        "int" | "long" | "unsigned" | "unsigned int" | "int64_t" | "uint64_t" | "int32_t"
        | "uint32_t" | "short" => ValueType::Int,
        "double" | "float" => ValueType::Float,
        "std::string"
        | "std::__cxx11::basic_string<char, std::char_traits<char>, std::allocator<char> >" => {
            ValueType::String
        }
        "tines::Pose" => ValueType::Pose,
        "tines::Tensor" => ValueType::Tensor,
        t if t.starts_with("std::vector") => ValueType::List,
        _ => ValueType::Any,
    }
}

fn is_entry(v: &str) -> bool {
    v.starts_with('{') && v.ends_with('}')
}

fn bool_text(v: &str) -> Option<String> {
    match v {
        "true" | "True" | "TRUE" | "1" => Some("true".into()),
        "false" | "False" | "FALSE" | "0" => Some("false".into()),
        _ => None,
    }
}

fn int_text(v: &str) -> Option<String> {
    v.parse::<i64>().ok().map(|i| i.to_string())
}

fn float_text(v: &str) -> Option<String> {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => Some(int_text(v).unwrap_or_else(|| crate::float_text(x))),
        _ => None,
    }
}

/// The YAML text of an attribute value filling a port of type `ty` (unknown: guessed).
fn typed(v: &str, ty: Option<ValueType>) -> String {
    if is_entry(v) {
        return quote(v);
    }
    let t = match ty {
        Some(ValueType::Bool) => bool_text(v),
        Some(ValueType::Int) => int_text(v),
        Some(ValueType::Float) => float_text(v),
        Some(ValueType::String) | Some(ValueType::Tensor) => None,
        Some(ValueType::Pose) | Some(ValueType::List) => Some(format!(
            "[{}]",
            v.split(';')
                .map(|p| guess(p.trim()))
                .collect::<Vec<_>>()
                .join(", ")
        )),
        Some(ValueType::Any) | None => return guess(v),
    };
    t.unwrap_or_else(|| quote(v))
}

/// A value of unknown type: a number or a bool if it reads as one, else a string.
fn guess(v: &str) -> String {
    if is_entry(v) {
        return quote(v);
    }
    if matches!(v, "true" | "false") {
        return v.to_owned();
    }
    int_text(v)
        .or_else(|| float_text(v).filter(|_| v.contains('.')))
        .unwrap_or_else(|| quote(v))
}

/// A double-quoted YAML scalar (JSON's string syntax is valid YAML).
fn quote(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

/// A mapping key, plain where YAML reads it back unchanged.
fn key(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        && s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && !matches!(
            s,
            "true" | "false" | "null" | "yes" | "no" | "on" | "off" | "y" | "n"
        );
    if plain {
        s.to_owned()
    } else {
        quote(s)
    }
}
