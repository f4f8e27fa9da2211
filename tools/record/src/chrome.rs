//! A run record as Chrome trace-event JSON (Perfetto and chrome://tracing open it): one
//! complete event per node activation, from entering RUNNING (or its one tick) to its
//! result, on the run's clock; an instant event per plugin or `Log` event.

use serde_json::{json, Value as Json};

use crate::format::Record;
use crate::read::RunRecord;

/// The trace's JSON; the number of events is `traceEvents`' length.
pub fn to_chrome(rec: &RunRecord) -> Json {
    let nodes = rec.nodes();
    let label = |id: u32| -> String {
        nodes
            .get(id as usize)
            .map(|n| match &n.name {
                Some(name) => format!("{} \"{name}\"", n.ty),
                None => n.ty.clone(),
            })
            .unwrap_or_else(|| format!("node {id}"))
    };
    let path = |id: u32| {
        nodes
            .get(id as usize)
            .map(|n| n.path.clone())
            .unwrap_or_default()
    };
    let mut open: std::collections::HashMap<u32, f64> = Default::default();
    let mut events = Vec::new();
    for r in &rec.records {
        match r {
            Record::Status {
                tick,
                t,
                node,
                status,
                busy_us,
                runs,
                reason,
            } => {
                let ts = t * 1e6;
                if status == "RUNNING" {
                    open.insert(*node, ts);
                    continue;
                }
                let start = open.remove(node).unwrap_or(ts);
                events.push(json!({
                    "name": label(*node), "cat": "node", "ph": "X", "ts": start,
                    "dur": (ts - start).max(*busy_us), "pid": 1, "tid": 1,
                    "args": {"path": path(*node), "status": status, "tick": tick,
                             "running_ticks": runs, "busy_us": busy_us, "reason": reason},
                }));
            }
            Record::Halt { tick, t, node, .. } => {
                let ts = t * 1e6;
                let start = open.remove(node).unwrap_or(ts);
                events.push(json!({
                    "name": label(*node), "cat": "node", "ph": "X", "ts": start,
                    "dur": ts - start, "pid": 1, "tid": 1,
                    "args": {"path": path(*node), "status": "HALTED", "tick": tick},
                }));
            }
            Record::Event {
                tick,
                t,
                level,
                target,
                message,
                fields,
            } => events.push(json!({
                "name": message, "cat": target, "ph": "i", "s": "t", "ts": t * 1e6,
                "pid": 1, "tid": 1, "args": {"level": level, "tick": tick, "fields": fields},
            })),
            _ => {}
        }
    }
    json!({"traceEvents": events, "displayTimeUnit": "ms"})
}
