//! The records of a run record, one JSON object per line, tagged by `k`. See
//! `docs/run-record.md` for the format, field by field.

use serde::{Deserialize, Serialize};
use serde_json::{json, Value as Json};
use tines_engine::{Outline, TensorData, Value};

/// The `format` of the header line.
pub const FORMAT: &str = "tines-run-record";
/// Bumped when a reader of the previous version would misread a file.
pub const VERSION: u32 = 1;

/// Tensors of at most this many elements are kept whole; larger ones by shape and
/// summary unless full capture is asked for.
pub const SMALL_TENSOR: usize = 64;

/// One line of a run record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "k", rename_all = "snake_case")]
pub enum Record {
    /// First line.
    Header {
        format: String,
        version: u32,
        /// Seconds since 1970 when the run started (wall clock).
        started_unix_s: f64,
        /// The tree file, as given.
        tree_file: String,
        main: String,
        /// Ticks per second of the run loop, and whether its clock is simulated.
        rate_hz: f64,
        simulated_time: bool,
        /// Whether tensors are recorded whole (`--run-record-tensors full`).
        full_tensors: bool,
    },
    /// The tree as written, SubTrees expanded: node `id` is its index here.
    Tree { nodes: Vec<NodeDef> },
    /// The blackboard's entries: `slot` is the index writes name.
    Blackboard { slots: Vec<SlotDef> },
    /// Node `node` returned `status`: on entering RUNNING, and on every SUCCESS,
    /// FAILURE or SKIPPED. `runs` RUNNING ticks since the node's previous line are
    /// folded into this one, and `busy_us` is the wall time of all of them.
    Status {
        tick: u64,
        t: f64,
        node: u32,
        status: String,
        busy_us: f64,
        #[serde(default, skip_serializing_if = "is_zero")]
        runs: u64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reason: Option<String>,
        /// Wall time of the return, µs since the record started (what the traces
        /// derived from the record lay their spans out by).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wall_us: Option<f64>,
    },
    /// A RUNNING node was halted (its parent moved on, or the run stopped).
    Halt {
        tick: u64,
        t: f64,
        node: u32,
        #[serde(default, skip_serializing_if = "is_zero")]
        runs: u64,
        busy_us: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wall_us: Option<f64>,
    },
    /// Entry `slot` was written (`value` null: it was emptied). `node` wrote it, when
    /// the write happened inside a node's tick.
    Write {
        tick: u64,
        t: f64,
        slot: u32,
        key: String,
        #[serde(rename = "type")]
        ty: String,
        value: Json,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        node: Option<u32>,
    },
    /// A plugin event, a `Log` node's line, or a host message (info level and above).
    Event {
        tick: u64,
        t: f64,
        level: String,
        /// The plugin's module path for plugin events; `tines::log` for `Log` nodes.
        target: String,
        message: String,
        #[serde(default, skip_serializing_if = "serde_json::Map::is_empty")]
        fields: serde_json::Map<String, Json>,
        /// Sent by a plugin (through its log or its typed event call).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        plugin: bool,
        /// The leaf that was ticking when it was sent, if one was.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        node: Option<u32>,
        /// The plugin's own spans open around it, outermost first.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        spans: Vec<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wall_us: Option<f64>,
    },
    /// The end of tick `tick` (written only for ticks that recorded something).
    Tick { tick: u64, t: f64, status: String },
    /// Last line of a run that ended normally.
    End {
        tick: u64,
        t: f64,
        outcome: String,
        wall_s: f64,
        /// Record chunks a live view could not take (its channel was full).
        view_lost: u64,
    },
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// A node of the tree definition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodeDef {
    pub id: u32,
    pub parent: Option<u32>,
    /// Node type, `SubTree`, or (for the root) the main tree's name.
    #[serde(rename = "type")]
    pub ty: String,
    /// The `name:` written in the tree (for a SubTree: the tree it runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub path: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ports: Vec<(String, String)>,
}

