//! The config file: where plugins are, which to load, and which implementation serves
//! each service name.
//!
//! ```yaml
//! plugin_path: [../target/release]       # relative to this file
//! plugins: [sim, {name: skills, sha256: "…"}, {name: vendor, isolate: process, timeout_ms: 500}]
//! services:
//!   robot: { type: SimRobot, config: { speed_limit: 0.3 } }
//!   wrist_camera: { type: SimCamera, config: { camera: wrist } }
//! ```
//!
//! Moving from simulation to hardware is a different config file (`config/real.yaml`),
//! not different trees.

use std::path::{Path, PathBuf};

use tines_engine::diag::{nearest, Pos, Sources};
use tines_engine::format::yaml::{self, Yaml, YamlKind};
use tines_engine::format::{plugin_list, PluginRef};
use tines_engine::LoadError;

/// Config files larger than this are refused while reading.
pub const MAX_CONFIG_BYTES: usize = tines_engine::format::MAX_FILE_BYTES;

/// A parsed config file.
#[derive(Debug, Default)]
pub struct Config {
    pub path: Option<PathBuf>,
    pub plugin_path: Vec<PathBuf>,
    pub plugins: Vec<PluginRef>,
    /// The plugins to run in a child process (`isolate: process`), by the position of
    /// their entry in `plugins`.
    pub isolated: Vec<(Pos, crate::isolate::Isolation)>,
    pub services: Vec<ServiceConfig>,
    /// Command-line flags the config declares, each naming the setting it overrides,
    /// e.g. `plate: services.world.config.plate` makes `--plate FILE` work.
    pub flags: Vec<(String, String)>,
    /// Other top-level sections, for plugins and tools that read their own settings.
    pub sections: Vec<(String, serde_json::Value)>,
    /// The `engine:` section: settings of the run loop.
    pub engine: EngineSettings,
}

/// `engine: { tick_deadline_s: 5 }`.
#[derive(Debug, Default, Clone)]
pub struct EngineSettings {
    /// Longest one tick may take (wall time) before the run is stopped; where it was set.
    pub tick_deadline_s: Option<(f64, Pos)>,
}

/// The top-level keys a config file has (any other becomes a section for tools).
pub const TOP_KEYS: [&str; 5] = ["plugins", "plugin_path", "services", "flags", "engine"];

/// Bounds of `engine.tick_deadline_s` and `--tick-deadline`, seconds.
pub const TICK_DEADLINE_RANGE: (f64, f64) = (0.001, 86_400.0);

fn engine_settings(v: &Yaml, src: &mut Sources) -> EngineSettings {
    let mut e = EngineSettings::default();
    let YamlKind::Map(entries) = &v.kind else {
        src.error(
            v.pos,
            format!(
                "`engine` is a mapping (tick_deadline_s), not {}",
                v.describe()
            ),
        );
        return e;
    };
    for (k, val) in entries {
        match k.name.as_str() {
            "tick_deadline_s" => {
                let x = match val.kind {
                    YamlKind::Int(i) => Some(i as f64),
                    YamlKind::Float(f) => Some(f),
                    _ => None,
                };
                let (lo, hi) = TICK_DEADLINE_RANGE;
                match x {
                    Some(x) if (lo..=hi).contains(&x) => e.tick_deadline_s = Some((x, val.pos)),
                    Some(x) => src.error(
                        val.pos,
                        format!("`tick_deadline_s` is between {lo} and {hi} seconds, got {x}"),
                    ),
                    None => src.error(
                        val.pos,
                        format!(
                            "`tick_deadline_s` is a number of seconds, not {}",
                            val.describe()
                        ),
                    ),
                }
            }
            other => {
                let hint = nearest(other, ["tick_deadline_s"])
                    .map(|n| format!("; did you mean `{n}`?"))
                    .unwrap_or_default();
                src.error(
                    k.pos,
                    format!("unknown key `{other}` in `engine` (expected tick_deadline_s){hint}"),
                )
            }
        }
    }
    e
}

#[derive(Debug, Clone)]
pub struct ServiceConfig {
    pub name: String,
    pub type_name: String,
    pub config: serde_json::Value,
    pub pos: Pos,
    /// Where each key under `config:` was written, by dotted path (`sim.physics_hz`),
    /// so an error a service reports about a key points at it.
    pub key_pos: Vec<(String, Pos)>,
    /// Keys set from the command line, by dotted path, with the flag that set them
    /// (`--seed`, or `--set services.world.config.seed`).
    pub overridden: Vec<(String, String)>,
}

