//! The fork's pose convention: how feeding nodes and fork robots read the core's generic
//! Cartesian tool pose.
//!
//! The core's Robot moves a tool frame (position + unit quaternion, robot frame, z up). A
//! fork's tool frame has its origin at the tine-tip midpoint and its y axis along the tine
//! row; its orientation is a roll γ about the vertical, then a pitch β about the (rolled)
//! tine row: `R = Rz(γ) · Ry(β)`. β = 0 is a vertical fork (tines down), β = π/2 a
//! horizontal one. A roll and roll + π lay the tines on the same row, so perception gives
//! rolls in (−π/2, π/2] ([`wrap_half_turn`]); a robot keeps the full angle.
//!
//! Velocities: a roll rate turns about the vertical, a pitch rate about the current tine
//! row, so the twist's angular part is `roll_rate · ẑ + pitch_rate · Rz(γ)ŷ` at the roll γ
//! of the moment ([`ForkRates::angular`], [`ForkRates::from_angular`]).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tines_sdk::services::{Robot, RobotState, ToolPose, Twist};

/// A fork pose: the tine-tip midpoint (m, robot frame), roll γ and pitch β (rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForkPose {
    pub position: [f64; 3],
    /// γ: about the vertical.
    pub roll: f64,
    /// β: tilt of the tines from vertical, about the tine row.
    pub pitch: f64,
}

impl ForkPose {
    pub fn new(position: [f64; 3], roll: f64, pitch: f64) -> Self {
        ForkPose {
            position,
            roll,
            pitch,
        }
    }

    /// The tool pose the Robot interface carries.
    pub fn to_tool(&self) -> ToolPose {
        // Rz(γ)·Ry(β) in closed form: (x, y, z, w) = (−sγ sβ, cγ sβ, sγ cβ, cγ cβ) with
        // half angles, a unit quaternion by construction.
        let (sg, cg) = (self.roll / 2.0).sin_cos();
        let (sb, cb) = (self.pitch / 2.0).sin_cos();
        ToolPose {
            position: self.position,
            orientation: [-sg * sb, cg * sb, sg * cb, cg * cb],
        }
    }

    /// The fork pose of a tool pose. γ is the heading of the tine row (the tool's y axis),
    /// in (−π, π]; β the tilt of the tool's z axis about that row. A tool pose that is no
    /// fork pose (its tine row not horizontal) gives the fork pose with the same row heading
    /// and tilt, dropping the row's slope.
    pub fn from_tool(p: &ToolPose) -> Self {
        let [x, y, z, w] = p.orientation;
        // Entries of the rotation matrix (row, column) of the quaternion.
        let r01 = 2.0 * (x * y - w * z);
        let r11 = 1.0 - 2.0 * (x * x + z * z);
        let r20 = 2.0 * (x * z - w * y);
        let r22 = 1.0 - 2.0 * (x * x + y * y);
        ForkPose {
            position: p.position,
            roll: (-r01).atan2(r11),
            pitch: (-r20).atan2(r22),
        }
    }

    /// [`ForkPose::from_tool`] with the roll taken as the equivalent angle (± 2π) nearest
    /// `reference`: a robot that interpolates roll turns the short way.
    pub fn from_tool_near(p: &ToolPose, reference: f64) -> Self {
        let mut f = Self::from_tool(p);
        let tau = std::f64::consts::TAU;
        // Shift only when needed, so an angle already near keeps its exact value.
        while f.roll - reference > std::f64::consts::PI {
            f.roll -= tau;
        }
        while f.roll - reference < -std::f64::consts::PI {
            f.roll += tau;
        }
        f
    }

    /// The fork pose of a pose value (a pose port): from its rotation as [`from_tool`](Self::from_tool).
    pub fn from_isometry(p: &Isometry3<f64>) -> Self {
        let (t, q) = (p.translation.vector, p.rotation.quaternion());
        Self::from_tool(&ToolPose {
            position: [t.x, t.y, t.z],
            orientation: [q.i, q.j, q.k, q.w],
        })
    }
}

/// Roll and pitch rates (rad/s), the fork's angular velocity in its own terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForkRates {
    pub roll_rate: f64,
    pub pitch_rate: f64,
}

impl ForkRates {
    /// The angular velocity vector (robot frame) of these rates at roll `roll`.
    pub fn angular(&self, roll: f64) -> [f64; 3] {
        let (s, c) = roll.sin_cos();
        [-self.pitch_rate * s, self.pitch_rate * c, self.roll_rate]
    }

    /// The rates of an angular velocity vector at roll `roll`: its vertical part and its
    /// part about the tine row (any part about the tine's normal is not a fork motion and
    /// is dropped).
    pub fn from_angular(w: [f64; 3], roll: f64) -> Self {
        let (s, c) = roll.sin_cos();
        ForkRates {
            roll_rate: w[2],
            pitch_rate: -w[0] * s + w[1] * c,
        }
    }
}

/// A robot state read as a fork: its pose in fork terms beside the raw state.
#[derive(Clone, Copy, Debug)]
pub struct ForkState {
    pub pose: ForkPose,
    pub robot: RobotState,
}

impl ForkState {
    pub fn of(robot: RobotState) -> Self {
        ForkState {
            pose: ForkPose::from_tool(&robot.pose),
            robot,
        }
    }
}

