//! Camera frames and the pixel work shared by the ONNX perception nodes: copying a frame
//! out of the camera, RGB → float CHW planes, square crops and resizes, heatmap argmax,
//! non-maximum suppression, depth look-ups and the image-axis → fork-roll conversion.
//! Pure functions on slices, so they are unit-tested directly.

/// A frame copied out of the camera (the SDK's [`Snapshot`](tines_sdk::services::Snapshot)).
pub use tines_sdk::services::Snapshot as Shot;
// One definition of the pose and list encodings for every plugin, in the SDK.
pub use tines_feeding::fork::{pose_with_roll, roll_of, wrap_half_turn};

/// A square region of an image, in source pixels: left, top, side (may extend past the
/// image; what lies outside reads as black).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Square {
    pub x0: f64,
    pub y0: f64,
    pub side: f64,
}

impl Square {
    /// Source pixel coordinates (continuous) of the centre of output pixel (i, j) of an
    /// `out`-sided resize of this square.
    pub fn to_source(&self, col: f64, row: f64, out: usize) -> (f64, f64) {
        let s = self.side / out as f64;
        (self.x0 + (col + 0.5) * s, self.y0 + (row + 0.5) * s)
    }
}

/// The `out_w`×`out_h` resize (nearest neighbour, sampled at pixel centres) of the region
/// `[x0, x0 + rw) × [y0, y0 + rh)` of an RGB image, as float planes `[3, out_h, out_w]` in
/// [0, 1], RGB order. Pixels outside the image are 0.
#[allow(clippy::too_many_arguments)]
pub fn region_to_chw(
    rgb: &[u8],
    w: usize,
    h: usize,
    x0: f64,
    y0: f64,
    rw: f64,
    rh: f64,
    out_w: usize,
    out_h: usize,
) -> Vec<f32> {
    let n = out_w * out_h;
    let mut out = vec![0.0f32; 3 * n];
    let (sx, sy) = (rw / out_w as f64, rh / out_h as f64);
    for row in 0..out_h {
        let v = (y0 + (row as f64 + 0.5) * sy).floor();
        if v < 0.0 || v >= h as f64 {
            continue;
        }
        for col in 0..out_w {
            let u = (x0 + (col as f64 + 0.5) * sx).floor();
            if u < 0.0 || u >= w as f64 {
                continue;
            }
            let s = 3 * (v as usize * w + u as usize);
            let o = row * out_w + col;
            out[o] = rgb[s] as f32 / 255.0;
            out[n + o] = rgb[s + 1] as f32 / 255.0;
            out[2 * n + o] = rgb[s + 2] as f32 / 255.0;
        }
    }
    out
}