impl ServiceConfig {
    /// Where the user wrote key `key` (a dotted path under `config:`): the flag that
    /// overrode it, or its position in the config file; `None` when neither is known.
    pub fn origin_of(&self, key: &str) -> Option<Result<String, Pos>> {
        if let Some((_, flag)) = self.overridden.iter().rev().find(|(k, _)| k == key) {
            return Some(Ok(flag.clone()));
        }
        self.key_pos
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, p)| Err(*p))
    }
}

impl Config {
    /// Reads `path`; every problem is reported with file, line and column.
    pub fn load(path: &Path) -> Result<(Config, Sources), LoadError> {
        let mut src = Sources::default();
        let file = src.add_file(path);
        let text = match tines_engine::format::read_source(path, MAX_CONFIG_BYTES) {
            Ok(b) => match String::from_utf8(b) {
                Ok(t) => t,
                Err(_) => {
                    src.error(
                        Pos {
                            file,
                            line: 1,
                            col: 1,
                        },
                        "config file is not valid UTF-8",
                    );
                    return Err(src.into_error());
                }
            },
            Err(e) => {
                src.error(
                    Pos {
                        file,
                        line: 1,
                        col: 1,
                    },
                    format!("cannot read config file: {e}"),
                );
                return Err(src.into_error());
            }
        };
        let doc = match yaml::parse(&text, file) {
            Ok(d) => d,
            Err((pos, msg)) => {
                src.error(pos, msg);
                return Err(src.into_error());
            }
        };
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let mut cfg = Config {
            path: Some(path.to_path_buf()),
            ..Config::default()
        };
        match doc.kind {
            YamlKind::Map(entries) => {
                for (k, v) in entries {
                    match k.name.as_str() {
                        "plugin_path" => match &v.kind {
                            YamlKind::Seq(items) => {
                                for i in items {
                                    match i.as_str() {
                                        Some(s) => cfg.plugin_path.push(base.join(s)),
                                        None => src.error(
                                            i.pos,
                                            "plugin_path entries are directory names (strings)",
                                        ),
                                    }
                                }
                            }
                            YamlKind::Str(s) => cfg.plugin_path.push(base.join(s)),
                            _ => src.error(v.pos, "plugin_path is a list of directories"),
                        },
                        "plugins" => {
                            let (plain, isolated) = isolation(&v, &mut src);
                            cfg.plugins = plugin_list(&plain, &mut src);
                            cfg.isolated = isolated;
                        }
                        "services" => cfg.services = services(&v, &mut src),
                        "flags" => match &v.kind {
                            YamlKind::Map(fl) => {
                                for (fk, fv) in fl {
                                    match fv.as_str() {
                                        Some(target) => cfg.flags.push((fk.name.clone(), target.to_string())),
                                        None => src.error(fv.pos, format!("flag `{}` names a setting like services.NAME.config.KEY", fk.name)),
                                    }
                                }
                            }
                            _ => src.error(
                                v.pos,
                                "`flags` maps flag names to the settings they override",
                            ),
                        },
                        "engine" => cfg.engine = engine_settings(&v, &mut src),
                        other => match nearest(other, TOP_KEYS) {
                            // A near miss of a known key is a typo, not a new section.
                            Some(n) => src.error(
                                k.pos,
                                format!("unknown top-level key `{other}`; did you mean `{n}`? (known: {})", TOP_KEYS.join(", ")),
                            ),
                            None => cfg.sections.push((other.to_string(), to_json(&v))),
                        },
                    }
                }
            }
            YamlKind::Null => {}
            _ => src.error(
                doc.pos,
                format!(
                    "a config file is a mapping (plugin_path, plugins, services, ...), not {}",
                    doc.describe()
                ),
            ),
        }
        if src.has_errors() {
            Err(src.into_error())
        } else {
            Ok((cfg, src))
        }
    }

    pub fn base_dir(&self) -> PathBuf {
        self.path
            .as_ref()
            .map(|p| crate::discovery::dir_of(p))
            .unwrap_or_else(|| crate::discovery::absolute(Path::new(".")))
    }

