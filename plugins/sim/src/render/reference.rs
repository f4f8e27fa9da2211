//! The scalar per-pixel shader as it was before [`Ctx::shade_rect`] shaded runs of pixels
//! together, kept only as the tests' oracle: every frame must come out bit for bit as it
//! shaded them (test `run_shader_equals_the_per_pixel_shader`).

use super::*;
use std::cell::Cell;

thread_local! {
    /// Set by a test: frames of this thread are made as before, by the reference shader
    /// and with the overhead camera's static layer drawn and shaded whole on any change.
    pub(super) static USE: Cell<bool> = const { Cell::new(false) };
}

/// The lighting functions as they were (with their branches).
impl LightF {
    /// [`light`] in f32 for a unit normal `n` and unit view vector `view`.
    #[inline(always)]
    fn shade_old(
        &self,
        albedo: [f32; 3],
        n: [f32; 3],
        view: [f32; 3],
        sheen: f32,
        shade: f32,
    ) -> [u8; 3] {
        self.shade_glazed_old(albedo, n, view, sheen, 0.0, shade)
    }

    /// As [`LightF::shade`], plus a glaze (sauce or oil film): a sharp highlight lobe
    /// (exponent 256) of strength `glaze`. A film is smooth, so its sheen shows as small
    /// bright spots on curved surfaces rather than a broad wash that bleaches the tint.
    #[inline(always)]
    fn shade_glazed_old(
        &self,
        albedo: [f32; 3],
        n: [f32; 3],
        view: [f32; 3],
        sheen: f32,
        glaze: f32,
        shade: f32,
    ) -> [u8; 3] {
        let l = self.dir;
        let ndl = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
        let diffuse = self.ambient + self.intensity * ndl * shade;
        let mut spec = 0.0;
        if sheen > 0.0 || glaze > 0.0 {
            let h = [l[0] + view[0], l[1] + view[1], l[2] + view[2]];
            let hh = h[0] * h[0] + h[1] * h[1] + h[2] * h[2];
            let ndh = (n[0] * h[0] + n[1] * h[1] + n[2] * h[2]).max(0.0) / hh.max(1e-18).sqrt();
            let p = ndh * ndh;
            let p = p * p;
            let p = p * p;
            let p = p * p;
            let p32 = p * p;
            let mut lobes = sheen * p32;
            // Only a plate modifier glazes; without one `glaze * p256` is +0 and adding
            // it changes no bit, so the three extra squarings are skipped.
            if glaze > 0.0 {
                let p256 = p32 * p32;
                let p256 = p256 * p256;
                let p256 = p256 * p256;
                lobes += glaze * p256;
            }
            spec = lobes * 200.0 * shade;
        }
        // `as u8` saturates, so this is round-half-up clamped to 0..=255.
        [
            (albedo[0] * diffuse * self.tint[0] + spec + 0.5) as u8,
            (albedo[1] * diffuse * self.tint[1] + spec + 0.5) as u8,
            (albedo[2] * diffuse * self.tint[2] + spec + 0.5) as u8,
        ]
    }
}

