//! Settings of the bridge, as `config/ros2.yaml` writes them: strict about unknown keys,
//! every default documented here and in the YAML, ranges checked by [`Check::check`]
//! with the key's name in the message.

use serde::Deserialize;

use crate::Ros2Error;

/// Which DDS domain and which ROS node name a service joins. Services with the same
/// `domain_id` and `node` share one DDS participant.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// ROS_DOMAIN_ID, 0..=232 (the range the RTPS port mapping allows).
    #[serde(default)]
    pub domain_id: u16,
    /// ROS node name of this process (default `tines`).
    #[serde(default = "default_node")]
    pub node: String,
    /// Node namespace (default `/`).
    #[serde(default = "default_namespace")]
    pub namespace: String,
}

fn default_node() -> String {
    "tines".into()
}
fn default_namespace() -> String {
    "/".into()
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig {
            domain_id: 0,
            node: default_node(),
            namespace: default_namespace(),
        }
    }
}

/// ROS 2 QoS of one topic: `reliable` or `best_effort`, `volatile` or `transient_local`,
/// keep-last `depth`. The defaults are ROS 2's sensor-data profile for sensor streams and
/// its default profile for commands (see each topic's default).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct QosConfig {
    pub reliability: Reliability,
    #[serde(default)]
    pub durability: Durability,
    pub depth: usize,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    Reliable,
    BestEffort,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Durability {
    #[default]
    Volatile,
    TransientLocal,
}

impl QosConfig {
    /// Reliable, transient local, keep last 50 (the status topic).
    pub const STATUS: QosConfig = QosConfig {
        reliability: Reliability::Reliable,
        durability: Durability::TransientLocal,
        depth: 50,
    };
    /// ROS 2's `qos_profile_sensor_data`: best effort, keep last 5.
    pub const SENSOR: QosConfig = QosConfig {
        reliability: Reliability::BestEffort,
        durability: Durability::Volatile,
        depth: 5,
    };
    /// ROS 2's default profile: reliable, keep last 10.
    pub const DEFAULT: QosConfig = QosConfig {
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
        depth: 10,
    };

    pub(crate) fn profile(&self) -> ros2_client::qos::QosProfile {
        use ros2_client::qos::{self, QosProfile, WhenFull};
        let p = QosProfile::subscription_default()
            .history(qos::History::KeepLast { depth: self.depth });
        let p = match self.reliability {
            Reliability::Reliable => p.reliability_reliable(WhenFull::DEFAULT),
            Reliability::BestEffort => p.reliability_best_effort(),
        };
        p.durability(match self.durability {
            Durability::Volatile => qos::Durability::Volatile,
            Durability::TransientLocal => qos::Durability::TransientLocal,
        })
    }
}

/// Range checks with the offending key named.
pub trait Check {
    fn check(&self) -> Result<(), Ros2Error>;
}

pub(crate) fn bad(key: &str, reason: impl Into<String>) -> Ros2Error {
    Ros2Error::Config {
        key: key.into(),
        reason: reason.into(),
    }
}

pub(crate) fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), Ros2Error> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(bad(key, format!("expected between {lo} and {hi}, got {v}")))
    }
}

impl Check for LinkConfig {
    fn check(&self) -> Result<(), Ros2Error> {
        if self.domain_id > 232 {
            return Err(bad(
                "domain_id",
                format!("expected 0 to 232, got {}", self.domain_id),
            ));
        }
        ros2_client::NodeName::new(&self.namespace, &self.node)
            .map(|_| ())
            .map_err(|e| bad("node", format!("`{}`: {e:?}", self.node)))
    }
}

impl Check for QosConfig {
    fn check(&self) -> Result<(), Ros2Error> {
        if self.depth == 0 || self.depth > 100_000 {
            return Err(bad(
                "qos.depth",
                format!("expected 1 to 100000, got {}", self.depth),
            ));
        }
        Ok(())
    }
}

/// How F/T readings are zeroed.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TareConfig {
    /// Average the next `samples` readings here and subtract the mean from later ones.
    Local {
        #[serde(default = "default_tare_samples")]
        samples: usize,
    },
    /// Call this `std_srvs/Trigger` service (e.g. the sensor driver's `~/reset`); the
    /// sensor then publishes zeroed readings itself.
    Service {
        name: String,
        #[serde(default = "default_service_timeout")]
        timeout_s: f64,
    },
}

