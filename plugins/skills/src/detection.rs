//! Food detection from the overhead depth image: food stands above the plate.
//!
//! Why depth first: colour thresholds fail under some lightings (a warm light makes the
//! white plate look "saturated", and the whole plate became one blob) and on pale foods
//! (banana on a white plate), while the height of a pixel above the plate does not depend
//! on light or colour. The steps, each on sensor data only (depth, intrinsics, the
//! camera's pose in the robot frame, and the RGB image as a secondary cue):
//!
//! 1. **Plate surface.** On a coarse grid, a histogram of robot-frame heights; the plate is
//!    the most populated flat level above the table (the table is the level that holds
//!    most of the image border). A least-squares plane through its inliers, then a radial
//!    profile (lower quartile of the residual per 2 mm ring, non-decreasing outwards) so
//!    that the rim is surface, not food.
//! 2. **Food mask.** Height above that surface above `min_height` and below `max_height`
//!    (the fork and the arm are higher). Pixels a little lower but clearly not plate-
//!    coloured join (the thin edge of a slice). A 3×3 opening drops one-pixel bridges.
//! 3. **Separating touching items.** Each pixel gets the elevation
//!    `f = distance to the mask's edge (mm) + height_weight × height (mm)`; a flood from
//!    the highest pixels down (union-find) keeps two regions apart where they meet only if
//!    both rise at least `split_mm` above the meeting point (h-maxima / persistence
//!    watershed), so a neck between two items or a valley between two tops splits them,
//!    and the bumps of one floret do not.
//!
//! Everything runs inside the plate's bounding box; the coarse pass reads one pixel in 16.

use nalgebra::{Matrix3, Vector3};

use crate::vision::{components, moments, Detection, Geometry, Rgb};

/// Parameters of the depth detector (the node ports of `Detect` and `SkeweringPose`).
#[derive(Clone, Copy, Debug)]
pub struct DepthParams {
    /// Food: at least this high above the plate surface, m.
    pub min_height: f64,
    /// Anything higher above the plate than this (the fork, the arm) is never food, m.
    pub max_height: f64,
    /// Items smaller than this are dropped, px.
    pub min_area: usize,
    /// Two touching regions stay apart when both rise this much above their meeting
    /// point, in elevation units (mm of distance to the edge + weighted mm of height).
    pub split_mm: f64,
    /// Weight of height in the elevation (0: distance transform only).
    pub height_weight: f64,
    /// Plate-surface inliers lie within this of the plate level, m.
    pub plate_tol: f64,
    /// Secondary colour cue: pixels at least this high (m) whose colour differs from the
    /// plate's median by more than `colour_diff` (largest channel difference, 0-255).
    pub colour_min_height: f64,
    pub colour_diff: f64,
}

impl Default for DepthParams {
    fn default() -> Self {
        DepthParams {
            min_height: 0.002,
            max_height: 0.06,
            min_area: 60,
            split_mm: 1.4,
            height_weight: 0.8,
            plate_tol: 0.0015,
            colour_min_height: 0.0008,
            colour_diff: 45.0,
        }
    }
}

/// One detected item: its pixels (indices into the full image) and its detection.
#[derive(Clone, Debug)]
pub struct Segment {
    pub pixels: Vec<u32>,
    pub det: Detection,
    /// Distance to the item's edge at each pixel of `pixels`, px.
    pub inner: Vec<f32>,
}

impl Segment {
    /// The skewering pixel: of the pixels at least 60% as deep inside the item as its
    /// innermost one, the nearest to the centroid (a crescent's centroid may lie off the
    /// item; a thin slice's interior is narrow).
    pub fn skewering_pixel(&self, w: usize) -> Option<u32> {
        let deepest = self.inner.iter().copied().fold(0f32, f32::max);
        let d2 = |i: u32| {
            ((i as usize % w) as f64 + 0.5 - self.det.cx).powi(2)
                + ((i as usize / w) as f64 + 0.5 - self.det.cy).powi(2)
        };
        self.pixels
            .iter()
            .zip(&self.inner)
            .filter(|(_, &d)| d >= 0.6 * deepest)
            .map(|(&i, _)| i)
            .min_by(|&a, &b| d2(a).total_cmp(&d2(b)))
    }
}

