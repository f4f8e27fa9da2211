//! The sweep manifest (`eval.json`): what makes two evals the same sweep, so that
//! `--resume` never continues a different one and `eval merge` never mixes two.
//!
//! A sweep is identified by flat `key → value` pairs, independent of where the files lie
//! (shards of one sweep run on different machines): the tines version; every tree by
//! method name with its content hash and the hash of every file it names (included
//! subtrees, models), recursively; every plate by name with its hash; the seed count; every
//! `--set` and flag; the config's hash and those of the files it names (the food catalog);
//! the tick rate and limit; and the job count. A file is "named" when a value in it is a
//! relative or absolute path to an existing file (`include: [common/acquire.yaml]`,
//! `model: ../models/x.onnx`, `foods: foods.yaml`), so a new reference is covered without
//! a list to keep up to date. The shard is stored beside the sweep: resuming checks it,
//! merging does not (the shards of one sweep differ only there).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::eval::EvalOptions;

pub const MANIFEST: &str = "eval.json";

/// What `eval.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The sweep's identity, key by key.
    pub sweep: BTreeMap<String, String>,
    /// `i/n`, or none for a whole sweep.
    pub shard: Option<String>,
    /// Where the files were when it started (for people; not compared).
    #[serde(default)]
    pub paths: BTreeMap<String, String>,
    /// For a merged folder: the shard folders it came from.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<String>,
}

fn hash(p: &Path) -> Result<String, String> {
    tines_host::discovery::sha256_hex(p).map_err(|e| format!("{}: {e}", p.display()))
}

/// Tokens of a YAML file that may be paths: split on YAML punctuation and spaces, quotes
/// removed, comments dropped.
fn path_tokens(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = match line.find(" #") {
            Some(k) => &line[..k],
            None if line.trim_start().starts_with('#') => "",
            None => line,
        };
        for t in line.split(|c: char| c.is_whitespace() || "[]{},".contains(c)) {
            let t = t.trim_matches(|c| c == '"' || c == '\'');
            if t.contains('.') && !t.contains("://") && t.len() > 2 {
                out.push(t.to_string());
            }
        }
    }
    out
}

