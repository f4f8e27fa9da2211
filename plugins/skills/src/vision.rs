//! Classical image processing for the skills: plate and food segmentation in the
//! overhead RGB-D frame, image moments, the wrist camera's tines and food, and the
//! post-contact crop. Pure functions on pixel slices, so they are tested without a camera.
//!
//! Images are row-major, 8-bit RGB (`H×W×3`); depth images are metres along the optical
//! axis (`H×W`), with 0 or a non-finite value where the sensor has none.

use nalgebra::{Isometry3, Point3};
use tines_sdk::geometry::{deproject, project};
use tines_sdk::services::Intrinsics;

/// A borrowed RGB image.
#[derive(Clone, Copy)]
pub struct Rgb<'a> {
    pub w: usize,
    pub h: usize,
    pub data: &'a [u8],
}

impl<'a> Rgb<'a> {
    pub fn new(w: usize, h: usize, data: &'a [u8]) -> Result<Self, String> {
        if data.len() != w * h * 3 {
            return Err(format!(
                "RGB image of {w}x{h} needs {} bytes, got {}",
                w * h * 3,
                data.len()
            ));
        }
        Ok(Rgb { w, h, data })
    }

    pub fn px(&self, i: usize) -> [u8; 3] {
        [self.data[3 * i], self.data[3 * i + 1], self.data[3 * i + 2]]
    }
}

/// Saturation and value (HSV), both in [0, 1].
pub fn sat_val(p: [u8; 3]) -> (f32, f32) {
    let mx = p[0].max(p[1]).max(p[2]) as f32;
    let mn = p[0].min(p[1]).min(p[2]) as f32;
    let v = mx / 255.0;
    let s = if mx > 0.0 { (mx - mn) / mx } else { 0.0 };
    (s, v)
}

/// Hue in degrees [0, 360).
pub fn hue(p: [u8; 3]) -> f32 {
    let (r, g, b) = (p[0] as f32, p[1] as f32, p[2] as f32);
    let mx = r.max(g).max(b);
    let mn = r.min(g).min(b);
    let d = mx - mn;
    if d <= 0.0 {
        return 0.0;
    }
    let h = if mx == r {
        60.0 * (((g - b) / d) % 6.0)
    } else if mx == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    if h < 0.0 {
        h + 360.0
    } else {
        h
    }
}

/// Camera geometry of a frame, for deprojection.
#[derive(Clone, Copy)]
pub struct Geometry<'a> {
    pub depth: &'a [f32],
    pub k: Intrinsics,
    pub cam_to_robot: Isometry3<f64>,
}

impl Geometry<'_> {
    /// The robot-frame point at pixel index `i` (of a `w`-wide image), if depth is valid.
    pub fn point(&self, i: usize, w: usize) -> Option<Point3<f64>> {
        let z = *self.depth.get(i)? as f64;
        deproject(
            &self.k,
            &self.cam_to_robot,
            (i % w) as f64 + 0.5,
            (i / w) as f64 + 0.5,
            z,
        )
    }

    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64, f64)> {
        project(&self.k, &self.cam_to_robot, p)
    }
}

/// Segmentation thresholds (the node ports of `Detect` and `SkeweringPose`).
#[derive(Clone, Copy, Debug)]
pub struct SegParams {
    /// Plate pixels: value at least this ...
    pub plate_v_min: f32,
    /// ... and saturation at most this.
    pub plate_s_max: f32,
    /// Food by colour: saturation above the plate's median saturation plus this.
    pub food_s_margin: f32,
    /// Food by depth: height above the plate's surface above this (m) ...
    pub min_height: f64,
    /// ... and anything higher than this (the fork, the arm) is never food (m).
    pub max_height: f64,
    /// Fraction of the visible plate radius (rim included) searched for food by colour.
    pub search_fraction: f64,
    /// Fraction of the visible plate radius where depth alone marks food (inside the rim).
    pub flat_fraction: f64,
    /// Connected components smaller than this are dropped (px).
    pub min_area: usize,
}

