//! ROS 2 bridge for tines: the core's ForceTorque, Camera and Robot interfaces served from
//! ROS 2 topics, and the run's status published on one, with no ROS installation needed
//! to build (pure Rust: `ros2-client` over RustDDS, wire-compatible with Fast DDS).
//!
//! * [`FtDriver`]: `geometry_msgs/WrenchStamped`, header stamps kept, local or
//!   `std_srvs/Trigger` tare, staleness and sample loss (DDS sequence numbers) counted.
//! * [`CameraDriver`]: `sensor_msgs/Image` colour (rgb8/bgr8) and depth (16UC1 mm,
//!   32FC1 m) paired by stamp, intrinsics from `sensor_msgs/CameraInfo`.
//! * [`ArmDriver`]: streamed `PoseStamped` / `TwistStamped` setpoints, measured pose from
//!   a `PoseStamped` topic, the simulated robot's motion, guard and stop semantics with
//!   the force guard enforced here from the wrench stream.
//! * [`StatusPublisher`]: node path and status as JSON on a `std_msgs/String` topic.
//!
//! Each driver is usable without tines (its tests run against real rclpy peers); the
//! [`plugin`] module is the thin tines adapter.

pub mod camera;
pub mod config;
mod error;
pub mod ft;
pub mod link;
pub mod msgs;
pub mod operator;
pub mod plugin;
pub mod pose;
pub mod robot;
#[cfg(feature = "sim-bridge")]
pub mod sim_bridge;
pub mod status;

pub use camera::{CameraDriver, CameraFrame, Intrinsics};
pub use error::Ros2Error;
pub use ft::{FtDriver, FtSample, FtStats, Health};
pub use robot::{ArmDriver, ArmState, ForkVelocity, MotionState};
pub use status::StatusPublisher;
