//! YAML read into a position-carrying value tree.
//!
//! serde-saphyr parses (and bounds alias expansion and nesting through its budget);
//! this module keeps each value's line and column, which serde's data model would drop,
//! so every later check can point at the exact spot in the file.

use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_saphyr::Spanned;

use crate::diag::Pos;

/// A YAML value with the position it was written at.
#[derive(Clone, Debug)]
pub struct Yaml {
    pub pos: Pos,
    pub kind: YamlKind,
}

#[derive(Clone, Debug)]
pub enum YamlKind {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Seq(Vec<Yaml>),
    /// Keys in file order, each with its own position.
    Map(Vec<(Key, Yaml)>),
}

#[derive(Clone, Debug)]
pub struct Key {
    pub pos: Pos,
    pub name: String,
}

impl Yaml {
    pub fn describe(&self) -> &'static str {
        match self.kind {
            YamlKind::Null => "nothing",
            YamlKind::Bool(_) => "a bool",
            YamlKind::Int(_) => "an int",
            YamlKind::Float(_) => "a float",
            YamlKind::Str(_) => "a string",
            YamlKind::Seq(_) => "a list",
            YamlKind::Map(_) => "a mapping",
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match &self.kind {
            YamlKind::Str(s) => Some(s),
            _ => None,
        }
    }
}

/// Parses `text` of file number `file`; on failure returns the position and message.
///
/// The serde path recurses a dozen frames per YAML nesting level, so the parse runs on
/// its own thread with a stack sized for [`MAX_DEPTH`] levels: the nesting bound, not
/// the caller's stack, decides what is refused.
pub fn parse(text: &str, file: u32) -> Result<Yaml, (Pos, String)> {
    std::thread::scope(|scope| {
        std::thread::Builder::new()
            .name("tines-yaml".into())
            .stack_size(PARSE_STACK_BYTES)
            .spawn_scoped(scope, || parse_here(text, file))
            .map_err(|e| {
                (
                    Pos {
                        file,
                        line: 1,
                        col: 1,
                    },
                    format!("cannot start the YAML parser thread: {e}"),
                )
            })?
            .join()
            .unwrap_or_else(|_| {
                Err((
                    Pos {
                        file,
                        line: 1,
                        col: 1,
                    },
                    "the YAML parser failed unexpectedly".into(),
                ))
            })
    })
}

const PARSE_STACK_BYTES: usize = 256 << 20;

fn parse_here(text: &str, file: u32) -> Result<Yaml, (Pos, String)> {
    let mut options = serde_saphyr::Options::default();
    let mut budget = serde_saphyr::Budget::default();
    budget.max_depth = MAX_DEPTH;
    options.budget = Some(budget);
    // YAML 1.2 booleans only: a node id `y` or a food called `no` stays a string.
    options.strict_booleans = true;
    options.duplicate_keys = serde_saphyr::DuplicateKeyPolicy::Error;
    match serde_saphyr::from_str_with_options::<Spanned<Raw>>(text, options) {
        Ok(v) => {
            let mut first_problem = None;
            let y = convert(v, file, text, &mut first_problem);
            match first_problem {
                Some(p) => Err(p),
                None => Ok(y),
            }
        }
        Err(e) => {
            let (line, col) = e
                .location()
                .map(|l| (l.line() as u32, l.column() as u32))
                .unwrap_or((1, 1));
            Err((Pos { file, line, col }, short_message(&e.to_string())))
        }
    }
}

/// Nesting deeper than this is refused; no sensible tree comes close.
pub const MAX_DEPTH: usize = 128;

/// serde-saphyr renders a source snippet; a diagnostic wants its one-line cause.
fn short_message(full: &str) -> String {
    let first = full.lines().next().unwrap_or(full).trim();
    let first = first.strip_prefix("error: ").unwrap_or(first);
    // Drop its own "line N column M: " since the diagnostic prints the position.
    let msg = match first.split_once(": ") {
        Some((head, rest)) if head.starts_with("line ") && head.contains(" column ") => rest,
        _ => first,
    };
    if msg.starts_with("multiple YAML documents detected") {
        return "malformed YAML: a file holds one YAML document, but a second one starts here (`---`): put everything in one mapping".into();
    }
    if let Some(rest) = msg.strip_prefix("duplicate mapping key") {
        let key = rest
            .trim_start_matches(':')
            .split(", set DuplicateKeyPolicy")
            .next()
            .unwrap_or("")
            .trim();
        return if key.is_empty() {
            "malformed YAML: duplicate key: a key appears twice in this mapping; keys must be unique".into()
        } else {
            format!("malformed YAML: duplicate key `{key}`: it appears twice in this mapping; keys must be unique (rename or merge one)")
        };
    }
    if msg.contains("budget breached: Depth") {
        return format!("malformed YAML: nesting exceeds the limit of {MAX_DEPTH} levels");
    }
    if msg.contains("budget breached") {
        return format!("malformed YAML: {msg} (the document expands past the parser's size budget, as an alias bomb does)");
    }
    format!("malformed YAML: {msg}")
}

