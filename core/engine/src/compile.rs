//! From parsed tree files to a runnable [`Tree`].
//!
//! Everything that can be checked without ticking is checked here: node types, ports,
//! literal types, entry types across SubTree remapping, child counts, subtree
//! references and cycles. Problems are collected, not returned at the first one.

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use crate::blackboard::{Binding, Blackboard, SlotId, SlotInfo};
use crate::control::Control;
use crate::diag::{nearest, Pos, Sources};
use crate::format::yaml::{Key, Yaml, YamlKind};
use crate::format::{TreeDef, TreeFile};
use crate::node::{Condition, NodeHooks, NodeInit, NodeKind, NodeSpec, PortSpec};
use crate::outline::Outline;
use crate::registry::{Builder, ControlKind, Enums, Registry};
use crate::tree::{Body, Child, Core, Counts, EngineNode, Env, Hooked, NodeInfo, Tree};
use crate::value::{pose_from_parts, Value, ValueType};

/// Trees deeper than this (counting SubTree expansion) are refused.
pub const MAX_TREE_DEPTH: usize = 64;
/// Trees with more nodes than this (after SubTree expansion) are refused.
pub const MAX_TREE_NODES: usize = 1_000_000;

/// BehaviorTree.CPP's pre- and post-condition ports, which any node may have; the
/// scripting language (see [`crate::registry::Scripting`]) compiles them.
pub const CONDITION_PORTS: [&str; 8] = [
    "_failureIf",
    "_successIf",
    "_skipIf",
    "_while",
    "_onSuccess",
    "_onFailure",
    "_onHalted",
    "_post",
];

pub(crate) struct Compiled {
    pub tree: Tree,
    pub outline: Outline,
}

pub(crate) fn compile(files: &[TreeFile], reg: &Registry, src: &mut Sources) -> Option<Compiled> {
    let root_file = files.last()?; // included files come first, the root last
    let mut trees: HashMap<&str, &TreeDef> = HashMap::new();
    for f in files {
        for t in &f.trees {
            if let Some(prev) = trees.get(t.name.as_str()) {
                let at = src.location(prev.pos);
                src.error(
                    t.pos,
                    format!("tree `{}` is defined twice (first at {at})", t.name),
                );
            } else {
                trees.insert(&t.name, t);
            }
        }
    }
    let main = match &root_file.main {
        Some((name, pos)) => {
            if !trees.contains_key(name.as_str()) {
                let hint = hint(name, trees.keys().copied());
                src.error(*pos, format!("main tree `{name}` is not defined{hint}"));
                return None;
            }
            name.clone()
        }
        None if root_file.trees.len() == 1 => root_file.trees[0].name.clone(),
        None => {
            let pos = Pos {
                file: root_file.file,
                line: 1,
                col: 1,
            };
            if root_file.trees.is_empty() {
                src.error(
                    pos,
                    "the file defines no trees (expected a `trees:` mapping)",
                );
            } else {
                src.error(
                    pos,
                    "the file defines several trees; say which one runs with `main: NAME`",
                );
            }
            return None;
        }
    };
    let mut c = Compiler {
        reg,
        src,
        trees,
        nodes: Vec::new(),
        hooked: Vec::new(),
        slots: Vec::new(),
        frames: vec![Frame::root()],
        expanding: vec![main.clone()],
        depth: 0,
        failed_trees: HashSet::new(),
        node_limit_said: false,
        scripts: Vec::new(),
    };
    let def = c.trees[main.as_str()];
    let built = c.node(NodeRef::Whole(&def.body), &main);
    c.finish_scripts();
    if c.src.has_errors() {
        return None;
    }
    let (root, outline) = built?;
    let outline = Outline {
        label: main.clone(),
        name: None,
        ports: vec![],
        children: vec![outline],
        path: main.clone(),
    };
    let root = Child(root);
    let slots = c.slots.into_iter().map(|s| s.info).collect();
    let trace = tracing::enabled!(target: "tines::node", tracing::Level::DEBUG);
    let core = Core {
        nodes: c.nodes,
        env: Env {
            bb: Blackboard::new(slots),
            now: Default::default(),
            failure: None,
        },
        trace,
        spans: trace,
        observer: None,
        halted_this_tick: 0,
        current: Default::default(),
        wake: false,
        hooked: c.hooked,
        enums: reg.enums().clone(),
    };
    Some(Compiled {
        tree: Tree {
            core,
            root,
            ticks: 0,
            main,
        },
        outline,
    })
}

struct SlotDef {
    info: SlotInfo,
    /// Where the entry's type was fixed, for mismatch messages.
    typed_at: Option<Pos>,
    /// A port or SubTree remap names it (not only scripts).
    from_port: bool,
}

/// One blackboard scope: the main tree's, or a SubTree instance's.
struct Frame {
    prefix: String,
    entries: HashMap<String, Binding>,
    autoremap: bool,
    /// Remapped entries some port of the subtree read or wrote.
    used: HashSet<String>,
}

impl Frame {
    fn root() -> Self {
        Frame {
            prefix: String::new(),
            entries: HashMap::new(),
            autoremap: false,
            used: HashSet::new(),
        }
    }
}

struct Compiler<'a, 'f> {
    reg: &'a Registry,
    src: &'a mut Sources,
    trees: HashMap<&'f str, &'f TreeDef>,
    nodes: Vec<EngineNode>,
    hooked: Vec<Option<Hooked>>,
    slots: Vec<SlotDef>,
    frames: Vec<Frame>,
    expanding: Vec<String>,
    depth: usize,
    /// Trees that failed to build once: later SubTrees of them fail at once, so an error
    /// is said once per cause, and a tree of many SubTrees over one mistake is not
    /// expanded (and reported) once per instance.
    failed_trees: HashSet<String>,
    /// The node limit is said once, not once per node past it.
    node_limit_said: bool,
    /// Scripts read so far, checked once every entry's type is known.
    scripts: Vec<scripts::Pending>,
}

/// A compiled node (its engine node id) and its outline.
type Built = (u32, Outline);