fn default_tare_samples() -> usize {
    100
}
fn default_service_timeout() -> f64 {
    2.0
}

/// The F/T sensor from `geometry_msgs/WrenchStamped`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FtConfig {
    #[serde(default)]
    pub link: LinkConfig,
    /// WrenchStamped topic (default `/ft/wrench`).
    #[serde(default = "default_wrench_topic")]
    pub topic: String,
    /// Default: sensor data (best effort, keep last 5).
    #[serde(default = "sensor_qos")]
    pub qos: QosConfig,
    /// Silence after which the stream reads as stale, s (default 0.1, as the Net F/T's
    /// `stall_timeout`).
    #[serde(default = "default_stale")]
    pub stale_after_s: f64,
    /// Samples kept for `read` before the oldest are dropped (and counted), default 4096.
    #[serde(default = "default_queue")]
    pub queue: usize,
    /// Local tare (default, 100 samples) or a Trigger service.
    #[serde(default = "default_tare")]
    pub tare: TareConfig,
    /// Sample stamps: `header` (default) keeps the message's header stamp, mapped onto the
    /// engine clock through the wall clock; `arrival` stamps on receipt.
    #[serde(default)]
    pub stamps: StampSource,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum StampSource {
    #[default]
    Header,
    Arrival,
}

fn default_wrench_topic() -> String {
    "/ft/wrench".into()
}
fn sensor_qos() -> QosConfig {
    QosConfig::SENSOR
}
fn command_qos() -> QosConfig {
    QosConfig::DEFAULT
}
fn default_stale() -> f64 {
    0.1
}
fn default_queue() -> usize {
    4096
}
fn default_tare() -> TareConfig {
    TareConfig::Local {
        samples: default_tare_samples(),
    }
}

impl Check for FtConfig {
    fn check(&self) -> Result<(), Ros2Error> {
        self.link.check()?;
        self.qos.check()?;
        in_range("stale_after_s", self.stale_after_s, 0.001, 60.0)?;
        if self.queue == 0 || self.queue > 1_000_000 {
            return Err(bad(
                "queue",
                format!("expected 1 to 1000000, got {}", self.queue),
            ));
        }
        match &self.tare {
            TareConfig::Local { samples } if *samples == 0 || *samples > 100_000 => Err(bad(
                "tare.local.samples",
                format!("expected 1 to 100000, got {samples}"),
            )),
            TareConfig::Service { timeout_s, .. } => {
                in_range("tare.service.timeout_s", *timeout_s, 0.01, 60.0)
            }
            _ => Ok(()),
        }
    }
}

/// Camera-to-robot transform: translation (m) and rotation as a quaternion `[x, y, z, w]`,
/// camera axes as OpenCV's (x right, y down, z forward), as sensor_msgs' optical frames.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Extrinsics {
    pub translation: [f64; 3],
    pub rotation: [f64; 4],
}

impl Extrinsics {
    fn check(&self, key: &str) -> Result<(), Ros2Error> {
        let q = self.rotation;
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(n.is_finite() && (n - 1.0).abs() < 1e-3) {
            return Err(bad(
                &format!("{key}.rotation"),
                format!("expected a unit quaternion [x, y, z, w], got {q:?} (norm {n})"),
            ));
        }
        if self.translation.iter().any(|v| !v.is_finite()) {
            return Err(bad(&format!("{key}.translation"), "expected finite metres"));
        }
        Ok(())
    }

    pub fn isometry(&self) -> nalgebra::Isometry3<f64> {
        let [x, y, z, w] = self.rotation;
        let t = self.translation;
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(t[0], t[1], t[2]),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
        )
    }
}

