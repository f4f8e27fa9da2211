//! Camera rendering: an overhead RGB-D camera and a wrist camera rigid with the fork mount.
//!
//! Why a software rasterizer: frames must be bit-identical for a seed on any machine (no
//! GPU, no driver variance) and cheap enough to stream wrist frames at 20 Hz while the
//! simulation runs far faster than real time. The wrist camera hangs on the mount, not the
//! fork, so when the fork shifts in its screw mount the tines move in the wrist image while
//! the commanded pose does not change: that is what visual servoing must correct.

pub mod mesh;
pub mod raster;
pub mod shade;

pub use shade::Lighting;

use crate::image::{DepthImage, RgbImage};
use crate::world::{ItemState, World};
use mesh::{Material, Mesh};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use raster::{GBuffer, Pinhole, MAT_ITEM0, MAT_METAL, MAT_NONE, MAT_PLATE, MAT_TABLE};
use serde::{Deserialize, Serialize};
use shade::Blob;
use std::collections::BTreeMap;
use std::time::Duration;

/// Pinhole intrinsics (OpenCV convention: pixel centres at integer coordinates).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// Back-projects pixel (u, v) at depth z (m) to the camera frame.
    pub fn deproject(&self, u: f64, v: f64, z: f64) -> [f64; 3] {
        [(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z]
    }
}

/// One camera frame: colour, aligned depth, and the calibration a driver would publish.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraFrame {
    pub t: Duration,
    pub rgb: RgbImage,
    pub depth: DepthImage,
    pub intrinsics: Intrinsics,
    /// Camera-to-robot transform (camera frame: x right, y down, z forward).
    pub extrinsics: Isometry3<f64>,
}

/// The table top lies this far below the plate's eating surface, m.
const TABLE_BELOW: f64 = 0.012;

#[derive(Default)]
pub(crate) struct MeshCache {
    items: BTreeMap<u32, Mesh>,
    plate: Option<Mesh>,
    fork: Option<Mesh>,
}

impl MeshCache {
    pub fn invalidate(&mut self, id: u32) {
        self.items.remove(&id);
    }
}

/// Camera pose from position / look-at / up (all in one frame).
pub fn look_at(pos: [f64; 3], target: [f64; 3], up: [f64; 3]) -> Isometry3<f64> {
    let p = Vector3::from(pos);
    let z = (Vector3::from(target) - p).normalize();
    let u = Vector3::from(up);
    let y = -(u - z * u.dot(&z)).normalize();
    let x = y.cross(&z);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_rotation_matrix(&rot))
}

impl World {
    /// Overhead RGB-D frame at the current simulated time.
    pub fn overhead_frame(&self) -> CameraFrame {
        let c = &self.cfg.overhead;
        let ext = look_at(c.position, c.look_at, c.up);
        self.render(ext, c.width, c.height, Pinhole { fx: c.fx, fy: c.fy, cx: c.cx, cy: c.cy })
    }

    /// Wrist camera frame (sees the tines and whatever is under or on them).
    pub fn wrist_frame(&self) -> CameraFrame {
        let c = &self.cfg.wrist;
        let ext = self.nominal_iso() * look_at(c.position, c.look_at, c.up);
        self.render(ext, c.width, c.height, Pinhole { fx: c.fx, fy: c.fy, cx: c.cx, cy: c.cy })
    }

    /// The post-contact image: `SimConfig::wrist_crop` = [x0, y0, size] of the wrist frame,
    /// resized to 200x200 when size differs (the paper crops 350x350 of 1280x720 and
    /// resizes to 200x200; the default wrist camera is chosen so the crop is 200 px).
    pub fn post_contact_image(&self, wrist_rgb: &RgbImage) -> RgbImage {
        let [x0, y0, s] = self.cfg.wrist_crop;
        wrist_rgb.crop(x0, y0, s, s).resize(200, 200)
    }

    fn render(&self, cam_to_robot: Isometry3<f64>, w: u32, h: u32, k: Pinhole) -> CameraFrame {
        let view = cam_to_robot.inverse();
        let mut gb = GBuffer::new(w as usize, h as usize);
        let mut cache = self.mesh_cache.borrow_mut();
        let cfg = &self.cfg;
        let ident = Isometry3::identity();
        // The table is not rasterised: uncovered pixels are intersected with its plane
        // analytically in `shade`, which is cheaper and needs no near-plane clipping.
        let plate = cache.plate.get_or_insert_with(|| mesh::plate_mesh(cfg.plate_center, cfg.plate_surface_z, cfg.plate_radius_m));
        raster::draw(&mut gb, plate, &ident, &view, k, Material::Plate);
        let fork = cache.fork.get_or_insert_with(mesh::fork_mesh);
        raster::draw(&mut gb, fork, &self.fork_iso(), &view, k, Material::Metal);
        for (i, it) in self.items.iter().enumerate() {
            if it.state == ItemState::Removed {
                continue;
            }
            let m = cache.items.entry(it.id).or_insert_with(|| mesh::item_mesh(&it.geom));
            raster::draw(&mut gb, m, &self.item_iso(it), &view, k, Material::Item(i as u32));
        }
        drop(cache);
        self.shade(&gb, &cam_to_robot, w, h, k)
    }