impl Default for SegParams {
    fn default() -> Self {
        SegParams {
            plate_v_min: 0.55,
            plate_s_max: 0.12,
            food_s_margin: 0.1,
            min_height: 0.003,
            max_height: 0.06,
            search_fraction: 0.95,
            flat_fraction: 0.76,
            min_area: 60,
        }
    }
}

/// The plate and the food mask of an overhead frame.
pub struct Scene {
    pub w: usize,
    pub h: usize,
    pub food: Vec<bool>,
    /// Visible plate disc in pixels (centre u, v and radius, rim included).
    pub plate_px: (f64, f64, f64),
    /// Plate surface height in the robot frame (m), when depth was given.
    pub plate_z: Option<f64>,
}

/// Finds the plate (the largest bright, low-saturation region) and marks food: pixels on
/// it whose colour is more saturated than the plate, or (with depth) that stand above
/// its surface; pixels far above the plate (the fork) are never food.
pub fn segment(img: &Rgb, geo: Option<&Geometry>, p: &SegParams) -> Result<Scene, String> {
    let (w, h) = (img.w, img.h);
    let n = w * h;
    let mut sat = vec![0f32; n];
    let mut plate_like = vec![false; n];
    for i in 0..n {
        let (s, v) = sat_val(img.px(i));
        sat[i] = s;
        plate_like[i] = v >= p.plate_v_min && s <= p.plate_s_max;
    }
    let comps = components(&plate_like, w, h, 1);
    let Some(plate) = comps.iter().max_by_key(|c| c.area) else {
        return Err("no plate in view (no bright low-saturation region)".into());
    };
    if plate.area < n / 50 {
        return Err(format!(
            "no plate in view: the largest bright low-saturation region has only {} px",
            plate.area
        ));
    }
    let [u0, v0, u1, v1] = plate.bbox;
    let (pcu, pcv) = ((u0 + u1) as f64 / 2.0 + 0.5, (v0 + v1) as f64 / 2.0 + 0.5);
    let pr = ((u1 - u0) as f64 + (v1 - v0) as f64) / 4.0 + 0.5;
    let mut plate_s: Vec<f32> = plate.pixels.iter().map(|&i| sat[i as usize]).collect();
    let s_med = median_f32(&mut plate_s).unwrap_or(0.0);
    let s_min = s_med + p.food_s_margin;
    // Plate surface height: median height of plate pixels inside the flat part.
    let plate_z = geo.and_then(|g| {
        let mut zs: Vec<f64> = plate
            .pixels
            .iter()
            .step_by(3)
            .filter(|&&i| {
                let (du, dv) = ((i as usize % w) as f64 - pcu, (i as usize / w) as f64 - pcv);
                du * du + dv * dv < (p.flat_fraction * pr).powi(2)
            })
            .filter_map(|&i| g.point(i as usize, w).map(|q| q.z))
            .collect();
        median_f64(&mut zs)
    });
    let mut food = vec![false; n];
    let (rs2, rf2) = (
        (p.search_fraction * pr).powi(2),
        (p.flat_fraction * pr).powi(2),
    );
    for (i, f) in food.iter_mut().enumerate() {
        let (du, dv) = ((i % w) as f64 + 0.5 - pcu, (i / w) as f64 + 0.5 - pcv);
        let r2 = du * du + dv * dv;
        if r2 > rs2 {
            continue;
        }
        let (_, v) = sat_val(img.px(i));
        let mut is_food = sat[i] >= s_min && v > 0.08;
        if let (Some(g), Some(pz)) = (geo, plate_z) {
            if let Some(q) = g.point(i, w) {
                let height = q.z - pz;
                if height > p.max_height {
                    is_food = false;
                } else if r2 < rf2 && height > p.min_height {
                    is_food = true;
                }
            }
        }
        *f = is_food;
    }
    Ok(Scene {
        w,
        h,
        food,
        plate_px: (pcu, pcv, pr),
        plate_z,
    })
}