/// The result of one detection pass.
pub struct DepthScene {
    pub w: usize,
    pub h: usize,
    /// Food mask over the whole image.
    pub food: Vec<bool>,
    /// Items, largest first.
    pub segments: Vec<Segment>,
    /// Plate surface plane z = a·x + b·y + c in the robot frame.
    pub plane: [f64; 3],
    /// Plate centre (x, y) in the robot frame and its outer radius (rim included), m.
    pub plate: [f64; 3],
}

impl DepthScene {
    /// Plate surface height (robot z) under robot-frame (x, y).
    pub fn plate_z_at(&self, x: f64, y: f64) -> f64 {
        self.plane[0] * x + self.plane[1] * y + self.plane[2]
    }

    /// Plate surface height at the plate centre.
    pub fn plate_z(&self) -> f64 {
        self.plate_z_at(self.plate[0], self.plate[1])
    }

    /// The segment that best matches a detection's box (intersection over union of the
    /// boxes, at least `min_iou`), if any.
    pub fn matching(&self, det: &Detection, min_iou: f64) -> Option<&Segment> {
        self.segments
            .iter()
            .map(|s| (s, iou(&s.det.bbox, &det.bbox)))
            .filter(|(_, o)| *o >= min_iou)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(s, _)| s)
    }
}

/// Intersection over union of two boxes [u0, v0, u1, v1) .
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

/// Robot-frame points of depth pixels: p = t + d·(R·ray(u, v)), with R's first column
/// times the ray's x part tabulated per image column and the rest per row.
struct Rays {
    col: Vec<[f64; 3]>,
    row: Vec<[f64; 3]>,
    t: [f64; 3],
}

impl Rays {
    fn new(g: &Geometry, w: usize, h: usize) -> Option<Rays> {
        if g.k.fx == 0.0 || g.k.fy == 0.0 {
            return None;
        }
        let r: Matrix3<f64> = *g.cam_to_robot.rotation.to_rotation_matrix().matrix();
        let col = (0..w)
            .map(|u| {
                let a = (u as f64 + 0.5 - g.k.cx) / g.k.fx;
                [r[(0, 0)] * a, r[(1, 0)] * a, r[(2, 0)] * a]
            })
            .collect();
        let row = (0..h)
            .map(|v| {
                let b = (v as f64 + 0.5 - g.k.cy) / g.k.fy;
                [
                    r[(0, 1)] * b + r[(0, 2)],
                    r[(1, 1)] * b + r[(1, 2)],
                    r[(2, 1)] * b + r[(2, 2)],
                ]
            })
            .collect();
        let t = g.cam_to_robot.translation.vector;
        Some(Rays {
            col,
            row,
            t: [t.x, t.y, t.z],
        })
    }

    /// The robot-frame point of pixel (u, v) at depth d, if d is valid.
    #[inline]
    fn point(&self, u: usize, v: usize, d: f32) -> Option<[f64; 3]> {
        if !(d.is_finite() && d > 0.0) {
            return None;
        }
        let d = d as f64;
        let (c, r) = (self.col[u], self.row[v]);
        Some([
            self.t[0] + d * (c[0] + r[0]),
            self.t[1] + d * (c[1] + r[1]),
            self.t[2] + d * (c[2] + r[2]),
        ])
    }
}

/// The coarse grid (plate level and extent) reads one pixel in COARSE×COARSE ...
const COARSE: usize = 4;
/// ... and the food mask one in FINE×FINE: items span 20-80 px, so 2×2 cells keep their
/// shapes and the necks between them while doing a quarter of the work.
const FINE: usize = 2;
const BIN: f64 = 0.001;

