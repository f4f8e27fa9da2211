//! Triangle meshes grown from the item height fields, plus the plate and the fork.
//!
//! Why meshes from the same height function as the contact model: the depth a camera
//! reports over an item must be the surface the tines meet, so there is one source of
//! geometry. Polar grids suit star-shaped food footprints and give ~300 triangles per item.

use crate::catalog::Shape;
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
    if g.shape == Shape::Floret {
        return floret_mesh(g);
    }
    let mut m = Mesh::default();
    let bounds: Vec<f64> = (0..SEGMENTS)
        .map(|s| g.boundary(s as f64 * std::f64::consts::TAU / SEGMENTS as f64))
        .collect();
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
                m.nrm.push(if ri == RINGS.len() - 2 {
                    unit([n[0] + cs, n[1] + sn, n[2]])
                } else {
                    n
                });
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

/// Broccoli floret: the head and the stem are separate meshes whose z-buffered union is the
/// height field's `max(head, stem)`.
///
/// Why not the generic polar grid: that grid is centred on the footprint, not on the head,
/// and its vertex normals came from finite differences of the head's millimetre bumps, so
/// per-vertex normal noise was smeared along the long radial triangles (radial streaks).
/// The head here is a polar grid around its own centre with the smooth dome's normals;
/// vertex heights still include the bumps, so depth matches the contact model, and the
/// floret look comes from the baked texture.
fn floret_mesh(g: &ItemGeom) -> Mesh {
    use std::f64::consts::TAU;
    let mut m = Mesh::default();
    let rh = g.b;
    let cu = g.a - rh;
    // Head: centre vertex, rings, then a wall ring on the plate.
    const HR: [f64; 10] = [0.18, 0.34, 0.48, 0.6, 0.7, 0.79, 0.87, 0.93, 0.975, 1.0];
    const HS: u32 = 40;
    let dome = |u: f64, v: f64| -> [f64; 3] {
        // Gradient of h * sqrt(1 - r^2) (the bump-free head).
        let (du, dv) = ((u - cu) / rh, v / rh);
        let q = (1.0 - du * du - dv * dv).max(1e-3).sqrt();
        let k = g.h / (rh * q);
        unit([du * k, dv * k, 1.0])
    };
    m.pos.push([cu, 0.0, g.floret_head(cu, 0.0).unwrap_or(g.h)]);
    m.nrm.push([0.0, 0.0, 1.0]);
    for (ri, &f) in HR.iter().enumerate() {
        let last = ri == HR.len() - 1;
        for s in 0..HS {
            let (sn, cs) = (s as f64 * TAU / HS as f64).sin_cos();
            let (u, v) = (cu + rh * f * cs, rh * f * sn);
            if last {
                m.pos.push([u, v, 0.0]);
                m.nrm.push([cs, sn, 0.0]);
            } else {
                m.pos.push([u, v, g.floret_head(u, v).unwrap_or(0.0)]);
                let n = dome(u, v);
                m.nrm.push(if ri == HR.len() - 2 {
                    unit([n[0] + cs, n[1] + sn, n[2]])
                } else {
                    n
                });
            }
        }
    }
    for s in 0..HS {
        m.tris.push([0, 1 + s, 1 + (s + 1) % HS]);
    }
    for ri in 0..(HR.len() as u32 - 1) {
        let (a0, b0) = (1 + ri * HS, 1 + (ri + 1) * HS);
        for s in 0..HS {
            let s1 = (s + 1) % HS;
            m.tris.push([a0 + s, b0 + s, b0 + s1]);
            m.tris.push([a0 + s, b0 + s1, a0 + s1]);
        }
    }
    // Stem: a rounded ridge from the cut end (u = -a) to under the head centre.
    let rs = g.b * 0.38 * 0.999;
    let (nu, nv) = (8u32, 10u32);
    let base = m.pos.len() as u32;
    let hs = g.h * 0.45;
    for i in 0..=nu {
        let u = -g.a * 0.999 + (cu + g.a * 0.999) * i as f64 / nu as f64;
        for j in 0..=nv {
            let t = -1.0 + 2.0 * j as f64 / nv as f64;
            let v = rs * t;
            let z = g.floret_stem(u, v).unwrap_or(hs * 0.5);
            let q = (1.0 - t * t).max(0.02).sqrt();
            // d/dv of hs * (0.5 + 0.5 * sqrt(1 - (v/rs)^2)).
            let dzdv = -hs * 0.5 * t / (rs * q);
            m.pos.push([u, v, z]);
            m.nrm.push(unit([0.0, -dzdv, 1.0]));
        }
    }
    let row = nv + 1;
    for i in 0..nu {
        for j in 0..nv {
            let a = base + i * row + j;
            m.tris.push([a, a + row, a + row + 1]);
            m.tris.push([a, a + row + 1, a + 1]);
        }
    }
    // Side walls (v = +-rs) and the cut end, down to the plate.
    let wall = |m: &mut Mesh, top: Vec<[f64; 3]>, n: [f64; 3]| {
        let b = m.pos.len() as u32;
        for p in &top {
            m.pos.push(*p);
            m.nrm.push(n);
            m.pos.push([p[0], p[1], 0.0]);
            m.nrm.push(n);
        }
        for k in 0..top.len() as u32 - 1 {
            let a = b + 2 * k;
            m.tris.push([a, a + 1, a + 3]);
            m.tris.push([a, a + 3, a + 2]);
        }
    };
    for (j, ny) in [(0u32, -1.0), (nv, 1.0)] {
        let top = (0..=nu)
            .map(|i| m.pos[(base + i * row + j) as usize])
            .collect();
        wall(&mut m, top, [0.0, ny, 0.0]);
    }
    let end = (0..=nv).map(|j| m.pos[(base + j) as usize]).collect();
    wall(&mut m, end, [-1.0, 0.0, 0.0]);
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
            m.pos
                .push([center[0] + pr * cs, center[1] + pr * sn, z + ph]);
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
        (
            [1.0, 0.0, 0.0],
            [
                [hi[0], lo[1], lo[2]],
                [hi[0], hi[1], lo[2]],
                [hi[0], hi[1], hi[2]],
                [hi[0], lo[1], hi[2]],
            ],
        ),
        (
            [-1.0, 0.0, 0.0],
            [
                [lo[0], lo[1], lo[2]],
                [lo[0], lo[1], hi[2]],
                [lo[0], hi[1], hi[2]],
                [lo[0], hi[1], lo[2]],
            ],
        ),
        (
            [0.0, 1.0, 0.0],
            [
                [lo[0], hi[1], lo[2]],
                [lo[0], hi[1], hi[2]],
                [hi[0], hi[1], hi[2]],
                [hi[0], hi[1], lo[2]],
            ],
        ),
        (
            [0.0, -1.0, 0.0],
            [
                [lo[0], lo[1], lo[2]],
                [hi[0], lo[1], lo[2]],
                [hi[0], lo[1], hi[2]],
                [lo[0], lo[1], hi[2]],
            ],
        ),
        (
            [0.0, 0.0, 1.0],
            [
                [lo[0], lo[1], hi[2]],
                [hi[0], lo[1], hi[2]],
                [hi[0], hi[1], hi[2]],
                [lo[0], hi[1], hi[2]],
            ],
        ),
        (
            [0.0, 0.0, -1.0],
            [
                [lo[0], lo[1], lo[2]],
                [lo[0], hi[1], lo[2]],
                [hi[0], hi[1], lo[2]],
                [hi[0], lo[1], lo[2]],
            ],
        ),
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
        push_box(
            &mut m,
            [-0.0005, o - 0.0007, 0.0],
            [0.0005, o + 0.0007, TINE_LENGTH],
        );
    }
    push_box(
        &mut m,
        [-0.001, -0.0088, TINE_LENGTH],
        [0.001, 0.0088, TINE_LENGTH + 0.012],
    );
    push_box(
        &mut m,
        [-0.0015, -0.004, TINE_LENGTH + 0.012],
        [0.0015, 0.004, 0.17],
    );
    m
}
