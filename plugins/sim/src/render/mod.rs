//! Camera rendering: an overhead RGB-D camera and a wrist camera rigid with the fork mount.
//!
//! Why a software rasterizer: frames must be bit-identical for a seed on any machine (no
//! GPU, no driver variance) and cheap enough to stream wrist frames at 20 Hz while the
//! simulation runs far faster than real time. The wrist camera hangs on the mount, not the
//! fork, so when the fork shifts in its screw mount the tines move in the wrist image while
//! the commanded pose does not change: that is what visual servoing must correct.
//!
//! How a frame is made (and why it is fast):
//! - **Static layer**: the plate, the items resting on it, the table and the items' blob
//!   shadows. The table and the plate's flat disc are intersected analytically per pixel;
//!   only the plate rim and the items are rasterised. For the fixed overhead camera the
//!   shaded layer is kept and reused until an item on the plate moves, changes or goes;
//!   then only the rectangles of what changed (the item, its shadow) are drawn and
//!   shaded again (`static_layer`), with the same bits as a whole re-render.
//! - **Dynamic layer**: the fork, anything on it and the fork's own blob shadow, drawn over
//!   the static layer inside their screen rectangle only. The result is the same as
//!   drawing everything at once, so a cached and an uncached frame are bit-identical.
//! - **Frame cache**: a camera asked again with nothing changed (same poses, same items)
//!   gets the previous frame back with the new timestamp.
//! - **Shading** is f32, a row in runs of 8 pixels whose arithmetic is vectorised, with
//!   precomputed lookups: each item's procedural albedo is baked
//!   once into a texture in its own (u, v) plane (0.25 mm texels, bilinear), the resting
//!   items' shadows into a 1 mm shadow map over the plate (bilinear), and the table's
//!   wood-grain noise lattice is tabulated once per process.
//!
//! Fidelity traded for speed (deliberately small): item albedo is the bilinear
//! interpolation of 0.25 mm texels instead of the exact procedural value per pixel (a pixel
//! covers about 0.7 mm on the plate in the overhead camera and 0.4-0.6 mm in the wrist
//! camera, so seed dots and stripes keep their look, with slightly softer edges); the
//! resting items' shadows are bilinear over 1 mm (they vary over centimetres); shading
//! arithmetic is f32, so pixel values may differ by one level from f64. Determinism is
//! unaffected: the same seed and commands give the same images on every run.
//!
//! Broccoli heads are their own mesh with smooth dome normals (the bumps stay in the
//! geometry and the texture); see `mesh::floret_mesh`. The fork's handle end, seen from
//! the overhead camera at the home pose, is drawn in a dark mount colour: in plain steel it
//! was lit to near white and read as a bite-shaped notch in whatever item lay under it.
//! A plate modifier (sauce, oil) tints the pattern's accent colour as well as the base, and
//! its sheen is a sharp film highlight (`LightF::shade_glazed`) instead of widening the
//! food's broad lobe, which had washed the sauce colour out of every flat top.

pub mod mesh;
pub mod raster;
#[cfg(test)]
mod reference;
pub mod shade;
mod static_layer;
pub(crate) mod texture;

pub use shade::Lighting;

use crate::image::{DepthImage, RgbImage};
use crate::world::{ItemState, World};
use mesh::Mesh;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use raster::{Pinhole, Rect, Target, MAT_ITEM0, MAT_METAL, MAT_NONE, MAT_PLATE};
use serde::{Deserialize, Serialize};
use shade::{Blob, LightF};
use static_layer::{blob_reach, ground_rect, Drawn, StaticLayer};
use std::collections::BTreeMap;
use std::time::Duration;
use texture::{ItemTexture, ShadowMap, TableNoise};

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
pub(crate) const TABLE_BELOW: f64 = 0.012;
/// Material code of the fork's handle (dark mount plastic); internal to the renderer.
const MAT_MOUNT: u16 = 4;
const PLATE_ALBEDO: [f32; 3] = [236.0, 235.0, 229.0];
const METAL_ALBEDO: [f32; 3] = [200.0, 203.0, 208.0];
const MOUNT_ALBEDO: [f32; 3] = [52.0, 54.0, 60.0];
const BACKGROUND: [u8; 3] = [30, 30, 34];