    /// A top-level section other than plugin_path, plugins and services.
    pub fn section(&self, name: &str) -> Option<&serde_json::Value> {
        self.sections
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
    }
}

/// Takes `isolate` and `timeout_ms` out of the plugin entries (the tree format's plugin
/// list knows neither), checking them; returns the rest and the isolated entries.
fn isolation(v: &Yaml, src: &mut Sources) -> (Yaml, Vec<(Pos, crate::isolate::Isolation)>) {
    let mut plain = v.clone();
    let mut out = Vec::new();
    let items: Vec<&mut Yaml> = match &mut plain.kind {
        YamlKind::Seq(items) => items.iter_mut().collect(),
        YamlKind::Map(_) => vec![&mut plain],
        _ => vec![],
    };
    for item in items {
        let pos = item.pos;
        let YamlKind::Map(entries) = &mut item.kind else {
            continue;
        };
        let mut iso: Option<crate::isolate::Isolation> = None;
        let mut timeout: Option<(Pos, std::time::Duration)> = None;
        entries.retain(|(k, val)| match k.name.as_str() {
            "isolate" => {
                match val.as_str() {
                    Some("process") => iso = Some(Default::default()),
                    Some("none") => {}
                    _ => src.error(
                        val.pos,
                        "`isolate` is `process` (run the plugin's nodes in a child process) or `none`",
                    ),
                }
                false
            }
            "timeout_ms" => {
                match val.kind {
                    YamlKind::Int(ms) if (1..=3_600_000).contains(&ms) => {
                        timeout = Some((val.pos, std::time::Duration::from_millis(ms as u64)))
                    }
                    _ => src.error(
                        val.pos,
                        "`timeout_ms` is a whole number of milliseconds from 1 to 3600000",
                    ),
                }
                false
            }
            _ => true,
        });
        match (iso, timeout) {
            (Some(mut i), t) => {
                if let Some((_, d)) = t {
                    i.timeout = d;
                }
                out.push((pos, i));
            }
            (None, Some((tpos, _))) => src.error(
                tpos,
                "`timeout_ms` applies to an isolated plugin: add `isolate: process`",
            ),
            (None, None) => {}
        }
    }
    (plain, out)
}

fn services(v: &Yaml, src: &mut Sources) -> Vec<ServiceConfig> {
    let YamlKind::Map(entries) = &v.kind else {
        src.error(
            v.pos,
            format!(
                "`services` maps service names to {{type, config}}, not {}",
                v.describe()
            ),
        );
        return vec![];
    };
    let mut out = Vec::new();
    for (k, body) in entries {
        let YamlKind::Map(fields) = &body.kind else {
            src.error(
                body.pos,
                format!(
                    "service `{}` is a mapping with `type` (and optionally `config`), not {}",
                    k.name,
                    body.describe()
                ),
            );
            continue;
        };
        if matches!(k.name.as_str(), "~" | "" | "<complex key>") {
            src.error(
                k.pos,
                "a service needs a name: write `NAME: {type: TYPE, config: {...}}`",
            );
            continue;
        }
        let mut type_name = None;
        let mut config = serde_json::Value::Null;
        let mut key_pos = Vec::new();
        for (fk, fv) in fields {
            match (fk.name.as_str(), &fv.kind) {
                ("type", YamlKind::Str(s)) => type_name = Some(s.clone()),
                ("config", _) => {
                    config = to_json(fv);
                    collect_key_pos(fv, "", &mut key_pos);
                }
                ("type", _) => src.error(
                    fv.pos,
                    format!(
                        "service `{}`: `type` names a service type (a string), not {}",
                        k.name,
                        fv.describe()
                    ),
                ),
                (other, _) => {
                    let hint = nearest(other, ["type", "config"])
                        .map(|n| format!("; did you mean `{n}`?"))
                        .unwrap_or_default();
                    src.error(
                        fk.pos,
                        format!(
                            "service `{}`: unknown key `{other}` (expected type, config){hint}",
                            k.name
                        ),
                    )
                }
            }
        }
        match type_name {
            Some(t) => out.push(ServiceConfig {
                name: k.name.clone(),
                type_name: t,
                config,
                pos: k.pos,
                key_pos,
                overridden: Vec::new(),
            }),
            None => src.error(
                k.pos,
                format!(
                    "service `{}` needs `type: NAME` (a service type a plugin provides)",
                    k.name
                ),
            ),
        }
    }
    out
}