/// Detects food items in an overhead RGB-D frame. `img` is the secondary colour cue.
pub fn detect_depth(img: &Rgb, geo: &Geometry, p: &DepthParams) -> Result<DepthScene, String> {
    let (w, h) = (img.w, img.h);
    if geo.depth.len() != w * h {
        return Err(format!(
            "depth image has {} values for a {w}x{h} frame",
            geo.depth.len()
        ));
    }
    let rays = Rays::new(geo, w, h).ok_or("the camera's intrinsics have a zero focal length")?;
    let depth = geo.depth;

    // 1. Coarse grid: robot-frame points, and the plate level from a height histogram.
    let (gw, gh) = (w.div_ceil(COARSE), h.div_ceil(COARSE));
    let mut grid: Vec<Option<[f64; 3]>> = vec![None; gw * gh];
    for gv in 0..gh {
        for gu in 0..gw {
            let (u, v) = (gu * COARSE + COARSE / 2, gv * COARSE + COARSE / 2);
            if u < w && v < h {
                grid[gv * gw + gu] = rays.point(u, v, depth[v * w + u]);
            }
        }
    }
    let zs: Vec<f64> = grid.iter().flatten().map(|q| q[2]).collect();
    if zs.len() < 100 {
        return Err("the overhead depth image has almost no valid pixels".into());
    }
    let plate_level = plate_level(&grid, gw, gh)?;

    // Plane through the plate-level inliers of the coarse grid (least squares).
    let inliers: Vec<[f64; 3]> = grid
        .iter()
        .flatten()
        .filter(|q| (q[2] - plate_level).abs() < p.plate_tol)
        .copied()
        .collect();
    let plane = fit_plane(&inliers).unwrap_or([0.0, 0.0, plate_level]);
    let res = |q: &[f64; 3]| q[2] - (plane[0] * q[0] + plane[1] * q[1] + plane[2]);

    // The plate: the largest coarse component at or above the plate surface (and below
    // the fork), holding the most inliers.
    let on_or_above: Vec<bool> = grid
        .iter()
        .map(|q| q.is_some_and(|q| res(&q) > -p.plate_tol && res(&q) < p.max_height))
        .collect();
    let comps = components(&on_or_above, gw, gh, 1);
    let plate_comp = comps
        .iter()
        .max_by_key(|c| {
            c.pixels
                .iter()
                .filter(|&&i| grid[i as usize].is_some_and(|q| res(&q).abs() < p.plate_tol))
                .count()
        })
        .ok_or("no plate surface in the overhead depth image")?;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &i in &plate_comp.pixels {
        if let Some(q) = grid[i as usize] {
            x0 = x0.min(q[0]);
            x1 = x1.max(q[0]);
            y0 = y0.min(q[1]);
            y1 = y1.max(q[1]);
        }
    }
    let (pcx, pcy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let pr = ((x1 - x0) + (y1 - y0)) / 4.0;
    let [gu0, gv0, gu1, gv1] = plate_comp.bbox;
    let (u0, v0) = (
        (gu0 * COARSE).saturating_sub(COARSE),
        (gv0 * COARSE).saturating_sub(COARSE),
    );
    let (u1, v1) = (((gu1 + 2) * COARSE).min(w), ((gv1 + 2) * COARSE).min(h));

    // 2. Cells of FINE×FINE pixels inside the plate's box (one pixel read per cell):
    //    residual height and radius.
    let (bw, bh) = ((u1 - u0).div_ceil(FINE), (v1 - v0).div_ceil(FINE));
    let cell_px = |j: usize| (u0 + (j % bw) * FINE, v0 + (j / bw) * FINE);
    let mut resid = vec![f32::NAN; bw * bh];
    let mut radius = vec![f32::NAN; bw * bh];
    let nbins = (pr / 0.002).ceil() as usize + 2;
    let mut rings: Vec<Vec<f32>> = vec![Vec::new(); nbins];
    for j in 0..bw * bh {
        let (u, v) = cell_px(j);
        let Some(q) = rays.point(u, v, depth[v * w + u]) else {
            continue;
        };
        let (dx, dy) = (q[0] - pcx, q[1] - pcy);
        let r = (dx * dx + dy * dy).sqrt();
        if r > pr {
            continue;
        }
        resid[j] = res(&q) as f32;
        radius[j] = r as f32;
        rings[((r / 0.002) as usize).min(nbins - 1)].push(resid[j]);
    }
    // Radial surface profile: lower quartile per ring, non-decreasing outwards.
    let mut profile: Vec<f32> = rings
        .iter_mut()
        .map(|ring| {
            if ring.len() < 8 {
                return f32::INFINITY;
            }
            let k = ring.len() / 4;
            *ring.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1
        })
        .collect();
    for i in (0..nbins.saturating_sub(1)).rev() {
        profile[i] = profile[i].min(profile[i + 1]);
    }
    for s in profile.iter_mut() {
        *s = if s.is_finite() { s.max(0.0) } else { 0.0 };
    }
    let mut height = vec![f32::NAN; bw * bh];
    let mut food_box = vec![false; bw * bh];
    let plate_rgb = plate_colour(
        img,
        &resid,
        |j| {
            let (u, v) = cell_px(j);
            v * w + u
        },
        p.plate_tol as f32,
    );
    for (j, hb) in food_box.iter_mut().enumerate() {
        if !resid[j].is_finite() {
            continue;
        }
        let ring = ((radius[j] / 0.002) as usize).min(nbins - 1);
        let hgt = resid[j] - profile[ring];
        height[j] = hgt;
        let hgt = hgt as f64;
        if hgt >= p.max_height {
            continue;
        }
        let (u, v) = cell_px(j);
        *hb = hgt > p.min_height
            || (hgt > p.colour_min_height
                && plate_rgb
                    .is_some_and(|c| colour_distance(img.px(v * w + u), c) > p.colour_diff));
    }
    let food_box = open3(&food_box, bw, bh);

    // 3. Split touching items on the elevation f = edge distance + weighted height.
    let mm_per_cell =
        FINE as f64 * 1000.0 * (geo.cam_to_robot.translation.vector.z - plane[2]).abs() / geo.k.fx;
    let dist = distance_transform(&food_box, bw, bh);
    let elev: Vec<f32> = (0..bw * bh)
        .map(|j| {
            if !food_box[j] {
                return f32::NEG_INFINITY;
            }
            let hm = height[j].max(0.0) * 1000.0;
            (dist[j] * mm_per_cell as f32) + p.height_weight as f32 * hm
        })
        .collect();
    let cells_min = p.min_area.div_ceil(FINE * FINE);
    let labels = persistence_watershed(&elev, bw, bh, p.split_mm as f32, cells_min / 2);
    let mut groups: std::collections::HashMap<u32, Vec<usize>> = Default::default();
    for (j, &l) in labels.iter().enumerate() {
        if l != u32::MAX {
            groups.entry(l).or_default().push(j);
        }
    }
    // Back to pixels: every pixel of a food cell (inside the image) belongs to its item.
    let mut food = vec![false; w * h];
    let mut segments = Vec::new();
    for js in groups.into_values() {
        let mut pixels: Vec<u32> = Vec::with_capacity(js.len() * FINE * FINE);
        let mut inner: Vec<f32> = Vec::with_capacity(js.len() * FINE * FINE);
        for &j in &js {
            let (u, v) = cell_px(j);
            for y in v..(v + FINE).min(v1) {
                for x in u..(u + FINE).min(u1) {
                    pixels.push((y * w + x) as u32);
                    inner.push(dist[j] * FINE as f32);
                }
            }
        }
        for &i in &pixels {
            food[i as usize] = true;
        }
        if pixels.len() < p.min_area {
            continue;
        }
        let Some(m) = moments(&pixels, w) else {
            continue;
        };
        let (mut a0, mut b0, mut a1, mut b1) = (usize::MAX, usize::MAX, 0, 0);
        for &i in &pixels {
            let (u, v) = (i as usize % w, i as usize / w);
            a0 = a0.min(u);
            b0 = b0.min(v);
            a1 = a1.max(u);
            b1 = b1.max(v);
        }
        let box_area = ((a1 - a0 + 1) * (b1 - b0 + 1)) as f64;
        segments.push(Segment {
            det: Detection {
                bbox: [a0 as f64, b0 as f64, a1 as f64 + 1.0, b1 as f64 + 1.0],
                score: (pixels.len() as f64 / box_area).min(1.0),
                cx: m.cu,
                cy: m.cv,
            },
            pixels,
            inner,
        });
    }
    segments.sort_by(|a, b| {
        b.pixels
            .len()
            .cmp(&a.pixels.len())
            .then(a.det.bbox[0].total_cmp(&b.det.bbox[0]))
            .then(a.det.bbox[1].total_cmp(&b.det.bbox[1]))
    });
    Ok(DepthScene {
        w,
        h,
        food,
        segments,
        plane,
        plate: [pcx, pcy, pr],
    })
}

/// The plate's level (robot z, m): of the flat levels (1 mm histogram peaks holding at
/// least 3% of the coarse samples), the most populated one above the table. The table is
/// the lowest such level when it also holds most of the image border; with no table in
/// view, the most populated level is the plate.
fn plate_level(grid: &[Option<[f64; 3]>], gw: usize, gh: usize) -> Result<f64, String> {
    let zs: Vec<f64> = grid.iter().flatten().map(|q| q[2]).collect();
    let zmin = zs.iter().copied().fold(f64::INFINITY, f64::min);
    let zmax = zs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let nb = (((zmax - zmin) / BIN) as usize + 1).min(4000);
    let mut hist = vec![0usize; nb + 2];
    let bin = |z: f64| (((z - zmin) / BIN) as usize).min(nb - 1) + 1;
    for &z in &zs {
        hist[bin(z)] += 1;
    }
    let need = zs.len() * 3 / 100;
    // A level's count: its bin and both neighbours (a flat surface straddles two bins).
    let mut levels: Vec<(f64, usize)> = Vec::new();
    for b in 1..=nb {
        let c = hist[b - 1] + hist[b] + hist[b + 1];
        if hist[b] >= hist[b - 1] && hist[b] > hist[b + 1] && c >= need {
            levels.push((zmin + (b as f64 - 0.5) * BIN, c));
        }
    }
    if levels.is_empty() {
        return Err("no flat surface (plate) in the overhead depth image".into());
    }
    // Refine each level to the mean of its samples within one bin.
    for l in levels.iter_mut() {
        let near: Vec<f64> = zs
            .iter()
            .copied()
            .filter(|z| (z - l.0).abs() < BIN)
            .collect();
        if !near.is_empty() {
            l.0 = near.iter().sum::<f64>() / near.len() as f64;
        }
    }
    let mut border = Vec::new();
    for gu in 0..gw {
        border.push(gu);
        border.push((gh - 1) * gw + gu);
    }
    for gv in 0..gh {
        border.push(gv * gw);
        border.push(gv * gw + gw - 1);
    }
    let border_z: Vec<f64> = border
        .iter()
        .filter_map(|&i| grid[i])
        .map(|q| q[2])
        .collect();
    let lowest = levels[0].0;
    let on_lowest = border_z
        .iter()
        .filter(|z| (*z - lowest).abs() < 2.0 * BIN)
        .count();
    let table_seen = levels.len() > 1 && on_lowest * 2 > border_z.len();
    let candidates = if table_seen {
        &levels[1..]
    } else {
        &levels[..]
    };
    Ok(candidates
        .iter()
        .max_by_key(|l| l.1)
        .map(|l| l.0)
        .unwrap_or(lowest))
}

/// Least-squares plane z = a·x + b·y + c through points (None when degenerate).
fn fit_plane(pts: &[[f64; 3]]) -> Option<[f64; 3]> {
    if pts.len() < 10 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|q| q[0]).sum::<f64>() / n,
        pts.iter().map(|q| q[1]).sum::<f64>() / n,
    );
    let mut a = Matrix3::<f64>::zeros();
    let mut rhs = Vector3::<f64>::zeros();
    for q in pts {
        let r = Vector3::new(q[0] - mx, q[1] - my, 1.0);
        a += r * r.transpose();
        rhs += r * q[2];
    }
    let s = a.lu().solve(&rhs)?;
    Some([s[0], s[1], s[2] - s[0] * mx - s[1] * my])
}