/// One item's render assets, rebuilt when its geometry or damage changes.
struct ItemVis {
    key: [u64; 5],
    mesh: Mesh,
    tex: ItemTexture,
}

#[derive(Default)]
pub(crate) struct MeshCache {
    items: BTreeMap<u32, ItemVis>,
    plate_rim: Option<Mesh>,
    /// Fork steel (tines and neck) and handle.
    fork: Option<(Mesh, Mesh)>,
    shadow: Option<(Vec<u64>, ShadowMap)>,
    overhead: Option<StaticLayer>,
    /// Scratch G-buffers: [overhead dynamic, wrist static, wrist dynamic].
    targets: [Option<Target>; 3],
    /// Last frame per camera (overhead, wrist) with the scene key it was made for.
    frames: [Option<(Vec<u64>, CameraFrame)>; 2],
}

impl MeshCache {
    pub fn invalidate(&mut self, id: u32) {
        self.items.remove(&id);
    }
}

fn target(slot: &mut Option<Target>, w: usize, h: usize) -> &mut Target {
    if slot.as_ref().is_none_or(|t| t.w != w || t.h != h) {
        *slot = Some(Target::new(w, h));
    }
    slot.as_mut().expect("target")
}

fn push_iso(k: &mut Vec<u64>, iso: &Isometry3<f64>) {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    k.extend([t.x, t.y, t.z, q.x, q.y, q.z, q.w].map(f64::to_bits));
}

/// Everything the shader needs per pixel, in f32.
struct Ctx<'a> {
    w: usize,
    cam: [f32; 3],
    /// World ray through pixel (x, y): r0 + x * rx + y * ry (unit camera-z component).
    r0: [f32; 3],
    rx: [f32; 3],
    ry: [f32; 3],
    lf: LightF,
    plate_c: [f32; 2],
    plate_r2: f32,
    zp: f32,
    zt: f32,
    shadow: &'a ShadowMap,
    /// The fork's blob (x, y, 1/r^2, strength), when it is drawn in this pass.
    fork_blob: Option<[f32; 4]>,
    /// Per item index: texture, sheen and glaze (None: not drawn).
    items: Vec<Option<(&'a ItemTexture, f32, f32)>>,
    table: &'static TableNoise,
}

