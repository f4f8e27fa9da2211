//! The tree as written, for `tines show`: text, Graphviz dot, or Mermaid.

use std::fmt::Write;

/// One node as the file wrote it (SubTrees shown expanded).
#[derive(Clone, Debug)]
pub struct Outline {
    pub label: String,
    pub name: Option<String>,
    pub ports: Vec<(String, String)>,
    pub children: Vec<Outline>,
    /// Engine path of the node, the key used in traces and statistics.
    pub path: String,
}

impl Outline {
    fn title(&self) -> String {
        let mut t = match &self.name {
            Some(n) if self.label == "SubTree" => format!("SubTree({n})"),
            Some(n) => format!("{} \"{n}\"", self.label),
            None => self.label.clone(),
        };
        for (k, v) in &self.ports {
            let _ = write!(t, " {k}={v}");
        }
        t
    }

    /// An indented tree, with `annotate` adding text after a node (e.g. counts).
    pub fn to_text_with(&self, annotate: &dyn Fn(&Outline) -> String) -> String {
        let mut out = format!("{}{}\n", self.title(), annotate(self));
        self.text_children(&mut out, "", annotate);
        out
    }

    pub fn to_text(&self) -> String {
        self.to_text_with(&|_| String::new())
    }

    fn text_children(&self, out: &mut String, indent: &str, annotate: &dyn Fn(&Outline) -> String) {
        for (i, c) in self.children.iter().enumerate() {
            let last = i + 1 == self.children.len();
            let _ = writeln!(
                out,
                "{indent}{}{}{}",
                if last { "└─ " } else { "├─ " },
                c.title(),
                annotate(c)
            );
            c.text_children(
                out,
                &format!("{indent}{}", if last { "   " } else { "│  " }),
                annotate,
            );
        }
    }

    pub fn to_dot(&self) -> String {
        let mut out = String::from("digraph tree {\n  node [shape=box, fontname=\"monospace\"];\n");
        let mut n = 0;
        self.dot_node(&mut out, &mut n);
        out.push_str("}\n");
        out
    }

    fn dot_node(&self, out: &mut String, n: &mut usize) -> usize {
        let me = *n;
        *n += 1;
        let _ = writeln!(
            out,
            "  n{me} [label=\"{}\"];",
            self.title().replace('\\', "\\\\").replace('"', "\\\"")
        );
        for c in &self.children {
            let id = c.dot_node(out, n);
            let _ = writeln!(out, "  n{me} -> n{id};");
        }
        me
    }

    pub fn to_mermaid(&self) -> String {
        let mut out = String::from("graph TD\n");
        let mut n = 0;
        self.mermaid_node(&mut out, &mut n);
        out
    }

    fn mermaid_node(&self, out: &mut String, n: &mut usize) -> usize {
        let me = *n;
        *n += 1;
        let _ = writeln!(out, "  n{me}[\"{}\"]", self.title().replace('"', "#quot;"));
        for c in &self.children {
            let id = c.mermaid_node(out, n);
            let _ = writeln!(out, "  n{me} --> n{id}");
        }
        me
    }
}