/// The parts of a node entry `Type: body`.
struct NodeParts<'y> {
    ty: &'y str,
    ty_pos: Pos,
    name: Option<String>,
    ports: Vec<(&'y str, Pos, &'y Yaml)>,
    children: Vec<NodeRef<'y>>,
    /// `_skipIf` and the other condition ports.
    conditions: Vec<ScriptPort<'y>>,
}

/// One script in a tree file: a condition port or a script-valued port, as written.
#[derive(Clone, Copy)]
pub struct ScriptPort<'y> {
    pub name: &'y str,
    /// Where the port's key is written.
    pub key_pos: Pos,
    /// The script itself; `value.pos` is where it starts.
    pub value: &'y Yaml,
}

/// A child node: a whole `{Type: body}` mapping, or one entry of a decorator's mapping.
#[derive(Clone, Copy)]
enum NodeRef<'y> {
    Whole(&'y Yaml),
    Entry(&'y Key, &'y Yaml),
}

fn hint<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> String {
    nearest(name, known)
        .map(|n| format!("; did you mean `{n}`?"))
        .unwrap_or_default()
}

impl<'a, 'f> Compiler<'a, 'f> {
    fn node(&mut self, r: NodeRef<'_>, parent_path: &str) -> Option<Built> {
        let pos = match r {
            NodeRef::Whole(y) => y.pos,
            NodeRef::Entry(k, _) => k.pos,
        };
        self.depth += 1;
        let built = if self.depth > MAX_TREE_DEPTH {
            self.src.error(
                pos,
                format!("tree is nested deeper than {MAX_TREE_DEPTH} levels"),
            );
            None
        } else if self.nodes.len() > MAX_TREE_NODES {
            if !std::mem::replace(&mut self.node_limit_said, true) {
                self.src.error(
                    pos,
                    format!(
                        "tree has more than {MAX_TREE_NODES} nodes (SubTrees count once per use)"
                    ),
                );
            }
            None
        } else {
            match r {
                NodeRef::Whole(y) => self.node_whole(y, parent_path),
                NodeRef::Entry(k, body) => self.node_entry(k, body, parent_path),
            }
        };
        self.depth -= 1;
        built
    }

    fn node_whole(&mut self, y: &Yaml, parent_path: &str) -> Option<Built> {
        match &y.kind {
            YamlKind::Map(entries) if entries.len() == 1 => {
                self.node_entry(&entries[0].0, &entries[0].1, parent_path)
            }
            YamlKind::Str(s) if self.reg.get(s).is_some() => {
                // A bare `- AlwaysSuccess` is a node with no ports.
                let parts = NodeParts {
                    ty: s,
                    ty_pos: y.pos,
                    name: None,
                    ports: vec![],
                    children: vec![],
                    conditions: vec![],
                };
                self.build(parts, parent_path)
            }
            // A bare `- AlwaysSucces`: most likely a misspelt node type.
            YamlKind::Str(s)
                if !s.is_empty()
                    && !s.contains(char::is_whitespace)
                    && nearest(s, self.reg.names()).is_some() =>
            {
                let h = hint(s, self.reg.names());
                self.src.error(y.pos, format!("unknown node type `{s}`{h}"));
                None
            }
            _ => {
                self.src.error(y.pos, format!("expected a node, written `Type: {{ports}}` (a mapping with one key), but found {}", describe_node(y)));
                None
            }
        }
    }

    fn node_entry(&mut self, key: &Key, body: &Yaml, parent_path: &str) -> Option<Built> {
        let Some(reg) = self.reg.get(&key.name) else {
            let h = hint(&key.name, self.reg.names());
            self.src
                .error(key.pos, format!("unknown node type `{}`{h}", key.name));
            return None;
        };
        let spec = &reg.spec;
        let wants_children = matches!(spec.kind, NodeKind::Control | NodeKind::Decorator);
        let mut parts = NodeParts {
            ty: &key.name,
            ty_pos: key.pos,
            name: None,
            ports: vec![],
            children: vec![],
            conditions: vec![],
        };
        let mut children_as_mapping = false;
        match &body.kind {
            YamlKind::Null => {}
            YamlKind::Seq(items) if spec.kind == NodeKind::Control => {
                parts.children.extend(items.iter().map(NodeRef::Whole))
            }
            YamlKind::Map(entries) => {
                for (k, v) in entries {
                    match k.name.as_str() {
                        "name" => match v.as_str() {
                            Some(s) => parts.name = Some(s.to_owned()),
                            None => self
                                .src
                                .error(v.pos, format!("`name` is a string, not {}", v.describe())),
                        },
                        "children" if spec.kind == NodeKind::Control => match &v.kind {
                            YamlKind::Seq(items) => {
                                parts.children.extend(items.iter().map(NodeRef::Whole))
                            }
                            _ => self.src.error(
                                v.pos,
                                format!("`children` is a list of nodes, not {}", v.describe()),
                            ),
                        },
                        "child" if spec.kind == NodeKind::Decorator => {
                            parts.children.push(NodeRef::Whole(v))
                        }
                        p if CONDITION_PORTS.contains(&p) => parts.conditions.push(ScriptPort {
                            name: p,
                            key_pos: k.pos,
                            value: v,
                        }),
                        p if spec.port(p).is_some()
                            || matches!(reg.builder, Builder::Control(ControlKind::SubTree)) =>
                        {
                            parts.ports.push((p, k.pos, v))
                        }
                        // Ports are lower_case by convention, node types CamelCase: an
                        // unknown CamelCase key is a child whose type is unknown.
                        // `Sequence: {A: {}, B: {}}`: children of a control node are a
                        // list; a mapping cannot repeat a type and reads as ports.
                        p if spec.kind == NodeKind::Control
                            && (self.reg.get(p).is_some()
                                || p.starts_with(|c: char| c.is_ascii_uppercase())) =>
                        {
                            children_as_mapping = true;
                            self.src.error(
                                k.pos,
                                format!(
                                    "`{p}` inside {0}'s mapping: the children of {0} are a list, written `{0}: [{p}: {{...}}, ...]` or `children: [...]`",
                                    spec.name
                                ),
                            );
                        }
                        p if wants_children
                            && (self.reg.get(p).is_some()
                                || p.starts_with(|c: char| c.is_ascii_uppercase())) =>
                        {
                            // `Decorator: { Child: {...} }`: an inline child node.
                            parts.children.push(NodeRef::Entry(k, v));
                        }
                        p => {
                            let names: Vec<&str> =
                                spec.ports.iter().map(|s| s.name.as_str()).collect();
                            // `_skipif` is most likely a condition port misspelt.
                            let h = hint(p, names.iter().copied().chain(CONDITION_PORTS));
                            let list = if names.is_empty() {
                                "it has no ports".to_string()
                            } else {
                                format!("its ports are {}", names.join(", "))
                            };
                            let extra = match spec.kind {
                                NodeKind::Control => ", `children`",
                                NodeKind::Decorator => ", `child`",
                                _ => "",
                            };
                            self.src.error(
                                k.pos,
                                format!(
                                    "unknown port `{p}` of {} ({list}; also `name`{extra}){h}",
                                    spec.name
                                ),
                            );
                        }
                    }
                }
            }
            _ => {
                let expect = match spec.kind {
                    NodeKind::Control => {
                        "a list of children, or a mapping of ports with `children:`"
                    }
                    NodeKind::Decorator => "a mapping of ports with its child node",
                    _ => "a mapping of ports",
                };
                self.src.error(
                    body.pos,
                    format!(
                        "{} takes {expect}, but found {}",
                        spec.name,
                        body.describe()
                    ),
                );
                return None;
            }
        }
        if children_as_mapping {
            return None;
        }
        self.build(parts, parent_path)
    }

