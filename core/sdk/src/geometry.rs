//! Camera geometry: from a pixel and its depth to a point in the robot frame.

use nalgebra::{Isometry3, Point3};

use crate::services::Intrinsics;

/// The robot-frame point seen at pixel (`u`, `v`) with depth `z` metres along the
/// optical axis, for a pinhole camera with `intrinsics` and pose `camera_to_robot`
/// (OpenCV axes: x right, y down, z forward). `None` for a non-positive or non-finite
/// depth, which is how sensors mark missing data.
pub fn deproject(
    intrinsics: &Intrinsics,
    camera_to_robot: &Isometry3<f64>,
    u: f64,
    v: f64,
    z: f64,
) -> Option<Point3<f64>> {
    if !(z.is_finite() && z > 0.0) || intrinsics.fx == 0.0 || intrinsics.fy == 0.0 {
        return None;
    }
    let x = (u - intrinsics.cx) / intrinsics.fx * z;
    let y = (v - intrinsics.cy) / intrinsics.fy * z;
    Some(camera_to_robot * Point3::new(x, y, z))
}

/// The pixel (u, v) and depth at which a robot-frame point appears: the inverse of
/// [`deproject`]. `None` behind the camera.
pub fn project(
    intrinsics: &Intrinsics,
    camera_to_robot: &Isometry3<f64>,
    p: &Point3<f64>,
) -> Option<(f64, f64, f64)> {
    let c = camera_to_robot.inverse_transform_point(p);
    (c.z > 0.0).then(|| {
        (
            intrinsics.fx * c.x / c.z + intrinsics.cx,
            intrinsics.fy * c.y / c.z + intrinsics.cy,
            c.z,
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn overhead() -> (Intrinsics, Isometry3<f64>) {
        let k = Intrinsics {
            fx: 600.0,
            fy: 600.0,
            cx: 320.0,
            cy: 240.0,
            width: 640,
            height: 480,
        };
        // 0.5 m above the origin, looking straight down: camera z is robot -z.
        let r = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        (
            k,
            Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.5), r),
        )
    }

    #[test]
    fn centre_pixel_lands_below_the_camera() {
        let (k, t) = overhead();
        let p = deproject(&k, &t, 320.0, 240.0, 0.5).unwrap();
        assert!((p - Point3::new(0.0, 0.0, 0.0)).norm() < 1e-12, "{p}");
    }

    #[test]
    fn offset_pixel_scales_with_depth_and_round_trips() {
        let (k, t) = overhead();
        let p = deproject(&k, &t, 380.0, 240.0, 0.4).unwrap();
        // 60 px right at 600 px focal length and 0.4 m: 4 cm along camera x = robot x.
        assert!(
            (p.x - 0.04).abs() < 1e-12 && p.y.abs() < 1e-12 && (p.z - 0.1).abs() < 1e-12,
            "{p}"
        );
        let (u, v, z) = project(&k, &t, &p).unwrap();
        assert!((u - 380.0).abs() < 1e-9 && (v - 240.0).abs() < 1e-9 && (z - 0.4).abs() < 1e-12);
    }

    #[test]
    fn missing_depth_gives_no_point() {
        let (k, t) = overhead();
        assert!(deproject(&k, &t, 10.0, 10.0, 0.0).is_none());
        assert!(deproject(&k, &t, 10.0, 10.0, f64::NAN).is_none());
    }
}
