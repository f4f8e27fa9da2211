//! One DDS participant and ROS node per (domain id, node name) in this process, shared by
//! every service that names them, and the receive threads that drain subscriptions.
//!
//! Why a thread per subscription: each stream has its own rate (1 kHz wrenches, 30 Hz
//! images), and a thread that blocks on its own reader stamps each message the moment it
//! is handed over, which is what staleness and latency are measured against.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock, Weak};
use std::thread::JoinHandle;
use std::time::Instant;

use futures::channel::oneshot;
use futures::future::{select, Either};
use futures::StreamExt;
use ros2_client::dds::{Context, ContextOptions, Node, Publisher, Subscription};
use ros2_client::qos::QosProfile;
use ros2_client::{Message, MessageInfo, MessageTypeName, Name, NodeName, NodeOptions};
use serde::de::DeserializeOwned;

use crate::config::{LinkConfig, QosConfig};
use crate::Ros2Error;

/// A joined DDS domain with one ROS node on it.
pub struct Link {
    domain_id: u16,
    node: Mutex<Node>,
    // Kept so the participant lives as long as the node.
    _context: Context,
}

type Links = Mutex<HashMap<(u16, String, String), Weak<Link>>>;

fn links() -> &'static Links {
    static LINKS: OnceLock<Links> = OnceLock::new();
    LINKS.get_or_init(Default::default)
}

/// Parses `/a/b` or `b` (relative to the node's namespace) into a ROS name.
pub fn ros_name(name: &str) -> Result<Name, Ros2Error> {
    let bad = |reason: String| Ros2Error::BadName {
        name: name.into(),
        reason,
    };
    if name.is_empty() {
        return Err(bad("empty".into()));
    }
    match name.rsplit_once('/') {
        Some((ns, base)) => Name::new(if ns.is_empty() { "/" } else { ns }, base),
        None => Name::new("", name),
    }
    .map_err(|e| bad(format!("{e:?}")))
}

impl Link {
    /// The process's link for this config, joined on first use.
    pub fn open(cfg: &LinkConfig) -> Result<Arc<Link>, Ros2Error> {
        let key = (cfg.domain_id, cfg.namespace.clone(), cfg.node.clone());
        let mut map = links().lock().unwrap_or_else(|p| p.into_inner());
        if let Some(link) = map.get(&key).and_then(Weak::upgrade) {
            return Ok(link);
        }
        let node_err = |reason: String| Ros2Error::Node {
            domain_id: cfg.domain_id,
            reason,
        };
        let context = Context::with_options(ContextOptions::new().domain_id(cfg.domain_id))
            .map_err(|e| node_err(format!("{e:?}")))?;
        let name = NodeName::new(&cfg.namespace, &cfg.node)
            .map_err(|e| node_err(format!("node name `{}`: {e:?}", cfg.node)))?;
        let node = context
            .new_node(
                name,
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .map_err(|e| node_err(format!("{e:?}")))?;
        let link = Arc::new(Link {
            domain_id: cfg.domain_id,
            node: Mutex::new(node),
            _context: context,
        });
        map.insert(key, Arc::downgrade(&link));
        Ok(link)
    }

    pub fn domain_id(&self) -> u16 {
        self.domain_id
    }

    fn node(&self) -> std::sync::MutexGuard<'_, Node> {
        self.node.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn topic(
        &self,
        topic: &str,
        ty: (&str, &str),
        qos: &QosConfig,
    ) -> Result<ros2_client::dds::rustdds::Topic, Ros2Error> {
        let name = ros_name(topic)?;
        self.node()
            .create_topic(&name, MessageTypeName::new(ty.0, ty.1), &qos.profile())
            .map_err(|e| Ros2Error::Create {
                what: format!("topic {topic} ({}/{})", ty.0, ty.1),
                reason: format!("{e:?}"),
            })
    }

    /// A subscription to `topic` of ROS type `pkg/Type`.
    pub fn subscribe<M: 'static>(
        &self,
        topic: &str,
        ty: (&str, &str),
        qos: &QosConfig,
    ) -> Result<Subscription<M>, Ros2Error> {
        let t = self.topic(topic, ty, qos)?;
        self.node()
            .create_subscription(&t, Some(qos.profile()))
            .map_err(|e| Ros2Error::Create {
                what: format!("subscription to {topic}"),
                reason: format!("{e:?}"),
            })
    }

