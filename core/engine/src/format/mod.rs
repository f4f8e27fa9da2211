//! Tree files: reading them, following `include:`, and splitting out the named trees.
//!
//! A tree file is a YAML mapping:
//!
//! ```yaml
//! main: clear_plate          # which tree `tines run` ticks (optional if there is one)
//! include: [common.yaml]     # more tree files, relative to this one
//! plugins: [skills]          # plugin libraries the trees need (names or paths)
//! trees:
//!   clear_plate: { Sequence: [ ... ] }
//! ```
//!
//! See `docs/format.md` for the node syntax.

pub mod yaml;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::diag::{nearest, Pos, Sources};
use yaml::{Yaml, YamlKind};

/// Tree files larger than this are refused before parsing.
pub const MAX_FILE_BYTES: usize = 16 << 20;

/// Reads a tree or config file of at most `limit` bytes. The limit holds while reading
/// (a file that grows, or `/dev/zero`, is cut off at once), and anything but a regular
/// file is refused before it is opened: opening a FIFO would block until a writer came.
pub fn read_source(path: &Path, limit: usize) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    let ft = meta.file_type();
    if !ft.is_file() {
        use std::os::unix::fs::FileTypeExt;
        let what = if ft.is_dir() {
            "a directory"
        } else if ft.is_fifo() {
            "a FIFO (named pipe)"
        } else if ft.is_char_device() || ft.is_block_device() {
            "a device"
        } else if ft.is_socket() {
            "a socket"
        } else {
            "not a regular file"
        };
        return Err(format!("it is {what}, not a regular file"));
    }
    if meta.len() > limit as u64 {
        return Err(format!(
            "it is {} bytes; the limit is {limit} bytes",
            meta.len()
        ));
    }
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(limit as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() > limit {
        return Err(format!(
            "it grew past the limit of {limit} bytes while being read"
        ));
    }
    Ok(bytes)
}

/// One parsed tree file.
#[derive(Debug)]
pub struct TreeFile {
    pub file: u32,
    pub path: PathBuf,
    pub main: Option<(String, Pos)>,
    pub plugins: Vec<PluginRef>,
    pub trees: Vec<TreeDef>,
}

/// A plugin a tree file asks for: a name (or path), optionally pinned by sha256.
#[derive(Debug, Clone)]
pub struct PluginRef {
    pub name: String,
    pub sha256: Option<String>,
    pub pos: Pos,
}

/// A named tree: its body is one node.
#[derive(Debug, Clone)]
pub struct TreeDef {
    pub name: String,
    pub pos: Pos,
    pub body: Yaml,
}

const TOP_KEYS: [&str; 4] = ["main", "include", "plugins", "trees"];

/// Reads `root` and everything it includes, depth first. Problems go to `sources`;
/// files that could not be read are skipped so the rest can still be checked.
pub fn load_files(root: &Path, sources: &mut Sources) -> Vec<TreeFile> {
    let mut out = Vec::new();
    let mut stack = Vec::new();
    let mut seen = HashMap::new();
    load_one(root, None, sources, &mut out, &mut stack, &mut seen);
    out
}

fn load_one(
    path: &Path,
    included_at: Option<Pos>,
    sources: &mut Sources,
    out: &mut Vec<TreeFile>,
    stack: &mut Vec<PathBuf>,
    seen: &mut HashMap<PathBuf, ()>,
) {
    let canon = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    if let Some(i) = stack.iter().position(|p| *p == canon) {
        let chain: Vec<String> = stack[i..]
            .iter()
            .chain([&canon])
            .map(|p| p.display().to_string())
            .collect();
        if let Some(at) = included_at {
            sources.error(at, format!("include cycle: {}", chain.join(" -> ")));
        }
        return;
    }
    if seen.contains_key(&canon) {
        return; // a diamond include: the file's trees are already in
    }
    seen.insert(canon.clone(), ());
    let bytes = match read_source(path, MAX_FILE_BYTES) {
        Ok(b) => b,
        Err(e) => {
            match included_at {
                Some(at) => sources.error(
                    at,
                    format!("cannot read included file {}: {e}", path.display()),
                ),
                None => {
                    let f = sources.add_file(path);
                    sources.error(
                        Pos {
                            file: f,
                            line: 1,
                            col: 1,
                        },
                        format!("cannot read tree file: {e}"),
                    );
                }
            }
            return;
        }
    };
    let file = sources.add_file(path);
    let Some(text) = check_text(&bytes, file, sources) else {
        return;
    };
    sources.set_text(file, text);
    let doc = match yaml::parse(text, file) {
        Ok(d) => d,
        Err((pos, msg)) => {
            sources.error(pos, msg);
            return;
        }
    };
    let Some(tf) = split_document(path, file, doc, sources, |inc_path, at, sources| {
        stack.push(canon.clone());
        load_one(&inc_path, Some(at), sources, out, stack, seen);
        stack.pop();
    }) else {
        return;
    };
    out.push(tf);
}