    fn build(&mut self, parts: NodeParts<'_>, parent_path: &str) -> Option<Built> {
        let reg = self.reg.get(parts.ty).expect("checked by caller");
        let spec = &reg.spec;
        let label = parts.name.clone().unwrap_or_else(|| spec.name.clone());
        let path = format!("{parent_path}/{label}");
        if let Builder::Control(ControlKind::SubTree) = reg.builder {
            return self.subtree(parts, path);
        }
        if !self.child_count_ok(spec, &parts) {
            return None;
        }
        let bindings = self.bind_ports(spec, &parts.ports, parts.ty_pos)?;
        let hooks = self.hooks(&parts.conditions)?;
        let mut ports_shown = show_ports(spec, &parts.ports);
        ports_shown.extend(
            parts
                .conditions
                .iter()
                .map(|c| (c.name.to_owned(), show_yaml(c.value))),
        );
        match &reg.builder {
            Builder::Script(kind) => {
                let id = self.push_node(&path, &spec.name, bindings, Body::Busy);
                self.attach_hooks(id, hooks);
                self.script_leaf(*kind, id, spec, &parts.ports, parts.ty_pos)?;
                let outline = Outline {
                    label: spec.name.clone(),
                    name: parts.name,
                    ports: ports_shown,
                    children: vec![],
                    path,
                };
                Some((id, outline))
            }
            Builder::Leaf(factory) => {
                if !self.check_leaf(spec, &bindings, &parts) {
                    return None;
                }
                let base = self
                    .src
                    .path(parts.ty_pos.file)
                    .parent()
                    .map(std::path::Path::to_path_buf)
                    .unwrap_or_default();
                let init = NodeInit {
                    spec,
                    bindings: &bindings,
                    path: &path,
                    base_dir: &base,
                };
                let node = match factory(&init) {
                    Ok(n) => n,
                    Err(e) => {
                        self.src.error(parts.ty_pos, format!("{}: {e}", spec.name));
                        return None;
                    }
                };
                let id = self.push_node(&path, &spec.name, bindings, Body::Leaf(node));
                self.attach_hooks(id, hooks);
                let outline = Outline {
                    label: spec.name.clone(),
                    name: parts.name,
                    ports: ports_shown,
                    children: vec![],
                    path,
                };
                Some((id, outline))
            }
            Builder::Control(kind) => {
                let kind = *kind;
                if !self.check_control(kind, spec, &bindings, &parts) {
                    return None;
                }
                let cond = match kind {
                    ControlKind::Precondition => Some(self.precondition(&parts)?),
                    _ => None,
                };
                // Every control node is an engine node, its id taken before its
                // children's (preorder).
                let id = self.push_node(&path, &spec.name, bindings, Body::Busy);
                let mut kids = Vec::new();
                let mut outlines = Vec::new();
                let mut ok = true;
                for (i, cy) in parts.children.iter().enumerate() {
                    let child_path = if parts.children.len() > 1 {
                        format!("{path}[{i}]")
                    } else {
                        path.clone()
                    };
                    match self.node(*cy, &child_path) {
                        Some((b, o)) => {
                            kids.push(Child(b));
                            outlines.push(o);
                        }
                        None => ok = false,
                    }
                }
                if !ok {
                    return None;
                }
                let outline = Outline {
                    label: spec.name.clone(),
                    name: parts.name,
                    ports: ports_shown,
                    children: outlines,
                    path,
                };
                let n = &mut self.nodes[id as usize];
                n.body = Body::Control(Box::new(Control::new(kind, kids, cond)));
                self.attach_hooks(id, hooks);
                Some((id, outline))
            }
        }
    }