    /// A publisher on `topic` of ROS type `pkg/Type`.
    pub fn publisher<M: Message>(
        &self,
        topic: &str,
        ty: (&str, &str),
        qos: &QosConfig,
    ) -> Result<Publisher<M>, Ros2Error> {
        let t = self.topic(topic, ty, qos)?;
        self.node()
            .create_publisher(&t, Some(qos.profile()))
            .map_err(|e| Ros2Error::Create {
                what: format!("publisher on {topic}"),
                reason: format!("{e:?}"),
            })
    }

    /// A client of the ROS 2 service `name` of type `pkg/Type`.
    pub fn client<Req: Message + Clone + 'static, Resp: Message + 'static>(
        &self,
        name: &str,
        ty: (&str, &str),
    ) -> Result<ros2_client::dds::Client<Req, Resp>, Ros2Error> {
        self.service_end("client", name, ty, Node::create_client)
    }

    /// A server of the ROS 2 service `name` of type `pkg/Type`.
    pub fn server<Req: Message + Clone + 'static, Resp: Message + 'static>(
        &self,
        name: &str,
        ty: (&str, &str),
    ) -> Result<ros2_client::dds::Server<Req, Resp>, Ros2Error> {
        self.service_end("server", name, ty, Node::create_server)
    }

    /// One end (`what`: client or server) of the service `name` of type `pkg/Type`, made
    /// by `create` with the enhanced mapping and the default QoS both ways.
    fn service_end<T, E: std::fmt::Debug>(
        &self,
        what: &str,
        name: &str,
        ty: (&str, &str),
        create: impl FnOnce(
            &mut Node,
            ros2_client::dds::ServiceMapping,
            &Name,
            &ros2_client::ServiceTypeName,
            QosProfile,
            QosProfile,
        ) -> Result<T, E>,
    ) -> Result<T, Ros2Error> {
        let n = ros_name(name)?;
        let qos = QosConfig::DEFAULT.profile();
        create(
            &mut self.node(),
            ros2_client::dds::ServiceMapping::Enhanced,
            &n,
            &ros2_client::ServiceTypeName::new(ty.0, ty.1),
            qos.clone(),
            qos,
        )
        .map_err(|e| Ros2Error::Create {
            what: format!("{what} of service {name}"),
            reason: format!("{e:?}"),
        })
    }
}

/// A receive thread; dropping it stops and joins the thread.
pub struct Reader {
    stop: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl Reader {
    /// Calls `on_message(message, info, arrival)` for every message on `sub`, on a thread
    /// of its own, until dropped.
    pub fn spawn<M, F>(
        name: &str,
        sub: Subscription<M>,
        mut on_message: F,
    ) -> Result<Reader, Ros2Error>
    where
        M: DeserializeOwned + Send + 'static,
        F: FnMut(M, MessageInfo, Instant) + Send + 'static,
    {
        let (tx, mut rx) = oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name(format!("ros2-{name}"))
            .spawn(move || {
                let mut stream = Box::pin(sub.async_stream());
                futures::executor::block_on(async {
                    loop {
                        match select(stream.next(), &mut rx).await {
                            Either::Left((Some(Ok((m, info))), _)) => {
                                on_message(m, info, Instant::now())
                            }
                            // A message that does not deserialise is dropped; the stream
                            // goes on (the consumer sees the gap in sequence numbers).
                            Either::Left((Some(Err(_)), _)) => {}
                            Either::Left((None, _)) | Either::Right(_) => break,
                        }
                    }
                })
            })
            .map_err(|e| Ros2Error::Create {
                what: format!("receive thread for {name}"),
                reason: e.to_string(),
            })?;
        Ok(Reader {
            stop: Some(tx),
            thread: Some(thread),
        })
    }
}

impl Drop for Reader {
    fn drop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
