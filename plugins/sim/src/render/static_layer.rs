//! The overhead camera's shaded static layer, and what part of it a change to the plate
//! invalidates.
//!
//! Why: the overhead camera is fixed, so between two of its frames the static layer
//! (plate, resting items, table, the items' shadows) changes only where an item came,
//! went, moved or changed, and where its shadow fell. Every pixel is shaded from its own
//! G-buffer entry and the shadow map alone, so re-drawing and re-shading just those
//! rectangles gives the same bits as shading the whole frame again.

use super::raster::{clip_rect, Pinhole, Rect, Target};
use super::shade::Blob;
use super::texture::{ShadowGrid, SHADOW_TEXEL_M};
use super::TABLE_BELOW;
use nalgebra::{Isometry3, Point3};

/// A resting item as the layer drew it: its index in the world, its part of the static
/// key (id, place, size, damage) and the screen rectangle its mesh covers.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Drawn {
    pub index: usize,
    pub key: [u64; 8],
    pub rect: Rect,
}

pub(super) struct StaticLayer {
    pub key: Vec<u64>,
    pub target: Target,
    pub rgb: Vec<u8>,
    pub depth: Vec<f32>,
    pub items: Vec<Drawn>,
    /// The resting items' shadow blobs (item index, blob) and the shadow map's grid.
    pub blobs: Vec<(usize, Blob)>,
    pub grid: ShadowGrid,
}

impl StaticLayer {
    /// The rectangles to draw and shade again to show `items` with shadows `blobs` on
    /// `grid` (non-overlapping), or `None` when that is most of the frame anyway.
    /// `blob_rect` gives the screen rectangle a blob's shadow can reach.
    pub fn dirty_rects(
        &self,
        items: &[Drawn],
        blobs: &[(usize, Blob)],
        grid: ShadowGrid,
        blob_rect: impl Fn(&Blob) -> Rect,
    ) -> Option<Vec<Rect>> {
        let mut rects = Vec::new();
        let same = |a: &Drawn, b: &Drawn| a.index == b.index && a.key == b.key;
        // An item's pixels depend on the items drawn before it only where they overlap,
        // which is inside the changed item's rectangle.
        for d in &self.items {
            if !items.iter().any(|n| same(d, n)) {
                rects.push(d.rect);
            }
        }
        for n in items {
            if !self.items.iter().any(|d| same(d, n)) {
                rects.push(n.rect);
            }
        }
        // On the same grid a texel changes only under a blob that changed (the others'
        // products keep their order); on a new grid every shadowed texel may change,
        // and unshadowed ones are exactly 1 on both.
        let regrid = grid != self.grid;
        for b in &self.blobs {
            if regrid || !blobs.contains(b) {
                rects.push(blob_rect(&b.1));
            }
        }
        for b in blobs {
            if regrid || !self.blobs.contains(b) {
                rects.push(blob_rect(&b.1));
            }
        }
        let rects = merge(rects);
        let frame = (self.target.w * self.target.h) as f64;
        let area: usize = rects.iter().map(area).sum();
        (area as f64 <= 0.6 * frame).then_some(rects)
    }
}

fn area(r: &Rect) -> usize {
    if r.is_empty() {
        0
    } else {
        (r.x1 - r.x0) * (r.y1 - r.y0)
    }
}

/// Merges overlapping rectangles into their bounding rectangles until none overlap, so
/// that no pixel is shaded twice.
fn merge(mut rects: Vec<Rect>) -> Vec<Rect> {
    rects.retain(|r| !r.is_empty());
    let overlap = |a: &Rect, b: &Rect| a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
    let mut i = 0;
    while i < rects.len() {
        let mut merged = false;
        for j in i + 1..rects.len() {
            if overlap(&rects[i], &rects[j]) {
                let b = rects.swap_remove(j);
                let a = &mut rects[i];
                *a = Rect {
                    x0: a.x0.min(b.x0),
                    y0: a.y0.min(b.y0),
                    x1: a.x1.max(b.x1),
                    y1: a.y1.max(b.y1),
                };
                merged = true;
                break;
            }
        }
        // A grown rectangle may now overlap one already passed: start again.
        i = if merged { 0 } else { i + 1 };
    }
    rects
}

/// Screen rectangle (clipped to `w` x `h`) of the square of half-side `half` around
/// robot-frame (x, y), from just below the table to the plate rim's top: where a shadow
/// falling there can be seen. The whole frame if a corner is behind the camera.
#[allow(clippy::too_many_arguments)]
pub(super) fn ground_rect(
    view: &Isometry3<f64>,
    k: Pinhole,
    w: usize,
    h: usize,
    x: f64,
    y: f64,
    half: f64,
    plate_z: f64,
) -> Rect {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for (dx, dy, z) in [
        (-1.0, -1.0, 0.0),
        (1.0, -1.0, 0.0),
        (-1.0, 1.0, 0.0),
        (1.0, 1.0, 0.0),
        (-1.0, -1.0, 1.0),
        (1.0, -1.0, 1.0),
        (-1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
    ] {
        let pz = if z > 0.0 {
            plate_z + 0.012
        } else {
            plate_z - TABLE_BELOW - 0.001
        };
        let c = view * Point3::new(x + dx * half, y + dy * half, pz);
        if c.z <= 1e-3 {
            return Rect {
                x0: 0,
                y0: 0,
                x1: w,
                y1: h,
            };
        }
        let (sx, sy) = (k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy);
        lo = [lo[0].min(sx), lo[1].min(sy)];
        hi = [hi[0].max(sx), hi[1].max(sy)];
    }
    clip_rect(w, h, lo, hi)
}

/// How far from a blob's centre its shadow can change a shadow-map sample: its reach
/// (2 radii, where the falloff ends), the bake's rounding to whole texels and the
/// bilinear lookup's neighbour texel.
pub(super) fn blob_reach(b: &Blob) -> f64 {
    2.0 / b.inv_r2.sqrt() + 3.0 * SHADOW_TEXEL_M
}