/// The core's Robot driven in fork terms.
pub trait ForkRobot {
    fn fork_state(&self) -> Result<ForkState, String>;
    /// `Robot::move_to` of the fork pose `target`.
    fn move_fork(
        &self,
        target: &ForkPose,
        max_speed: f64,
        max_angular_speed: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String>;
    /// `Robot::move_velocity` of a linear velocity and fork rates, at the current roll.
    fn move_fork_velocity(
        &self,
        linear: [f64; 3],
        rates: ForkRates,
        duration: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String>;
}

impl ForkRobot for Robot {
    fn fork_state(&self) -> Result<ForkState, String> {
        self.state().map(ForkState::of)
    }

    fn move_fork(
        &self,
        target: &ForkPose,
        max_speed: f64,
        max_angular_speed: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String> {
        self.move_to(&target.to_tool(), max_speed, max_angular_speed, force_limit)
    }

    fn move_fork_velocity(
        &self,
        linear: [f64; 3],
        rates: ForkRates,
        duration: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String> {
        let roll = self.fork_state()?.pose.roll;
        let twist = Twist {
            linear,
            angular: rates.angular(roll),
        };
        self.move_velocity(&twist, duration, force_limit)
    }
}

/// A pose value at `p` whose rotation is a roll γ about the vertical: how nodes pass a
/// fork target (position plus tine-row direction) through a pose port.
pub fn pose_with_roll(p: [f64; 3], roll: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll),
    )
}

/// The roll γ a pose value encodes: its rotation about the vertical.
pub fn roll_of(p: &Isometry3<f64>) -> f64 {
    p.rotation.euler_angles().2
}

/// Wraps an angle into (−π/2, π/2]: a fork roll and roll + π are the same tine row.
pub fn wrap_half_turn(a: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let mut a = a % pi;
    if a <= -pi / 2.0 {
        a += pi;
    } else if a > pi / 2.0 {
        a -= pi;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn rotation(p: &ToolPose) -> UnitQuaternion<f64> {
        let [x, y, z, w] = p.orientation;
        UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, x, y, z))
    }

    #[test]
    fn the_tool_rotation_is_roll_about_z_then_pitch_about_the_tine_row() {
        for (g, b) in [(0.0, 0.0), (0.4, 0.0), (0.0, 1.1), (-1.2, 0.7), (2.9, 1.4)] {
            let want = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), g)
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), b);
            let got = rotation(&ForkPose::new([0.0; 3], g, b).to_tool());
            assert!(got.angle_to(&want) < 1e-12, "γ {g} β {b}");
            // The tine row (tool y) stays horizontal; the tines (tool −z) tilt by β.
            let row = got * Vector3::y();
            assert!((row - Vector3::new(-g.sin(), g.cos(), 0.0)).norm() < 1e-12);
            assert!(((-(got * Vector3::z())).z - (-b.cos())).abs() < 1e-12);
        }
    }

    #[test]
    fn fork_poses_round_trip_through_the_tool_pose() {
        let mut n = 0;
        for i in -12..=12 {
            for j in -6..=8 {
                let g = i as f64 * PI / 12.5;
                let b = j as f64 * 0.19;
                let f = ForkPose::new([0.1, -0.2, 0.3], g, b);
                let back = ForkPose::from_tool(&f.to_tool());
                assert_eq!(back.position, f.position);
                assert!((back.roll - g).abs() < 1e-12, "γ {g} → {}", back.roll);
                assert!((back.pitch - b).abs() < 1e-12, "β {b} → {}", back.pitch);
                n += 1;
            }
        }
        assert_eq!(n, 25 * 15);
        // The identity: a vertical fork with no roll is the identity rotation, exactly.
        let id = ForkPose::new([0.0; 3], 0.0, 0.0).to_tool();
        assert_eq!(id.orientation, [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(ForkPose::from_tool(&id), ForkPose::new([0.0; 3], 0.0, 0.0));
    }

    #[test]
    fn a_roll_past_a_half_turn_comes_back_near_the_reference() {
        let t = ForkPose::new([0.0; 3], 3.0, 0.2).to_tool();
        assert!((ForkPose::from_tool(&t).roll - 3.0).abs() < 1e-12);
        let near = ForkPose::from_tool_near(&ForkPose::new([0.0; 3], -3.0, 0.2).to_tool(), 3.0);
        assert!(
            (near.roll - (2.0 * PI - 3.0)).abs() < 1e-12,
            "{}",
            near.roll
        );
        // Already near: the value is kept as decoded.
        let f = ForkPose::from_tool_near(&t, 2.5);
        assert_eq!(f, ForkPose::from_tool(&t));
    }

    #[test]
    fn rates_round_trip_through_the_angular_velocity() {
        for g in [0.0, 0.3, -1.4, 2.8] {
            let r = ForkRates {
                roll_rate: 0.25,
                pitch_rate: -0.6,
            };
            let w = r.angular(g);
            let back = ForkRates::from_angular(w, g);
            assert!((back.roll_rate - r.roll_rate).abs() < 1e-15);
            assert!((back.pitch_rate - r.pitch_rate).abs() < 1e-15);
            // The pitch axis is the rolled tine row.
            let row = Vector3::new(-g.sin(), g.cos(), 0.0);
            let pitch_part = Vector3::from(w) - Vector3::z() * r.roll_rate;
            assert!((pitch_part - row * r.pitch_rate).norm() < 1e-15);
        }
    }

    #[test]
    fn pose_values_carry_the_roll_and_rolls_wrap() {
        let p = pose_with_roll([0.1, 0.2, 0.3], 0.4);
        assert!((roll_of(&p) - 0.4).abs() < 1e-12);
        assert!((ForkPose::from_isometry(&p).roll - 0.4).abs() < 1e-12);
        assert!(wrap_half_turn(PI).abs() < 1e-12);
        assert!((wrap_half_turn(0.75 * PI) + 0.25 * PI).abs() < 1e-12);
        assert!((wrap_half_turn(-0.75 * PI) - 0.25 * PI).abs() < 1e-12);
        assert!((wrap_half_turn(FRAC_PI_2) - FRAC_PI_2).abs() < 1e-12);
    }
}
