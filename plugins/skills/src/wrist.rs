//! What the wrist camera shows while servoing: where the tine tips are relative to the
//! item under them (the classical `Servo`'s measurement; see the crate docs).

use crate::perception::{Shot, ShotViews};
use crate::vision;

/// One measurement: the correction (dx, dy) in m that brings the tine tips over the item,
/// and the error in wrist-image pixels.
pub fn servo_measure(
    shot: &Shot,
    item: [f64; 3],
    plate_z: Option<f64>,
    radius: f64,
    near: f32,
) -> Result<(f64, f64, f64), String> {
    let geo = shot.geo().ok_or("the wrist camera gave no depth image")?;
    let img = shot.img();
    let (tu, tv, tz) = vision::tine_tips(&img, geo.depth, near, 0.15)
        .ok_or("tine tips not found in the wrist image")?;
    let tip = tines_sdk::geometry::deproject(&geo.k, &geo.cam_to_robot, tu, tv, tz)
        .ok_or("cannot deproject the tine tips")?;
    // Food pixels near the expected item, above the plate and well below the fork.
    let mut pts = Vec::new();
    for i in 0..shot.w * shot.h {
        if let Some(q) = geo.point(i, shot.w) {
            if (q.x - item[0]).hypot(q.y - item[1]) < radius && q.z < tip.z - 0.01 {
                pts.push(q);
            }
        }
    }
    if pts.is_empty() {
        return Err("the item is not in the wrist camera's view".into());
    }
    let floor = plate_z.unwrap_or_else(|| pts.iter().map(|q| q.z).fold(f64::INFINITY, f64::min));
    let food: Vec<_> = pts.iter().filter(|q| q.z > floor + 0.001).collect();
    if food.is_empty() {
        return Err("no food above the plate near the item".into());
    }
    let n = food.len() as f64;
    let (fx, fy, fz) = (
        food.iter().map(|q| q.x).sum::<f64>() / n,
        food.iter().map(|q| q.y).sum::<f64>() / n,
        food.iter().map(|q| q.z).sum::<f64>() / n,
    );
    let (dx, dy) = (fx - tip.x, fy - tip.y);
    // Error in pixels: where the tips would land on the food's height vs the food centre.
    let below = nalgebra::Point3::new(tip.x, tip.y, fz);
    let at = nalgebra::Point3::new(fx, fy, fz);
    let err = match (geo.project(&below), geo.project(&at)) {
        (Some(a), Some(b)) => (a.0 - b.0).hypot(a.1 - b.1),
        _ => f64::INFINITY,
    };
    Ok((dx, dy, err))
}