impl Ctx<'_> {
    /// The per-pixel shader [`Ctx::shade_rect`] replaced, unchanged.
    pub(super) fn shade_rect_reference(
        &self,
        t: &Target,
        r: Rect,
        rgb: &mut [u8],
        depth: &mut [f32],
        analytic: bool,
    ) {
        let up = [0.0f32, 0.0, 1.0];
        for py in r.y0..r.y1 {
            let yf = py as f32;
            let rowd = [
                self.r0[0] + yf * self.ry[0],
                self.r0[1] + yf * self.ry[1],
                self.r0[2] + yf * self.ry[2],
            ];
            for px in r.x0..r.x1 {
                let i = py * self.w + px;
                let m = t.mat[i];
                if !analytic && m == MAT_NONE as u16 {
                    continue;
                }
                let xf = px as f32;
                let d = [
                    rowd[0] + xf * self.rx[0],
                    rowd[1] + xf * self.rx[1],
                    rowd[2] + xf * self.rx[2],
                ];
                let dr = t.depth[i];
                let il = 1.0 / (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let view = [-d[0] * il, -d[1] * il, -d[2] * il];
                let (px_rgb, z) = 'px: {
                    if analytic && d[2] < 0.0 {
                        let inv = 1.0 / d[2];
                        let sp = (self.zp - self.cam[2]) * inv;
                        let (hx, hy) = (self.cam[0] + sp * d[0], self.cam[1] + sp * d[1]);
                        let (ex, ey) = (hx - self.plate_c[0], hy - self.plate_c[1]);
                        if ex * ex + ey * ey < self.plate_r2 && sp < dr - 1e-5 {
                            break 'px (
                                self.lf.shade_old(
                                    PLATE_ALBEDO,
                                    up,
                                    view,
                                    0.35,
                                    self.shadow_at(hx, hy),
                                ),
                                sp,
                            );
                        }
                        if m == MAT_NONE as u16 {
                            let st = (self.zt - self.cam[2]) * inv;
                            if st <= 0.0 {
                                break 'px (BACKGROUND, 0.0);
                            }
                            let (wx, wy) = (self.cam[0] + st * d[0], self.cam[1] + st * d[1]);
                            let g = self.table.at(wx, wy);
                            let a = [120.0 + 14.0 * g, 92.0 + 10.0 * g, 66.0 + 8.0 * g];
                            break 'px (
                                self.lf.shade_old(a, up, view, 0.05, self.shadow_at(wx, wy)),
                                st,
                            );
                        }
                    }
                    if m == MAT_NONE as u16 {
                        break 'px (BACKGROUND, 0.0);
                    }
                    let nn = t.nrm[i];
                    let inn = 1.0
                        / (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2])
                            .max(1e-18)
                            .sqrt();
                    let n = [nn[0] * inn, nn[1] * inn, nn[2] * inn];
                    let c = match m {
                        MAT_PLATE_U16 => {
                            let (wx, wy) = (self.cam[0] + dr * d[0], self.cam[1] + dr * d[1]);
                            self.lf
                                .shade_old(PLATE_ALBEDO, n, view, 0.35, self.shadow_at(wx, wy))
                        }
                        MAT_METAL_U16 => self.lf.shade_old(METAL_ALBEDO, n, view, 1.2, 1.0),
                        MAT_MOUNT => self.lf.shade_old(MOUNT_ALBEDO, n, view, 0.3, 1.0),
                        _ => match self
                            .items
                            .get((m - MAT_ITEM0 as u16) as usize)
                            .copied()
                            .flatten()
                        {
                            Some((tex, sheen, glaze)) => {
                                let uv = t.uv[i];
                                self.lf.shade_glazed_old(
                                    tex.sample(uv[0], uv[1]),
                                    n,
                                    view,
                                    sheen,
                                    glaze,
                                    1.0,
                                )
                            }
                            None => BACKGROUND,
                        },
                    };
                    (c, dr)
                };
                rgb[i * 3..i * 3 + 3].copy_from_slice(&px_rgb);
                depth[i] = z;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::USE;
    use crate::{CameraFrame, Catalog, ForkPose, Plate, SimConfig, World};
    use std::path::PathBuf;
    use std::time::Duration;

    fn frames(w: &World, reference: bool) -> [CameraFrame; 2] {
        USE.with(|u| u.set(reference));
        let f = [w.overhead_frame(), w.wrist_frame()];
        USE.with(|u| u.set(false));
        f
    }

    fn assert_same(a: &[CameraFrame; 2], b: &[CameraFrame; 2], what: &str) {
        for (cam, (a, b)) in ["overhead", "wrist"].iter().zip(a.iter().zip(b)) {
            assert!(a.rgb == b.rgb, "{what}: {cam} colours differ");
            let bits =
                |f: &CameraFrame| f.depth.data.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
            assert!(bits(a) == bits(b), "{what}: {cam} depths differ");
        }
    }

    /// Small cameras (debug builds shade slowly), with widths that leave a partial run at
    /// the end of each row and a rectangle (the fork's) that starts mid-run.
    fn config() -> SimConfig {
        let mut c = SimConfig::default();
        let scale = |cam: &mut crate::CameraConfig, w: u32, h: u32| {
            let s = w as f64 / cam.width as f64;
            (cam.fx, cam.fy) = (cam.fx * s, cam.fy * s);
            (cam.cx, cam.cy) = (cam.cx * s, cam.cy * s);
            (cam.width, cam.height) = (w, h);
        };
        scale(&mut c.overhead, 213, 160);
        scale(&mut c.wrist, 107, 80);
        c.wrist_crop = [20, 6, 66];
        c
    }

    /// Every frame of a pierce-and-lift over an item and of items taken away by hand, on
    /// plates with and without a sauce (the glaze lobe), comes out of the run shader and
    /// the partly re-shaded static layer exactly as the per-pixel shader made them with
    /// whole re-renders: the static layer, the fork's shadow over it, the wrist camera's
    /// full frames and the dynamic layer, before and after items leave the plate.
    #[test]
    fn run_shader_equals_the_per_pixel_shader() {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        let cat = Catalog::load(root.join("config/foods.yaml")).expect("catalog");
        for (name, seed) in [
            ("plate1", 1),
            ("plate4", 2),
            ("plate6", 3),
            ("sauteed_soy", 4),
        ] {
            let plate =
                Plate::load(root.join(format!("config/plates/{name}.yaml")), &cat).expect("plate");
            let mut a = World::new(&cat, &plate, seed, config());
            let mut b = World::new(&cat, &plate, seed, config());
            assert_same(
                &frames(&a, false),
                &frames(&b, true),
                &format!("{name}: home"),
            );
            let items = a.annotator().items();
            for (n, it) in items.iter().take(3).enumerate() {
                let top = a.config().plate_surface_z + it.height_m;
                let pose = |z: f64, roll: f64| ForkPose {
                    position: [it.position[0], it.position[1], z],
                    roll,
                    pitch: 0.1,
                };
                for (k, (z, roll, speed, steps)) in [
                    (top + 0.03, 0.3, 0.3, 3),
                    (top - 0.01, 0.3, 0.05, 3),
                    (top + 0.05, 0.0, 0.2, 3),
                ]
                .into_iter()
                .enumerate()
                {
                    for w in [&mut a, &mut b] {
                        w.move_to(pose(z, roll), speed, 2.0, None);
                    }
                    for s in 0..steps {
                        for w in [&mut a, &mut b] {
                            w.step_for(Duration::from_millis(150));
                        }
                        let what = format!("{name} seed {seed}: item {n}, move {k}, step {s}");
                        assert_same(&frames(&a, false), &frames(&b, true), &what);
                    }
                }
                // What the pierce left: off the fork, or (every other item) off the plate
                // by hand.
                for w in [&mut a, &mut b] {
                    w.operator().remove_from_fork();
                    if n % 2 == 1 {
                        w.operator().remove_item_at(it.position);
                    }
                }
                let what = format!("{name} seed {seed}: item {n} removed");
                assert_same(&frames(&a, false), &frames(&b, true), &what);
            }
            // The rest taken away one by one (the shadow map's extent shrinks on the way).
            for (n, it) in items.iter().enumerate().skip(3) {
                for w in [&mut a, &mut b] {
                    w.operator().remove_item_at(it.position);
                }
                let what = format!("{name} seed {seed}: item {n} removed by hand");
                assert_same(&frames(&a, false), &frames(&b, true), &what);
            }
        }
    }
}