/// Refuses oversized and non-UTF-8 input, pointing at the first bad byte.
fn check_text<'a>(bytes: &'a [u8], file: u32, sources: &mut Sources) -> Option<&'a str> {
    if bytes.len() > MAX_FILE_BYTES {
        sources.error(
            Pos {
                file,
                line: 1,
                col: 1,
            },
            format!(
                "file is {} bytes; tree files are limited to {MAX_FILE_BYTES}",
                bytes.len()
            ),
        );
        return None;
    }
    match std::str::from_utf8(bytes) {
        Ok(t) => Some(t),
        Err(e) => {
            let good = &bytes[..e.valid_up_to()];
            let line = good.iter().filter(|b| **b == b'\n').count() as u32 + 1;
            let line_start = good.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
            let col = String::from_utf8_lossy(&good[line_start..]).chars().count() as u32 + 1;
            sources.error(
                Pos { file, line, col },
                format!("file is not valid UTF-8 (byte 0x{:02x} at offset {}); tree files must be UTF-8 text", bytes[e.valid_up_to()], e.valid_up_to()),
            );
            None
        }
    }
}

fn split_document(
    path: &Path,
    file: u32,
    doc: Yaml,
    sources: &mut Sources,
    mut include: impl FnMut(PathBuf, Pos, &mut Sources),
) -> Option<TreeFile> {
    let YamlKind::Map(entries) = doc.kind else {
        sources.error(doc.pos, format!("a tree file is a mapping with `trees:` (and optionally main, include, plugins), but this is {}", doc.describe()));
        return None;
    };
    let mut tf = TreeFile {
        file,
        path: path.to_path_buf(),
        main: None,
        plugins: Vec::new(),
        trees: Vec::new(),
    };
    let base = path.parent().unwrap_or(Path::new("."));
    for (key, value) in entries {
        match key.name.as_str() {
            "main" => match value.as_str() {
                Some(s) => tf.main = Some((s.to_owned(), value.pos)),
                None => sources.error(
                    value.pos,
                    format!(
                        "`main` names a tree, so it is a string, not {}",
                        value.describe()
                    ),
                ),
            },
            "include" => {
                for (name, pos) in string_list(&value, "include", sources) {
                    include(base.join(name), pos, sources);
                }
            }
            "plugins" => tf.plugins = plugin_list(&value, sources),
            "trees" => match value.kind {
                YamlKind::Map(trees) => {
                    for (k, body) in trees {
                        if matches!(k.name.as_str(), "~" | "<complex key>" | "") {
                            sources.error(
                                k.pos,
                                "a tree's name is a string (like `clear_plate`), not a list, a mapping or `~`",
                            );
                            continue;
                        }
                        tf.trees.push(TreeDef {
                            name: k.name,
                            pos: k.pos,
                            body,
                        });
                    }
                }
                _ => sources.error(
                    value.pos,
                    format!(
                        "`trees` maps tree names to their root node, but this is {}",
                        value.describe()
                    ),
                ),
            },
            other => {
                let hint = nearest(other, TOP_KEYS)
                    .map(|n| format!("; did you mean `{n}`?"))
                    .unwrap_or_default();
                sources.error(key.pos, format!("unknown top-level key `{other}` (expected one of main, include, plugins, trees){hint}"));
            }
        }
    }
    Some(tf)
}

/// `plugins: [skills, {name: sim, sha256: "..."}]`.
pub fn plugin_list(value: &Yaml, sources: &mut Sources) -> Vec<PluginRef> {
    let items: Vec<&Yaml> = match &value.kind {
        YamlKind::Seq(items) => items.iter().collect(),
        YamlKind::Null => vec![],
        _ => vec![value],
    };
    let mut out = Vec::new();
    for i in items {
        match &i.kind {
            YamlKind::Str(s) => out.push(PluginRef {
                name: s.clone(),
                sha256: None,
                pos: i.pos,
            }),
            YamlKind::Map(entries) => {
                let mut r = PluginRef {
                    name: String::new(),
                    sha256: None,
                    pos: i.pos,
                };
                for (k, v) in entries {
                    match (k.name.as_str(), v.as_str()) {
                        ("name", Some(s)) => r.name = s.to_owned(),
                        ("sha256", Some(s))
                            if s.len() == 64 && s.chars().all(|c| c.is_ascii_hexdigit()) =>
                        {
                            r.sha256 = Some(s.to_ascii_lowercase())
                        }
                        ("sha256", _) => sources.error(
                            v.pos,
                            "`sha256` is 64 hex digits, written as a quoted string",
                        ),
                        ("name", None) => sources.error(v.pos, "a plugin `name` is a string"),
                        (other, _) => sources.error(
                            k.pos,
                            format!(
                                "unknown key `{other}` in a plugin entry (expected name, sha256)"
                            ),
                        ),
                    }
                }
                if r.name.is_empty() {
                    sources.error(i.pos, "a plugin entry needs `name`");
                } else {
                    out.push(r);
                }
            }
            _ => sources.error(
                i.pos,
                format!(
                    "a plugin is a name, or {{name, sha256}}, not {}",
                    i.describe()
                ),
            ),
        }
    }
    out
}

fn string_list(value: &Yaml, what: &str, sources: &mut Sources) -> Vec<(String, Pos)> {
    let items: Vec<&Yaml> = match &value.kind {
        YamlKind::Seq(items) => items.iter().collect(),
        YamlKind::Str(_) => vec![value],
        YamlKind::Null => vec![],
        _ => {
            sources.error(
                value.pos,
                format!("`{what}` is a list of strings, not {}", value.describe()),
            );
            return vec![];
        }
    };
    items
        .into_iter()
        .filter_map(|i| match i.as_str() {
            Some(s) => Some((s.to_owned(), i.pos)),
            None => {
                sources.error(
                    i.pos,
                    format!("`{what}` entries are strings, not {}", i.describe()),
                );
                None
            }
        })
        .collect()
}
