//! Starting (or, for checks, only declaring) the configured services, and putting each
//! failure where the user made the mistake.
//!
//! A service reports a bad setting in its own words. When the message names a config
//! key in backquotes (`` `sim.physics_hz` ``), or is a JSON decoding error with a column
//! in the configuration text the host handed over, the problem is pinned to that key:
//! its `file:line:col`, or the flag that set it (`--seed`). A service that fails only
//! because one it needs did not start is counted under that one, not reported again.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use tines_engine::diag::{Diagnostic, Pos, Sources};

use crate::config::{Config, ServiceConfig};
use crate::loader::{Plugin, PluginServiceType};
use crate::services::ServiceTable;

/// Creates (`start`) or declares every service of `config`; problems go to `diags`.
pub(crate) fn services(
    config: &Config,
    cfg_src: Option<&Sources>,
    plugins: &[Arc<Plugin>],
    table: &Arc<ServiceTable>,
    start: bool,
    diags: &mut Vec<Diagnostic>,
) {
    let file_of = |pos: Pos| -> PathBuf {
        cfg_src
            .map(|src| src.path(pos.file).to_path_buf())
            .unwrap_or_default()
    };
    // (service that failed, index of its diagnostic, names of those that needed it)
    let mut failed: Vec<(String, usize, Vec<String>)> = Vec::new();
    for s in &config.services {
        let found: Vec<(&Arc<Plugin>, &PluginServiceType)> = plugins
            .iter()
            .flat_map(|p| {
                p.services
                    .iter()
                    .filter(|t| t.name == s.type_name)
                    .map(move |t| (p, t))
            })
            .collect();
        let (p, t) = match found.as_slice() {
            [(p, t)] => (*p, *t),
            [] => {
                let known: Vec<String> = plugins
                    .iter()
                    .flat_map(|p| p.services.iter().map(|t| t.name.clone()))
                    .collect();
                let hint =
                    tines_engine::diag::nearest(&s.type_name, known.iter().map(String::as_str))
                        .map(|n| format!("; did you mean `{n}`?"))
                        .unwrap_or_default();
                diags.push(at(
                    &file_of(s.pos),
                    s.pos,
                    format!(
                        "service `{}`: unknown service type `{}` (loaded plugins provide: {}){hint}",
                        s.name,
                        s.type_name,
                        if known.is_empty() { "none".into() } else { known.join(", ") }
                    ),
                ));
                continue;
            }
            many => {
                diags.push(at(
                    &file_of(s.pos),
                    s.pos,
                    format!(
                        "service `{}`: service type `{}` is provided by several plugins: {}",
                        s.name,
                        s.type_name,
                        many.iter()
                            .map(|(p, _)| p.path.display().to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
                continue;
            }
        };
        let plugin_file = p.path.display().to_string();
        let lib = match &p.backend {
            crate::loader::Backend::InProcess(lib) => lib.clone(),
            crate::loader::Backend::Isolated(iso) => {
                // Made in the plugin's process; the table gets a proxy for it.
                let index = p.services.iter().position(|x| std::ptr::eq(x, t));
                let (json, spans) = json_with_spans(&s.config);
                let made = iso.create_service(
                    index.unwrap_or(0) as u32,
                    &s.name,
                    &t.interface,
                    json,
                    &config.base_dir(),
                    start,
                );
                let added = made.and_then(|sref| match sref {
                    Some(sref) => table.insert(
                        &s.name,
                        t,
                        &plugin_file,
                        sref,
                        crate::isolate::destroy_proxy,
                        iso.clone(),
                    ),
                    None => {
                        table.elsewhere(&s.name, &t.interface, &p.name);
                        Ok(())
                    }
                });
                if let Err(e) = added {
                    failed.push((s.name.clone(), diags.len(), Vec::new()));
                    for line in e.lines().filter(|l| !l.trim().is_empty()) {
                        diags.push(pin(s, line, &spans, &file_of));
                    }
                }
                continue;
            }
        };
        if !start {
            if let Err(e) = table.declare(&s.name, t, lib.clone(), &plugin_file) {
                diags.push(at(
                    &file_of(s.pos),
                    s.pos,
                    format!("service `{}`: {e}", s.name),
                ));
            }
            continue;
        }
        let (json, spans) = json_with_spans(&s.config);
        crate::api::take_missed_lookups();
        let r = table.create(
            &s.name,
            t,
            lib,
            &plugin_file,
            json.clone(),
            &config.base_dir(),
        );
        let missed = crate::api::take_missed_lookups();
        let Err(e) = r else { continue };
        if let Some(f) = failed.iter_mut().find(|(n, _, _)| missed.contains(n)) {
            f.2.push(s.name.clone());
            continue;
        }
        failed.push((s.name.clone(), diags.len(), Vec::new()));
        // A service may list several problems, one per line: each goes to its own key.
        for line in e.lines().filter(|l| !l.trim().is_empty()) {
            diags.push(pin(s, line, &spans, &file_of));
        }
    }
    for (name, i, needed_by) in failed {
        if !needed_by.is_empty() {
            diags[i].message.push_str(&format!(
                " (so {} could not start either: {} need{} `{name}`)",
                if needed_by.len() == 1 {
                    "one more service"
                } else {
                    "these services"
                },
                needed_by.join(", "),
                if needed_by.len() == 1 { "s" } else { "" },
            ));
        }
    }
}

fn at(file: &Path, pos: Pos, message: String) -> Diagnostic {
    Diagnostic {
        file: file.to_path_buf(),
        line: pos.line.max(1),
        col: pos.col.max(1),
        message,
    }
}

/// The diagnostic for service `s` failing with `e`, placed at the key it names.
fn pin(
    s: &ServiceConfig,
    e: &str,
    spans: &[(String, usize, usize)],
    file_of: &dyn Fn(Pos) -> PathBuf,
) -> Diagnostic {
    let (key, message) = match json_error_column(e) {
        Some((col, cut)) => {
            // serde_json counts columns from 1 on its single line.
            let off = col.saturating_sub(1);
            let key = spans
                .iter()
                .filter(|(_, lo, hi)| (*lo..=*hi).contains(&off))
                .min_by_key(|(_, lo, hi)| hi - lo)
                .map(|(k, _, _)| k.clone());
            let msg = match &key {
                Some(k) => format!("`{k}`: {}", cut.trim_end()),
                None => cut.trim_end().to_string(),
            };
            (key, msg)
        }
        None => (named_key(e, s), e.to_string()),
    };
    let origin = key.as_deref().and_then(|k| s.origin_of(k));
    let message = format!("service `{}`: {message}", s.name);
    match origin {
        Some(Ok(flag)) => Diagnostic {
            file: PathBuf::from(flag),
            line: 0,
            col: 0,
            message,
        },
        Some(Err(pos)) => at(&file_of(pos), pos, message),
        None => at(&file_of(s.pos), s.pos, message),
    }
}

/// The longest backquoted word of `e` that is a key of the service's config.
fn named_key(e: &str, s: &ServiceConfig) -> Option<String> {
    e.split('`')
        .skip(1)
        .step_by(2)
        .filter(|w| {
            s.key_pos.iter().any(|(k, _)| k == w) || s.overridden.iter().any(|(k, _)| k == w)
        })
        .max_by_key(|w| w.len())
        .map(str::to_string)
}

/// serde_json's "… at line 1 column N": the column, and the message without that tail.
fn json_error_column(e: &str) -> Option<(usize, String)> {
    let i = e.rfind(" at line 1 column ")?;
    let col = e[i + " at line 1 column ".len()..].trim().parse().ok()?;
    Some((col, e[..i].to_string()))
}

/// `v` as compact JSON, with the byte range of every value under a key (dotted path).
pub(crate) fn json_with_spans(v: &serde_json::Value) -> (String, Vec<(String, usize, usize)>) {
    fn walk(
        v: &serde_json::Value,
        path: &str,
        out: &mut String,
        spans: &mut Vec<(String, usize, usize)>,
    ) {
        use serde_json::Value as J;
        match v {
            J::Object(m) => {
                out.push('{');
                for (i, (k, child)) in m.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    out.push_str(&serde_json::Value::String(k.clone()).to_string());
                    out.push(':');
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    let lo = out.len();
                    walk(child, &p, out, spans);
                    spans.push((p, lo, out.len()));
                }
                out.push('}');
            }
            J::Array(items) => {
                out.push('[');
                for (i, child) in items.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    walk(child, path, out, spans);
                }
                out.push(']');
            }
            scalar => out.push_str(&scalar.to_string()),
        }
    }
    let mut out = String::new();
    let mut spans = Vec::new();
    walk(v, "", &mut out, &mut spans);
    (out, spans)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_cover_each_keyed_value() {
        let v: serde_json::Value = serde_json::from_str(r#"{"a":1,"sim":{"hz":-2}}"#).unwrap();
        let (text, spans) = json_with_spans(&v);
        assert_eq!(text, r#"{"a":1,"sim":{"hz":-2}}"#);
        let hz = spans.iter().find(|(k, _, _)| k == "sim.hz").unwrap();
        assert_eq!(&text[hz.1..hz.2], "-2");
        assert_eq!(
            json_error_column("bad: x at line 1 column 19"),
            Some((19, "bad: x".into()))
        );
    }
}