/// An RGB-D camera from `sensor_msgs/Image` (colour, depth) and `sensor_msgs/CameraInfo`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    #[serde(default)]
    pub link: LinkConfig,
    /// rgb8 or bgr8 Image topic.
    pub color_topic: String,
    /// 16UC1 (mm) or 32FC1 (m) Image topic, registered to the colour image; omit for a
    /// colour-only camera.
    #[serde(default)]
    pub depth_topic: Option<String>,
    /// CameraInfo of the colour image (its K gives the intrinsics).
    pub info_topic: String,
    /// Default: sensor data (best effort, keep last 5).
    #[serde(default = "sensor_qos")]
    pub qos: QosConfig,
    /// Largest stamp difference for a colour and a depth image to pair, s (default 0.005).
    #[serde(default = "default_pair_tolerance")]
    pub pair_tolerance_s: f64,
    /// A capture waits this long for a pair, s (default 1.0).
    #[serde(default = "default_capture_timeout")]
    pub capture_timeout_s: f64,
    /// A pair older than this is not returned, s (default 0.5).
    #[serde(default = "default_frame_stale")]
    pub stale_after_s: f64,
    /// A camera fixed in the cell: its optical frame in the robot frame.
    #[serde(default)]
    pub camera_to_robot: Option<Extrinsics>,
    /// A camera on the arm (a wrist camera): its pose is the arm's measured tool pose at
    /// the image's stamp times this mount (hand-eye calibration). Give this or
    /// `camera_to_robot`.
    #[serde(default)]
    pub mount: Option<MountConfig>,
}

/// A camera carried by the arm.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MountConfig {
    /// The tool's measured PoseStamped (default `/arm/pose`).
    #[serde(default = "default_pose_topic")]
    pub pose_topic: String,
    #[serde(default = "sensor_qos")]
    pub pose_qos: QosConfig,
    /// The camera's optical frame in the tool frame.
    pub tool_to_camera: Extrinsics,
}

fn default_pair_tolerance() -> f64 {
    0.005
}
fn default_capture_timeout() -> f64 {
    1.0
}
fn default_frame_stale() -> f64 {
    0.5
}

impl Check for CameraConfig {
    fn check(&self) -> Result<(), Ros2Error> {
        self.link.check()?;
        self.qos.check()?;
        in_range("pair_tolerance_s", self.pair_tolerance_s, 0.0, 1.0)?;
        in_range("capture_timeout_s", self.capture_timeout_s, 0.001, 60.0)?;
        in_range("stale_after_s", self.stale_after_s, 0.001, 60.0)?;
        match (&self.camera_to_robot, &self.mount) {
            (Some(e), None) => e.check("camera_to_robot"),
            (None, Some(m)) => {
                m.pose_qos.check()?;
                m.tool_to_camera.check("mount.tool_to_camera")
            }
            _ => Err(bad(
                "camera_to_robot",
                "give exactly one of `camera_to_robot` (a fixed camera) and `mount` (a camera on the arm)",
            )),
        }
    }
}

/// The arm, commanded by Cartesian targets.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    #[serde(default)]
    pub link: LinkConfig,
    /// PoseStamped targets published here (default `/arm/target_pose`).
    #[serde(default = "default_target_topic")]
    pub target_topic: String,
    /// TwistStamped velocity commands for servoing (default `/arm/target_twist`).
    #[serde(default = "default_twist_topic")]
    pub twist_topic: String,
    /// The measured tool pose, PoseStamped (default `/arm/pose`).
    #[serde(default = "default_pose_topic")]
    pub pose_topic: String,
    /// Frame of targets and measured pose (default `base_link`); a measured pose in another
    /// frame is refused.
    #[serde(default = "default_frame")]
    pub frame_id: String,
    /// QoS of the commands (default reliable, keep last 10).
    #[serde(default = "command_qos")]
    pub command_qos: QosConfig,
    /// QoS of the measured pose (default sensor data).
    #[serde(default = "sensor_qos")]
    pub pose_qos: QosConfig,
    /// WrenchStamped topic the force guard reads (default `/ft/wrench`).
    #[serde(default = "default_wrench_topic")]
    pub wrench_topic: String,
    #[serde(default = "sensor_qos")]
    pub wrench_qos: QosConfig,
    /// The guard reads force minus the mean of this many samples at the start of each
    /// guarded motion (default 20); 0 reads it raw (a sensor that is tared upstream).
    #[serde(default = "default_guard_tare")]
    pub guard_tare_samples: usize,
    /// Guarded motions are refused or stopped when the newest wrench is older, s (0.1).
    #[serde(default = "default_stale")]
    pub wrench_stale_after_s: f64,
    /// The measured pose is stale after this, s (default 0.2); state() then fails.
    #[serde(default = "default_pose_stale")]
    pub pose_stale_after_s: f64,
    /// A move is done (Reached) within this distance, m (default 0.002) ...
    #[serde(default = "default_pos_tol")]
    pub position_tolerance_m: f64,
    /// ... and this angle, rad (default 0.02).
    #[serde(default = "default_ang_tol")]
    pub angle_tolerance_rad: f64,
    /// Workspace box, robot frame, m; targets are clamped into it (as the simulated robot).
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    /// Speed limits the arm is asked for, m/s and rad/s.
    pub max_speed: f64,
    pub max_angular_speed: f64,
    /// Pitch range of the fork, rad.
    #[serde(default = "default_pitch_min")]
    pub pitch_min: f64,
    #[serde(default = "default_pitch_max")]
    pub pitch_max: f64,
    /// Period of the bridge's control loop: target re-publishing, done detection, guard
    /// watchdog, s (default 0.002).
    #[serde(default = "default_period")]
    pub control_period_s: f64,
}