/// One connected region.
#[derive(Clone, Debug)]
pub struct Blob {
    /// Pixel indices.
    pub pixels: Vec<u32>,
    pub area: usize,
    /// [u_min, v_min, u_max, v_max], inclusive.
    pub bbox: [usize; 4],
}

/// 4-connected components of `mask` with at least `min_area` pixels.
pub fn components(mask: &[bool], w: usize, h: usize, min_area: usize) -> Vec<Blob> {
    let mut seen = vec![false; mask.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut pixels = Vec::new();
        let mut bbox = [usize::MAX, usize::MAX, 0, 0];
        while let Some(i) = stack.pop() {
            pixels.push(i as u32);
            let (u, v) = (i % w, i / w);
            bbox = [
                bbox[0].min(u),
                bbox[1].min(v),
                bbox[2].max(u),
                bbox[3].max(v),
            ];
            let mut visit = |j: usize| {
                if mask[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if u > 0 {
                visit(i - 1);
            }
            if u + 1 < w {
                visit(i + 1);
            }
            if v > 0 {
                visit(i - w);
            }
            if v + 1 < h {
                visit(i + w);
            }
        }
        if pixels.len() >= min_area {
            out.push(Blob {
                area: pixels.len(),
                pixels,
                bbox,
            });
        }
    }
    out
}

/// Image moments of a pixel set: centroid, major-axis angle (rad, image axes: u right,
/// v down, angle from +u towards +v) and elongation (sqrt of the eigenvalue ratio, ≥ 1).
#[derive(Clone, Copy, Debug)]
pub struct Moments {
    pub cu: f64,
    pub cv: f64,
    pub angle: f64,
    pub elongation: f64,
}

pub fn moments(pixels: &[u32], w: usize) -> Option<Moments> {
    if pixels.is_empty() {
        return None;
    }
    let n = pixels.len() as f64;
    let (mut su, mut sv) = (0.0, 0.0);
    for &i in pixels {
        su += (i as usize % w) as f64 + 0.5;
        sv += (i as usize / w) as f64 + 0.5;
    }
    let (cu, cv) = (su / n, sv / n);
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for &i in pixels {
        let du = (i as usize % w) as f64 + 0.5 - cu;
        let dv = (i as usize / w) as f64 + 0.5 - cv;
        a += du * du;
        b += du * dv;
        c += dv * dv;
    }
    let (a, b, c) = (a / n, b / n, c / n);
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    let tr = a + c;
    let disc = ((a - c) * (a - c) / 4.0 + b * b).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(1e-9));
    Some(Moments {
        cu,
        cv,
        angle,
        elongation: (l1 / l2).sqrt(),
    })
}

/// A detection as Detect writes it: see the crate docs for the list layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    pub bbox: [f64; 4],
    pub score: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Detection {
    pub fn to_vec(&self) -> Vec<f64> {
        vec![
            self.bbox[0],
            self.bbox[1],
            self.bbox[2],
            self.bbox[3],
            self.score,
            self.cx,
            self.cy,
        ]
    }

    pub fn from_slice(v: &[f64]) -> Result<Self, String> {
        if v.len() < 4 {
            return Err(format!(
                "a detection is [u_min, v_min, u_max, v_max, score, cx, cy]; got {} numbers",
                v.len()
            ));
        }
        let bbox = [v[0], v[1], v[2], v[3]];
        let score = v.get(4).copied().unwrap_or(1.0);
        let cx = v.get(5).copied().unwrap_or((v[0] + v[2]) / 2.0);
        let cy = v.get(6).copied().unwrap_or((v[1] + v[3]) / 2.0);
        Ok(Detection {
            bbox,
            score,
            cx,
            cy,
        })
    }
}

/// Food items: the food mask's components, largest first. The score is the fraction of
/// the box the item fills (a compact blob scores high, a stray sliver low).
pub fn detect(scene: &Scene, min_area: usize) -> Vec<Detection> {
    let mut blobs = components(&scene.food, scene.w, scene.h, min_area);
    blobs.sort_by_key(|b| std::cmp::Reverse(b.area));
    blobs
        .iter()
        .filter_map(|b| {
            let m = moments(&b.pixels, scene.w)?;
            let [u0, v0, u1, v1] = b.bbox;
            let box_area = ((u1 - u0 + 1) * (v1 - v0 + 1)) as f64;
            Some(Detection {
                bbox: [u0 as f64, v0 as f64, u1 as f64 + 1.0, v1 as f64 + 1.0],
                score: (b.area as f64 / box_area).min(1.0),
                cx: m.cu,
                cy: m.cv,
            })
        })
        .collect()
}

/// The food blob of `scene` that overlaps the detection's box most, clipped to the box.
pub fn item_pixels(scene: &Scene, det: &Detection) -> Vec<u32> {
    let w = scene.w;
    let clip = |x: f64, hi: usize| (x.max(0.0) as usize).min(hi);
    let (u0, v0) = (clip(det.bbox[0], w), clip(det.bbox[1], scene.h));
    let (u1, v1) = (clip(det.bbox[2], w), clip(det.bbox[3], scene.h));
    let mut mask = vec![false; scene.food.len()];
    for v in v0..v1 {
        for u in u0..u1 {
            let i = v * w + u;
            mask[i] = scene.food[i];
        }
    }
    let blobs = components(&mask, w, scene.h, 1);
    blobs
        .into_iter()
        .max_by_key(|b| b.area)
        .map(|b| b.pixels)
        .unwrap_or_default()
}

/// The pixel of `pixels` nearest (u, v).
pub fn nearest_pixel(pixels: &[u32], w: usize, u: f64, v: f64) -> Option<u32> {
    pixels.iter().copied().min_by(|&a, &b| {
        let d = |i: u32| {
            ((i as usize % w) as f64 + 0.5 - u).powi(2)
                + ((i as usize / w) as f64 + 0.5 - v).powi(2)
        };
        d(a).total_cmp(&d(b))
    })
}

/// Median of the valid depths in a (2r+1)² window around pixel i that are also in `keep`.
pub fn depth_around(
    depth: &[f32],
    w: usize,
    h: usize,
    i: usize,
    r: usize,
    keep: Option<&[bool]>,
) -> Option<f64> {
    let (u, v) = (i % w, i / w);
    let mut zs = Vec::new();
    for y in v.saturating_sub(r)..(v + r + 1).min(h) {
        for x in u.saturating_sub(r)..(u + r + 1).min(w) {
            let j = y * w + x;
            let z = depth[j];
            if z.is_finite() && z > 0.0 && keep.is_none_or(|k| k[j]) {
                zs.push(z as f64);
            }
        }
    }
    median_f64(&mut zs)
}

pub fn median_f64(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

fn median_f32(v: &mut [f32]) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

/// A square crop `[x0, y0, size]` of an RGB image resized (nearest neighbour) to
/// `out`×`out`. Parts outside the image are black.
pub fn crop_resize(img: &Rgb, x0: usize, y0: usize, size: usize, out: usize) -> Vec<u8> {
    let mut o = vec![0u8; out * out * 3];
    for y in 0..out {
        for x in 0..out {
            let sx = x0 + x * size / out;
            let sy = y0 + y * size / out;
            if sx < img.w && sy < img.h {
                let s = 3 * (sy * img.w + sx);
                o[3 * (y * out + x)..3 * (y * out + x) + 3].copy_from_slice(&img.data[s..s + 3]);
            }
        }
    }
    o
}

/// The fork's tine tips in a wrist image: pixels nearer than `near` metres that are
/// steel-coloured (low saturation); of their connected regions, the nearest to the camera
/// (the fork is nearer than anything under it: a pale item or the white plate can also
/// pass the colour and distance tests); the tips are that region's lowest rows (the
/// camera's up is the handle). Returns the tip midpoint pixel (u, v) and its depth.
pub fn tine_tips(img: &Rgb, depth: &[f32], near: f32, steel_s_max: f32) -> Option<(f64, f64, f64)> {
    let n = img.w * img.h;
    let mut mask = vec![false; n];
    for (i, m) in mask.iter_mut().enumerate() {
        let z = depth[i];
        let (s, v) = sat_val(img.px(i));
        *m = z.is_finite() && z > 0.0 && z < near && s <= steel_s_max && v > 0.2;
    }
    let blobs = components(&mask, img.w, img.h, 20);
    let median_depth = |b: &Blob| {
        let mut zs: Vec<f64> = b.pixels.iter().map(|&i| depth[i as usize] as f64).collect();
        median_f64(&mut zs).unwrap_or(f64::INFINITY)
    };
    let fork = blobs
        .iter()
        .min_by(|a, b| median_depth(a).total_cmp(&median_depth(b)))?;
    // Other regions as near as the fork's (a tine split off by a highlight) belong to it.
    let fork_depth = median_depth(fork);
    let pixels: Vec<u32> = blobs
        .iter()
        .filter(|b| median_depth(b) < fork_depth + 0.01)
        .flat_map(|b| b.pixels.iter().copied())
        .collect();
    let vmax = pixels.iter().map(|&i| i as usize / img.w).max()?;
    let tips: Vec<u32> = pixels
        .iter()
        .copied()
        .filter(|&i| i as usize / img.w + 3 >= vmax)
        .collect();
    let u = tips
        .iter()
        .map(|&i| (i as usize % img.w) as f64 + 0.5)
        .sum::<f64>()
        / tips.len() as f64;
    let v = tips
        .iter()
        .map(|&i| (i as usize / img.w) as f64 + 0.5)
        .sum::<f64>()
        / tips.len() as f64;
    let mut zs: Vec<f64> = tips.iter().map(|&i| depth[i as usize] as f64).collect();
    Some((u, v, median_f64(&mut zs)?))
}

/// Fraction of the pixels in `region` ([u0, v0, u1, v1), clipped) nearer than `near` m.
pub fn near_fraction(depth: &[f32], w: usize, h: usize, region: [usize; 4], near: f32) -> f64 {
    let (u0, v0, u1, v1) = (
        region[0].min(w),
        region[1].min(h),
        region[2].min(w),
        region[3].min(h),
    );
    let (mut k, mut n) = (0usize, 0usize);
    for v in v0..v1 {
        for u in u0..u1 {
            let z = depth[v * w + u];
            n += 1;
            if z.is_finite() && z > 0.0 && z < near {
                k += 1;
            }
        }
    }
    if n == 0 {
        0.0
    } else {
        k as f64 / n as f64
    }
}

/// Fraction of the pixels in `region` that differ from the reference image by more
/// than `tol` (sum of absolute channel differences).
pub fn changed_fraction(img: &Rgb, reference: &[u8], region: [usize; 4], tol: u32) -> f64 {
    let (u0, v0, u1, v1) = (
        region[0].min(img.w),
        region[1].min(img.h),
        region[2].min(img.w),
        region[3].min(img.h),
    );
    let (mut k, mut n) = (0usize, 0usize);
    for v in v0..v1 {
        for u in u0..u1 {
            let i = 3 * (v * img.w + u);
            let d: u32 = (0..3)
                .map(|c| (img.data[i + c] as i32 - reference[i + c] as i32).unsigned_abs())
                .sum();
            n += 1;
            if d > tol {
                k += 1;
            }
        }
    }
    if n == 0 {
        0.0
    } else {
        k as f64 / n as f64
    }
}

/// Appearance of an item for the SPANet baseline heuristic.
#[derive(Clone, Copy, Debug)]
pub struct Appearance {
    /// Mean saturation in [0, 1].
    pub saturation: f64,
    /// Mean value in [0, 1].
    pub value: f64,
    /// Standard deviation of the value inside the item (texture), in [0, 1].
    pub texture: f64,
    /// Major/minor axis ratio.
    pub elongation: f64,
    pub area: usize,
}

pub fn appearance(img: &Rgb, pixels: &[u32]) -> Option<Appearance> {
    let m = moments(pixels, img.w)?;
    let n = pixels.len() as f64;
    let (mut ss, mut sv, mut sv2) = (0.0, 0.0, 0.0);
    for &i in pixels {
        let (s, v) = sat_val(img.px(i as usize));
        ss += s as f64;
        sv += v as f64;
        sv2 += (v * v) as f64;
    }
    let mv = sv / n;
    Some(Appearance {
        saturation: ss / n,
        value: mv,
        texture: (sv2 / n - mv * mv).max(0.0).sqrt(),
        elongation: m.elongation,
        area: pixels.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100×80 picture: grey-brown table, white plate disc, a red bar and a green disc.
    fn picture() -> (usize, usize, Vec<u8>) {
        let (w, h) = (100, 80);
        let mut d = vec![0u8; w * h * 3];
        for v in 0..h {
            for u in 0..w {
                let (fu, fv) = (u as f64 - 50.0, v as f64 - 40.0);
                let mut c = [110, 80, 50];
                if fu * fu + fv * fv < 35.0 * 35.0 {
                    c = [235, 235, 230];
                }
                if (30..50).contains(&u) && (30..36).contains(&v) {
                    c = [200, 40, 30];
                }
                if (u as f64 - 62.0).powi(2) + (v as f64 - 50.0).powi(2) < 36.0 {
                    c = [40, 140, 40];
                }
                d[3 * (v * w + u)..3 * (v * w + u) + 3].copy_from_slice(&c);
            }
        }
        (w, h, d)
    }

    #[test]
    fn segments_two_items_on_a_plate() {
        let (w, h, d) = picture();
        let img = Rgb::new(w, h, &d).unwrap();
        let s = segment(
            &img,
            None,
            &SegParams {
                min_area: 10,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(
            (s.plate_px.0 - 50.0).abs() < 2.0 && (s.plate_px.2 - 35.0).abs() < 2.0,
            "{:?}",
            s.plate_px
        );
        let dets = detect(&s, 10);
        assert_eq!(dets.len(), 2, "{dets:?}");
        assert_eq!(dets[0].bbox, [30.0, 30.0, 50.0, 36.0]);
        let bar = item_pixels(&s, &dets[0]);
        let m = moments(&bar, w).unwrap();
        assert!(m.angle.abs() < 1e-6 && m.elongation > 3.0, "{m:?}");
    }

    #[test]
    fn moments_find_a_diagonal_axis() {
        let w = 20;
        let px: Vec<u32> = (0..10).map(|k| (k * w + k) as u32).collect();
        let m = moments(&px, w).unwrap();
        assert!(
            (m.angle - std::f64::consts::FRAC_PI_4).abs() < 1e-9,
            "{m:?}"
        );
    }

    #[test]
    fn crop_resizes_to_the_output_size() {
        let (w, h, d) = picture();
        let img = Rgb::new(w, h, &d).unwrap();
        let c = crop_resize(&img, 10, 10, 40, 20);
        assert_eq!(c.len(), 20 * 20 * 3);
        assert_eq!(&c[0..3], &d[3 * (10 * w + 10)..3 * (10 * w + 10) + 3]);
    }

    #[test]
    fn detection_round_trips_through_a_list() {
        let d = Detection {
            bbox: [1.0, 2.0, 3.0, 4.0],
            score: 0.5,
            cx: 2.0,
            cy: 3.0,
        };
        assert_eq!(Detection::from_slice(&d.to_vec()).unwrap(), d);
        assert!(Detection::from_slice(&[1.0]).is_err());
    }
}
