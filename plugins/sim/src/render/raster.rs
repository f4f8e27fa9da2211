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
        GBuffer { w, h, depth: vec![f32::INFINITY; n], mat: vec![MAT_NONE; n], local: vec![[0.0; 3]; n], normal: vec![[0.0, 0.0, 1.0]; n], world: vec![[0.0; 3]; n] }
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
pub fn draw(gb: &mut GBuffer, mesh: &Mesh, model: &Isometry3<f64>, view: &Isometry3<f64>, k: Pinhole, mat: Material) {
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
            V { sx: k.fx * c.x * iz + k.cx, sy: k.fy * c.y * iz + k.cy, iz, z, local: *p, normal: [nw.x, nw.y, nw.z], world: [w.x, w.y, w.z] }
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
                    [(p0 * u[0] + p1 * v[0] + p2 * s[0]) as f32, (p0 * u[1] + p1 * v[1] + p2 * s[1]) as f32, (p0 * u[2] + p1 * v[2] + p2 * s[2]) as f32]
                };
                gb.local[idx] = lerp(&a.local, &b.local, &c.local);
                gb.normal[idx] = lerp(&a.normal, &b.normal, &c.normal);
                gb.world[idx] = lerp(&a.world, &b.world, &c.world);
            }
        }
    }
}