    /// The hooks of a node's condition ports; `Some(None)` when it has none, `None`
    /// after an error.
    fn hooks(&mut self, conditions: &[ScriptPort<'_>]) -> Option<Option<Box<dyn NodeHooks>>> {
        let Some(first) = conditions.first() else {
            return Some(None);
        };
        let Some(scripting) = self.reg.scripting().cloned() else {
            self.src.error(
                first.key_pos,
                format!(
                    "`{}` is a script, and this build has no scripting language",
                    first.name
                ),
            );
            return None;
        };
        let errors = self.src.error_count();
        let hooks = scripting.conditions(&mut Scope { c: self }, conditions);
        match hooks {
            Some(h) if self.src.error_count() == errors => Some(Some(h)),
            _ => None,
        }
    }

    /// Precondition's `if`, compiled by the scripting language.
    fn precondition(&mut self, parts: &NodeParts<'_>) -> Option<Box<dyn Condition>> {
        let (name, key_pos, value) = *parts.ports.iter().find(|(n, _, _)| *n == "if")?;
        let Some(scripting) = self.reg.scripting().cloned() else {
            self.src.error(
                value.pos,
                "Precondition's `if` is a script, and this build has no scripting language",
            );
            return None;
        };
        let port = ScriptPort {
            name,
            key_pos,
            value,
        };
        let errors = self.src.error_count();
        let cond = scripting.condition(&mut Scope { c: self }, &port);
        match cond {
            Some(c) if self.src.error_count() == errors => Some(c),
            _ => None,
        }
    }

    /// Load-time refusals of leaf port values BehaviorTree.CPP cannot use either.
    fn check_leaf(&mut self, spec: &NodeSpec, bindings: &[Binding], parts: &NodeParts<'_>) -> bool {
        if spec.name == "Sleep" {
            return self.non_negative(spec, bindings, parts, 0);
        }
        true
    }

    /// Load-time refusals of control ports written as literals (a port fed by an entry
    /// is checked when it is read).
    fn check_control(
        &mut self,
        kind: ControlKind,
        spec: &NodeSpec,
        bindings: &[Binding],
        parts: &NodeParts<'_>,
    ) -> bool {
        let n = parts.children.len();
        let lit_int = |i: usize| match bindings.get(i) {
            Some(Binding::Literal(Value::Int(v))) => Some(*v),
            _ => None,
        };
        let mut problems: Vec<(usize, String)> = Vec::new();
        match kind {
            ControlKind::RetryUntilSuccessful | ControlKind::Repeat => {
                if let Some(v) = lit_int(0).filter(|v| *v < -1) {
                    problems.push((0, format!("is {v}; it is a count, or -1 for no limit")));
                }
            }
            ControlKind::Timeout | ControlKind::Delay => {
                return self.non_negative(spec, bindings, parts, 0);
            }
            ControlKind::Parallel => {
                for (i, what) in [(0, "succeed"), (1, "fail")] {
                    if let Some(v) = lit_int(i) {
                        let t = threshold(v, n);
                        if t > n {
                            problems.push((
                                i,
                                format!("is {v}, more than its {n} children: it can never {what}"),
                            ));
                        } else if t == 0 {
                            problems.push((i, format!("is {v}, which means no child at all: the node would {what} before any child finished")));
                        }
                    }
                }
            }
            ControlKind::ParallelAll => {
                if let Some(v) = lit_int(0) {
                    let t = threshold(v, n);
                    if t > n {
                        problems.push((
                            0,
                            format!("is {v}, more than its {n} children: it can never fail"),
                        ));
                    } else if t == 0 {
                        problems.push((
                            0,
                            format!(
                                "is {v}, which means no child at all: the node would always fail"
                            ),
                        ));
                    }
                }
            }
            ControlKind::Loop(elem) => {
                if let Some(Binding::Literal(v)) = bindings.first() {
                    if let Err(e) = crate::control::loop_queue(v, elem) {
                        problems.push((0, e));
                    }
                }
                self.status_literal(spec, bindings, parts, 2, &mut problems);
            }
            ControlKind::Precondition => {
                self.status_literal(spec, bindings, parts, 1, &mut problems)
            }
            ControlKind::ReactiveSequence => {
                // BehaviorTree.CPP refuses this when the tree is built: both would run
                // interleaved, each halting the other.
                let asyncs = parts
                    .children
                    .iter()
                    .filter(|c| child_type(c) == Some("AsyncSequence"))
                    .count();
                if asyncs > 1 {
                    self.src.error(
                        parts.ty_pos,
                        "ReactiveSequence cannot have more than one AsyncSequence child",
                    );
                    return false;
                }
            }
            _ => {}
        }
        let ok = problems.is_empty();
        for (i, msg) in problems {
            let name = &spec.ports[i].name;
            let pos = port_pos(parts, name).unwrap_or(parts.ty_pos);
            self.src
                .error(pos, format!("`{name}` of {} {msg}", spec.name));
        }
        ok
    }

    fn status_literal(
        &self,
        _spec: &NodeSpec,
        bindings: &[Binding],
        _parts: &NodeParts<'_>,
        i: usize,
        problems: &mut Vec<(usize, String)>,
    ) {
        if let Some(Binding::Literal(v)) = bindings.get(i) {
            if crate::control::status_value(v).is_err() {
                problems.push((i, format!("is `{v}`; it is SUCCESS, FAILURE or SKIPPED")));
            }
        }
    }

    /// A millisecond port must not be negative (BehaviorTree.CPP reads it as unsigned).
    fn non_negative(
        &mut self,
        spec: &NodeSpec,
        bindings: &[Binding],
        parts: &NodeParts<'_>,
        i: usize,
    ) -> bool {
        match bindings.get(i) {
            Some(Binding::Literal(Value::Int(v))) if *v < 0 => {
                let name = &spec.ports[i].name;
                let pos = port_pos(parts, name).unwrap_or(parts.ty_pos);
                self.src.error(
                    pos,
                    format!(
                        "`{name}` of {} is {v}; a time cannot be negative",
                        spec.name
                    ),
                );
                false
            }
            _ => true,
        }
    }

    /// Moves node `id`'s body beside its hooks, out of the plain nodes' way.
    fn attach_hooks(&mut self, id: u32, hooks: Option<Box<dyn NodeHooks>>) {
        let Some(hooks) = hooks else {
            return;
        };
        let ix = self.hooked.len() as u32;
        let body = std::mem::replace(&mut self.nodes[id as usize].body, Body::Hooked(ix));
        self.hooked.push(Some(Hooked { hooks, body }));
    }

    fn push_node(&mut self, path: &str, ty: &str, bindings: Vec<Binding>, body: Body) -> u32 {
        self.nodes.push(EngineNode {
            info: NodeInfo {
                path: Arc::from(path),
                type_name: Arc::from(ty),
                bindings,
                port_names: self
                    .reg
                    .get(ty)
                    .map(|r| {
                        r.spec
                            .ports
                            .iter()
                            .map(|p| Arc::from(p.name.as_str()))
                            .collect()
                    })
                    .unwrap_or_default(),
            },
            running: false,
            body,
            stats: Counts::default(),
        });
        (self.nodes.len() - 1) as u32
    }

    fn child_count_ok(&mut self, spec: &NodeSpec, parts: &NodeParts<'_>) -> bool {
        let n = parts.children.len();
        let switch = spec
            .name
            .strip_prefix("Switch")
            .and_then(|c| c.parse::<usize>().ok());
        let switch_want;
        let (ok, want) = match (spec.kind, spec.name.as_str()) {
            (_, "IfThenElse" | "WhileDoElse") => (n == 2 || n == 3, "2 or 3 children"),
            (_, "TryCatch") => (n >= 2, "at least 2 children (the last is the catch)"),
            (NodeKind::Control, _) if switch.is_some() => {
                let cases = switch.unwrap_or_default();
                switch_want = format!("{} children ({cases} cases and the default)", cases + 1);
                (n == cases + 1, switch_want.as_str())
            }
            (NodeKind::Control, _) => (n >= 1, "at least one child"),
            (NodeKind::Decorator, _) => (n == 1, "exactly one child"),
            _ => (n == 0, "no children"),
        };
        if !ok {
            self.src.error(
                parts.ty_pos,
                format!("{} takes {want}, but has {n}", spec.name),
            );
        }
        ok
    }

    fn subtree(&mut self, parts: NodeParts<'_>, path: String) -> Option<Built> {
        let mut tree_name = None;
        let mut autoremap = false;
        let mut remaps = Vec::new();
        for (p, pos, v) in &parts.ports {
            match *p {
                "tree" | "ID" => match v.as_str() {
                    Some(s) => tree_name = Some((s.to_owned(), v.pos)),
                    None => self.src.error(
                        v.pos,
                        format!(
                            "`tree` names a tree, so it is a string, not {}",
                            v.describe()
                        ),
                    ),
                },
                "_autoremap" => match v.kind {
                    YamlKind::Bool(b) => autoremap = b,
                    _ => self.src.error(
                        v.pos,
                        format!("`_autoremap` is a bool, not {}", v.describe()),
                    ),
                },
                // Ports of SubTree itself start with `_`; entries never do.
                other if other.starts_with('_') => {
                    let h = hint(other, ["_autoremap"]);
                    self.src.error(
                        *pos,
                        format!("unknown SubTree setting `{other}` (SubTree's own settings are tree and _autoremap){h}"),
                    );
                }
                _ => remaps.push((*p, *pos, *v)),
            }
        }
        let Some((name, name_pos)) = tree_name else {
            self.src.error(parts.ty_pos, "SubTree needs `tree: NAME`");
            return None;
        };
        let Some(def) = self.trees.get(name.as_str()).copied() else {
            let h = hint(&name, self.trees.keys().copied());
            self.src.error(
                name_pos,
                format!("SubTree refers to tree `{name}`, which is not defined{h}"),
            );
            return None;
        };
        if self.failed_trees.contains(&name) {
            return None; // its errors were reported where it first failed
        }
        if self.expanding.contains(&name) {
            let mut chain = self.expanding.clone();
            chain.push(name.clone());
            self.src
                .error(name_pos, format!("SubTree cycle: {}", chain.join(" -> ")));
            return None;
        }
        // Remaps are resolved in the parent's scope, then become the child's entries.
        let mut entries = HashMap::new();
        let mut shown = Vec::new();
        let mut remap_pos = Vec::new();
        for (inner, pos, v) in remaps {
            shown.push((inner.to_owned(), show_yaml(v)));
            if !self.reference_ok(v) {
                return None;
            }
            let b = match entry_key(v, inner) {
                Some(outer) => self.resolve(&outer, v.pos),
                None => Binding::Literal(natural_literal(v, self.src)?),
            };
            entries.insert(inner.to_owned(), b);
            remap_pos.push((inner, pos));
        }
        self.frames.push(Frame {
            prefix: path.clone(),
            entries,
            autoremap,
            used: HashSet::new(),
        });
        self.expanding.push(name.clone());
        let built = self.node(NodeRef::Whole(&def.body), &path);
        self.expanding.pop();
        let frame = self.frames.pop().expect("pushed above");
        let Some((b, o)) = built else {
            self.failed_trees.insert(name);
            return None;
        };
        let mut unused = false;
        for (inner, pos) in remap_pos {
            if !frame.used.contains(inner) {
                unused = true;
                self.src.error(
                    pos,
                    format!("SubTree remaps `{inner}`, but tree `{name}` never uses `{{{inner}}}` (a typo, or a port it no longer has?)"),
                );
            }
        }
        if unused {
            return None;
        }
        let hooks = self.hooks(&parts.conditions)?;
        let outline = Outline {
            label: "SubTree".into(),
            name: Some(name),
            ports: shown,
            children: vec![o],
            path,
        };
        let Some(hooks) = hooks else {
            return Some((b, outline));
        };
        // A SubTree is otherwise inlined; with conditions it becomes a node of its own.
        let child = Child(b);
        let id = self.push_node(
            &outline.path,
            "SubTree",
            vec![],
            Body::Control(Box::new(Control::new(
                ControlKind::SubTree,
                vec![child],
                None,
            ))),
        );
        self.attach_hooks(id, Some(hooks));
        Some((id, outline))
    }

    /// The binding of `{key}` in the current scope, creating the entry on first use.
    ///
    /// `@key` is the main tree's entry `key`, from any SubTree depth (BehaviorTree.CPP's
    /// root blackboard). Autoremapping passes names through, except private ones that
    /// start with `_`.
    fn resolve(&mut self, key: &str, pos: Pos) -> Binding {
        let b = self.resolve_name(key, pos);
        if let Binding::Slot(s) = b {
            self.slots[s as usize].from_port = true;
        }
        b
    }

    /// [`Self::resolve`] without marking the entry as named by a port (scripts).
    fn resolve_name(&mut self, key: &str, pos: Pos) -> Binding {
        if let Some(root_key) = key.strip_prefix('@') {
            if root_key.contains('@') || root_key.is_empty() {
                self.src.error(
                    pos,
                    format!("`{{{key}}}`: `@` marks a root entry once, at the start"),
                );
                return Binding::Unbound;
            }
            return self.resolve_at(0, root_key);
        }
        let mut level = self.frames.len() - 1;
        loop {
            if let Some(b) = self.frames[level].entries.get(key) {
                let b = b.clone();
                self.frames[level].used.insert(key.to_owned());
                return b;
            }
            if self.frames[level].autoremap && level > 0 && !key.starts_with('_') {
                level -= 1;
                continue;
            }
            break;
        }
        self.resolve_at(level, key)
    }

    /// The entry `key` of scope `level`, created on first use.
    fn resolve_at(&mut self, level: usize, key: &str) -> Binding {
        if let Some(b) = self.frames[level].entries.get(key) {
            return b.clone();
        }
        let frame = &mut self.frames[level];
        let name = if frame.prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{}:{key}", frame.prefix)
        };
        self.slots.push(SlotDef {
            info: SlotInfo {
                name,
                ty: ValueType::Any,
            },
            typed_at: None,
            from_port: false,
        });
        let b = Binding::Slot((self.slots.len() - 1) as SlotId);
        self.frames[level].entries.insert(key.to_owned(), b.clone());
        b
    }