/// A blackboard entry of the definition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlotDef {
    pub slot: u32,
    pub key: String,
    #[serde(rename = "type")]
    pub ty: String,
}

/// The tree definition from the outline, in pre-order, root first.
pub fn tree_nodes(outline: &Outline) -> Vec<NodeDef> {
    fn walk(o: &Outline, parent: Option<u32>, out: &mut Vec<NodeDef>) {
        let id = out.len() as u32;
        out.push(NodeDef {
            id,
            parent,
            ty: o.label.clone(),
            name: o.name.clone(),
            path: o.path.clone(),
            ports: o.ports.clone(),
        });
        for c in &o.children {
            walk(c, Some(id), out);
        }
    }
    let mut out = Vec::new();
    walk(outline, None, &mut out);
    out
}

fn num(x: f64) -> Json {
    // JSON has no NaN or infinity; they are written as strings so nothing is lost.
    if x.is_finite() {
        json!(x)
    } else {
        json!(x.to_string())
    }
}

/// A blackboard value as JSON: numbers, strings and lists as themselves, a pose as
/// `{"xyz": [..], "q": [x, y, z, w]}`, a tensor as `{"shape", "dtype", "min", "max",
/// "mean"}` plus `"data"` when small or when `full`.
pub fn value_json(v: &Value, full: bool) -> Json {
    match v {
        Value::Bool(b) => json!(b),
        Value::Int(i) => json!(i),
        Value::Float(x) => num(*x),
        Value::String(s) => json!(&**s),
        Value::Pose(p) => {
            let t = p.translation.vector;
            let q = p.rotation.quaternion();
            json!({"xyz": [num(t.x), num(t.y), num(t.z)], "q": [num(q.i), num(q.j), num(q.k), num(q.w)]})
        }
        Value::List(l) => Json::Array(l.iter().map(|x| value_json(x, full)).collect()),
        Value::Tensor(t) => {
            let (dtype, vals): (&str, Vec<f64>) = match &t.data {
                TensorData::F32(v) => ("f32", v.iter().map(|&x| x as f64).collect()),
                TensorData::U8(v) => ("u8", v.iter().map(|&x| x as f64).collect()),
            };
            let finite = vals.iter().copied().filter(|x| x.is_finite());
            let (mut lo, mut hi, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0);
            for x in finite {
                lo = lo.min(x);
                hi = hi.max(x);
                sum += x;
                n += 1;
            }
            let mut o = serde_json::Map::new();
            o.insert("shape".into(), json!(t.shape));
            o.insert("dtype".into(), json!(dtype));
            if n > 0 {
                o.insert("min".into(), num(lo));
                o.insert("max".into(), num(hi));
                o.insert("mean".into(), num(sum / n as f64));
            }
            if full || vals.len() <= SMALL_TENSOR {
                o.insert(
                    "data".into(),
                    Json::Array(vals.iter().map(|&x| num(x)).collect()),
                );
            }
            Json::Object(o)
        }
    }
}

/// A recorded value as a person reads it: `[1, 2]`, `angled`, `0.25`.
pub fn value_text(v: &Json) -> String {
    match v {
        Json::String(s) => s.clone(),
        Json::Array(a) => format!(
            "[{}]",
            a.iter().map(value_text).collect::<Vec<_>>().join(", ")
        ),
        Json::Object(o) if o.contains_key("shape") => {
            format!(
                "tensor{}",
                o.get("shape").map(|s| s.to_string()).unwrap_or_default()
            )
        }
        other => other.to_string(),
    }
}

/// The numbers of a recorded tensor (or list of numbers), when it was kept whole.
pub fn value_numbers(v: &Json) -> Vec<f64> {
    let arr = match v {
        Json::Object(o) => o.get("data").and_then(Json::as_array),
        Json::Array(a) => Some(a),
        _ => None,
    };
    arr.map(|a| a.iter().filter_map(Json::as_f64).collect())
        .unwrap_or_default()
}
