//! `tines-sim`: a deterministic simulated feeding cell for bite acquisition.
//!
//! Why it exists: policies, behaviour trees and datasets for robot-assisted feeding need a
//! world that reproduces the paper's observations (hard vs soft probe forces, thin banana
//! slices reading hard, broccoli heads reading soft, frozen fruit slipping, look-alike foods)
//! without a robot. The crate is split by who may see what:
//!
//! - **Sensor-level API** (what a hardware driver would serve): [`World::robot_state`],
//!   [`World::move_to`], [`World::move_velocity`], [`World::stop`],
//!   [`World::drain_ft_samples`], [`World::tare_ft`], [`World::overhead_frame`],
//!   [`World::wrist_frame`], [`World::post_contact_image`], [`World::step_to`].
//! - **Human roles** (ground truth; never for perception or skills):
//!   [`World::operator`] (clears fork and plate), [`World::annotator`] (labels, item truth),
//!   [`World::experimenter_record`] (true outcomes of every attempt).
//!
//! The crate is also the tines plugin `sim` (`libtines_sim.so`, module [`plugin`]): it serves
//! the sensor-level API through the core's Robot, Camera and ForceTorque interfaces and the
//! human roles through `tines-feeding`'s Operator and Annotator, configured in `config/sim.yaml`.

pub mod catalog;
pub mod config;
pub mod contact;
pub mod ft;
pub mod geometry;
pub mod image;
pub mod operator;
pub mod outcome;
pub mod plate;
pub mod plugin;
pub mod record;
pub mod render;
pub mod rng;
pub mod robot;
pub mod world;

pub use catalog::{Catalog, ConfigError, Food, Primitive, Shape};
pub use config::{CameraConfig, SimConfig};
pub use ft::FtSample;
pub use image::{DepthImage, RgbImage};
pub use operator::{Annotator, ItemTruth, Operator};
pub use outcome::{AttemptFeatures, FailureMode, Outcome};
pub use plate::Plate;
pub use record::{AttemptRecord, ExperimenterRecord, OperatorEvent};
pub use render::{CameraFrame, Intrinsics};
pub use robot::{ForceGuard, ForkPose, ForkVelocity, MotionStatus, RobotLimits, RobotState};
pub use world::World;
