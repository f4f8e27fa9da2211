//! Simulation settings (`SimConfig`).
//!
//! Why one serde struct with documented defaults: a run is defined by (catalog, plate,
//! seed, SimConfig); recording the config next to an experiment makes it reproducible,
//! and the defaults mirror the paper's hardware (Panda at 1 kHz, Net F/T, D435-like
//! cameras) so an unconfigured sim behaves like the real cell.

use serde::{Deserialize, Serialize};

/// Pinhole camera settings. Extrinsics are derived from `position` / `look_at`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    pub width: u32,
    pub height: u32,
    /// Focal lengths and principal point, pixels.
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Overhead: camera centre in the robot frame (m). Wrist: in the fork's nominal frame.
    pub position: [f64; 3],
    /// Point the optical axis passes through (same frame as `position`).
    pub look_at: [f64; 3],
    /// Direction that appears "up" in the image (same frame).
    pub up: [f64; 3],
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            width: 640,
            height: 480,
            fx: 615.0,
            fy: 615.0,
            cx: 320.0,
            cy: 240.0,
            position: [0.5, 0.0, 0.47],
            look_at: [0.5, 0.0, 0.02],
            up: [1.0, 0.0, 0.0],
        }
    }
}

/// Everything tunable about a simulated run except the food catalog and plate.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Internal physics and robot-controller rate, Hz (default 1000, like Franka FCI).
    pub physics_hz: f64,
    /// F/T output rate, Hz (default 1000; the Net F/T does 1-7000).
    pub ft_rate_hz: f64,
    /// White noise per force axis, N (default 0.03).
    pub ft_noise_n: f64,
    /// White noise per torque axis, N·m (default 0.002).
    pub ft_noise_nm: f64,
    /// Constant sensor bias on force axes, N (default [0.35, -0.2, 0.8]).
    pub ft_bias_n: [f64; 3],
    /// Constant sensor bias on torque axes, N·m.
    pub ft_bias_nm: [f64; 3],
    /// Drift as a random walk, N per sqrt(second) per axis (default 0.01).
    pub ft_drift_n_per_sqrt_s: f64,
    /// Mass of fork + mount hanging below the sensor, kg (default 0.06): its weight
    /// changes in the sensor frame as the fork tilts, so re-tare before a phase.
    pub tool_mass_kg: f64,
    /// Distance from the tine tips up the fork to the sensor origin, m (default 0.15).
    pub sensor_to_tip_m: f64,
    /// Plate centre in the robot frame (x, y), m.
    pub plate_center: [f64; 2],
    /// Height of the plate's eating surface in the robot frame, m (default 0.02).
    pub plate_surface_z: f64,
    /// Radius of the flat part of the plate, m (default 0.1); the rim goes to +0.025.
    pub plate_radius_m: f64,
    /// Stiffness of the plate on its mat, N/mm (default 20); the fork's compliance
    /// (`fork_stiffness_n_per_mm`) is in series with it.
    pub plate_stiffness_n_per_mm: f64,
    /// Stiffness of the fork, its mount and the arm's controller in series with every
    /// contact, N/mm (default 4; 0 = rigid): the tines lag the commanded pose by the
    /// force over this, so no contact reads steeper than the fork.
    pub fork_stiffness_n_per_mm: f64,
    /// Width of a tine's tip, mm (default 2): flesh thinner than this between a pierced
    /// tine's tip and the plate is trapped and stiffens towards the plate
    /// (`contact::trapped_flesh`; 0 = the plate is felt only when a tip reaches it).
    pub tine_confinement_mm: f64,
    /// SD of each tine tip's height about the fork's nominal tip line, mm (default 0.25;
    /// drawn per world): real tines are not coplanar, so contact onset is staggered.
    pub tine_height_sd_mm: f64,
    /// Overhead RGB-D camera (default 640x480 at 0.45 m above the plate, looking down).
    pub overhead: CameraConfig,
    /// Wrist camera, pose given in the fork's nominal frame (origin at the tine-tip
    /// midpoint, z up the handle, x the side the handle tilts towards).
    pub wrist: CameraConfig,
    /// Square crop of the wrist image used for the post-contact image: [x0, y0, size] px.
    pub wrist_crop: [u32; 3],
    /// Relative variation of light intensity / direction / colour between seeds (default 0.15).
    pub lighting_variation: f64,
    /// SD of the fork's shift in its mount per skewer attempt, mm (default 0.8).
    pub fork_drift_mm: f64,
    /// The shift saturates at this radius, mm (default 4).
    pub fork_drift_max_mm: f64,
    /// A fork that touches no item but comes down below an item's top with its tines'
    /// midpoint within this distance of the item's outline is the experimenter's miss of
    /// that item (a skewer that stopped at its clearance beside a thin pod, or reached the
    /// plate beside a slice), mm (default 6); farther from every item it is a miss of no
    /// item when it reaches the plate, and no attempt when it does not.
    pub miss_attribution_mm: f64,
    /// The person asked to remove an item at a point after failed attempts takes, of the
    /// items whose outline is within this distance of the point, the one they saw fail
    /// most (the robot's point can lie on a neighbour of the item it failed on: a damaged
    /// item that detection no longer outlines apart), mm (default 50, half the plate's
    /// radius); with none failed there, the topmost item under the point.
    pub operator_reach_mm: f64,
    /// Robot workspace box for the tine tip, robot frame, m.
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    /// Speed limits of the Cartesian controller.
    pub max_speed_m_s: f64,
    pub max_angular_speed_rad_s: f64,
    /// Items placed per plate unless the plate file says otherwise.
    pub default_items: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            physics_hz: 1000.0,
            ft_rate_hz: 1000.0,
            ft_noise_n: 0.03,
            ft_noise_nm: 0.002,
            ft_bias_n: [0.35, -0.2, 0.8],
            ft_bias_nm: [0.01, -0.015, 0.004],
            ft_drift_n_per_sqrt_s: 0.01,
            tool_mass_kg: 0.06,
            sensor_to_tip_m: 0.15,
            plate_center: [0.5, 0.0],
            plate_surface_z: 0.02,
            plate_radius_m: 0.1,
            plate_stiffness_n_per_mm: 20.0,
            fork_stiffness_n_per_mm: 4.0,
            tine_height_sd_mm: 0.25,
            tine_confinement_mm: 2.0,
            overhead: CameraConfig::default(),
            wrist: CameraConfig {
                width: 320,
                height: 240,
                fx: 250.0,
                fy: 250.0,
                cx: 160.0,
                cy: 120.0,
                position: [-0.06, 0.0, 0.12],
                look_at: [0.0, 0.0, -0.012],
                up: [0.0, 0.0, 1.0],
            },
            wrist_crop: [60, 20, 200],
            lighting_variation: 0.15,
            fork_drift_mm: 0.8,
            fork_drift_max_mm: 4.0,
            miss_attribution_mm: 6.0,
            operator_reach_mm: 50.0,
            workspace_min: [0.25, -0.3, 0.0],
            workspace_max: [0.8, 0.3, 0.6],
            max_speed_m_s: 0.5,
            max_angular_speed_rad_s: 3.0,
            default_items: 10,
        }
    }
}