    fn bind_ports(
        &mut self,
        spec: &NodeSpec,
        given: &[(&str, Pos, &Yaml)],
        node_pos: Pos,
    ) -> Option<Vec<Binding>> {
        let mut out = Vec::with_capacity(spec.ports.len());
        let mut ok = true;
        for port in &spec.ports {
            let Some((_, _, v)) = given.iter().find(|(n, _, _)| *n == port.name) else {
                match (&port.default, port.required()) {
                    (Some(d), _) => out.push(Binding::Literal(d.clone())),
                    (None, false) => out.push(Binding::Unbound),
                    (None, true) => {
                        self.src.error(
                            node_pos,
                            format!(
                                "{} is missing required port `{}` ({}: {})",
                                spec.name, port.name, port.ty, port.doc
                            ),
                        );
                        ok = false;
                        out.push(Binding::Unbound);
                    }
                }
                continue;
            };
            match self.bind_one(spec, port, v) {
                Some(b) => out.push(b),
                None => {
                    ok = false;
                    out.push(Binding::Unbound);
                }
            }
        }
        if let (true, Some((o, i))) = (ok, spec.output_type_from) {
            let ty = match &out[i] {
                Binding::Literal(v) => v.ty(),
                Binding::Slot(s) => self.slots[*s as usize].info.ty,
                Binding::Unbound => ValueType::Any,
            };
            if let (Binding::Slot(s), Some((_, _, y))) = (
                &out[o],
                given.iter().find(|(n, _, _)| *n == spec.ports[o].name),
            ) {
                ok &= self.type_slot(*s, ty, y.pos, spec, &spec.ports[o]);
            }
        }
        ok.then_some(out)
    }