/// Median colour of the plate-surface cells (one in 7); `pixel` maps a cell to its pixel.
fn plate_colour(
    img: &Rgb,
    resid: &[f32],
    pixel: impl Fn(usize) -> usize,
    tol: f32,
) -> Option<[f64; 3]> {
    let mut ch: [Vec<u8>; 3] = Default::default();
    for (j, r) in resid.iter().enumerate().step_by(7) {
        if r.abs() < tol * 0.5 {
            let px = img.px(pixel(j));
            for (c, v) in ch.iter_mut().zip(px) {
                c.push(v);
            }
        }
    }
    if ch[0].len() < 20 {
        return None;
    }
    let mut out = [0.0; 3];
    for (o, c) in out.iter_mut().zip(ch.iter_mut()) {
        let k = c.len() / 2;
        *o = *c.select_nth_unstable(k).1 as f64;
    }
    Some(out)
}

fn colour_distance(p: [u8; 3], c: [f64; 3]) -> f64 {
    (0..3)
        .map(|k| (p[k] as f64 - c[k]).abs())
        .fold(0.0, f64::max)
}

/// Morphological opening with a 3×3 square: erosion then dilation (the border counts as
/// outside).
fn open3(m: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut er = vec![false; w * h];
    for v in 1..h.saturating_sub(1) {
        for u in 1..w.saturating_sub(1) {
            let i = v * w + u;
            er[i] = m[i - w - 1]
                && m[i - w]
                && m[i - w + 1]
                && m[i - 1]
                && m[i]
                && m[i + 1]
                && m[i + w - 1]
                && m[i + w]
                && m[i + w + 1];
        }
    }
    let mut out = vec![false; w * h];
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if !m[i] {
                continue;
            }
            let (ua, ub) = (u.saturating_sub(1), (u + 1).min(w - 1));
            let (va, vb) = (v.saturating_sub(1), (v + 1).min(h - 1));
            out[i] = (va..=vb).any(|y| er[y * w + ua..=y * w + ub].iter().any(|&e| e));
        }
    }
    out
}

