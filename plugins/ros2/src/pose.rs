//! The fork pose (tine-tip position, roll γ about the vertical, pitch β from vertical) as
//! a ROS pose: orientation q = Rz(γ)·Ry(β), so the tool's z axis is the fork's axis,
//! tilted by β in the plane set by γ: the feeding convention of `tines_feeding::fork`,
//! which the core's tool pose carries too. Positions are metres in the configured frame.

use crate::msgs::{Pose, Quaternion, Vector3};

pub use tines_feeding::fork::ForkPose;

pub fn to_ros(p: &ForkPose) -> Pose {
    let (sg, cg) = (p.roll * 0.5).sin_cos();
    let (sb, cb) = (p.pitch * 0.5).sin_cos();
    // Rz(γ)·Ry(β) as a quaternion product (w, x, y, z) = (cg, 0, 0, sg)(cb, 0, sb, 0).
    Pose {
        position: Vector3::from_array(p.position),
        orientation: Quaternion {
            w: cg * cb,
            x: -sg * sb,
            y: cg * sb,
            z: sg * cb,
        },
    }
}

/// The fork pose of a ROS pose (the rotation about the fork's own axis, which a fork pose
/// does not have, is dropped). None for a non-finite or zero quaternion.
pub fn from_ros(p: &Pose) -> Option<ForkPose> {
    let q = p.orientation;
    let n = (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt();
    let pos = p.position.to_array();
    if !(n.is_finite() && n > 1e-9) || pos.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let (w, x, y, z) = (q.w / n, q.x / n, q.y / n, q.z / n);
    // Columns of the rotation matrix.
    let r00 = 1.0 - 2.0 * (y * y + z * z);
    let r10 = 2.0 * (x * y + w * z);
    let r02 = 2.0 * (x * z + w * y);
    let r12 = 2.0 * (y * z - w * x);
    let r22 = 1.0 - 2.0 * (x * x + y * y);
    let sin_b = (r02 * r02 + r12 * r12).sqrt();
    let pitch = sin_b.atan2(r22);
    // γ from the x axis while the fork is nearer vertical, from the z axis past 45°.
    let roll = if r22.abs() >= sin_b {
        r10.atan2(r00)
    } else {
        r12.atan2(r02)
    };
    Some(ForkPose {
        position: pos,
        roll,
        pitch,
    })
}

/// Distance (m) and largest angle difference (rad) between two fork poses.
pub fn distance(a: &ForkPose, b: &ForkPose) -> (f64, f64) {
    let d = (0..3)
        .map(|i| (a.position[i] - b.position[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let wrap = |v: f64| {
        let t = std::f64::consts::TAU;
        (v + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
    };
    (
        d,
        wrap(a.roll - b.roll).abs().max((a.pitch - b.pitch).abs()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_over_the_fork_range() {
        for &roll in &[-3.0, -1.2, 0.0, 0.4, 2.9] {
            for &pitch in &[0.0, 0.3, 0.78, 1.2, 1.57] {
                let p = ForkPose {
                    position: [0.1, -0.2, 0.3],
                    roll,
                    pitch,
                };
                let back = from_ros(&to_ros(&p)).unwrap();
                let (d, a) = distance(&p, &back);
                // At pitch 0 roll is still defined through the x axis.
                assert!(d < 1e-12 && a < 1e-9, "{p:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn pitch_tilts_the_tool_axis_toward_the_roll_direction() {
        // roll 90°, pitch 90°: the fork axis (tool z) points along robot +y.
        let q = to_ros(&ForkPose {
            position: [0.0; 3],
            roll: std::f64::consts::FRAC_PI_2,
            pitch: std::f64::consts::FRAC_PI_2,
        })
        .orientation;
        let (w, x, y, z) = (q.w, q.x, q.y, q.z);
        let zaxis = [
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        ];
        assert!((zaxis[1] - 1.0).abs() < 1e-12, "{zaxis:?}");
    }

    #[test]
    fn refuses_nonsense() {
        let mut p = to_ros(&ForkPose::default());
        p.orientation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert!(from_ros(&p).is_none());
        p.orientation.w = f64::NAN;
        assert!(from_ros(&p).is_none());
    }
}