    /// Refuses what looks like a blackboard reference but is not one: `"{item"`,
    /// `"{{item}}"`, and an unquoted `{item}` (which YAML reads as a mapping).
    fn reference_ok(&mut self, v: &Yaml) -> bool {
        if let YamlKind::Map(e) = &v.kind {
            if let [(k, val)] = e.as_slice() {
                if matches!(val.kind, YamlKind::Null) && !k.name.contains(char::is_whitespace) {
                    self.src.error(v.pos, format!("`{{{0}}}` without quotes is a YAML mapping, not a blackboard entry: write \"{{{0}}}\" in quotes", k.name));
                    return false;
                }
            }
        }
        let Some(s) = v.as_str() else { return true };
        let t = s.trim();
        // `${VAR:-default}` is an environment reference that a plugin's port expands.
        let looks_like_ref =
            t.starts_with('{') || (t.ends_with('}') && !t.contains(' ') && !t.starts_with('$'));
        if looks_like_ref && entry_key(v, "=").is_none() {
            let name: String = t.trim_matches(['{', '}']).trim().to_string();
            let fix = if name.is_empty() || name.contains(['{', '}']) {
                "a blackboard entry is written \"{name}\"".to_string()
            } else {
                format!("did you mean \"{{{name}}}\"?")
            };
            self.src.error(
                v.pos,
                format!("`{s}` is not a well-formed blackboard entry: {fix}"),
            );
            return false;
        }
        true
    }