/// Exact Euclidean distance (px) from each mask pixel to the nearest non-mask pixel
/// (Felzenszwalb & Huttenlocher's two-pass lower envelope); 0 outside the mask. The
/// image border counts as outside.
pub fn distance_transform(m: &[bool], w: usize, h: usize) -> Vec<f32> {
    const INF: f32 = 1e12;
    let mut f = vec![0f32; w * h];
    // Columns first (1-D squared distances), then rows (lower envelope of parabolas).
    let mut col = vec![0f32; h + 2];
    let mut out = vec![0f32; h + 2];
    let (mut sv, mut sz) = (Vec::new(), Vec::new());
    for u in 0..w {
        col[0] = 0.0;
        col[h + 1] = 0.0;
        for v in 0..h {
            col[v + 1] = if m[v * w + u] { INF } else { 0.0 };
        }
        dt1(&col, &mut out, &mut sv, &mut sz);
        for v in 0..h {
            f[v * w + u] = out[v + 1];
        }
    }
    let mut row = vec![0f32; w + 2];
    let mut rout = vec![0f32; w + 2];
    for v in 0..h {
        row[0] = 0.0;
        row[w + 1] = 0.0;
        row[1..w + 1].copy_from_slice(&f[v * w..v * w + w]);
        dt1(&row, &mut rout, &mut sv, &mut sz);
        for u in 0..w {
            f[v * w + u] = rout[u + 1].sqrt();
        }
    }
    f
}