/// Index of the largest value of `plane` (the first one on a tie); NaN never wins.
pub fn argmax(plane: &[f32]) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, &v) in plane.iter().enumerate() {
        if v.is_finite() && best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

/// Intersection over union of two boxes `[u_min, v_min, u_max, v_max]`.
pub fn iou(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let area = |r: &[f64; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let union = area(a) + area(b) - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// Greedy non-maximum suppression: boxes with `score ≥ min_score`, highest score first;
/// a box overlapping a kept one by IoU above `max_iou` is dropped. Degenerate boxes
/// (non-finite, or no area) are dropped. Returns `(box, score)`, best first.
pub fn nms(
    boxes: &[[f64; 4]],
    scores: &[f64],
    min_score: f64,
    max_iou: f64,
) -> Vec<([f64; 4], f64)> {
    let mut cand: Vec<([f64; 4], f64)> = boxes
        .iter()
        .zip(scores)
        .filter(|(b, &s)| {
            s.is_finite()
                && s >= min_score
                && b.iter().all(|x| x.is_finite())
                && b[2] > b[0]
                && b[3] > b[1]
        })
        .map(|(b, &s)| (*b, s))
        .collect();
    cand.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut kept: Vec<([f64; 4], f64)> = Vec::new();
    for c in cand {
        if kept.iter().all(|k| iou(&k.0, &c.0) <= max_iou) {
            kept.push(c);
        }
    }
    kept
}

/// Median of the valid depths (finite, > 0, and below `below` when given) in the
/// (2r+1)² window around pixel (u, v).
pub fn depth_near(
    depth: &[f32],
    w: usize,
    h: usize,
    u: usize,
    v: usize,
    r: usize,
    below: Option<f32>,
) -> Option<f64> {
    let mut zs = Vec::new();
    for y in v.saturating_sub(r)..(v + r + 1).min(h) {
        for x in u.saturating_sub(r)..(u + r + 1).min(w) {
            let z = depth[y * w + x];
            if z.is_finite() && z > 0.0 && below.is_none_or(|b| z < b) {
                zs.push(z as f64);
            }
        }
    }
    if zs.is_empty() {
        return None;
    }
    zs.sort_by(f64::total_cmp);
    Some(zs[zs.len() / 2])
}

/// The fork roll γ̂ that lays the tine row (the fork's y axis) along an item axis seen at
/// `angle` (radians, from the image's u axis towards v) at pixel (u, v) with depth z:
/// a point 5 px along the axis is deprojected, as the classical SkeweringPose does.
pub fn roll_from_image_axis(shot: &Shot, u: f64, v: f64, z: f64, angle: f64) -> Option<f64> {
    let p = shot.deproject(u, v, z)?;
    let q = shot.deproject(u + 5.0 * angle.cos(), v + 5.0 * angle.sin(), z)?;
    let theta = (q.y - p.y).atan2(q.x - p.x);
    Some(wrap_half_turn(theta - std::f64::consts::FRAC_PI_2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nms_thresholds_and_suppresses() {
        let boxes = [
            [10.0, 10.0, 50.0, 50.0],
            [12.0, 12.0, 52.0, 52.0],
            [0.0, 0.0, 10.0, 10.0],
            [100.0, 100.0, 120.0, 130.0],
            [5.0, 5.0, 5.0, 9.0],
        ];
        let scores = [0.8, 0.9, 0.05, 0.6, 0.99];
        let kept = nms(&boxes, &scores, 0.5, 0.5);
        assert_eq!(kept.len(), 2);
        assert_eq!(kept[0], ([12.0, 12.0, 52.0, 52.0], 0.9));
        assert_eq!(kept[1].0, [100.0, 100.0, 120.0, 130.0]);
        assert!((iou(&boxes[0], &boxes[0]) - 1.0).abs() < 1e-12);
        assert_eq!(iou(&boxes[0], &boxes[3]), 0.0);
    }

    #[test]
    fn argmax_skips_nan_and_takes_the_first_tie() {
        assert_eq!(argmax(&[0.0, f32::NAN, 3.0, 3.0, -1.0]), Some(2));
        assert_eq!(argmax(&[f32::NAN]), None);
    }

    #[test]
    fn region_resize_maps_pixel_centres() {
        // 4×2 image, pixel (u, v) has R = 10u + v.
        let (w, h) = (4, 2);
        let mut rgb = vec![0u8; w * h * 3];
        for v in 0..h {
            for u in 0..w {
                rgb[3 * (v * w + u)] = (10 * u + v) as u8;
            }
        }
        // Region [2, 4) × [0, 2) to 2×2: exactly the right half.
        let p = region_to_chw(&rgb, w, h, 2.0, 0.0, 2.0, 2.0, 2, 2);
        assert_eq!(
            &p[..4],
            &[20.0 / 255.0, 30.0 / 255.0, 21.0 / 255.0, 31.0 / 255.0]
        );
        // Outside the image is black.
        let p = region_to_chw(&rgb, w, h, 3.0, 1.0, 2.0, 2.0, 2, 2);
        assert_eq!(&p[..4], &[31.0 / 255.0, 0.0, 0.0, 0.0]);
        let sq = Square {
            x0: 10.0,
            y0: 20.0,
            side: 100.0,
        };
        assert_eq!(sq.to_source(0.0, 0.0, 50), (11.0, 21.0));
    }

    #[test]
    fn half_turns_wrap_and_rolls_round_trip() {
        use std::f64::consts::PI;
        assert!((wrap_half_turn(0.75 * PI) + 0.25 * PI).abs() < 1e-12);
        assert!((roll_of(&pose_with_roll([0.0; 3], 0.4)) - 0.4).abs() < 1e-12);
    }
}