fn pos_of<T>(s: &Spanned<T>, file: u32) -> Pos {
    Pos {
        file,
        line: s.referenced.line() as u32,
        col: s.referenced.column() as u32,
    }
}

/// The YAML core schema's tags, which serde-saphyr understands; any other tag would be
/// silently dropped, so it is refused.
const KNOWN_TAGS: [&str; 8] = [
    "!!str", "!!int", "!!float", "!!bool", "!!null", "!!seq", "!!map", "!!binary",
];

/// What the source says right at a value: a tag written before it, and whether the
/// value is written as a plain integer (so a float came from one too big for 64 bits).
fn source_checks<T>(v: &Spanned<T>, text: &str) -> (Option<String>, bool) {
    let span = v.referenced.span();
    let Some(at) = span.byte_offset().map(|o| o as usize) else {
        return (None, false);
    };
    let len = span.byte_len().unwrap_or(0) as usize;
    let before = text.get(..at).unwrap_or("");
    let line = before.rsplit('\n').next().unwrap_or("");
    let tag = line
        .trim_end()
        .rsplit([' ', '\t', '[', '{', ','])
        .next()
        .filter(|t| t.starts_with('!') && !KNOWN_TAGS.contains(t))
        .map(str::to_string);
    let raw = text.get(at..at + len).unwrap_or("").trim();
    let digits = raw.strip_prefix(['-', '+']).unwrap_or(raw);
    let big_int = !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit());
    (tag, big_int)
}

fn convert(v: Spanned<Raw>, file: u32, text: &str, problem: &mut Option<(Pos, String)>) -> Yaml {
    let pos = pos_of(&v, file);
    if problem.is_none() {
        let (tag, big_int) = source_checks(&v, text);
        if let Some(t) = tag {
            *problem = Some((pos, format!("unknown YAML tag `{t}`: tines files take plain values (write the number or string without a tag; only the standard !!str, !!int, !!float, !!bool, !!null are allowed)")));
        } else if big_int && matches!(v.value, Raw::Float(_)) {
            *problem = Some((
                pos,
                "this integer does not fit in 64 bits (the largest is 9223372036854775807)".into(),
            ));
        }
    }
    let kind = match v.value {
        Raw::Null => YamlKind::Null,
        Raw::Bool(b) => YamlKind::Bool(b),
        Raw::Int(i) => YamlKind::Int(i),
        Raw::Float(f) => YamlKind::Float(f),
        Raw::Str(s) => YamlKind::Str(s),
        Raw::Seq(items) => YamlKind::Seq(
            items
                .into_iter()
                .map(|i| convert(i, file, text, problem))
                .collect(),
        ),
        Raw::Map(entries) => YamlKind::Map(
            entries
                .into_iter()
                .map(|(k, v)| {
                    let kpos = pos_of(&k, file);
                    (
                        Key {
                            pos: kpos,
                            name: k.value.into_key(),
                        },
                        convert(v, file, text, problem),
                    )
                })
                .collect(),
        ),
    };
    Yaml { pos, kind }
}

/// What serde-saphyr hands us before positions are attached.
enum Raw {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Seq(Vec<Spanned<Raw>>),
    Map(Vec<(Spanned<Raw>, Spanned<Raw>)>),
}

impl Raw {
    fn into_key(self) -> String {
        match self {
            Raw::Str(s) => s,
            Raw::Int(i) => i.to_string(),
            Raw::Float(f) => f.to_string(),
            Raw::Bool(b) => b.to_string(),
            Raw::Null => "~".into(),
            Raw::Seq(_) | Raw::Map(_) => "<complex key>".into(),
        }
    }
}

impl<'de> Deserialize<'de> for Raw {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(RawVisitor)
    }
}

struct RawVisitor;

impl<'de> Visitor<'de> for RawVisitor {
    type Value = Raw;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any YAML value")
    }
    fn visit_unit<E>(self) -> Result<Raw, E> {
        Ok(Raw::Null)
    }
    fn visit_none<E>(self) -> Result<Raw, E> {
        Ok(Raw::Null)
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Raw, D::Error> {
        Raw::deserialize(d)
    }
    fn visit_bool<E>(self, v: bool) -> Result<Raw, E> {
        Ok(Raw::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Raw, E> {
        Ok(Raw::Int(v))
    }
    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Raw, E> {
        i64::try_from(v)
            .map(Raw::Int)
            .map_err(|_| E::custom(format!("integer {v} does not fit in 64 bits")))
    }
    fn visit_f64<E>(self, v: f64) -> Result<Raw, E> {
        Ok(Raw::Float(v))
    }
    fn visit_str<E>(self, v: &str) -> Result<Raw, E> {
        Ok(Raw::Str(v.to_owned()))
    }
    fn visit_string<E>(self, v: String) -> Result<Raw, E> {
        Ok(Raw::Str(v))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Raw, A::Error> {
        let mut v = Vec::new();
        while let Some(x) = a.next_element()? {
            v.push(x);
        }
        Ok(Raw::Seq(v))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Raw, A::Error> {
        let mut v = Vec::new();
        while let Some(k) = a.next_key()? {
            v.push((k, a.next_value()?));
        }
        Ok(Raw::Map(v))
    }
}
