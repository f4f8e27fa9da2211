//! The simulated world as a tines plugin (`plugins: [sim]`, file `libtines_sim.so`).
//!
//! Why a plugin serving the core's interfaces: trees and skill nodes must not know whether
//! they run against the sim or the cell. The sim therefore serves exactly what a hardware
//! driver would (Robot, Camera, ForceTorque) plus the people of the paper's protocol
//! (Operator, Annotator from `tines-feeding`); ground truth leaves the sim only through
//! those two and the experimenter's record file. Nothing here is a node type.
//!
//! Service types (configure them in `config/sim.yaml`):
//!
//! | type | interface | config |
//! |---|---|---|
//! | `SimWorld` | `tines-sim/World` (private) | `foods`, `plate`, `seed`, `sim`, `record`, `print_summary` |
//! | `SimRobot` | Robot | `world` |
//! | `SimCamera` | Camera | `world`, `camera: overhead \| wrist` |
//! | `SimForceTorque` | ForceTorque | `world`, `stale_after`, `stop_streaming_at` |
//! | `SimOperator` | Operator | `world` |
//! | `SimAnnotator` | Annotator | `world` |
//!
//! **Time.** The world has no clock of its own: every service call first steps it to the
//! engine clock (`tines_sdk::host::now()`, rounded to the nanosecond the run loop wrote),
//! in whole 1 kHz physics steps, never backwards. So a run under `--simulated-time` is
//! reproducible bit for bit whatever the tree's rate, and a guard trips within one physics
//! step however seldom the tree looks. Nothing advances the world between calls; a call
//! made at the same engine time as the previous one sees the same state.

mod devices;
mod people;
#[cfg(feature = "test-nodes")]
mod test_nodes;
mod world;

pub use devices::{
    CameraChoice, CameraConfig, DeviceConfig, FtConfig, SimCamera, SimForceTorque, SimRobot,
};
pub use people::{SimAnnotator, SimOperator};
pub use world::{SimWorld, WorldClient, WorldConfig, WORLD_INTERFACE};

/// Expands `export_plugin!` with the given node types (none, or the test nodes).
macro_rules! sim_plugin {
    ($($node:expr),*) => {
        tines_sdk::export_plugin! {
            name: "sim",
            version: env!("CARGO_PKG_VERSION"),
            nodes: [$($node),*],
            services: [
                tines_sdk::services::custom_service::<SimWorld, WorldClient>(
                    "SimWorld",
                    "the simulated feeding world (plate, foods, physics at 1 kHz); config: foods, plate, seed, sim, record, print_summary",
                    &world::VTABLE,
                ),
                tines_sdk::services::robot_service::<SimRobot>("SimRobot", "the world's fork robot; config: world"),
                tines_sdk::services::camera_service::<SimCamera>("SimCamera", "an RGB-D camera of the world; config: world, camera (overhead | wrist)"),
                tines_sdk::services::force_torque_service::<SimForceTorque>(
                    "SimForceTorque",
                    "the world's wrist F/T sensor, stamped on the engine clock; config: world, stale_after, stop_streaming_at",
                ),
                tines_feeding::operator_service::<SimOperator>("SimOperator", "the human operator of the paper's protocol, played by the world; config: world"),
                tines_feeding::annotator_service::<SimAnnotator>("SimAnnotator", "the annotator (hard -> vertical, soft -> angled), played by the world; config: world"),
            ],
        }
    };
}

#[cfg(not(feature = "test-nodes"))]
sim_plugin!();

#[cfg(feature = "test-nodes")]
sim_plugin!(test_nodes::service_ref_decl());
