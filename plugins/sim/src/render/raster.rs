//! A small z-buffered triangle rasterizer writing a G-buffer.
//!
//! Why deferred shading: procedural textures cost more than coverage, so each pixel is
//! shaded once after visibility is resolved; overdraw (food over plate over table) only
//! costs a depth test and a few stores.

use super::mesh::{Material, Mesh};
use nalgebra::{Isometry3, Point3};

pub const MAT_NONE: u32 = 0;
pub const MAT_TABLE: u32 = 1;
pub const MAT_PLATE: u32 = 2;
pub const MAT_METAL: u32 = 3;
pub const MAT_ITEM0: u32 = 100;

pub fn mat_code(m: Material) -> u32 {
    match m {
        Material::Table => MAT_TABLE,
        Material::Plate => MAT_PLATE,
        Material::Metal => MAT_METAL,
        Material::Item(i) => MAT_ITEM0 + i,
    }
}

pub struct GBuffer {
    pub w: usize,
    pub h: usize,
    /// Camera-frame z (m); `f32::INFINITY` where nothing was drawn.
    pub depth: Vec<f32>,
    pub mat: Vec<u32>,
    /// Position in the mesh's own frame (texture coordinates), m.
    pub local: Vec<[f32; 3]>,
    pub normal: Vec<[f32; 3]>,
    pub world: Vec<[f32; 3]>,
}

impl GBuffer {
    pub fn new(w: usize, h: usize) -> Self {
        let n = w * h;
        GBuffer {
            w,
            h,
            depth: vec![f32::INFINITY; n],
            mat: vec![MAT_NONE; n],
            local: vec![[0.0; 3]; n],
            normal: vec![[0.0, 0.0, 1.0]; n],
            world: vec![[0.0; 3]; n],
        }
    }
}

#[derive(Clone, Copy)]
pub struct Pinhole {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

struct V {
    sx: f64,
    sy: f64,
    iz: f64,
    z: f64,
    local: [f64; 3],
    normal: [f64; 3],
    world: [f64; 3],
}

const NEAR: f64 = 0.005;

/// Draws `mesh` placed by `model` (mesh frame -> robot frame) as seen by a camera whose
/// robot->camera transform is `view`.
pub fn draw(
    gb: &mut GBuffer,
    mesh: &Mesh,
    model: &Isometry3<f64>,
    view: &Isometry3<f64>,
    k: Pinhole,
    mat: Material,
) {
    let code = mat_code(mat);
    let mv = view * model;
    let vs: Vec<V> = mesh
        .pos
        .iter()
        .zip(&mesh.nrm)
        .map(|(p, n)| {
            let lp = Point3::new(p[0], p[1], p[2]);
            let c = mv * lp;
            let w = model * lp;
            let nw = model.rotation * nalgebra::Vector3::new(n[0], n[1], n[2]);
            let z = c.z;
            let iz = if z > NEAR { 1.0 / z } else { 0.0 };
            V {
                sx: k.fx * c.x * iz + k.cx,
                sy: k.fy * c.y * iz + k.cy,
                iz,
                z,
                local: *p,
                normal: [nw.x, nw.y, nw.z],
                world: [w.x, w.y, w.z],
            }
        })
        .collect();
    let (wf, hf) = (gb.w as f64, gb.h as f64);
    for t in &mesh.tris {
        let (a, b, c) = (&vs[t[0] as usize], &vs[t[1] as usize], &vs[t[2] as usize]);
        if a.z <= NEAR || b.z <= NEAR || c.z <= NEAR {
            continue;
        }
        let area = (b.sx - a.sx) * (c.sy - a.sy) - (b.sy - a.sy) * (c.sx - a.sx);
        if area.abs() < 1e-12 {
            continue;
        }
        let minx = a.sx.min(b.sx).min(c.sx).floor().max(0.0);
        let maxx = a.sx.max(b.sx).max(c.sx).ceil().min(wf - 1.0);
        let miny = a.sy.min(b.sy).min(c.sy).floor().max(0.0);
        let maxy = a.sy.max(b.sy).max(c.sy).ceil().min(hf - 1.0);
        if minx > maxx || miny > maxy {
            continue;
        }
        let inv_area = 1.0 / area;
        for py in miny as usize..=maxy as usize {
            let y = py as f64;
            for px in minx as usize..=maxx as usize {
                let x = px as f64;
                let w0 = ((b.sx - x) * (c.sy - y) - (b.sy - y) * (c.sx - x)) * inv_area;
                let w1 = ((c.sx - x) * (a.sy - y) - (c.sy - y) * (a.sx - x)) * inv_area;
                let w2 = 1.0 - w0 - w1;
                if w0 < -1e-7 || w1 < -1e-7 || w2 < -1e-7 {
                    continue;
                }
                let iz = w0 * a.iz + w1 * b.iz + w2 * c.iz;
                let z = 1.0 / iz;
                let idx = py * gb.w + px;
                if (z as f32) >= gb.depth[idx] {
                    continue;
                }
                gb.depth[idx] = z as f32;
                gb.mat[idx] = code;
                // Perspective-correct weights.
                let (p0, p1, p2) = (w0 * a.iz * z, w1 * b.iz * z, w2 * c.iz * z);
                let lerp = |u: &[f64; 3], v: &[f64; 3], s: &[f64; 3]| -> [f32; 3] {
                    [
                        (p0 * u[0] + p1 * v[0] + p2 * s[0]) as f32,
                        (p0 * u[1] + p1 * v[1] + p2 * s[1]) as f32,
                        (p0 * u[2] + p1 * v[2] + p2 * s[2]) as f32,
                    ]
                };
                gb.local[idx] = lerp(&a.local, &b.local, &c.local);
                gb.normal[idx] = lerp(&a.normal, &b.normal, &c.normal);
                gb.world[idx] = lerp(&a.world, &b.world, &c.world);
            }
        }
    }
}

/// Screen rectangle, half-open: x in [x0, x1), y in [y0, y1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rect {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Rect {
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }
}