fn default_target_topic() -> String {
    "/arm/target_pose".into()
}
fn default_twist_topic() -> String {
    "/arm/target_twist".into()
}
fn default_pose_topic() -> String {
    "/arm/pose".into()
}
fn default_frame() -> String {
    "base_link".into()
}
fn default_guard_tare() -> usize {
    20
}
fn default_pose_stale() -> f64 {
    0.2
}
fn default_pos_tol() -> f64 {
    0.002
}
fn default_ang_tol() -> f64 {
    0.02
}
fn default_pitch_min() -> f64 {
    0.0
}
fn default_pitch_max() -> f64 {
    std::f64::consts::FRAC_PI_2
}
fn default_period() -> f64 {
    0.002
}

impl Check for RobotConfig {
    fn check(&self) -> Result<(), Ros2Error> {
        self.link.check()?;
        self.command_qos.check()?;
        self.pose_qos.check()?;
        self.wrench_qos.check()?;
        in_range(
            "wrench_stale_after_s",
            self.wrench_stale_after_s,
            0.001,
            60.0,
        )?;
        in_range("pose_stale_after_s", self.pose_stale_after_s, 0.001, 60.0)?;
        in_range("position_tolerance_m", self.position_tolerance_m, 1e-5, 0.1)?;
        in_range("angle_tolerance_rad", self.angle_tolerance_rad, 1e-5, 0.5)?;
        in_range("max_speed", self.max_speed, 1e-4, 2.0)?;
        in_range("max_angular_speed", self.max_angular_speed, 1e-4, 10.0)?;
        in_range("control_period_s", self.control_period_s, 1e-4, 0.1)?;
        in_range("pitch_min", self.pitch_min, -3.2, 3.2)?;
        in_range("pitch_max", self.pitch_max, self.pitch_min, 3.2)?;
        for i in 0..3 {
            in_range("workspace_min", self.workspace_min[i], -10.0, 10.0)?;
            in_range(
                "workspace_max",
                self.workspace_max[i],
                self.workspace_min[i],
                10.0,
            )?;
        }
        if self.guard_tare_samples > 10_000 {
            return Err(bad("guard_tare_samples", "expected 0 to 10000"));
        }
        Ok(())
    }
}

/// The run's status out: one `std_msgs/String` per node status change, JSON
/// `{"t": engine s, "path": "...", "status": "running|success|failure|halted"}`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StatusConfig {
    #[serde(default)]
    pub link: LinkConfig,
    /// Default `/tines/status`.
    #[serde(default = "default_status_topic")]
    pub topic: String,
    /// Default reliable, transient local, keep last 50: a monitor that starts late (rqt,
    /// `ros2 topic echo --qos-durability transient_local`) still sees the latest changes.
    #[serde(default = "status_qos")]
    pub qos: QosConfig,
}

pub(crate) fn status_qos() -> QosConfig {
    QosConfig::STATUS
}

fn default_status_topic() -> String {
    "/tines/status".into()
}

impl Check for StatusConfig {
    fn check(&self) -> Result<(), Ros2Error> {
        self.link.check()?;
        self.qos.check()
    }
}