    fn shadow_blobs(&self) -> Vec<Blob> {
        let lt = &self.lighting;
        let (ox, oy) = (-lt.dir[0] / lt.dir[2], -lt.dir[1] / lt.dir[2]);
        let mut blobs = Vec::new();
        for it in &self.items {
            if it.state != ItemState::OnPlate {
                continue;
            }
            let r = it.geom.a.min(it.geom.b) * 0.6 + it.geom.bound_radius() * 0.4;
            let hh = it.geom.h * 0.6;
            blobs.push(Blob { x: it.place.x + ox * hh, y: it.place.y + oy * hh, inv_r2: 1.0 / (r * r), strength: 0.45 });
        }
        let f = self.fork_iso();
        let above = (f.translation.z - self.cfg.plate_surface_z).max(0.0);
        if above < 0.15 {
            let r = 0.008 + above * 0.15;
            blobs.push(Blob { x: f.translation.x + ox * (above + 0.02), y: f.translation.y + oy * (above + 0.02), inv_r2: 1.0 / (r * r), strength: 0.3 * (1.0 - above / 0.15) });
        }
        blobs
    }

    fn shade(&self, gb: &GBuffer, cam_to_robot: &Isometry3<f64>, w: u32, h: u32, k: Pinhole) -> CameraFrame {
        let blobs = self.shadow_blobs();
        let cam = cam_to_robot.translation.vector;
        let lt = &self.lighting;
        let extra_sheen = self.modifier.as_ref().map(|m| m.1.sheen).unwrap_or(0.0);
        let mut rgb = RgbImage::new(w, h);
        let mut depth = DepthImage { width: w, height: h, data: vec![0.0; (w * h) as usize] };
        for i in 0..gb.w * gb.h {
            let m = gb.mat[i];
            let (wx, wy, wz, n, m) = if m == MAT_NONE {
                // Ray through the pixel against the table plane.
                let (px, py) = ((i % gb.w) as f64, (i / gb.w) as f64);
                let dir_c = Vector3::new((px - k.cx) / k.fx, (py - k.cy) / k.fy, 1.0);
                let dir = cam_to_robot.rotation * dir_c;
                let zt = self.cfg.plate_surface_z - TABLE_BELOW;
                let s = (zt - cam.z) / dir.z;
                if dir.z >= 0.0 || s <= 0.0 {
                    rgb.data[i * 3..i * 3 + 3].copy_from_slice(&[30, 30, 34]);
                    continue;
                }
                depth.data[i] = s as f32; // dir_c has unit z, so s is the optical-axis depth
                (cam.x + s * dir.x, cam.y + s * dir.y, zt, [0.0, 0.0, 1.0], MAT_TABLE)
            } else {
                depth.data[i] = gb.depth[i];
                let wp = gb.world[i];
                let nn = gb.normal[i];
                (wp[0] as f64, wp[1] as f64, wp[2] as f64, [nn[0] as f64, nn[1] as f64, nn[2] as f64], m)
            };
            let vd = Vector3::new(cam.x - wx, cam.y - wy, cam.z - wz).normalize();
            let view = [vd.x, vd.y, vd.z];
            let px = match m {
                MAT_TABLE => {
                    let g = crate::geometry::value_noise(wx * 40.0, wy * 400.0, 5);
                    let a = [120.0 + 14.0 * g, 92.0 + 10.0 * g, 66.0 + 8.0 * g];
                    shade::light(a, n, view, lt, 0.05, shade::shadow(&blobs, wx, wy))
                }
                MAT_PLATE => shade::light([236.0, 235.0, 229.0], n, view, lt, 0.35, shade::shadow(&blobs, wx, wy)),
                MAT_METAL => shade::light([200.0, 203.0, 208.0], n, view, lt, 1.2, 1.0),
                _ => {
                    let idx = (m - MAT_ITEM0) as usize;
                    let it = &self.items[idx];
                    let food = &self.foods[it.food];
                    let l = gb.local[i];
                    let local = [l[0] as f64, l[1] as f64, l[2] as f64];
                    let layer = it.geom.layer_weight(local[0], local[1]);
                    let a = shade::food_albedo(food, it.colour, it.geom.seed, local, layer, it.damaged);
                    let sheen = (food.sheen + extra_sheen).max(0.0);
                    shade::light(a, n, view, lt, sheen, 1.0)
                }
            };
            rgb.data[i * 3..i * 3 + 3].copy_from_slice(&px);
        }
        CameraFrame {
            t: self.time(),
            rgb,
            depth,
            intrinsics: Intrinsics { width: w, height: h, fx: k.fx, fy: k.fy, cx: k.cx, cy: k.cy },
            extrinsics: *cam_to_robot,
        }
    }
}
