//! Triangle meshes grown from the item height fields, plus the plate and the fork.
//!
//! Why meshes from the same height function as the contact model: the depth a camera
//! reports over an item must be the surface the tines meet, so there is one source of
//! geometry. Polar grids suit star-shaped food footprints and give ~300 triangles per item.

use crate::contact::{TINE_LENGTH, TINE_OFFSETS};
use crate::geometry::ItemGeom;

/// Material of a mesh; items carry their index in `World::items`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Material {
    Table,
    Plate,
    Metal,
    Item(u32),
}

#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions in the mesh's own frame, m.
    pub pos: Vec<[f64; 3]>,
    /// Vertex normals (unit), own frame.
    pub nrm: Vec<[f64; 3]>,
    pub tris: Vec<[u32; 3]>,
}

const RINGS: [f64; 7] = [0.0, 0.3, 0.55, 0.75, 0.88, 0.97, 1.0];
const SEGMENTS: usize = 28;

/// Item mesh in the item frame (origin on the plate at the footprint centre, z up).
pub fn item_mesh(g: &ItemGeom) -> Mesh {
    let mut m = Mesh::default();
    let bounds: Vec<f64> = (0..SEGMENTS).map(|s| g.boundary(s as f64 * std::f64::consts::TAU / SEGMENTS as f64)).collect();
    let centre_h = g.top(0.0, 0.0).unwrap_or(g.h * 0.5);
    m.pos.push([0.0, 0.0, centre_h]);
    m.nrm.push(unit(g.normal(0.0, 0.0)));
    for (ri, &f) in RINGS.iter().enumerate().skip(1) {
        for (s, &rb) in bounds.iter().enumerate() {
            let ang = s as f64 * std::f64::consts::TAU / SEGMENTS as f64;
            let (sn, cs) = ang.sin_cos();
            let last = ri == RINGS.len() - 1;
            let r = rb * if last { 1.0 } else { f };
            let (u, v) = (r * cs, r * sn);
            if last {
                m.pos.push([u, v, 0.0]);
                m.nrm.push([cs, sn, 0.0]);
            } else {
                let h = g.top(u, v).unwrap_or(0.0);
                m.pos.push([u, v, h]);
                let n = unit(g.normal(u, v));
                // Blend towards horizontal at the rim so the side wall shades smoothly.
                m.nrm.push(if ri == RINGS.len() - 2 { unit([n[0] + cs, n[1] + sn, n[2]]) } else { n });
            }
        }
    }
    for s in 0..SEGMENTS as u32 {
        let n = SEGMENTS as u32;
        m.tris.push([0, 1 + s, 1 + (s + 1) % n]);
    }
    for ri in 0..(RINGS.len() as u32 - 2) {
        let n = SEGMENTS as u32;
        let a0 = 1 + ri * n;
        let b0 = 1 + (ri + 1) * n;
        for s in 0..n {
            let s1 = (s + 1) % n;
            m.tris.push([a0 + s, b0 + s, b0 + s1]);
            m.tris.push([a0 + s, b0 + s1, a0 + s1]);
        }
    }
    m
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-12);
    [v[0] / n, v[1] / n, v[2] / n]
}

/// Plate in the robot frame: flat disc of radius `r` at `z`, a raised rim to `r + 0.025`.
pub fn plate_mesh(center: [f64; 2], z: f64, r: f64) -> Mesh {
    let mut m = Mesh::default();
    // (radius, height above the surface, normal radial component, normal z component)
    let profile: [(f64, f64, f64, f64); 7] = [
        (0.0, 0.0, 0.0, 1.0),
        (r * 0.5, 0.0, 0.0, 1.0),
        (r, 0.0, 0.0, 1.0),
        (r + 0.01, 0.004, -0.5, 0.87),
        (r + 0.02, 0.010, -0.3, 0.95),
        (r + 0.025, 0.011, 0.3, 0.95),
        (r + 0.027, -0.008, 1.0, 0.0),
    ];
    let n = 48u32;
    m.pos.push([center[0], center[1], z]);
    m.nrm.push([0.0, 0.0, 1.0]);
    for &(pr, ph, nr, nz) in profile.iter().skip(1) {
        for s in 0..n {
            let ang = s as f64 * std::f64::consts::TAU / n as f64;
            let (sn, cs) = ang.sin_cos();
            m.pos.push([center[0] + pr * cs, center[1] + pr * sn, z + ph]);
            m.nrm.push(unit([nr * cs, nr * sn, nz]));
        }
    }
    for s in 0..n {
        m.tris.push([0, 1 + s, 1 + (s + 1) % n]);
    }
    for ri in 0..(profile.len() as u32 - 2) {
        let a0 = 1 + ri * n;
        let b0 = 1 + (ri + 1) * n;
        for s in 0..n {
            let s1 = (s + 1) % n;
            m.tris.push([a0 + s, b0 + s, b0 + s1]);
            m.tris.push([a0 + s, b0 + s1, a0 + s1]);
        }
    }
    m
}

fn push_box(m: &mut Mesh, lo: [f64; 3], hi: [f64; 3]) {
    let faces: [([f64; 3], [[f64; 3]; 4]); 6] = [
        ([1.0, 0.0, 0.0], [[hi[0], lo[1], lo[2]], [hi[0], hi[1], lo[2]], [hi[0], hi[1], hi[2]], [hi[0], lo[1], hi[2]]]),
        ([-1.0, 0.0, 0.0], [[lo[0], lo[1], lo[2]], [lo[0], lo[1], hi[2]], [lo[0], hi[1], hi[2]], [lo[0], hi[1], lo[2]]]),
        ([0.0, 1.0, 0.0], [[lo[0], hi[1], lo[2]], [lo[0], hi[1], hi[2]], [hi[0], hi[1], hi[2]], [hi[0], hi[1], lo[2]]]),
        ([0.0, -1.0, 0.0], [[lo[0], lo[1], lo[2]], [hi[0], lo[1], lo[2]], [hi[0], lo[1], hi[2]], [lo[0], lo[1], hi[2]]]),
        ([0.0, 0.0, 1.0], [[lo[0], lo[1], hi[2]], [hi[0], lo[1], hi[2]], [hi[0], hi[1], hi[2]], [lo[0], hi[1], hi[2]]]),
        ([0.0, 0.0, -1.0], [[lo[0], lo[1], lo[2]], [lo[0], hi[1], lo[2]], [hi[0], hi[1], lo[2]], [hi[0], lo[1], lo[2]]]),
    ];
    for (n, q) in faces {
        let b = m.pos.len() as u32;
        for p in q {
            m.pos.push(p);
            m.nrm.push(n);
        }
        m.tris.push([b, b + 1, b + 2]);
        m.tris.push([b, b + 2, b + 3]);
    }
}

/// The fork in its own (physical) frame: tips at z = 0, handle up +z.
pub fn fork_mesh() -> Mesh {
    let mut m = Mesh::default();
    for o in TINE_OFFSETS {
        push_box(&mut m, [-0.0005, o - 0.0007, 0.0], [0.0005, o + 0.0007, TINE_LENGTH]);
    }
    push_box(&mut m, [-0.001, -0.0088, TINE_LENGTH], [0.001, 0.0088, TINE_LENGTH + 0.012]);
    push_box(&mut m, [-0.0015, -0.004, TINE_LENGTH + 0.012], [0.0015, 0.004, 0.17]);
    m
}
