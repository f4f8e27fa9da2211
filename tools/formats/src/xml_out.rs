//! tines YAML to BehaviorTree.CPP v4 XML: every tree of the file and of its includes
//! becomes one `<BehaviorTree ID=...>` of one document, ports become attributes (vectors
//! joined with `;`), and the types BehaviorTree.CPP does not know itself are described in
//! a `<TreeNodesModel>` so Groot2 can draw and edit them.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

use tines_engine::diag::Sources;
use tines_engine::format::yaml::{Key, Yaml, YamlKind};
use tines_engine::format::{load_files, TreeFile};
use tines_engine::{LoadError, NodeKind, Registry, CONDITION_PORTS};

use crate::groot::{attr, models};
use crate::{float_text, is_subtree, BTCPP_BUILTINS};

/// The comment that carries a tree file's `plugins:` through XML (BehaviorTree.CPP has no
/// such notion; [`crate::xml_in`] reads it back).
pub const PLUGINS_COMMENT: &str = "tines:plugins";

/// Converts the tree file at `path` (and its includes) into one XML document.
pub fn to_xml(path: &Path, reg: &Registry) -> Result<String, LoadError> {
    let mut src = Sources::default();
    let files = load_files(path, &mut src);
    if src.has_errors() {
        return Err(src.into_error());
    }
    let mut w = Writer {
        reg,
        src: &mut src,
        xml: String::new(),
        used: BTreeSet::new(),
    };
    let xml = w.document(&files);
    if src.has_errors() {
        return Err(src.into_error());
    }
    Ok(xml)
}

struct Writer<'a> {
    reg: &'a Registry,
    src: &'a mut Sources,
    xml: String,
    used: BTreeSet<String>,
}

