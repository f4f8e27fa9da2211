//! The bridge's typed errors: each names the topic, service or setting involved.

use std::fmt;

/// What can go wrong talking to ROS 2.
#[derive(Debug, Clone, PartialEq)]
pub enum Ros2Error {
    /// The DDS participant or ROS node could not be created.
    Node { domain_id: u16, reason: String },
    /// A topic name is not a valid ROS 2 name.
    BadName { name: String, reason: String },
    /// A topic, publisher, subscription or service client could not be created.
    Create { what: String, reason: String },
    /// Publishing failed.
    Publish { topic: String, reason: String },
    /// A configured ROS 2 service did not answer, or refused.
    Service { service: String, reason: String },
    /// Nothing (recent enough) arrived on a topic.
    NoData { topic: String, waited_s: f64 },
    /// Nothing ever arrived on a topic.
    Silent { topic: String },
    /// A message arrived that the bridge cannot use (encoding, size, frame).
    BadMessage { topic: String, reason: String },
    /// A command the driver will not carry out (e.g. a guard without force data).
    Refused { reason: String },
    /// A setting is out of range.
    Config { key: String, reason: String },
}

impl fmt::Display for Ros2Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ros2Error::Node { domain_id, reason } => {
                write!(f, "ROS 2: cannot join domain {domain_id}: {reason}")
            }
            Ros2Error::BadName { name, reason } => {
                write!(f, "ROS 2: `{name}` is not a valid topic or service name: {reason}")
            }
            Ros2Error::Create { what, reason } => write!(f, "ROS 2: cannot create {what}: {reason}"),
            Ros2Error::Publish { topic, reason } => {
                write!(f, "ROS 2: cannot publish on {topic}: {reason}")
            }
            Ros2Error::Service { service, reason } => {
                write!(f, "ROS 2: service {service}: {reason}")
            }
            Ros2Error::NoData { topic, waited_s } => write!(
                f,
                "ROS 2: nothing usable on {topic} within {:.0} ms (is the publisher running, on the same domain id and QoS?)",
                waited_s * 1e3
            ),
            Ros2Error::Silent { topic } => write!(
                f,
                "ROS 2: nothing received on {topic} yet (is the publisher running, on the same domain id and QoS?)"
            ),
            Ros2Error::BadMessage { topic, reason } => {
                write!(f, "ROS 2: unusable message on {topic}: {reason}")
            }
            Ros2Error::Refused { reason } => write!(f, "{reason}"),
            Ros2Error::Config { key, reason } => write!(f, "ros2 config `{key}`: {reason}"),
        }
    }
}

impl std::error::Error for Ros2Error {}