impl Ctx<'_> {
    #[inline(always)]
    fn shadow_at(&self, x: f32, y: f32) -> f32 {
        let mut s = self.shadow.sample(x, y);
        if let Some(b) = self.fork_blob {
            let d2 = ((x - b[0]) * (x - b[0]) + (y - b[1]) * (y - b[1])) * b[2];
            if d2 < 4.0 {
                let t = 1.0 - d2 * 0.25;
                s *= 1.0 - b[3] * t * t;
            }
        }
        s
    }

    /// Shades the pixels of `r` into `rgb` / `depth`. With `analytic`, every pixel is
    /// resolved (plate disc, table, background, or the G-buffer's surface); without, only
    /// pixels `t` covers are written.
    ///
    /// A row is shaded in runs of [`RUN`] pixels: the rays, view vectors, plane hits,
    /// normalisation and lighting are loops over the run's lanes (the compiler makes them
    /// SIMD), and only what each pixel shows and its lookups (texture, shadow, table grain)
    /// are decided pixel by pixel. Each lane does the f32 operations of the per-pixel
    /// shader in the same order, so the frames are the same bit for bit.
    fn shade_rect(&self, t: &Target, r: Rect, rgb: &mut [u8], depth: &mut [f32], analytic: bool) {
        #[cfg(test)]
        if reference::USE.with(|u| u.get()) {
            return self.shade_rect_reference(t, r, rgb, depth, analytic);
        }
        for py in r.y0..r.y1 {
            let yf = py as f32;
            let rowd = [
                self.r0[0] + yf * self.ry[0],
                self.r0[1] + yf * self.ry[1],
                self.r0[2] + yf * self.ry[2],
            ];
            let mut x0 = r.x0;
            while x0 < r.x1 {
                let n = RUN.min(r.x1 - x0);
                let i0 = py * self.w + x0;
                // Without `analytic` only covered pixels are shaded: skip empty runs whole.
                if analytic || t.mat[i0..i0 + n].iter().any(|&m| m != MAT_NONE as u16) {
                    self.shade_run(t, rowd, x0, i0, n, rgb, depth, analytic);
                }
                x0 += n;
            }
        }
    }

    /// Shades pixels `x0 .. x0 + n` (`n <= RUN`) of the row whose ray offset is `rowd`;
    /// `i0` is the first pixel's index. Lanes past `n` are computed and not written.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn shade_run(
        &self,
        t: &Target,
        rowd: [f32; 3],
        x0: usize,
        i0: usize,
        n: usize,
        rgb: &mut [u8],
        depth: &mut [f32],
        analytic: bool,
    ) {
        // Rays and view vectors; the plate- and table-plane hits of downward rays (used
        // only where the ray points down). Exact: pixel numbers are far below 2^24.
        let xf0 = x0 as f32;
        let mut d = [[0f32; RUN]; 3];
        let mut view = [[0f32; RUN]; 3];
        let (mut sp, mut st) = ([0f32; RUN], [0f32; RUN]);
        let (mut plate_hit, mut table_hit) = ([[0f32; RUN]; 2], [[0f32; RUN]; 2]);
        let mut in_disc = [false; RUN];
        for l in 0..RUN {
            let xf = xf0 + LANE[l];
            let dl = [
                rowd[0] + xf * self.rx[0],
                rowd[1] + xf * self.rx[1],
                rowd[2] + xf * self.rx[2],
            ];
            let il = 1.0 / (dl[0] * dl[0] + dl[1] * dl[1] + dl[2] * dl[2]).sqrt();
            for k in 0..3 {
                d[k][l] = dl[k];
                view[k][l] = -dl[k] * il;
            }
            let inv = 1.0 / dl[2];
            let s = (self.zp - self.cam[2]) * inv;
            let (hx, hy) = (self.cam[0] + s * dl[0], self.cam[1] + s * dl[1]);
            let (ex, ey) = (hx - self.plate_c[0], hy - self.plate_c[1]);
            in_disc[l] = ex * ex + ey * ey < self.plate_r2;
            sp[l] = s;
            plate_hit[0][l] = hx;
            plate_hit[1][l] = hy;
            let s = (self.zt - self.cam[2]) * inv;
            st[l] = s;
            table_hit[0][l] = self.cam[0] + s * dl[0];
            table_hit[1][l] = self.cam[1] + s * dl[1];
        }
        // What each pixel shows: its albedo, normal (not yet unit), sheen, glaze, shadow
        // and depth. Flat surfaces get the normal (0, 0, 1), which normalises to itself.
        let mut shown = [Shown::Skip; RUN];
        let mut albedo = [[0f32; RUN]; 3];
        let mut nrm = [[0f32; RUN], [0f32; RUN], [1f32; RUN]];
        let (mut sheen, mut glaze) = ([0f32; RUN], [0f32; RUN]);
        let (mut shade, mut z) = ([1f32; RUN], [0f32; RUN]);
        for l in 0..n {
            let i = i0 + l;
            let m = t.mat[i];
            if !analytic && m == MAT_NONE as u16 {
                continue;
            }
            let dr = t.depth[i];
            shown[l] = Shown::Lit;
            let mut flat = |l: usize, a: [f32; 3], s: f32, sh: f32, zz: f32| {
                for k in 0..3 {
                    albedo[k][l] = a[k];
                }
                sheen[l] = s;
                shade[l] = sh;
                z[l] = zz;
            };
            if analytic && d[2][l] < 0.0 {
                if in_disc[l] && sp[l] < dr - 1e-5 {
                    let sh = self.shadow_at(plate_hit[0][l], plate_hit[1][l]);
                    flat(l, PLATE_ALBEDO, 0.35, sh, sp[l]);
                    continue;
                }
                if m == MAT_NONE as u16 {
                    if st[l] <= 0.0 {
                        shown[l] = Shown::Background;
                        continue;
                    }
                    let (wx, wy) = (table_hit[0][l], table_hit[1][l]);
                    let g = self.table.at(wx, wy);
                    let a = [120.0 + 14.0 * g, 92.0 + 10.0 * g, 66.0 + 8.0 * g];
                    flat(l, a, 0.05, self.shadow_at(wx, wy), st[l]);
                    continue;
                }
            }
            if m == MAT_NONE as u16 {
                shown[l] = Shown::Background;
                continue;
            }
            let nn = t.nrm[i];
            for k in 0..3 {
                nrm[k][l] = nn[k];
            }
            let (a, s, g, sh) = match m {
                MAT_PLATE_U16 => {
                    let (wx, wy) = (self.cam[0] + dr * d[0][l], self.cam[1] + dr * d[1][l]);
                    (PLATE_ALBEDO, 0.35, 0.0, self.shadow_at(wx, wy))
                }
                MAT_METAL_U16 => (METAL_ALBEDO, 1.2, 0.0, 1.0),
                MAT_MOUNT => (MOUNT_ALBEDO, 0.3, 0.0, 1.0),
                _ => match self
                    .items
                    .get((m - MAT_ITEM0 as u16) as usize)
                    .copied()
                    .flatten()
                {
                    Some((tex, sheen, glaze)) => {
                        let uv = t.uv[i];
                        (tex.sample(uv[0], uv[1]), sheen, glaze, 1.0)
                    }
                    None => {
                        shown[l] = Shown::Background;
                        z[l] = dr;
                        continue;
                    }
                },
            };
            for k in 0..3 {
                albedo[k][l] = a[k];
            }
            (sheen[l], glaze[l], shade[l], z[l]) = (s, g, sh, dr);
        }
        // Unit normals and lighting, lane by lane.
        let mut out = [[0u8; 3]; RUN];
        for l in 0..RUN {
            let nn = [nrm[0][l], nrm[1][l], nrm[2][l]];
            let inn = 1.0
                / (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2])
                    .max(1e-18)
                    .sqrt();
            out[l] = self.lf.shade_glazed(
                [albedo[0][l], albedo[1][l], albedo[2][l]],
                [nn[0] * inn, nn[1] * inn, nn[2] * inn],
                [view[0][l], view[1][l], view[2][l]],
                sheen[l],
                glaze[l],
                shade[l],
            );
        }
        for l in 0..n {
            let i = i0 + l;
            let c = match shown[l] {
                Shown::Skip => continue,
                Shown::Background => BACKGROUND,
                Shown::Lit => out[l],
            };
            rgb[i * 3..i * 3 + 3].copy_from_slice(&c);
            depth[i] = z[l];
        }
    }
}

