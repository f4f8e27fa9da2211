//! # tines-host
//!
//! Loads plugin libraries through the C ABI, turns their node types into engine node
//! types, and creates the services (drivers) that config names. The engine itself knows
//! nothing of libraries; this crate is the only place that does.
//!
//! A [`Session`] is one configuration of plugins and services; trees compile and run
//! inside it.

#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

mod adapter;
mod api;
pub mod config;
pub mod discovery;
mod elf;
pub mod isolate;
pub mod loader;
pub mod services;
mod startup;
mod trace_bridge;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use tines_engine::diag::Diagnostic;
use tines_engine::format::PluginRef;
use tines_engine::run::{RunOptions, RunReport};
use tines_engine::{LoadError, Loaded, Registry, Tree, TreeSource};

pub use api::enter_session;
pub use config::Config;
pub use discovery::SearchPath;
pub use loader::Plugin;
pub use services::ServiceTable;

/// Where to find plugins and which config to use.
#[derive(Clone, Debug, Default)]
pub struct SessionOptions {
    pub config: Option<PathBuf>,
    pub plugin_path: Vec<PathBuf>,
    /// Plugin files to load besides those the config and tree name (`tines plugins`).
    pub extra_plugins: Vec<PathBuf>,
    /// `(flag or setting path, value)` overrides of the config (see [`Config::apply_override`]).
    pub overrides: Vec<(String, String)>,
}

/// Loaded plugins, the registry of node types they add, and the configured services.
pub struct Session {
    pub search: SearchPath,
    pub plugins: Vec<Arc<Plugin>>,
    pub registry: Registry,
    pub services: Arc<ServiceTable>,
    pub config: Config,
}

fn diag(file: &Path, pos: tines_engine::diag::Pos, message: String) -> Diagnostic {
    Diagnostic {
        file: file.to_path_buf(),
        line: pos.line.max(1),
        col: pos.col.max(1),
        message,
    }
}

impl Session {
    /// Reads the config, loads the plugins it and `tree` name, builds the registry, and
    /// creates the configured services. Every problem is reported.
    pub fn open(opts: &SessionOptions, tree: Option<&TreeSource>) -> Result<Session, LoadError> {
        Self::open_with(opts, tree, true)
    }

    /// As [`Session::open`], but the services are only checked (their types exist, once
    /// each) and declared, never created: nothing is opened or started. For `tines
    /// validate`, `nodes` and `plugins`; a tree compiles against it but cannot run.
    pub fn open_unstarted(
        opts: &SessionOptions,
        tree: Option<&TreeSource>,
    ) -> Result<Session, LoadError> {
        Self::open_with(opts, tree, false)
    }

    fn open_with(
        opts: &SessionOptions,
        tree: Option<&TreeSource>,
        start: bool,
    ) -> Result<Session, LoadError> {
        let (mut config, cfg_src) = match &opts.config {
            Some(p) => {
                let (c, s) = Config::load(p)?;
                (c, Some(s))
            }
            None => (Config::default(), None),
        };
        let mut flag_errors = Vec::new();
        for (k, v) in &opts.overrides {
            if let Err(e) = config.apply_override(k, v) {
                // Named by the flag, not by a place in the config file.
                let flag = if k.starts_with("services.") {
                    format!("--set {k}")
                } else {
                    format!("--{k}")
                };
                flag_errors.push(Diagnostic {
                    file: PathBuf::from(flag),
                    line: 0,
                    col: 0,
                    message: e,
                });
            }
        }
        if !flag_errors.is_empty() {
            return Err(LoadError {
                diagnostics: flag_errors,
            });
        }
        SearchPath::check_flag_dirs(&opts.plugin_path).map_err(|message| LoadError {
            diagnostics: vec![Diagnostic {
                file: PathBuf::from("<command line>"),
                line: 1,
                col: 1,
                message,
            }],
        })?;
        let search = SearchPath::new(&opts.plugin_path, &config.plugin_path);
        let mut diags = Vec::new();
        let cfg_file = config.path.clone().unwrap_or_default();
        let mut wanted: Vec<(PluginRef, PathBuf, PathBuf)> = config
            .plugins
            .iter()
            .map(|p| (p.clone(), config.base_dir(), cfg_file.clone()))
            .collect();
        for p in &opts.extra_plugins {
            wanted.push((
                PluginRef {
                    name: p.display().to_string(),
                    sha256: None,
                    pos: Default::default(),
                },
                PathBuf::from("."),
                p.clone(),
            ));
        }
        if let Some(t) = tree {
            for (p, file) in t.plugins() {
                let dir = discovery::dir_of(&file);
                wanted.push((p, dir, file));
            }
        }
        let mut plugins: Vec<Arc<Plugin>> = Vec::new();
        for (r, base, file) in &wanted {
            let path = match search.resolve(&r.name, base) {
                Ok(p) => p,
                Err(e) => {
                    diags.push(diag(file, r.pos, e));
                    continue;
                }
            };
            if let Some(pin) = &r.sha256 {
                if let Err(e) = discovery::check_pin(&path, pin) {
                    diags.push(diag(file, r.pos, e));
                    continue;
                }
            }
            let canon = path.canonicalize().unwrap_or(path.clone());
            if plugins
                .iter()
                .any(|p| p.path.canonicalize().unwrap_or(p.path.clone()) == canon)
            {
                continue;
            }
            let isolated = config
                .isolated
                .iter()
                .find(|(pos, _)| *pos == r.pos && file == &cfg_file)
                .map(|(_, i)| *i);
            let opened = match isolated {
                Some(iso) => isolate::open(&path, iso),
                None => loader::load(&path),
            };
            match opened {
                Ok(p) => plugins.push(Arc::new(p)),
                Err(e) => diags.push(diag(file, r.pos, e)),
            }
        }
        let mut registry = Registry::with_builtins();
        for p in &plugins {
            let origin = p.path.display().to_string();
            for (i, n) in p.nodes.iter().enumerate() {
                let factory = match &p.backend {
                    loader::Backend::InProcess(lib) => adapter::factory(n.raw, lib.clone()),
                    loader::Backend::Isolated(iso) => isolate::factory(iso.clone(), i as u32),
                };
                if let Err(e) = registry.register_leaf(n.spec.clone(), factory, &origin) {
                    diags.push(Diagnostic {
                        file: p.path.clone(),
                        line: 1,
                        col: 1,
                        message: e,
                    });
                }
            }
            for (name, value) in &p.enums {
                if let Err(e) = registry.register_enum(name, *value) {
                    diags.push(Diagnostic {
                        file: p.path.clone(),
                        line: 1,
                        col: 1,
                        message: format!("{origin}: {e}"),
                    });
                }
            }
        }
        let services = ServiceTable::new();
        // Before services start: an isolated plugin's may look up the host's.
        for p in &plugins {
            if let loader::Backend::Isolated(iso) = &p.backend {
                iso.attach_services(&services);
            }
        }
        if diags.is_empty() {
            startup::services(
                &config,
                cfg_src.as_ref(),
                &plugins,
                &services,
                start,
                &mut diags,
            );
        }
        if !diags.is_empty() {
            return Err(LoadError { diagnostics: diags });
        }
        Ok(Session {
            search,
            plugins,
            registry,
            services,
            config,
        })
    }