impl Writer<'_> {
    fn document(&mut self, files: &[TreeFile]) -> String {
        // The root file is read last: its includes are pushed before it.
        let root = files.last();
        let main = root.and_then(|r| {
            r.main
                .as_ref()
                .map(|(m, _)| m.clone())
                .or_else(|| (r.trees.len() == 1).then(|| r.trees[0].name.clone()))
        });
        let mut plugins: Vec<&str> = Vec::new();
        for f in files {
            for p in &f.plugins {
                if !plugins.contains(&p.name.as_str()) {
                    plugins.push(&p.name);
                }
            }
        }
        let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        if let Some(r) = root {
            let _ = writeln!(
                out,
                "<!-- Converted by `tines convert` from {} -->",
                r.path.display().to_string().replace("--", "- -")
            );
        }
        out.push_str("<root BTCPP_format=\"4\"");
        if let Some(m) = &main {
            let _ = write!(out, " main_tree_to_execute=\"{}\"", attr(m));
        }
        out.push_str(">\n");
        if !plugins.is_empty() {
            let _ = writeln!(out, "  <!--{PLUGINS_COMMENT} {}-->", plugins.join(" "));
        }
        for f in files {
            for t in &f.trees {
                self.xml.clear();
                self.node(&t.body, 2);
                let _ = write!(
                    out,
                    "  <BehaviorTree ID=\"{}\">\n{}  </BehaviorTree>\n",
                    attr(&t.name),
                    self.xml
                );
            }
        }
        let custom: Vec<_> = self
            .used
            .iter()
            .filter(|n| !BTCPP_BUILTINS.contains(&n.as_str()))
            .filter_map(|n| self.reg.get(n))
            .collect();
        if !custom.is_empty() {
            out.push_str(&models(self.reg, &custom, 1));
        }
        out.push_str("</root>\n");
        out
    }

    fn node(&mut self, y: &Yaml, depth: usize) {
        match &y.kind {
            YamlKind::Str(s) if self.reg.get(s).is_some() => {
                let key = Key {
                    pos: y.pos,
                    name: s.clone(),
                };
                self.entry(
                    &key,
                    &Yaml {
                        pos: y.pos,
                        kind: YamlKind::Null,
                    },
                    depth,
                );
            }
            YamlKind::Map(entries) if entries.len() == 1 => {
                self.entry(&entries[0].0, &entries[0].1, depth)
            }
            _ => self.src.error(
                y.pos,
                format!(
                    "expected a node (`Type: {{ports}}`), found {}",
                    y.describe()
                ),
            ),
        }
    }

    fn entry(&mut self, key: &Key, body: &Yaml, depth: usize) {
        let Some(reg) = self.reg.get(&key.name) else {
            self.src
                .error(key.pos, format!("unknown node type `{}`", key.name));
            return;
        };
        let kind = reg.spec.kind;
        let subtree = is_subtree(self.reg, &key.name);
        let wants_children = matches!(kind, NodeKind::Control | NodeKind::Decorator);
        self.used.insert(key.name.clone());
        let mut attrs: Vec<(String, String)> = Vec::new();
        let mut children: Vec<(&Key, &Yaml)> = Vec::new();
        let mut whole: Vec<&Yaml> = Vec::new();
        match &body.kind {
            YamlKind::Null => {}
            YamlKind::Seq(items) if kind == NodeKind::Control => whole.extend(items),
            YamlKind::Map(entries) => {
                for (k, v) in entries {
                    let p = k.name.as_str();
                    match p {
                        "children" if kind == NodeKind::Control => match &v.kind {
                            YamlKind::Seq(items) => whole.extend(items),
                            _ => self.src.error(v.pos, "`children` is a list of nodes"),
                        },
                        "child" if kind == NodeKind::Decorator => whole.push(v),
                        "tree" if subtree => attrs.push(("ID".into(), self.text(v))),
                        _ if p == "name"
                            || CONDITION_PORTS.contains(&p)
                            || reg.spec.port(p).is_some()
                            || subtree =>
                        {
                            attrs.push((p.to_owned(), self.text(v)))
                        }
                        _ if wants_children
                            && (self.reg.get(p).is_some()
                                || p.starts_with(|c: char| c.is_ascii_uppercase())) =>
                        {
                            children.push((k, v))
                        }
                        _ => self
                            .src
                            .error(k.pos, format!("unknown port `{p}` of {}", reg.spec.name)),
                    }
                }
            }
            _ => self.src.error(
                body.pos,
                format!(
                    "{} takes a mapping of ports here, not {}",
                    key.name,
                    body.describe()
                ),
            ),
        }
        let pad = "  ".repeat(depth);
        let _ = write!(self.xml, "{pad}<{}", key.name);
        for (k, v) in &attrs {
            let _ = write!(self.xml, " {k}=\"{}\"", attr(v));
        }
        if whole.is_empty() && children.is_empty() {
            self.xml.push_str("/>\n");
            return;
        }
        self.xml.push_str(">\n");
        for y in whole {
            self.node(y, depth + 1);
        }
        for (k, v) in children {
            self.entry(k, v, depth + 1);
        }
        let _ = writeln!(self.xml, "{pad}</{}>", key.name);
    }

    /// A port value as BehaviorTree.CPP writes it.
    fn text(&mut self, v: &Yaml) -> String {
        match &v.kind {
            YamlKind::Null => String::new(),
            YamlKind::Bool(b) => b.to_string(),
            YamlKind::Int(i) => i.to_string(),
            YamlKind::Float(x) => float_text(*x),
            YamlKind::Str(s) => s.clone(),
            YamlKind::Seq(items) => items
                .iter()
                .map(|i| self.text(i))
                .collect::<Vec<_>>()
                .join(";"),
            YamlKind::Map(entries) => {
                // A pose written `{position: [...], orientation: [...]}`.
                let mut parts = Vec::new();
                for want in ["position", "orientation"] {
                    match entries.iter().find(|(k, _)| k.name == want) {
                        Some((_, v)) => parts.push(self.text(v)),
                        None => {
                            self.src.error(
                                v.pos,
                                "only a pose (`{position: [...], orientation: [...]}`) may be written as a mapping in a port",
                            );
                            return String::new();
                        }
                    }
                }
                parts.join(";")
            }
        }
    }
}