/// Files a YAML file names (relative to its folder, or absolute), recursively through
/// named YAML files; each once, as (name as written from the top file, path).
pub(crate) fn named_files(top: &Path) -> Vec<(String, PathBuf)> {
    let mut out: Vec<(String, PathBuf)> = Vec::new();
    let mut seen: BTreeSet<PathBuf> = BTreeSet::new();
    let mut stack: Vec<(String, PathBuf)> = vec![(String::new(), top.to_path_buf())];
    if let Ok(c) = top.canonicalize() {
        seen.insert(c);
    }
    while let Some((prefix, file)) = stack.pop() {
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        let dir = file.parent().unwrap_or(Path::new(".")).to_path_buf();
        for t in path_tokens(&text) {
            let p = dir.join(&t);
            if !p.is_file() {
                continue;
            }
            let Ok(c) = p.canonicalize() else { continue };
            if !seen.insert(c.clone()) {
                continue;
            }
            let name = if prefix.is_empty() {
                t.clone()
            } else {
                format!("{prefix} > {t}")
            };
            if matches!(c.extension().and_then(|e| e.to_str()), Some("yaml" | "yml")) {
                stack.push((name.clone(), c.clone()));
            }
            out.push((name, c));
        }
    }
    out.sort();
    out
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The manifest of the sweep `o` describes.
pub fn of(o: &EvalOptions, jobs: usize) -> Result<Manifest, String> {
    let mut s = BTreeMap::new();
    let mut paths = BTreeMap::new();
    s.insert(
        "tines version".into(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    for t in &o.trees {
        let m = stem(t);
        s.insert(format!("tree {m}"), hash(t)?);
        paths.insert(format!("tree {m}"), t.display().to_string());
        for (name, p) in named_files(t) {
            s.insert(format!("tree {m} > {name}"), hash(&p)?);
        }
    }
    for p in &o.plates {
        s.insert(format!("plate {}", stem(p)), hash(p)?);
        paths.insert(format!("plate {}", stem(p)), p.display().to_string());
    }
    s.insert("seeds".into(), o.seeds.to_string());
    s.insert("jobs".into(), jobs.to_string());
    for (k, v) in &o.overrides {
        s.insert(format!("--set {k}"), v.clone());
    }
    match &o.config {
        Some(c) => {
            s.insert("config".into(), hash(c)?);
            paths.insert("config".into(), c.display().to_string());
            for (name, p) in named_files(c) {
                s.insert(format!("config > {name}"), hash(&p)?);
            }
        }
        None => {
            s.insert("config".into(), "none".into());
        }
    }
    s.insert("rate_hz".into(), o.rate_hz.to_string());
    s.insert(
        "max_ticks".into(),
        o.max_ticks
            .map(|n| n.to_string())
            .unwrap_or_else(|| "none".into()),
    );
    Ok(Manifest {
        sweep: s,
        shard: o.shard.map(|(i, n)| format!("{i}/{n}")),
        paths,
        merged_from: Vec::new(),
    })
}

/// Reads `dir`'s manifest: None when there is none; an error when it does not parse.
pub fn read(dir: &Path) -> Result<Option<Manifest>, String> {
    let p = dir.join(MANIFEST);
    match std::fs::read_to_string(&p) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| format!("{}: not a sweep manifest: {e}", p.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: {e}", p.display())),
    }
}

/// Writes `dir`'s manifest (through a temporary file and a rename).
pub fn write(dir: &Path, m: &Manifest) -> Result<(), String> {
    let p = dir.join(MANIFEST);
    let tmp = dir.join(format!(".{MANIFEST}.tmp"));
    let text = serde_json::to_string_pretty(m).map_err(|e| e.to_string())?;
    std::fs::write(&tmp, text + "\n").map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &p).map_err(|e| format!("{}: {e}", p.display()))
}

fn short(v: &str) -> &str {
    // A sha256 is shown by its first 12 digits.
    if v.len() == 64 && v.bytes().all(|b| b.is_ascii_hexdigit()) {
        &v[..12]
    } else {
        v
    }
}

/// Every key where `a` (`a_name`) and `b` (`b_name`) differ, one line each.
pub fn differences(
    a_name: &str,
    a: &BTreeMap<String, String>,
    b_name: &str,
    b: &BTreeMap<String, String>,
) -> Vec<String> {
    let keys: BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    keys.into_iter()
        .filter_map(|k| match (a.get(k), b.get(k)) {
            (Some(x), Some(y)) if x == y => None,
            (Some(x), Some(y)) => Some(format!(
                "{k}: {} in {a_name}, {} in {b_name}",
                short(x),
                short(y)
            )),
            (Some(x), None) => Some(format!("{k}: {} in {a_name}, absent in {b_name}", short(x))),
            (None, Some(y)) => Some(format!("{k}: absent in {a_name}, {} in {b_name}", short(y))),
            (None, None) => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_find_paths_not_comments() {
        let t = "include: [common/acquire.yaml, \"b.yaml\"] # not: c.yaml\n# d.yaml\nmodel: '../m.onnx'\nvalue: 0.5\n";
        let v = path_tokens(t);
        assert!(v.contains(&"common/acquire.yaml".to_string()), "{v:?}");
        assert!(v.contains(&"b.yaml".to_string()) && v.contains(&"../m.onnx".to_string()));
        assert!(!v
            .iter()
            .any(|x| x.contains("c.yaml") || x.contains("d.yaml")));
    }

    #[test]
    fn differences_name_every_key() {
        let a: BTreeMap<String, String> = [("seeds", "3"), ("--set x", "1")]
            .map(|(k, v)| (k.into(), v.into()))
            .into();
        let b: BTreeMap<String, String> = [("seeds", "4"), ("tree t", "h")]
            .map(|(k, v)| (k.into(), v.into()))
            .into();
        let d = differences("old", &a, "new", &b);
        assert_eq!(
            d,
            vec![
                "--set x: 1 in old, absent in new",
                "seeds: 3 in old, 4 in new",
                "tree t: absent in old, h in new"
            ]
        );
    }
}