fn collect_key_pos(v: &Yaml, prefix: &str, out: &mut Vec<(String, Pos)>) {
    if let YamlKind::Map(entries) = &v.kind {
        for (k, child) in entries {
            let path = if prefix.is_empty() {
                k.name.clone()
            } else {
                format!("{prefix}.{}", k.name)
            };
            out.push((path.clone(), k.pos));
            collect_key_pos(child, &path, out);
        }
    }
}

/// YAML as JSON, the form services receive their configuration in.
pub fn to_json(v: &Yaml) -> serde_json::Value {
    use serde_json::Value as J;
    match &v.kind {
        YamlKind::Null => J::Null,
        YamlKind::Bool(b) => J::Bool(*b),
        YamlKind::Int(i) => J::from(*i),
        YamlKind::Float(f) => serde_json::Number::from_f64(*f)
            .map(J::Number)
            .unwrap_or(J::Null),
        YamlKind::Str(s) => J::String(s.clone()),
        YamlKind::Seq(items) => J::Array(items.iter().map(to_json).collect()),
        YamlKind::Map(entries) => J::Object(
            entries
                .iter()
                .map(|(k, v)| (k.name.clone(), to_json(v)))
                .collect(),
        ),
    }
}

impl Config {
    /// Applies `--NAME VALUE` (a flag the config declares) or `--set PATH=VALUE`
    /// overrides. `PATH` is `services.NAME.config.KEY[.KEY...]`. A value is read as a
    /// YAML scalar; a value naming an existing file or directory (relative to the working
    /// directory) is made absolute, since the service resolves relative paths against the
    /// config file instead.
    pub fn apply_override(&mut self, key: &str, value: &str) -> Result<(), String> {
        let (path, flag) = match self.flags.iter().find(|(n, _)| n == key) {
            Some((_, target)) => (target.clone(), format!("--{key}")),
            None if key.starts_with("services.") => (key.to_string(), format!("--set {key}")),
            None => {
                let known: Vec<&str> = self.flags.iter().map(|(n, _)| n.as_str()).collect();
                return Err(format!(
                    "unknown flag --{key} (this config declares: {})",
                    if known.is_empty() {
                        "none".into()
                    } else {
                        known.join(", ")
                    }
                ));
            }
        };
        let parts: Vec<&str> = path.split('.').collect();
        let [_, name, "config", keys @ ..] = parts.as_slice() else {
            return Err(format!(
                "`{path}` is not a setting: expected services.NAME.config.KEY"
            ));
        };
        if keys.is_empty() {
            return Err(format!("`{path}` names no key under config"));
        }
        let svc = self
            .services
            .iter_mut()
            .find(|s| s.name == *name)
            .ok_or_else(|| format!("`{path}`: no service `{name}` in the config"))?;
        let mut v = scalar(value);
        if let serde_json::Value::String(s) = &v {
            let p = Path::new(s);
            if !p.is_absolute() && p.exists() {
                if let Ok(abs) = p.canonicalize() {
                    v = serde_json::Value::String(abs.display().to_string());
                }
            }
        }
        if svc.config.is_null() {
            svc.config = serde_json::Value::Object(Default::default());
        }
        let mut node = &mut svc.config;
        for k in &keys[..keys.len() - 1] {
            let obj = node.as_object_mut().ok_or_else(|| {
                format!("`{path}`: `{k}` is inside a value that is not a mapping")
            })?;
            node = obj
                .entry(k.to_string())
                .or_insert_with(|| serde_json::Value::Object(Default::default()));
        }
        let obj = node.as_object_mut().ok_or_else(|| {
            format!(
                "`{path}`: the value above `{}` is not a mapping",
                keys[keys.len() - 1]
            )
        })?;
        obj.insert(keys[keys.len() - 1].to_string(), v);
        svc.overridden.push((keys.join("."), flag));
        Ok(())
    }
}

fn scalar(text: &str) -> serde_json::Value {
    match yaml::parse(text, 0) {
        Ok(y) if !matches!(y.kind, YamlKind::Map(_) | YamlKind::Null) => to_json(&y),
        _ => serde_json::Value::String(text.to_string()),
    }
}
