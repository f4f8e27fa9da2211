//! # tines-engine
//!
//! The core of tines: behaviour trees written in YAML, checked when they load, compiled
//! to a table of engine nodes, and ticked with BehaviorTree.CPP v4 semantics, halting
//! included ([bonsai-bt](https://docs.rs/bonsai-bt) remains the baseline that
//! `tines bench engine` measures the engine against).
//!
//! The engine knows nothing about food or robots. Leaves are [`Node`]s made by
//! factories in a [`Registry`]; the built-ins live here, everything else comes from
//! plugins.
//!
//! ```no_run
//! use tines_engine::{Registry, TreeSource};
//! let registry = Registry::with_builtins();
//! let source = TreeSource::read("trees/demo.yaml".as_ref());
//! let mut loaded = source.compile(&registry).expect("tree loads");
//! let status = loaded.tree.tick(std::time::Duration::ZERO);
//! ```

pub mod bench;
pub mod blackboard;
mod builtin;
mod compile;
mod control;
pub mod diag;
pub mod format;
pub mod node;
pub mod observe;
pub mod outline;
pub mod registry;
pub mod run;
pub mod script;
mod status;
mod tree;
pub mod value;

use std::path::{Path, PathBuf};

pub use blackboard::{Binding, Blackboard, SlotId};
pub use compile::{Scope, ScriptPort, CONDITION_PORTS};
pub use diag::Pos;
pub use diag::{Diagnostic, LoadError};
pub use node::{
    Condition, HookCtx, Node, NodeFactory, NodeHooks, NodeInit, NodeKind, NodeSpec, PortDir,
    PortSpec, Pre, TickCtx,
};
pub use observe::Observer;
pub use outline::Outline;
pub use registry::{Enums, Registry, Scripting};
pub use status::Status;
pub use tree::{Activity, NodeStats, Tree};
pub use value::{Tensor, TensorData, Value, ValueType};

/// Tree files read from disk, includes followed, not yet compiled: a caller can load
/// the plugins they name before compiling against the resulting registry.
pub struct TreeSource {
    sources: diag::Sources,
    files: Vec<format::TreeFile>,
}

/// A compiled tree and its outline.
pub struct Loaded {
    pub tree: Tree,
    pub outline: Outline,
}

impl TreeSource {
    pub fn read(path: &Path) -> Self {
        let mut sources = diag::Sources::default();
        let files = format::load_files(path, &mut sources);
        TreeSource { sources, files }
    }

    /// Plugins named by the files' `plugins:` entries, with the directory of the file
    /// that named each (relative paths are relative to it) and where it was written.
    pub fn plugins(&self) -> Vec<(format::PluginRef, PathBuf)> {
        self.files
            .iter()
            .flat_map(|f| f.plugins.iter().map(move |p| (p.clone(), f.path.clone())))
            .collect()
    }

    /// Problems found while reading (before compiling).
    pub fn read_errors(&self) -> &[Diagnostic] {
        &self.sources.diags
    }

    /// Compiles against `registry`; every problem found is in the error.
    pub fn compile(mut self, registry: &Registry) -> Result<Loaded, LoadError> {
        if self.sources.has_errors() {
            // Files that failed to parse are missing; compiling the rest would only add
            // confusing follow-on errors such as undefined subtrees.
            return Err(self.sources.into_error());
        }
        let compiled = compile::compile(&self.files, registry, &mut self.sources);
        match compiled {
            Some(c) if !self.sources.has_errors() => Ok(Loaded {
                tree: c.tree,
                outline: c.outline,
            }),
            _ => {
                if !self.sources.has_errors() {
                    self.sources
                        .error(diag::Pos::default(), "tree could not be built");
                }
                Err(self.sources.into_error())
            }
        }
    }
}

/// Reads and compiles `path` with the built-in node types only.
pub fn load(path: &Path, registry: &Registry) -> Result<Loaded, LoadError> {
    TreeSource::read(path).compile(registry)
}