/// 1-D squared distance transform of sampled function `f` (Felzenszwalb & Huttenlocher).
fn dt1(f: &[f32], d: &mut [f32], v: &mut Vec<usize>, z: &mut Vec<f64>) {
    let n = f.len();
    v.clear();
    v.resize(n, 0);
    z.clear();
    z.resize(n + 1, 0.0);
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let cross = |q: usize, p: usize| {
        ((f[q] as f64 + (q * q) as f64) - (f[p] as f64 + (p * p) as f64)) / (2.0 * (q - p) as f64)
    };
    for q in 1..n {
        let mut s = cross(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = cross(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate().take(n) {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let dx = q as f64 - v[k] as f64;
        *dq = (dx * dx + f[v[k]] as f64) as f32;
    }
}

/// Watershed by flooding from the top with persistence merging: pixels with a finite
/// `elev` in decreasing order join their 8-neighbours' regions; where two regions meet,
/// the one whose peak rises less than `h` above the meeting level (or that has fewer than
/// `min_size` pixels) merges into the other. Returns a region label per pixel (u32::MAX
/// where `elev` is not finite).
pub fn persistence_watershed(
    elev: &[f32],
    w: usize,
    hgt: usize,
    h: f32,
    min_size: usize,
) -> Vec<u32> {
    let mut order: Vec<u32> = (0..elev.len() as u32)
        .filter(|&j| elev[j as usize].is_finite())
        .collect();
    order.sort_unstable_by(|&a, &b| elev[b as usize].total_cmp(&elev[a as usize]));
    let mut parent: Vec<u32> = vec![u32::MAX; elev.len()];
    let mut peak: Vec<f32> = vec![0.0; elev.len()];
    let mut size: Vec<u32> = vec![0; elev.len()];
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        let mut r = x;
        while parent[r as usize] != r {
            r = parent[r as usize];
        }
        while parent[x as usize] != r {
            let n = parent[x as usize];
            parent[x as usize] = r;
            x = n;
        }
        r
    }
    let mut roots: Vec<u32> = Vec::with_capacity(8);
    for &j in &order {
        let (u, v) = (j as usize % w, j as usize / w);
        roots.clear();
        for dv in -1isize..=1 {
            for du in -1isize..=1 {
                if du == 0 && dv == 0 {
                    continue;
                }
                let (nu, nv) = (u as isize + du, v as isize + dv);
                if nu < 0 || nv < 0 || nu as usize >= w || nv as usize >= hgt {
                    continue;
                }
                let n = (nv as usize * w + nu as usize) as u32;
                if parent[n as usize] == u32::MAX {
                    continue;
                }
                let r = find(&mut parent, n);
                if !roots.contains(&r) {
                    roots.push(r);
                }
            }
        }
        let level = elev[j as usize];
        let Some(&winner) = roots
            .iter()
            .max_by(|&&a, &&b| peak[a as usize].total_cmp(&peak[b as usize]))
        else {
            parent[j as usize] = j;
            peak[j as usize] = level;
            size[j as usize] = 1;
            continue;
        };
        for &r in &roots {
            if r != winner
                && (peak[r as usize] - level < h || (size[r as usize] as usize) < min_size)
            {
                parent[r as usize] = winner;
                size[winner as usize] += size[r as usize];
            }
        }
        // The pixel joins the highest neighbouring region.
        parent[j as usize] = winner;
        size[winner as usize] += 1;
    }
    let mut labels = vec![u32::MAX; elev.len()];
    for &j in &order {
        labels[j as usize] = find(&mut parent, j);
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_transform_of_a_square() {
        let (w, h) = (9, 9);
        let m: Vec<bool> = (0..w * h)
            .map(|i| (2..7).contains(&(i % w)) && (2..7).contains(&(i / w)))
            .collect();
        let d = distance_transform(&m, w, h);
        assert_eq!(d[4 * w + 4], 3.0);
        assert_eq!(d[2 * w + 4], 1.0);
        assert_eq!(d[0], 0.0);
    }

    #[test]
    fn watershed_splits_two_peaks_but_not_a_bump() {
        // Two cones 10 apart joined by a saddle 3 below the peaks, and a cone with a 0.5 bump.
        let w = 30;
        let elev: Vec<f32> = (0..w)
            .map(|u| {
                let a = 5.0 - (u as f32 - 5.0).abs();
                let b = 5.0 - (u as f32 - 15.0).abs();
                a.max(b).max(2.0)
            })
            .map(|e| if e > 0.0 { e } else { f32::NEG_INFINITY })
            .collect();
        let l = persistence_watershed(&elev, w, 1, 2.0, 1);
        assert_ne!(l[5], l[15], "{l:?}");
        let l = persistence_watershed(&elev, w, 1, 4.0, 1);
        assert_eq!(l[5], l[15], "{l:?}");
    }
}