/// The lean G-buffer of the frame renderer: depth, material, item texture coordinates and
/// world normal. World positions are not stored: the shader rebuilds them from depth.
pub(crate) struct Target {
    pub w: usize,
    pub h: usize,
    pub depth: Vec<f32>,
    pub mat: Vec<u16>,
    pub uv: Vec<[f32; 2]>,
    pub nrm: Vec<[f32; 3]>,
}

impl Target {
    pub fn new(w: usize, h: usize) -> Self {
        let n = w * h;
        Target {
            w,
            h,
            depth: vec![f32::INFINITY; n],
            mat: vec![MAT_NONE as u16; n],
            uv: vec![[0.0; 2]; n],
            nrm: vec![[0.0, 0.0, 1.0]; n],
        }
    }

    pub fn full(&self) -> Rect {
        Rect {
            x0: 0,
            y0: 0,
            x1: self.w,
            y1: self.h,
        }
    }

    /// Clears `r`; depth is taken from `depth` (0 = nothing) when given, else infinity.
    pub fn clear(&mut self, r: Rect, depth: Option<&[f32]>) {
        for y in r.y0..r.y1 {
            let (a, b) = (y * self.w + r.x0, y * self.w + r.x1);
            self.mat[a..b].fill(MAT_NONE as u16);
            match depth {
                Some(d) => {
                    for (o, s) in self.depth[a..b].iter_mut().zip(&d[a..b]) {
                        *o = if *s > 0.0 { *s } else { f32::INFINITY };
                    }
                }
                None => self.depth[a..b].fill(f32::INFINITY),
            }
        }
    }
}

struct SV {
    sx: f64,
    sy: f64,
    iz: f64,
    ok: bool,
    /// Attributes pre-multiplied by 1/z (perspective-correct interpolation).
    uv: [f64; 2],
    n: [f64; 3],
}

/// Screen-space bounding rectangle of `mesh`'s vertices (all of them in front of the
/// camera), clipped to the image; `None` if any vertex is behind the near plane.
pub(crate) fn screen_bounds(
    w: usize,
    h: usize,
    mesh: &Mesh,
    model: &Isometry3<f64>,
    view: &Isometry3<f64>,
    k: Pinhole,
) -> Option<Rect> {
    let mv = view * model;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &mesh.pos {
        let c = mv * Point3::new(p[0], p[1], p[2]);
        if c.z <= NEAR {
            return None;
        }
        let (sx, sy) = (k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy);
        lo = [lo[0].min(sx), lo[1].min(sy)];
        hi = [hi[0].max(sx), hi[1].max(sy)];
    }
    Some(clip_rect(w, h, lo, hi))
}

pub(crate) fn clip_rect(w: usize, h: usize, lo: [f64; 2], hi: [f64; 2]) -> Rect {
    let c = |v: f64, m: usize| v.clamp(0.0, m as f64) as usize;
    Rect {
        x0: c(lo[0].floor() - 1.0, w),
        y0: c(lo[1].floor() - 1.0, h),
        x1: c(hi[0].ceil() + 2.0, w),
        y1: c(hi[1].ceil() + 2.0, h),
    }
}

