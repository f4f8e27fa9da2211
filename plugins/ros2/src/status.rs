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