    /// Compiles a tree against this session's node types; plugin nodes are created now,
    /// so they can look services up and check their models.
    ///
    /// The tree's `plugins:` must be among those the session loaded (open the session with
    /// the tree, or name them in the config); otherwise its plugin nodes would read as
    /// unknown types, so that is reported instead.
    pub fn compile(&self, source: TreeSource) -> Result<Loaded, LoadError> {
        let loaded: Vec<PathBuf> = self
            .plugins
            .iter()
            .map(|p| p.path.canonicalize().unwrap_or(p.path.clone()))
            .collect();
        let mut missing = Vec::new();
        for (r, file) in source.plugins() {
            let base = discovery::dir_of(&file);
            let found = self
                .search
                .resolve(&r.name, &base)
                .ok()
                .map(|p| p.canonicalize().unwrap_or(p));
            let by_name = self.plugins.iter().any(|p| p.name == r.name);
            if !by_name && !found.is_some_and(|f| loaded.contains(&f)) {
                missing.push(diag(&file, r.pos, format!("plugin `{}` is not loaded in this session: open the session with this tree (or list the plugin in the config)", r.name)));
            }
        }
        if !missing.is_empty() {
            return Err(LoadError {
                diagnostics: missing,
            });
        }
        api::with_session(&self.services, || source.compile(&self.registry))
    }

    /// Runs `tree` on the calling thread, publishing the engine clock to services.
    pub fn run(&self, tree: &mut Tree, opts: &RunOptions) -> Result<RunReport, String> {
        let mut opts = opts.clone();
        opts.clock = Some(self.services.clock());
        api::with_session(&self.services, || tines_engine::run::run(tree, &opts))
    }

    /// Ticks once at `now` within this session (for tests and embedding).
    pub fn tick(&self, tree: &mut Tree, now: std::time::Duration) -> tines_engine::Status {
        self.services
            .clock()
            .store(now.as_nanos() as u64, std::sync::atomic::Ordering::Release);
        api::with_session(&self.services, || tree.tick(now))
    }

    /// Tells every Robot service to stop now (callable from any thread, e.g. a signal
    /// handler's or a watchdog's); returns `(service, error)` for those that refused.
    pub fn stop_robots(&self) -> Vec<(String, String)> {
        self.services.stop_robots()
    }

    /// Halts a tree within this session.
    pub fn halt(&self, tree: &mut Tree) -> usize {
        api::with_session(&self.services, || tree.halt())
    }
}

/// Every plugin library on the search path that loads, and the files that failed.
/// A plugin name found again later on the path (another build of it) is shadowed by
/// the first, as a name lookup would resolve it.
pub fn scan(search: &SearchPath) -> (Vec<Plugin>, Vec<String>) {
    let mut ok: Vec<Plugin> = Vec::new();
    let mut bad = Vec::new();
    // Each file is opened in a child process first, where one whose initialisers or
    // entry point crash or hang cannot take the listing down with it.
    let probe = isolate::program().is_ok();
    for f in search.candidates() {
        let checked = if probe { isolate::probe(&f) } else { Ok(()) };
        match checked.and_then(|()| loader::load(&f)) {
            Ok(p) if ok.iter().any(|o| o.name == p.name) => {}
            Ok(p) => ok.push(p),
            // Libraries that are not plugins at all are simply not listed; anything else
            // (random bytes, a truncated copy, a library dlopen refuses, a bad
            // descriptor) is reported.
            Err(e) if e.contains("does not export `tines_plugin_entry`") => {}
            Err(e) => bad.push(e),
        }
    }
    (ok, bad)
}