/// Rasterises `mesh` into `t` inside `clip` with a strict less-than depth test, writing
/// material `code`, the world normal and, for items (`code >= MAT_ITEM0`), the mesh-frame
/// (x, y) as texture coordinates. Coverage: pixel centres inside the triangle (same rule as [`draw`]).
pub(crate) fn draw_fast(
    t: &mut Target,
    clip: Rect,
    mesh: &Mesh,
    model: &Isometry3<f64>,
    view: &Isometry3<f64>,
    k: Pinhole,
    code: u16,
) {
    let uv = code >= MAT_ITEM0 as u16;
    if clip.is_empty() {
        return;
    }
    let mv = view * model;
    let rot = model.rotation.to_rotation_matrix();
    let r = rot.matrix();
    let vs: Vec<SV> = mesh
        .pos
        .iter()
        .zip(&mesh.nrm)
        .map(|(p, n)| {
            let c = mv * Point3::new(p[0], p[1], p[2]);
            let ok = c.z > NEAR;
            let iz = if ok { 1.0 / c.z } else { 0.0 };
            let nw = [
                r[(0, 0)] * n[0] + r[(0, 1)] * n[1] + r[(0, 2)] * n[2],
                r[(1, 0)] * n[0] + r[(1, 1)] * n[1] + r[(1, 2)] * n[2],
                r[(2, 0)] * n[0] + r[(2, 1)] * n[1] + r[(2, 2)] * n[2],
            ];
            SV {
                sx: k.fx * c.x * iz + k.cx,
                sy: k.fy * c.y * iz + k.cy,
                iz,
                ok,
                uv: [p[0] * iz, p[1] * iz],
                n: [nw[0] * iz, nw[1] * iz, nw[2] * iz],
            }
        })
        .collect();
    let (cx0, cy0, cx1, cy1) = (
        clip.x0 as f64,
        clip.y0 as f64,
        (clip.x1 - 1) as f64,
        (clip.y1 - 1) as f64,
    );
    const EPS: f64 = 1e-7;
    for tri in &mesh.tris {
        let (a, b, c) = (
            &vs[tri[0] as usize],
            &vs[tri[1] as usize],
            &vs[tri[2] as usize],
        );
        if !(a.ok && b.ok && c.ok) {
            continue;
        }
        let area = (b.sx - a.sx) * (c.sy - a.sy) - (b.sy - a.sy) * (c.sx - a.sx);
        if area.abs() < 1e-12 {
            continue;
        }
        let minx = a.sx.min(b.sx).min(c.sx).floor().max(cx0);
        let maxx = a.sx.max(b.sx).max(c.sx).ceil().min(cx1);
        let miny = a.sy.min(b.sy).min(c.sy).floor().max(cy0);
        let maxy = a.sy.max(b.sy).max(c.sy).ceil().min(cy1);
        if minx > maxx || miny > maxy {
            continue;
        }
        let ia = 1.0 / area;
        // Normalised barycentrics as affine functions of the pixel: w = ex * x + ey * y + e0.
        let e = |p: &SV, q: &SV| -> [f64; 3] {
            [
                (p.sy - q.sy) * ia,
                (q.sx - p.sx) * ia,
                (p.sx * q.sy - p.sy * q.sx) * ia,
            ]
        };
        let e0 = e(b, c);
        let e1 = e(c, a);
        for py in miny as usize..=maxy as usize {
            let y = py as f64;
            let c0 = e0[1] * y + e0[2];
            let c1 = e1[1] * y + e1[2];
            // w2 = 1 - w0 - w1.
            let e2 = [-(e0[0] + e1[0]), 1.0 - c0 - c1];
            // Span where all three are >= -EPS.
            let (mut lo, mut hi) = (minx, maxx);
            let mut empty = false;
            for (ax, cc) in [(e0[0], c0), (e1[0], c1), (e2[0], e2[1])] {
                if ax > 1e-15 {
                    lo = lo.max(((-EPS - cc) / ax).ceil() - 1.0);
                } else if ax < -1e-15 {
                    hi = hi.min(((-EPS - cc) / ax).floor() + 1.0);
                } else if cc < -EPS {
                    empty = true;
                }
            }
            if empty || lo > hi {
                continue;
            }
            let row = py * t.w;
            for px in lo as usize..=hi as usize {
                let x = px as f64;
                let w0 = e0[0] * x + c0;
                let w1 = e1[0] * x + c1;
                let w2 = 1.0 - w0 - w1;
                if w0 < -EPS || w1 < -EPS || w2 < -EPS {
                    continue;
                }
                let iz = w0 * a.iz + w1 * b.iz + w2 * c.iz;
                let z = 1.0 / iz;
                let idx = row + px;
                if (z as f32) >= t.depth[idx] {
                    continue;
                }
                t.depth[idx] = z as f32;
                t.mat[idx] = code;
                let (p0, p1, p2) = (w0 * z, w1 * z, w2 * z);
                t.nrm[idx] = [
                    (p0 * a.n[0] + p1 * b.n[0] + p2 * c.n[0]) as f32,
                    (p0 * a.n[1] + p1 * b.n[1] + p2 * c.n[1]) as f32,
                    (p0 * a.n[2] + p1 * b.n[2] + p2 * c.n[2]) as f32,
                ];
                if uv {
                    t.uv[idx] = [
                        (p0 * a.uv[0] + p1 * b.uv[0] + p2 * c.uv[0]) as f32,
                        (p0 * a.uv[1] + p1 * b.uv[1] + p2 * c.uv[1]) as f32,
                    ];
                }
            }
        }
    }
}
