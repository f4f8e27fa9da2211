//! The paper's human operator over ROS 2 services: `std_srvs/Trigger` to take the bite
//! off the fork, `tines_msgs/srv/RemoveItemAt` (a point, robot frame) to remove an item
//! from the plate by hand. A cell's operator console answers them (and the sim bridge
//! does in the tests); the answer's `success: false` and `message` come back as the
//! node's failure.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ros2_client::dds::Client;
use serde::Deserialize;

use crate::config::{bad, Check, LinkConfig};
use crate::link::Link;
use crate::msgs::{RemoveItemAtRequest, TriggerRequest, TriggerResponse, Vector3};
use crate::Ros2Error;

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperatorConfig {
    #[serde(default)]
    pub link: LinkConfig,
    /// Default `/operator/remove_from_fork`.
    #[serde(default = "default_fork")]
    pub remove_from_fork_service: String,
    /// Default `/operator/remove_item_at`.
    #[serde(default = "default_item")]
    pub remove_item_service: String,
    /// How long a person may take, s (default 60).
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
}

fn default_fork() -> String {
    "/operator/remove_from_fork".into()
}
fn default_item() -> String {
    "/operator/remove_item_at".into()
}
fn default_timeout() -> f64 {
    60.0
}

impl Check for OperatorConfig {
    fn check(&self) -> Result<(), Ros2Error> {
        self.link.check()?;
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0 && self.timeout_s <= 3600.0) {
            return Err(bad(
                "timeout_s",
                format!("expected 0 to 3600 s, got {}", self.timeout_s),
            ));
        }
        Ok(())
    }
}

pub struct OperatorClient {
    cfg: OperatorConfig,
    fork: Mutex<Client<TriggerRequest, TriggerResponse>>,
    item: Mutex<Client<RemoveItemAtRequest, TriggerResponse>>,
    _link: Arc<Link>,
}

impl OperatorClient {
    pub fn start(cfg: OperatorConfig) -> Result<OperatorClient, Ros2Error> {
        cfg.check()?;
        let link = Link::open(&cfg.link)?;
        let fork = link.client(&cfg.remove_from_fork_service, ("std_srvs", "Trigger"))?;
        let item = link.client(&cfg.remove_item_service, ("tines_msgs", "RemoveItemAt"))?;
        Ok(OperatorClient {
            cfg,
            fork: Mutex::new(fork),
            item: Mutex::new(item),
            _link: link,
        })
    }

    pub fn remove_from_fork(&self) -> Result<(), Ros2Error> {
        let c = self.fork.lock().unwrap_or_else(|p| p.into_inner());
        call(
            &c,
            &self.cfg.remove_from_fork_service,
            self.cfg.timeout_s,
            TriggerRequest::default,
        )
    }

    pub fn remove_item_at(&self, point: [f64; 3]) -> Result<(), Ros2Error> {
        let c = self.item.lock().unwrap_or_else(|p| p.into_inner());
        call(
            &c,
            &self.cfg.remove_item_service,
            self.cfg.timeout_s,
            || RemoveItemAtRequest {
                point: Vector3::from_array(point),
            },
        )
    }
}

/// Calls a service whose response is Trigger's (success, message), re-sending until the
/// service is matched and answers, up to `timeout_s`.
pub(crate) fn call<Req: ros2_client::Message + Clone + 'static>(
    client: &Client<Req, TriggerResponse>,
    name: &str,
    timeout_s: f64,
    request: impl Fn() -> Req,
) -> Result<(), Ros2Error> {
    let err = |reason: String| Ros2Error::Service {
        service: name.into(),
        reason,
    };
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    let mut sent = Vec::new();
    let mut next_send = Instant::now();
    // Re-send while unanswered: a request sent before discovery matched the service is
    // lost. The service must tolerate a repeat (the answer to the first is the one used).
    let mut resend = Duration::from_millis(200);
    while Instant::now() < deadline {
        if Instant::now() >= next_send && sent.len() < 20 {
            match client.send_request(request()) {
                Ok(id) => sent.push(id),
                Err(e) => return Err(err(format!("cannot send the request: {e:?}"))),
            }
            next_send = Instant::now() + resend;
            resend = (resend * 2).min(Duration::from_secs(5));
        }
        match client.receive_response() {
            Ok(Some((id, resp))) if sent.contains(&id) => {
                return if resp.success {
                    Ok(())
                } else {
                    Err(err(format!("refused: {}", resp.message)))
                };
            }
            Ok(_) => std::thread::sleep(Duration::from_millis(1)),
            Err(e) => return Err(err(format!("bad response: {e:?}"))),
        }
    }
    Err(err(format!("no answer within {timeout_s} s")))
}