    fn bind_one(&mut self, spec: &NodeSpec, port: &PortSpec, v: &Yaml) -> Option<Binding> {
        if !self.reference_ok(v) {
            return None;
        }
        let named = port
            .names_entry
            .then(|| v.as_str().map(str::trim))
            .flatten()
            .filter(|s| !s.is_empty() && !s.contains(['{', '}']))
            .map(str::to_owned);
        if let Some(key) = named.or_else(|| entry_key(v, &port.name)) {
            let b = self.resolve(&key, v.pos);
            return match &b {
                Binding::Slot(s) => self.type_slot(*s, port.ty, v.pos, spec, port).then_some(b),
                Binding::Literal(lit)
                    if port.dir.writes() && port.dir != crate::node::PortDir::InOut =>
                {
                    self.src.error(v.pos, format!("port `{}` of {} writes `{{{key}}}`, but the SubTree remaps that entry to the literal {lit}", port.name, spec.name));
                    None
                }
                Binding::Literal(lit) => {
                    match lit.clone().coerce(port.ty) {
                        Ok(l) => Some(Binding::Literal(l)),
                        Err(l) => {
                            self.src.error(v.pos, format!("port `{}` of {} is {}, but `{{{key}}}` is remapped to the {} {l}", port.name, spec.name, port.ty, l.ty()));
                            None
                        }
                    }
                }
                Binding::Unbound => None,
            };
        }
        if port.dir == crate::node::PortDir::Output {
            self.src.error(
                v.pos,
                format!(
                    "port `{}` of {} is an output: write the entry to store it in, like \"{{{}}}\"",
                    port.name, spec.name, port.name
                ),
            );
            return None;
        }
        if let (ValueType::Int, Some(name)) = (port.ty, v.as_str()) {
            if let Some(i) = self.reg.enums().get(name.trim()) {
                return Some(Binding::Literal(Value::Int(i)));
            }
            let known: Vec<&str> = self.reg.enums().iter().map(|(n, _)| n).collect();
            if !known.is_empty() {
                let h = hint(name.trim(), known.iter().copied());
                self.src.error(
                    v.pos,
                    format!(
                        "port `{}` of {} is int, but found a string `{name}`, which is not a registered enum name either{h}",
                        port.name, spec.name
                    ),
                );
                return None;
            }
        }
        match literal(v, port.ty) {
            Ok(val) => Some(Binding::Literal(val)),
            Err(e) => {
                self.src.error(
                    v.pos,
                    format!(
                        "port `{}` of {} is {}, but {e}",
                        port.name, spec.name, port.ty
                    ),
                );
                None
            }
        }
    }

    /// Gives entry `s` type `ty`, or reports that it already has another.
    fn type_slot(
        &mut self,
        s: SlotId,
        ty: ValueType,
        pos: Pos,
        spec: &NodeSpec,
        port: &PortSpec,
    ) -> bool {
        if ty == ValueType::Any {
            return true;
        }
        let slot = &mut self.slots[s as usize];
        if slot.info.ty == ValueType::Any {
            slot.info.ty = ty;
            slot.typed_at = Some(pos);
            return true;
        }
        let have = slot.info.ty;
        let fits = if port.dir.writes() {
            ty.fits(have)
        } else {
            have.fits(ty)
        };
        if fits {
            return true;
        }
        let name = slot.info.name.clone();
        let at = slot
            .typed_at
            .map(|p| format!(" (typed at {})", self.src.location(p)))
            .unwrap_or_default();
        self.src.error(
            pos,
            format!(
                "type mismatch: port `{}` of {} is {ty}, but entry `{name}` is {have}{at}",
                port.name, spec.name
            ),
        );
        false
    }
}

#[path = "script/load.rs"]
pub(crate) mod scripts;

/// A count port as BehaviorTree.CPP reads it: negative means "all but", -1 every child.
fn threshold(v: i64, n: usize) -> usize {
    if v < 0 {
        (n as i64 + v + 1).max(0) as usize
    } else {
        v as usize
    }
}

/// The node type a child is written as.
fn child_type<'y>(c: &NodeRef<'y>) -> Option<&'y str> {
    match c {
        NodeRef::Entry(k, _) => Some(k.name.as_str()),
        NodeRef::Whole(y) => match &y.kind {
            YamlKind::Map(e) if e.len() == 1 => Some(e[0].0.name.as_str()),
            YamlKind::Str(s) => Some(s.as_str()),
            _ => None,
        },
    }
}

/// Where port `name` is written in the node.
fn port_pos(parts: &NodeParts<'_>, name: &str) -> Option<Pos> {
    parts
        .ports
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, _, v)| v.pos)
}

/// What the scripting language sees of the tree being compiled: the blackboard scope of
/// the node whose scripts it compiles, entry types, enums, and the error list.
pub struct Scope<'s, 'a, 'f> {
    c: &'s mut Compiler<'a, 'f>,
}

impl Scope<'_, '_, '_> {
    /// The binding of entry `key` (as written inside `{...}`: `name` or `@name`) in the
    /// node's scope, created on first use. A SubTree may have remapped it to a literal.
    pub fn entry(&mut self, key: &str, pos: Pos) -> Binding {
        self.c.resolve(key, pos)
    }

    /// The entry's type (`any` until something fixes it).
    pub fn entry_type(&self, slot: SlotId) -> ValueType {
        self.c.slots[slot as usize].info.ty
    }

    /// The entry's scoped name, for messages.
    pub fn entry_name(&self, slot: SlotId) -> &str {
        &self.c.slots[slot as usize].info.name
    }

    /// Fixes the type of an entry whose type is still `any`; an entry of another type is
    /// reported at `pos` and `false` returned.
    pub fn set_entry_type(&mut self, slot: SlotId, ty: ValueType, pos: Pos) -> bool {
        if ty == ValueType::Any {
            return true;
        }
        let def = &mut self.c.slots[slot as usize];
        if def.info.ty == ValueType::Any {
            def.info.ty = ty;
            def.typed_at = Some(pos);
            return true;
        }
        if def.info.ty.fits(ty) || ty.fits(def.info.ty) {
            return true;
        }
        let (name, have, at) = (def.info.name.clone(), def.info.ty, def.typed_at);
        let at = at
            .map(|p| format!(" (typed at {})", self.c.src.location(p)))
            .unwrap_or_default();
        self.c.src.error(
            pos,
            format!("type mismatch: the script uses `{name}` as {ty}, but it is {have}{at}"),
        );
        false
    }

    pub fn enums(&self) -> &Enums {
        self.c.reg.enums()
    }

    /// Reports a problem at `pos` (a script's position: its start plus an offset).
    pub fn error(&mut self, pos: Pos, message: impl Into<String>) {
        self.c.src.error(pos, message);
    }
}

/// `{key}` → `key`; `{=}` → the port's own name.
fn entry_key(v: &Yaml, port: &str) -> Option<String> {
    let s = v.as_str()?.trim();
    let inner = s.strip_prefix('{')?.strip_suffix('}')?.trim();
    if inner == "=" {
        return Some(port.to_owned());
    }
    (!inner.is_empty() && !inner.contains(['{', '}'])).then(|| inner.to_owned())
}

