//! Status out: the run's current node path and status on a `std_msgs/String` topic as one
//! JSON object a message, so `ros2 topic echo /tines/status` and rqt show what the robot
//! is doing.

use std::sync::Arc;

use ros2_client::dds::Publisher;

use crate::config::{Check, StatusConfig};
use crate::link::Link;
use crate::msgs::StringMsg;
use crate::Ros2Error;

pub struct StatusPublisher {
    topic: String,
    publisher: Publisher<StringMsg>,
    _link: Arc<Link>,
}

/// Escapes a string for JSON.
fn json_str(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

impl StatusPublisher {
    pub fn start(cfg: &StatusConfig) -> Result<StatusPublisher, Ros2Error> {
        cfg.check()?;
        let link = Link::open(&cfg.link)?;
        let publisher =
            link.publisher::<StringMsg>(&cfg.topic, ("std_msgs", "String"), &cfg.qos)?;
        Ok(StatusPublisher {
            topic: cfg.topic.clone(),
            publisher,
            _link: link,
        })
    }

    /// Publishes `{"t": t, "path": path, "status": status}`.
    pub fn publish(&self, t: f64, path: &str, status: &str) -> Result<(), Ros2Error> {
        let data = format!(
            "{{\"t\":{t:.6},\"path\":{},\"status\":{}}}",
            json_str(path),
            json_str(status)
        );
        self.publisher
            .publish(StringMsg { data })
            .map_err(|e| Ros2Error::Publish {
                topic: self.topic.clone(),
                reason: format!("{e:?}"),
            })
    }
}

/// Status changes of a run, read from the JSON-lines trace `tines run --trace-json FILE`
/// writes (one line per closed node span, with the node's `path` and `status`).
pub struct TraceFollower {
    reader: std::io::BufReader<std::fs::File>,
    partial: String,
    last: std::collections::HashMap<String, String>,
}

/// One node status change.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeStatus {
    pub path: String,
    pub status: String,
}

impl TraceFollower {
    pub fn open(path: &std::path::Path) -> Result<TraceFollower, Ros2Error> {
        let f = std::fs::File::open(path).map_err(|e| Ros2Error::Config {
            key: "trace".into(),
            reason: format!("cannot open {}: {e}", path.display()),
        })?;
        Ok(TraceFollower {
            reader: std::io::BufReader::new(f),
            partial: String::new(),
            last: Default::default(),
        })
    }

    /// The status changes written since the last call (a node ticked to the status it
    /// already had is not a change). Returns at the end of what is written so far.
    pub fn poll(&mut self) -> Vec<NodeStatus> {
        use std::io::BufRead;
        let mut out = Vec::new();
        loop {
            match self.reader.read_line(&mut self.partial) {
                Ok(0) | Err(_) => break,
                Ok(_) if !self.partial.ends_with('\n') => break,
                Ok(_) => {
                    let line = std::mem::take(&mut self.partial);
                    if let Some(s) = node_status(&line) {
                        if self.last.get(&s.path) != Some(&s.status) {
                            self.last.insert(s.path.clone(), s.status.clone());
                            out.push(s);
                        }
                    }
                }
            }
        }
        out
    }
}

fn node_status(line: &str) -> Option<NodeStatus> {
    let v: serde_json::Value = serde_json::from_str(line).ok()?;
    if v["target"] != "tines::node" {
        return None;
    }
    let span = &v["span"];
    Some(NodeStatus {
        path: span["path"].as_str()?.to_string(),
        status: span["status"].as_str()?.to_lowercase(),
    })
}
