//! The classical perception the nodes share: a camera frame's views for the vision code,
//! and the food items in an overhead frame from whichever detector applies.

use nalgebra::Point3;
use tines_sdk::geometry::deproject;

use crate::detection::{detect_depth, distance_transform, iou, DepthParams, Segment};
use crate::motion::wrap_half_turn;
use crate::vision::{self, Detection, Geometry, Rgb, SegParams};

/// A frame copied out of the camera (the SDK's [`Snapshot`](tines_sdk::services::Snapshot)),
/// with the views the classical vision code works on.
pub use tines_sdk::services::Snapshot as Shot;

pub trait ShotViews {
    fn img(&self) -> Rgb<'_>;
    fn geo(&self) -> Option<Geometry<'_>>;
}

impl ShotViews for Shot {
    fn img(&self) -> Rgb<'_> {
        Rgb {
            w: self.w,
            h: self.h,
            data: &self.rgb,
        }
    }

    fn geo(&self) -> Option<Geometry<'_>> {
        self.depth.as_deref().map(|d| Geometry {
            depth: d,
            k: self.k,
            cam_to_robot: self.cam_to_robot,
        })
    }
}

/// The detector's settings (the `Detect` and `SkeweringPose` ports).
#[derive(Clone, Copy, Debug)]
pub struct DetectorParams {
    /// The depth detector's; its `min_area` serves the colour detector too.
    pub depth: DepthParams,
    /// The colour detector's (a camera without depth, or `use_depth` false).
    pub colour: SegParams,
    pub use_depth: bool,
}

/// Items in an overhead frame, from whichever detector applies.
pub struct Items {
    pub segments: Vec<Segment>,
    /// Plate surface plane z = a·x + b·y + c (depth detector), or a level plate (colour).
    pub plane: Option<[f64; 3]>,
}

impl Items {
    pub fn plate_z_at(&self, x: f64, y: f64) -> Option<f64> {
        self.plane.map(|p| p[0] * x + p[1] * y + p[2])
    }
}

/// Runs the depth detector on `shot` (the colour detector when it has no depth or
/// `use_depth` is false).
pub fn find_items(shot: &Shot, p: &DetectorParams) -> Result<Items, String> {
    let img = shot.img();
    match shot.geo().filter(|_| p.use_depth) {
        Some(geo) => {
            let scene = detect_depth(&img, &geo, &p.depth)?;
            Ok(Items {
                plane: Some(scene.plane),
                segments: scene.segments,
            })
        }
        None => {
            let min_area = p.depth.min_area;
            let colour = SegParams {
                min_area,
                ..p.colour
            };
            let scene = vision::segment(&img, None, &colour)?;
            Ok(Items {
                plane: scene.plate_z.map(|z| [0.0, 0.0, z]),
                segments: colour_segments(&scene, min_area),
            })
        }
    }
}

/// The colour detector's blobs as segments (each pixel's distance to the blob's edge).
fn colour_segments(scene: &vision::Scene, min_area: usize) -> Vec<Segment> {
    let dist = distance_transform(&scene.food, scene.w, scene.h);
    vision::detect(scene, min_area)
        .into_iter()
        .map(|det| {
            let pixels = vision::item_pixels(scene, &det);
            let inner = pixels.iter().map(|&i| dist[i as usize]).collect();
            Segment { pixels, det, inner }
        })
        .collect()
}

/// A detection box and a segment's box must overlap this much (IoU) to be one item, or
/// the segment's box must hold the detection's centre.
pub const SAME_ITEM_IOU: f64 = 0.15;

/// The item as detected now that `det` was detected before: the best box overlap, or
/// (after a failed attempt pushed, squashed or partly hid it) the item under the
/// detection's centre, or else the nearest within `search` px of its centre.
pub fn match_item<'a>(
    found: &'a Items,
    det: &Detection,
    search: f64,
) -> Result<&'a Segment, String> {
    let best = found
        .segments
        .iter()
        .map(|s| {
            let [u0, v0, u1, v1] = s.det.bbox;
            let under = (u0..u1).contains(&det.cx) && (v0..v1).contains(&det.cy);
            (
                s,
                iou(&s.det.bbox, &det.bbox) + if under { SAME_ITEM_IOU } else { 0.0 },
            )
        })
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let nearest = found
        .segments
        .iter()
        .map(|s| (s, (s.det.cx - det.cx).hypot(s.det.cy - det.cy)))
        .filter(|(_, d)| *d <= search)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(s, _)| s);
    match (best, nearest) {
        (Some((s, o)), _) if o >= SAME_ITEM_IOU => Ok(s),
        (_, Some(s)) => Ok(s),
        _ => Err(format!(
            "no item where it was detected (best box overlap {:.2} < {SAME_ITEM_IOU}, none under its centre): it moved or went",
            best.map(|b| b.1).unwrap_or(0.0)
        )),
    }
}

/// Where to skewer an item, in the robot frame.
#[derive(Clone, Copy, Debug)]
pub struct Skewering {
    /// The skewering point; z is the item's top, m.
    pub point: Point3<f64>,
    /// Fork roll γ̂, rad: the tine row along the item's major axis.
    pub roll: f64,
    /// The mask's major/minor axis ratio.
    pub elongation: f64,
}

/// The skewering point of `seg` (its innermost pixel nearest the centroid, at its median
/// depth over a 5×5 window) and the roll that lays the tines along its major axis.
pub fn skewering(shot: &Shot, geo: &Geometry<'_>, seg: &Segment) -> Result<Skewering, String> {
    let m = vision::moments(&seg.pixels, shot.w).ok_or("empty item mask")?;
    let key = seg.skewering_pixel(shot.w).ok_or("empty item mask")?;
    let mut mask = vec![false; shot.w * shot.h];
    for &i in &seg.pixels {
        mask[i as usize] = true;
    }
    let z = vision::depth_around(geo.depth, shot.w, shot.h, key as usize, 2, Some(&mask))
        .ok_or("no valid depth at the skewering point")?;
    let (ku, kv) = (
        (key as usize % shot.w) as f64 + 0.5,
        (key as usize / shot.w) as f64 + 0.5,
    );
    let p = deproject(&geo.k, &geo.cam_to_robot, ku, kv, z)
        .ok_or("cannot deproject the skewering point")?;
    // The major axis in the robot frame: deproject a point one step along it.
    let (du, dv) = (m.angle.cos() * 5.0, m.angle.sin() * 5.0);
    let axis =
        deproject(&geo.k, &geo.cam_to_robot, ku + du, kv + dv, z).map(|q| (q.x - p.x, q.y - p.y));
    let theta = axis.map(|(ax, ay)| ay.atan2(ax)).unwrap_or(0.0);
    // The fork's tine row is its y axis; roll γ turns it onto the major axis.
    let roll = wrap_half_turn(theta - std::f64::consts::FRAC_PI_2);
    Ok(Skewering {
        point: p,
        roll,
        elongation: m.elongation,
    })
}