fn describe_node(y: &Yaml) -> String {
    match &y.kind {
        YamlKind::Map(e) if e.is_empty() => "an empty mapping".into(),
        YamlKind::Map(e) => format!(
            "a mapping with {} keys ({})",
            e.len(),
            e.iter()
                .map(|(k, _)| k.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        YamlKind::Str(s) => format!("the string `{s}`"),
        _ => y.describe().into(),
    }
}

fn show_ports(spec: &NodeSpec, given: &[(&str, Pos, &Yaml)]) -> Vec<(String, String)> {
    spec.ports
        .iter()
        .filter_map(|p| {
            given
                .iter()
                .find(|(n, _, _)| *n == p.name)
                .map(|(_, _, v)| (p.name.clone(), show_yaml(v)))
        })
        .collect()
}

fn show_yaml(v: &Yaml) -> String {
    match &v.kind {
        YamlKind::Null => "~".into(),
        YamlKind::Bool(b) => b.to_string(),
        YamlKind::Int(i) => i.to_string(),
        YamlKind::Float(f) => f.to_string(),
        YamlKind::Str(s) => s.clone(),
        YamlKind::Seq(items) => format!(
            "[{}]",
            items.iter().map(show_yaml).collect::<Vec<_>>().join(", ")
        ),
        YamlKind::Map(e) => format!(
            "{{{}}}",
            e.iter()
                .map(|(k, v)| format!("{}: {}", k.name, show_yaml(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A literal of whatever type it reads as (SubTree remaps, `any` ports).
fn natural_literal(v: &Yaml, src: &mut Sources) -> Option<Value> {
    match literal(v, ValueType::Any) {
        Ok(x) => Some(x),
        Err(e) => {
            src.error(v.pos, e);
            None
        }
    }
}

/// Converts a YAML literal to a value of type `ty`, or says what was wrong.
pub(crate) fn literal(v: &Yaml, ty: ValueType) -> Result<Value, String> {
    let wrong = || format!("found {} `{}`", v.describe(), show_yaml(v));
    match (ty, &v.kind) {
        (ValueType::Bool, YamlKind::Bool(b)) => Ok(Value::Bool(*b)),
        (ValueType::Int, YamlKind::Int(i)) => Ok(Value::Int(*i)),
        (ValueType::Float, YamlKind::Int(i)) => Ok(Value::Float(*i as f64)),
        (ValueType::Float, YamlKind::Float(f)) => Ok(Value::Float(*f)),
        (ValueType::String, YamlKind::Str(s)) => Ok(Value::string(s.as_str())),
        // BehaviorTree.CPP's queue literal `a;b;c` (the typed Loops convert the parts).
        (ValueType::List, YamlKind::Str(s)) => Ok(Value::List(Arc::new(
            s.split(';')
                .map(str::trim)
                .filter(|p| !p.is_empty())
                .map(Value::string)
                .collect(),
        ))),
        (ValueType::String, YamlKind::Int(_) | YamlKind::Float(_) | YamlKind::Bool(_)) => {
            Ok(Value::string(show_yaml(v)))
        }
        (ValueType::Pose, _) => pose_literal(v).map(Value::Pose),
        (ValueType::Tensor, _) => Err(format!(
            "tensor ports take an entry like {{image}}, not a literal; {}",
            wrong()
        )),
        (ValueType::List, YamlKind::Seq(items)) | (ValueType::Any, YamlKind::Seq(items)) => items
            .iter()
            .map(|i| literal(i, ValueType::Any))
            .collect::<Result<Vec<_>, _>>()
            .map(|l| Value::List(Arc::new(l))),
        (ValueType::Any, YamlKind::Bool(b)) => Ok(Value::Bool(*b)),
        (ValueType::Any, YamlKind::Int(i)) => Ok(Value::Int(*i)),
        (ValueType::Any, YamlKind::Float(f)) => Ok(Value::Float(*f)),
        (ValueType::Any, YamlKind::Str(s)) => Ok(Value::string(s.as_str())),
        (ValueType::Any, YamlKind::Map(_)) => pose_literal(v)
            .map(Value::Pose)
            .map_err(|e| format!("a mapping literal is read as a pose: {e}")),
        _ => Err(wrong()),
    }
}

/// `{position: [x, y, z], orientation: [qx, qy, qz, qw]}` or `[x, y, z, qx, qy, qz, qw]`.
fn pose_literal(v: &Yaml) -> Result<nalgebra::Isometry3<f64>, String> {
    fn nums(y: &Yaml, n: usize, what: &str) -> Result<Vec<f64>, String> {
        let YamlKind::Seq(items) = &y.kind else {
            return Err(format!(
                "{what} is a list of {n} numbers, not {}",
                y.describe()
            ));
        };
        let v: Option<Vec<f64>> = items
            .iter()
            .map(|i| match i.kind {
                YamlKind::Int(x) => Some(x as f64),
                YamlKind::Float(x) => Some(x),
                _ => None,
            })
            .collect();
        match v {
            Some(v) if v.len() == n => Ok(v),
            _ => Err(format!("{what} is a list of {n} numbers")),
        }
    }
    match &v.kind {
        YamlKind::Seq(_) => {
            let n = nums(v, 7, "a pose list [x, y, z, qx, qy, qz, qw]")?;
            pose_from_parts([n[0], n[1], n[2]], [n[3], n[4], n[5], n[6]])
        }
        YamlKind::Map(entries) => {
            let mut p = [0.0; 3];
            let mut q = [0.0, 0.0, 0.0, 1.0];
            for (k, val) in entries {
                match k.name.as_str() {
                    "position" => p.copy_from_slice(&nums(val, 3, "position")?),
                    "orientation" => {
                        q.copy_from_slice(&nums(val, 4, "orientation [qx, qy, qz, qw]")?)
                    }
                    other => {
                        return Err(format!(
                            "unknown pose field `{other}` (expected position, orientation)"
                        ))
                    }
                }
            }
            pose_from_parts(p, q)
        }
        _ => Err(format!(
            "a pose is [x, y, z, qx, qy, qz, qw] or {{position, orientation}}, not {}",
            v.describe()
        )),
    }
}