/// Pixels of a row shaded together by [`Ctx::shade_rect`].
const RUN: usize = 8;
/// Lane offsets within a run, as f32.
const LANE: [f32; RUN] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// What a pixel of a run shows.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shown {
    /// Not written (a pass without `analytic` over a pixel nothing covers).
    Skip,
    Background,
    Lit,
}

const MAT_PLATE_U16: u16 = MAT_PLATE as u16;
const MAT_METAL_U16: u16 = MAT_METAL as u16;
/// Camera pose from position / look-at / up (all in one frame).
pub fn look_at(pos: [f64; 3], target: [f64; 3], up: [f64; 3]) -> Isometry3<f64> {
    let p = Vector3::from(pos);
    let z = (Vector3::from(target) - p).normalize();
    let u = Vector3::from(up);
    let y = -(u - z * u.dot(&z)).normalize();
    let x = y.cross(&z);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::from(p),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

impl World {
    /// Overhead RGB-D frame at the current simulated time.
    pub fn overhead_frame(&self) -> CameraFrame {
        let c = &self.cfg.overhead;
        let ext = look_at(c.position, c.look_at, c.up);
        self.render(
            0,
            ext,
            c.width,
            c.height,
            Pinhole {
                fx: c.fx,
                fy: c.fy,
                cx: c.cx,
                cy: c.cy,
            },
        )
    }

    /// Wrist camera frame (sees the tines and whatever is under or on them).
    pub fn wrist_frame(&self) -> CameraFrame {
        let c = &self.cfg.wrist;
        let ext = self.nominal_iso() * look_at(c.position, c.look_at, c.up);
        self.render(
            1,
            ext,
            c.width,
            c.height,
            Pinhole {
                fx: c.fx,
                fy: c.fy,
                cx: c.cx,
                cy: c.cy,
            },
        )
    }

    /// The post-contact image: `SimConfig::wrist_crop` = [x0, y0, size] of the wrist frame,
    /// resized to 200x200 when size differs (the paper crops 350x350 of 1280x720 and
    /// resizes to 200x200; the default wrist camera is chosen so the crop is 200 px).
    pub fn post_contact_image(&self, wrist_rgb: &RgbImage) -> RgbImage {
        let [x0, y0, s] = self.cfg.wrist_crop;
        wrist_rgb.crop(x0, y0, s, s).resize(200, 200)
    }

    /// What the static layer depends on: the items resting on the plate.
    fn static_key(&self) -> Vec<u64> {
        self.resting_keys().flat_map(|(_, k)| k).collect()
    }

    /// Per item resting on the plate: its index and its part of the static key.
    fn resting_keys(&self) -> impl Iterator<Item = (usize, [u64; 8])> + '_ {
        self.items
            .iter()
            .enumerate()
            .filter(|(_, it)| it.state == ItemState::OnPlate)
            .map(|(i, it)| {
                let key = [
                    it.id as u64,
                    it.place.x.to_bits(),
                    it.place.y.to_bits(),
                    it.place.yaw.to_bits(),
                    it.geom.a.to_bits(),
                    it.geom.b.to_bits(),
                    it.geom.h.to_bits(),
                    it.damaged as u64,
                ];
                (i, key)
            })
    }

    /// `static_key` plus the fork, the camera mount and what is carried.
    fn frame_key(&self, stat: &[u64]) -> Vec<u64> {
        let mut k = stat.to_vec();
        k.push(u64::MAX);
        push_iso(&mut k, &self.nominal_iso());
        push_iso(&mut k, &self.fork_iso());
        for it in &self.items {
            if let ItemState::OnFork { rel, .. } = &it.state {
                k.extend([
                    it.id as u64,
                    it.geom.a.to_bits(),
                    it.geom.b.to_bits(),
                    it.geom.h.to_bits(),
                    it.damaged as u64,
                ]);
                push_iso(&mut k, rel);
            }
        }
        k
    }

    /// The resting items' shadow blobs, each with its item's index.
    fn item_blobs(&self) -> Vec<(usize, Blob)> {
        let lt = &self.lighting;
        let (ox, oy) = (-lt.dir[0] / lt.dir[2], -lt.dir[1] / lt.dir[2]);
        let mut blobs = Vec::new();
        for (i, it) in self.items.iter().enumerate() {
            if it.state != ItemState::OnPlate {
                continue;
            }
            let r = it.geom.a.min(it.geom.b) * 0.6 + it.geom.bound_radius() * 0.4;
            let hh = it.geom.h * 0.6;
            let blob = Blob {
                x: it.place.x + ox * hh,
                y: it.place.y + oy * hh,
                inv_r2: 1.0 / (r * r),
                strength: 0.45,
            };
            blobs.push((i, blob));
        }
        blobs
    }

    fn fork_blob(&self) -> Option<Blob> {
        let lt = &self.lighting;
        let (ox, oy) = (-lt.dir[0] / lt.dir[2], -lt.dir[1] / lt.dir[2]);
        let f = self.fork_iso();
        let above = (f.translation.z - self.cfg.plate_surface_z).max(0.0);
        (above < 0.15).then(|| {
            let r = 0.008 + above * 0.15;
            Blob {
                x: f.translation.x + ox * (above + 0.02),
                y: f.translation.y + oy * (above + 0.02),
                inv_r2: 1.0 / (r * r),
                strength: 0.3 * (1.0 - above / 0.15),
            }
        })
    }

    fn render(
        &self,
        cam_id: usize,
        cam_to_robot: Isometry3<f64>,
        w: u32,
        h: u32,
        k: Pinhole,
    ) -> CameraFrame {
        let stat_key = self.static_key();
        let key = self.frame_key(&stat_key);
        let mut guard = self.mesh_cache.borrow_mut();
        let cache = &mut *guard;
        if let Some((fk, f)) = &cache.frames[cam_id] {
            if *fk == key && f.rgb.width == w && f.rgb.height == h && f.extrinsics == cam_to_robot {
                let mut f = f.clone();
                f.t = self.time();
                return f;
            }
        }
        let frame = self.render_uncached(
            cache,
            &stat_key,
            cam_id,
            cam_to_robot,
            w as usize,
            h as usize,
            k,
        );
        cache.frames[cam_id] = Some((key, frame.clone()));
        frame
    }

    #[allow(clippy::too_many_arguments)]
    fn render_uncached(
        &self,
        cache: &mut MeshCache,
        stat_key: &[u64],
        cam_id: usize,
        cam_to_robot: Isometry3<f64>,
        w: usize,
        h: usize,
        k: Pinhole,
    ) -> CameraFrame {
        let cfg = &self.cfg;
        let view = cam_to_robot.inverse();
        let tint = self.modifier.as_ref().map(|m| m.1.tint).unwrap_or([1.0; 3]);
        let extra_sheen = self.modifier.as_ref().map(|m| m.1.sheen).unwrap_or(0.0);
        // Item assets (lazily, once per geometry).
        for it in &self.items {
            if it.state == ItemState::Removed {
                continue;
            }
            let vkey = [
                it.geom.a.to_bits(),
                it.geom.b.to_bits(),
                it.geom.h.to_bits(),
                it.geom.seed,
                it.damaged as u64,
            ];
            if cache.items.get(&it.id).is_none_or(|v| v.key != vkey) {
                let food = &self.foods[it.food];
                let mesh = mesh::item_mesh(&it.geom);
                // The sauce coats the whole surface: the base colour was tinted at set-up,
                // the pattern's accent colour is tinted here.
                let acc = [
                    food.accent[0] * tint[0],
                    food.accent[1] * tint[1],
                    food.accent[2] * tint[2],
                ];
                let tex = ItemTexture::bake(food, it.colour, acc, &it.geom, it.damaged, &mesh);
                cache.items.insert(
                    it.id,
                    ItemVis {
                        key: vkey,
                        mesh,
                        tex,
                    },
                );
            }
        }
        if cache.shadow.as_ref().is_none_or(|s| s.0 != stat_key) {
            let blobs: Vec<Blob> = self.item_blobs().into_iter().map(|b| b.1).collect();
            cache.shadow = Some((stat_key.to_vec(), ShadowMap::bake(&blobs)));
        }
        let MeshCache {
            items: vis,
            plate_rim,
            fork,
            shadow,
            overhead,
            targets,
            ..
        } = cache;
        let plate_rim = plate_rim.get_or_insert_with(|| {
            let mut m = mesh::plate_mesh(cfg.plate_center, cfg.plate_surface_z, cfg.plate_radius_m);
            let (c, r2) = (cfg.plate_center, (cfg.plate_radius_m * 0.999).powi(2));
            let inner = |p: &[f64; 3]| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) < r2;
            let pos = m.pos.clone();
            // The flat disc is intersected analytically; keep the rim only.
            m.tris
                .retain(|t| t.iter().all(|&v| !inner(&pos[v as usize])));
            m
        });
        let (steel, handle) = fork.get_or_insert_with(|| {
            let all = mesh::fork_mesh();
            let mut steel = all.clone();
            let mut handle = all;
            // The last box of `fork_mesh` (12 triangles) is the handle.
            let n = steel.tris.len() - 12;
            handle.tris.drain(..n);
            steel.tris.truncate(n);
            (steel, handle)
        });
        let shadow = &shadow.as_ref().expect("shadow map").1;
        let rot = cam_to_robot.rotation.to_rotation_matrix();
        let r = rot.matrix();
        let col = |j: usize| [r[(0, j)], r[(1, j)], r[(2, j)]];
        let (c0, c1, c2) = (col(0), col(1), col(2));
        let f3 = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
        let cam = cam_to_robot.translation.vector;
        let mut items_ctx: Vec<Option<(&ItemTexture, f32, f32)>> = vec![None; self.items.len()];
        for (i, it) in self.items.iter().enumerate() {
            if it.state != ItemState::Removed {
                // A modifier's sheen is a film on top (sharp lobe); a negative one dulls.
                let sheen = (self.foods[it.food].sheen + extra_sheen.min(0.0)).max(0.0) as f32;
                let glaze = extra_sheen.max(0.0) as f32;
                items_ctx[i] = vis.get(&it.id).map(|v| (&v.tex, sheen, glaze));
            }
        }
        let zp = cfg.plate_surface_z;
        let mut ctx = Ctx {
            w,
            cam: f3([cam.x, cam.y, cam.z]),
            r0: f3([0, 1, 2].map(|i| c2[i] - c0[i] * k.cx / k.fx - c1[i] * k.cy / k.fy)),
            rx: f3(c0.map(|v| v / k.fx)),
            ry: f3(c1.map(|v| v / k.fy)),
            lf: LightF::new(&self.lighting),
            plate_c: [cfg.plate_center[0] as f32, cfg.plate_center[1] as f32],
            plate_r2: (cfg.plate_radius_m * cfg.plate_radius_m) as f32,
            zp: zp as f32,
            zt: (zp - TABLE_BELOW) as f32,
            shadow,
            fork_blob: None,
            items: items_ctx,
            table: TableNoise::get(),
        };
        let fork_blob = self
            .fork_blob()
            .map(|b| [b.x as f32, b.y as f32, b.inv_r2 as f32, b.strength as f32]);
        let ident = Isometry3::identity();
        // Draws the static layer inside `r` (the same pixels as drawing it whole).
        let draw_static = |t: &mut Target, r: Rect| {
            t.clear(r, None);
            raster::draw_fast(t, r, plate_rim, &ident, &view, k, MAT_PLATE as u16);
            for (i, it) in self.items.iter().enumerate() {
                if it.state == ItemState::OnPlate {
                    let m = &vis[&it.id].mesh;
                    raster::draw_fast(
                        t,
                        r,
                        m,
                        &self.item_iso(it),
                        &view,
                        k,
                        MAT_ITEM0 as u16 + i as u16,
                    );
                }
            }
        };
        let (mut rgb, mut depth);
        if cam_id == 0 {
            // Fixed camera: keep the shaded static layer (without the fork's shadow); when
            // the plate changes, draw and shade again only where it changed.
            let stale = overhead
                .as_ref()
                .is_none_or(|l| l.key != stat_key || l.target.w != w || l.target.h != h);
            if stale {
                let full = Rect {
                    x0: 0,
                    y0: 0,
                    x1: w,
                    y1: h,
                };
                let items: Vec<Drawn> = self
                    .resting_keys()
                    .map(|(index, key)| {
                        let it = &self.items[index];
                        let m = &vis[&it.id].mesh;
                        let rect = raster::screen_bounds(w, h, m, &self.item_iso(it), &view, k)
                            .unwrap_or(full);
                        Drawn { index, key, rect }
                    })
                    .collect();
                let blobs = self.item_blobs();
                let grid = shadow.grid();
                let blob_rect = |b: &Blob| ground_rect(&view, k, w, h, b.x, b.y, blob_reach(b), zp);
                let old = overhead
                    .take()
                    .filter(|l| l.target.w == w && l.target.h == h);
                let dirty = old
                    .as_ref()
                    .and_then(|l| l.dirty_rects(&items, &blobs, grid, blob_rect));
                #[cfg(test)]
                let dirty = dirty.filter(|_| !reference::USE.with(|u| u.get()));
                let layer = match (old, dirty) {
                    (Some(mut l), Some(rects)) => {
                        for r in rects {
                            draw_static(&mut l.target, r);
                            ctx.shade_rect(&l.target, r, &mut l.rgb, &mut l.depth, true);
                        }
                        l
                    }
                    (old, _) => {
                        // The old layer's buffers are reused (as the moving camera's are):
                        // `draw_static` clears what the shader reads.
                        let mut t = old.map(|l| l.target).unwrap_or_else(|| Target::new(w, h));
                        draw_static(&mut t, full);
                        let (mut srgb, mut sdepth) = (vec![0u8; w * h * 3], vec![0f32; w * h]);
                        ctx.shade_rect(&t, full, &mut srgb, &mut sdepth, true);
                        StaticLayer {
                            key: Vec::new(),
                            target: t,
                            rgb: srgb,
                            depth: sdepth,
                            items: Vec::new(),
                            blobs: Vec::new(),
                            grid,
                        }
                    }
                };
                *overhead = Some(StaticLayer {
                    key: stat_key.to_vec(),
                    items,
                    blobs,
                    grid,
                    ..layer
                });
            }
            let layer = overhead.as_ref().expect("static layer");
            rgb = layer.rgb.clone();
            depth = layer.depth.clone();
            let stat = &layer.target;
            ctx.fork_blob = fork_blob;
            if let Some(b) = fork_blob {
                // Re-shade the static pixels the fork's shadow can reach (it is 1 outside).
                let rr = 2.0 / (b[2] as f64).sqrt();
                let rect = ground_rect(&view, k, w, h, b[0] as f64, b[1] as f64, rr, zp);
                ctx.shade_rect(stat, rect, &mut rgb, &mut depth, true);
            }
        } else {
            // Moving camera: the whole static layer, with the fork's shadow, every frame.
            let t = target(&mut targets[1], w, h);
            draw_static(t, t.full());
            rgb = vec![0u8; w * h * 3];
            depth = vec![0f32; w * h];
            ctx.fork_blob = fork_blob;
            ctx.shade_rect(t, t.full(), &mut rgb, &mut depth, true);
        }
        // Dynamic layer: the fork and what it carries, over the static depth.
        let fork_iso = self.fork_iso();
        let mut dynamic: Vec<(&Mesh, Isometry3<f64>, u16)> = vec![
            (steel, fork_iso, MAT_METAL as u16),
            (handle, fork_iso, MAT_MOUNT),
        ];
        for (i, it) in self.items.iter().enumerate() {
            if let ItemState::OnFork { .. } = it.state {
                dynamic.push((
                    &vis[&it.id].mesh,
                    self.item_iso(it),
                    MAT_ITEM0 as u16 + i as u16,
                ));
            }
        }
        let mut rect: Option<Rect> = None;
        for (m, iso, _) in &dynamic {
            let b = raster::screen_bounds(w, h, m, iso, &view, k).unwrap_or(Rect {
                x0: 0,
                y0: 0,
                x1: w,
                y1: h,
            });
            rect = Some(match rect {
                None => b,
                Some(a) => Rect {
                    x0: a.x0.min(b.x0),
                    y0: a.y0.min(b.y0),
                    x1: a.x1.max(b.x1),
                    y1: a.y1.max(b.y1),
                },
            });
        }
        let rect = rect.unwrap_or(Rect {
            x0: 0,
            y0: 0,
            x1: 0,
            y1: 0,
        });
        if !rect.is_empty() {
            let dt = target(&mut targets[if cam_id == 0 { 0 } else { 2 }], w, h);
            dt.clear(rect, Some(&depth));
            for (m, iso, code) in &dynamic {
                raster::draw_fast(dt, rect, m, iso, &view, k, *code);
            }
            ctx.shade_rect(dt, rect, &mut rgb, &mut depth, false);
        }
        CameraFrame {
            t: self.time(),
            rgb: RgbImage {
                width: w as u32,
                height: h as u32,
                data: rgb,
            },
            depth: DepthImage {
                width: w as u32,
                height: h as u32,
                data: depth,
            },
            intrinsics: Intrinsics {
                width: w as u32,
                height: h as u32,
                fx: k.fx,
                fy: k.fy,
                cx: k.cx,
                cy: k.cy,
            },
            extrinsics: cam_to_robot,
        }
    }
}
