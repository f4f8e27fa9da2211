//! The simulated feeding world: plate, items, fork robot, F/T sensor and cameras.
//!
//! Why explicit time: `step_to` is the only thing that advances the world, in fixed 1 kHz
//! physics steps, and nothing reads the wall clock. A seed plus a sequence of commands
//! therefore reproduces a run bit for bit, and a test can simulate a minute of robot time
//! in milliseconds. The public methods here are the ones a hardware driver could also
//! serve (robot state and commands, F/T samples, camera frames). Ground truth lives behind
//! `operator()`, `annotator()` and `experimenter_record()`, the human roles of the paper.

use crate::catalog::{Catalog, Food, Modifier, Primitive};
use crate::config::SimConfig;
use crate::contact::{
    solve_deflection, tine_force, tine_force_at, ItemPhysics, TineContact, TineState, TINES,
    TINE_OFFSETS,
};
use crate::ft::{FtSample, FtSensor};
use crate::geometry::ItemGeom;
use crate::outcome::{sample_outcome, AttemptFeatures, FailureMode, Outcome};
use crate::plate::{layout, Placement, Plate};
use crate::record::{AttemptRecord, ExperimenterRecord};
use crate::render::Lighting;
use crate::rng::Rng;
use crate::robot::{
    ForceGuard, ForkPose, ForkVelocity, MotionStatus, Robot, RobotLimits, RobotState,
};
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::time::Duration;

const G: f64 = 9.81;
/// Pitch at which a scoop counts as complete (the paper scoops to 80 deg).
const SCOOP_PITCH: f64 = 70.0 * std::f64::consts::PI / 180.0;
/// Insertion pitch above which the attempt counts as an angled skewer.
const ANGLED_PITCH: f64 = 30.0 * std::f64::consts::PI / 180.0;

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum ItemState {
    OnPlate,
    /// Carried by the fork; `rel` is the item's pose in the physical fork frame.
    OnFork {
        rel: Isometry3<f64>,
        drop_at_ns: Option<u64>,
    },
    Removed,
}

#[derive(Clone, Debug)]
pub(crate) struct SlipMotion {
    pub dir: [f64; 2],
    pub remaining_m: f64,
}

#[derive(Clone, Debug)]
pub(crate) struct Item {
    pub id: u32,
    pub food: usize,
    pub geom: ItemGeom,
    /// This item's own stiffness, layer and pierce force (drawn around the catalog's).
    pub phys: ItemPhysics,
    pub place: Placement,
    pub colour: [f64; 3],
    pub state: ItemState,
    pub damaged: bool,
    pub tines: [TineState; TINES],
    /// Tines are left inside after a judged attempt: ignore contact until they are out.
    pub ghost: bool,
    pub in_contact: bool,
    pub slip_armed: bool,
    pub slip: Option<SlipMotion>,
    pub attempts: u32,
    pub failed: u32,
}

#[derive(Clone, Debug, Default)]
struct Episode {
    item: Option<usize>,
    peak_item_force: f64,
    peak_force: f64,
    plate_hit: bool,
    max_insert_pitch: f64,
    pitch_at_peak: f64,
    pierced_max: u8,
    angled: bool,
    /// Lowest commanded tip height in the episode, m.
    min_z: Option<f64>,
    /// Item-frame (u, v) of the tine midpoint at the episode's first item contact.
    first_contact_uv: Option<(f64, f64)>,
    lateral_error: Option<(f64, f64)>,
    /// The item the tines came down beside without touching it (below its top, within
    /// `miss_attribution_mm` of its outline), with the smallest gap seen, m.
    beside: Option<(usize, f64)>,
}

/// A deterministic simulated feeding cell.
pub struct World {
    pub(crate) cfg: SimConfig,
    pub(crate) foods: Vec<Food>,
    pub(crate) modifier: Option<(String, Modifier)>,
    pub(crate) seed: u64,
    t_ns: u64,
    step_ns: u64,
    robot: Robot,
    ft: FtSensor,
    pub(crate) items: Vec<Item>,
    /// Fork shift in its mount, fork frame (x, y), m.
    pub(crate) drift: [f64; 2],
    /// Each tine tip's height below the nominal tip line, mm (fixed for the fork).
    tine_dz: [f64; TINES],
    /// Deflection of the compliant fork at the last physics step, mm.
    pub(crate) deflection_mm: f64,
    /// Tine-item contacts of the current physics step (kept to reuse its allocation).
    contacts: Vec<TineContact>,
    rng_drift: Rng,
    rng_outcome: Rng,
    rng_slip: Rng,
    episode: Option<Episode>,
    await_clear: bool,
    pub(crate) record: ExperimenterRecord,
    pub(crate) lighting: Lighting,
    last_wrench: [f64; 6],
    /// The force magnitude the guard read at the previous physics step, N.
    guard_force_n: f64,
    pub(crate) mesh_cache: std::cell::RefCell<crate::render::MeshCache>,
}

/// Rotation of the fork frame: roll about world z, then pitch about the fork's y axis.
/// How much a guarded load may rise from one physics step to the next and still count as
/// falling (sensor noise), N.
const GUARD_NOISE_N: f64 = 0.3;

pub(crate) fn fork_rotation(roll: f64, pitch: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), roll)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), pitch)
}

impl World {
    /// Builds a world: draws the plate's foods, item sizes and colours, the layout and the
    /// lighting from `seed`.
    pub fn new(catalog: &Catalog, plate: &Plate, seed: u64, config: SimConfig) -> World {
        let mut rng_layout = Rng::stream(seed, "layout");
        let foods_on_plate = plate.draw_foods(config.default_items, &mut rng_layout);
        let mut geoms = Vec::new();
        let mut colours = Vec::new();
        let tint = plate
            .modifier
            .as_ref()
            .map(|m| m.1.tint)
            .unwrap_or([1.0; 3]);
        for (k, &fi) in foods_on_plate.iter().enumerate() {
            let f = &catalog.foods[fi];
            let draw =
                |rng: &mut Rng, ms: [f64; 2]| (rng.normal(ms[0], ms[1]).max(ms[0] * 0.5)) * 1e-3;
            let sx = draw(&mut rng_layout, f.size_mm[0]);
            let sy = draw(&mut rng_layout, f.size_mm[1]);
            let sz = draw(&mut rng_layout, f.size_mm[2]);
            let g = ItemGeom {
                shape: f.shape,
                a: 0.5 * sx.max(sy * 0.2),
                b: 0.5 * sy,
                h: sz,
                seed: crate::rng::hash64(seed ^ ((k as u64 + 1) * 7919)),
            };
            geoms.push(g);
            let mut c = [0.0; 3];
            let shade = rng_layout.normal(0.0, f.colour_variation * 0.5);
            for (i, ci) in c.iter_mut().enumerate() {
                *ci = ((f.rgb[i] + shade + rng_layout.normal(0.0, f.colour_variation * 0.5))
                    * tint[i])
                    .clamp(0.0, 255.0);
            }
            colours.push(c);
        }
        let places = layout(
            &geoms,
            config.plate_center,
            config.plate_radius_m,
            &mut rng_layout,
        );
        // Mechanics come from their own stream, so the layout of a seed does not depend on them.
        let mut rng_phys = Rng::stream(seed, "item-physics");
        let phys: Vec<ItemPhysics> = foods_on_plate
            .iter()
            .map(|&fi| ItemPhysics::draw(&catalog.foods[fi], &mut rng_phys))
            .collect();
        let mut rng_fork = Rng::stream(seed, "fork-tines");
        let mut tine_dz = [0.0; TINES];
        for dz in tine_dz.iter_mut() {
            *dz = rng_fork.normal(0.0, config.tine_height_sd_mm.max(0.0));
        }
        let items = foods_on_plate
            .iter()
            .zip(geoms)
            .zip(places)
            .zip(colours)
            .enumerate()
            .map(|(k, (((&food, geom), place), colour))| Item {
                id: k as u32,
                food,
                geom,
                phys: phys[k],
                place,
                colour,
                state: ItemState::OnPlate,
                damaged: false,
                tines: [TineState::default(); TINES],
                ghost: false,
                in_contact: false,
                slip_armed: false,
                slip: None,
                attempts: 0,
                failed: 0,
            })
            .collect();
        let limits = RobotLimits {
            workspace_min: config.workspace_min,
            workspace_max: config.workspace_max,
            max_speed_m_s: config.max_speed_m_s,
            max_angular_speed_rad_s: config.max_angular_speed_rad_s,
            pitch_min: -0.2,
            pitch_max: 90f64.to_radians(),
        };
        let home = ForkPose {
            position: [
                config.plate_center[0],
                config.plate_center[1],
                config.plate_surface_z + 0.15,
            ],
            roll: 0.0,
            pitch: 0.0,
        };
        let ft = FtSensor::new(
            config.ft_rate_hz,
            config.ft_noise_n,
            config.ft_noise_nm,
            config.ft_bias_n,
            config.ft_bias_nm,
            config.ft_drift_n_per_sqrt_s,
            seed,
        );
        let step_ns = (1e9 / config.physics_hz.max(1.0)).round() as u64;
        let lighting = Lighting::draw(
            &mut Rng::stream(seed, "lighting"),
            config.lighting_variation,
        );
        let mut w = World {
            foods: catalog.foods.clone(),
            modifier: plate.modifier.clone(),
            seed,
            t_ns: 0,
            step_ns,
            robot: Robot::new(home, limits),
            ft,
            items,
            drift: [0.0; 2],
            tine_dz,
            deflection_mm: 0.0,
            contacts: Vec::new(),
            rng_drift: Rng::stream(seed, "fork-drift"),
            rng_outcome: Rng::stream(seed, "outcome"),
            rng_slip: Rng::stream(seed, "slip"),
            episode: None,
            await_clear: false,
            record: ExperimenterRecord::default(),
            lighting,
            last_wrench: [0.0; 6],
            guard_force_n: 0.0,
            mesh_cache: Default::default(),
            cfg: config,
        };
        // Settle the sensor at t = 0 so that the first reading includes the tool weight.
        w.last_wrench = w.wrench(&[0.0; 3], &[0.0; 3]);
        w.ft.advance(0, w.last_wrench);
        w
    }

    /// The seed this world was built from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Simulated time.
    pub fn time(&self) -> Duration {
        Duration::from_nanos(self.t_ns)
    }

    /// Advances the physics in fixed steps up to `t` (rounded down to a whole step).
    pub fn step_to(&mut self, t: Duration) {
        let target = t.as_nanos() as u64;
        while self.t_ns + self.step_ns <= target {
            self.step();
        }
    }

    /// Convenience: advance by `dt`.
    pub fn step_for(&mut self, dt: Duration) {
        self.step_to(self.time() + dt);
    }

    // ----- robot interface -----

    pub fn robot_state(&self) -> RobotState {
        RobotState {
            t: self.time(),
            pose: self.robot.pose,
            velocity: self.robot.velocity,
            status: self.robot.status,
            limits: self.robot.limits,
        }
    }

    /// Straight-line move of the tine-tip midpoint, with angles interpolated in step; speeds
    /// are clamped to the limits. The guard (if any) replaces the previous one.
    pub fn move_to(
        &mut self,
        target: ForkPose,
        max_speed: f64,
        max_angular_speed: f64,
        guard: Option<ForceGuard>,
    ) {
        self.robot
            .move_to(target, max_speed, max_angular_speed, guard);
    }

    /// Constant-velocity motion for `duration` (clamped at the workspace limits).
    pub fn move_velocity(
        &mut self,
        velocity: ForkVelocity,
        duration: Duration,
        guard: Option<ForceGuard>,
    ) {
        self.robot
            .move_velocity(velocity, duration.as_secs_f64(), guard);
    }

    /// Stops at once, in the current step.
    pub fn stop(&mut self) {
        self.robot.stop();
    }

    // ----- force/torque interface -----

    /// All F/T samples produced since the last drain (oldest first; at most 60 s kept).
    pub fn drain_ft_samples(&mut self) -> Vec<FtSample> {
        self.ft.drain()
    }

    /// Zeroes the current F/T reading (software bias, Net F/T command 0x0042).
    pub fn tare_ft(&mut self) {
        self.ft.tare();
    }

    pub fn ft_rate_hz(&self) -> u64 {
        self.ft.rate_hz()
    }

    /// Fault injection and staleness bound of the F/T stream (the `SimForceTorque` config):
    /// no sample from `stop_at` on, for the nodes and the robot's force guard alike.
    pub fn set_ft_stream(&mut self, stop_at: Option<Duration>, stale_after: Duration) {
        self.ft.set_stream(stop_at, stale_after);
    }

    /// When the F/T stream is stale: the newest sample's age and the bound, s.
    pub fn ft_stale(&self) -> Option<(f64, f64)> {
        self.ft
            .stale_at(self.t_ns)
            .then(|| (self.ft.age_at(self.t_ns), self.ft.stale_after()))
    }

    // ----- ground truth roles -----

    /// The human operator (removes acquired or thrice-failed items). Ground truth: not
    /// for perception or skills.
    pub fn operator(&mut self) -> crate::operator::Operator<'_> {
        crate::operator::Operator { world: self }
    }

    /// The annotator (labels, item truth for datasets and tests). Ground truth: not for
    /// perception or skills.
    pub fn annotator(&self) -> crate::operator::Annotator<'_> {
        crate::operator::Annotator { world: self }
    }

    /// The experimenter's log of true outcomes. Ground truth: nodes never read it.
    pub fn experimenter_record(&self) -> &ExperimenterRecord {
        &self.record
    }

    // ----- internals -----

    pub(crate) fn t_ns(&self) -> u64 {
        self.t_ns
    }

    /// Physical fork frame (tine-tip midpoint including the mount shift) in the robot frame.
    pub(crate) fn fork_iso(&self) -> Isometry3<f64> {
        let p = self.robot.pose;
        let r = fork_rotation(p.roll, p.pitch);
        let tip = Vector3::from(p.position) + r * Vector3::new(self.drift[0], self.drift[1], 0.0);
        Isometry3::from_parts(
            Translation3::from(tip),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    /// Nominal fork frame (where the commanded pose says the tips are; the wrist camera
    /// and the sensor are rigid with it).
    pub(crate) fn nominal_iso(&self) -> Isometry3<f64> {
        let p = self.robot.pose;
        let r = fork_rotation(p.roll, p.pitch);
        Isometry3::from_parts(
            Translation3::from(Vector3::from(p.position)),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    pub(crate) fn item_iso(&self, it: &Item) -> Isometry3<f64> {
        match &it.state {
            ItemState::OnFork { rel, .. } => self.fork_iso() * rel,
            _ => Isometry3::from_parts(
                Translation3::new(it.place.x, it.place.y, self.cfg.plate_surface_z),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), it.place.yaw),
            ),
        }
    }

    /// Sensor-frame wrench from world-frame contact force and torque (about the sensor).
    fn wrench(&self, f_contact: &[f64; 3], t_contact: &[f64; 3]) -> [f64; 6] {
        let nominal = self.nominal_iso();
        let r = nominal.rotation;
        let sensor = nominal * Point3::new(0.0, 0.0, self.cfg.sensor_to_tip_m);
        let mut f = Vector3::from(*f_contact);
        let mut tq = Vector3::from(*t_contact);
        // Tool weight acts at the fork's centre of mass, halfway to the tips.
        let com = nominal * Point3::new(0.0, 0.0, self.cfg.sensor_to_tip_m * 0.5);
        let wt = Vector3::new(0.0, 0.0, -self.cfg.tool_mass_kg * G);
        f += wt;
        tq += (com - sensor).cross(&wt);
        for it in &self.items {
            if let ItemState::OnFork { .. } = it.state {
                let m = self.foods[it.food].mass_g * 1e-3;
                let w = Vector3::new(0.0, 0.0, -m * G);
                let pos = self.item_iso(it) * Point3::new(0.0, 0.0, it.geom.h * 0.5);
                f += w;
                tq += (pos - sensor).cross(&w);
            }
        }
        let fs = r.inverse() * f;
        let ts = r.inverse() * tq;
        [fs.x, fs.y, fs.z, ts.x, ts.y, ts.z]
    }

    fn step(&mut self) {
        let dt = self.step_ns as f64 * 1e-9;
        self.robot.step(dt);
        self.t_ns += self.step_ns;
        let fork = self.fork_iso();
        let nominal = self.nominal_iso();
        let sensor = nominal * Point3::new(0.0, 0.0, self.cfg.sensor_to_tip_m);
        let plate_z = self.cfg.plate_surface_z;
        let plate_k = self.cfg.plate_stiffness_n_per_mm;
        let confine_mm = self.cfg.tine_confinement_mm;
        // Commanded tine tips: the physical fork (mount shift included) with each tine's
        // own height; the fork's deflection is applied below.
        let tips: Vec<Point3<f64>> = TINE_OFFSETS
            .iter()
            .zip(self.tine_dz)
            .map(|(o, dz)| fork * Point3::new(0.0, *o, -dz * 1e-3))
            .collect();
        let mid = fork * Point3::origin();

        // Every tine-item pair in reach, at its commanded depth.
        let mut contacts = std::mem::take(&mut self.contacts);
        contacts.clear();
        let mut deepest: f64 = 0.0;
        for (j, q) in tips.iter().enumerate() {
            deepest = deepest.max((plate_z - q.z) * 1e3);
            for (ii, it) in self.items.iter_mut().enumerate() {
                if it.state != ItemState::OnPlate {
                    continue;
                }
                let dx = q.x - it.place.x;
                let dy = q.y - it.place.y;
                let br = it.geom.bound_radius() * 1.4;
                if dx * dx + dy * dy > br * br {
                    it.tines[j] = TineState::default();
                    continue;
                }
                let (s, c) = it.place.yaw.sin_cos();
                let u = c * dx + s * dy;
                let v = -s * dx + c * dy;
                let Some(top) = it.geom.top(u, v) else {
                    it.tines[j] = TineState::default();
                    continue;
                };
                if it.ghost {
                    continue;
                }
                let d_cmd_mm = (plate_z + top - q.z) * 1e3;
                if d_cmd_mm < -0.5 {
                    it.tines[j] = TineState::default();
                    continue;
                }
                deepest = deepest.max(d_cmd_mm);
                contacts.push(TineContact {
                    item: ii,
                    tine: j,
                    u,
                    v,
                    d_cmd_mm,
                    h_mm: top * 1e3,
                    layer_mm: it.phys.layer_mm
                        * it.geom.layer_weight(u, v)
                        * it.geom.layer_scale(u, v),
                });
            }
        }

        // The compliant fork gives way until its spring balances what the tines feel.
        let delta = {
            let items = &self.items;
            let total = |d: f64| -> f64 {
                let plate: f64 = tips
                    .iter()
                    .map(|q| plate_k / TINES as f64 * ((plate_z - q.z) * 1e3 - d).max(0.0))
                    .sum();
                plate
                    + contacts
                        .iter()
                        .map(|c| {
                            let it = &items[c.item];
                            tine_force_at(
                                &it.phys,
                                c.layer_mm,
                                c.h_mm,
                                c.d_cmd_mm - d,
                                plate_k,
                                confine_mm,
                                &it.tines[c.tine],
                            )
                        })
                        .sum::<f64>()
            };
            solve_deflection(self.cfg.fork_stiffness_n_per_mm, deepest, total)
        };
        self.deflection_mm = delta;
        let lift = Vector3::new(0.0, 0.0, delta * 1e-3);

        let mut f_world = Vector3::zeros();
        let mut t_world = Vector3::zeros();
        let mut plate_hit = false;
        let mut any_item_contact = false;
        let mut per_item_force = vec![0.0; self.items.len()];
        for q in &tips {
            let q = q + lift;
            if q.z < plate_z {
                let f = Vector3::new(0.0, 0.0, plate_k / TINES as f64 * (plate_z - q.z) * 1e3);
                f_world += f;
                t_world += (q - sensor).cross(&f);
            }
            if q.z < plate_z + 0.0005 {
                plate_hit = true;
            }
        }
        for c in &contacts {
            let it = &mut self.items[c.item];
            let j = c.tine;
            let q = tips[j] + lift;
            let mut fm = tine_force(
                &it.phys,
                c,
                c.d_cmd_mm - delta,
                plate_k,
                confine_mm,
                &mut it.tines[j],
            );
            if fm <= 0.0 {
                continue;
            }
            any_item_contact = true;
            let mut lateral = [0.0, 0.0];
            if let Some(sl) = &it.slip {
                fm *= 0.3 + 0.9 * self.rng_slip.uniform();
                lateral = [-sl.dir[0] * 0.4 * fm, -sl.dir[1] * 0.4 * fm];
            }
            let fv = if it.tines[j].pierced {
                Vector3::new(lateral[0], lateral[1], fm)
            } else {
                let (s, co) = it.place.yaw.sin_cos();
                let n = it.geom.normal(c.u, c.v);
                let nw = Vector3::new(co * n[0] - s * n[1], s * n[0] + co * n[1], n[2]).normalize();
                nw * fm + Vector3::new(lateral[0], lateral[1], 0.0)
            };
            per_item_force[c.item] += fm;
            f_world += fv;
            t_world += (q - sensor).cross(&fv);
        }
        self.contacts = contacts;

        // Ghost items become solid again once every tine is out of them.
        for it in self.items.iter_mut() {
            if it.ghost && it.state == ItemState::OnPlate {
                let inside = tips.iter().any(|q| {
                    let dx = q.x - it.place.x;
                    let dy = q.y - it.place.y;
                    let (s, c) = it.place.yaw.sin_cos();
                    it.geom
                        .top(c * dx + s * dy, -s * dx + c * dy)
                        .is_some_and(|top| plate_z + top > q.z)
                });
                if !inside {
                    it.ghost = false;
                    it.tines = [TineState::default(); TINES];
                }
            }
        }

        // Frozen items may skate away from the tines instead of taking the load.
        for (ii, it) in self.items.iter_mut().enumerate() {
            let touching = per_item_force[ii] > 0.0;
            if touching && !it.in_contact {
                it.slip_armed = self.rng_slip.chance(self.foods[it.food].slip_on_probe);
            }
            it.in_contact = touching;
            let pierced = it.tines.iter().any(|t| t.pierced);
            if it.slip_armed && per_item_force[ii] > 1.5 && !pierced && it.slip.is_none() {
                it.slip_armed = false;
                let ang = self.rng_slip.range(0.0, std::f64::consts::TAU);
                it.slip = Some(SlipMotion {
                    dir: [ang.cos(), ang.sin()],
                    remaining_m: self.rng_slip.range(0.003, 0.007),
                });
            }
            if let Some(sl) = &mut it.slip {
                let d = sl.remaining_m.min(0.4 * dt);
                it.place.x += sl.dir[0] * d;
                it.place.y += sl.dir[1] * d;
                sl.remaining_m -= d;
                if sl.remaining_m <= 1e-9 {
                    it.slip = None;
                }
            }
        }

        let wrench = self.wrench(
            &[f_world.x, f_world.y, f_world.z],
            &[t_world.x, t_world.y, t_world.z],
        );
        self.ft.advance(self.t_ns, wrench);
        self.last_wrench = wrench;

        if let Some(g) = self.robot.guard {
            if self.robot.status == MotionStatus::Moving {
                // The guard sees what the F/T stream delivers; a stale stream stops the robot.
                match self.ft.guard_reading(&wrench, self.t_ns) {
                    Some(r) => {
                        let m = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                        // Backing up out of a contact while its load falls relieves it: a
                        // skewer stopped at the limit leaves the fork pressed above it, and
                        // the lift that follows must be able to go. A load that grows
                        // (beyond the sensor's noise) trips the guard as ever.
                        let retreating = self.robot.velocity.linear[2] > 1e-4
                            && m <= self.guard_force_n + GUARD_NOISE_N;
                        if m > g.max_force_n && !retreating {
                            self.robot.trip(m);
                        }
                        self.guard_force_n = m;
                    }
                    None => self.robot.sensor_fault(self.ft.age_at(self.t_ns)),
                }
            }
        }

        let lowest_tip = tips
            .iter()
            .map(|q| q.z + lift.z)
            .fold(f64::INFINITY, f64::min);
        let low = self.item_below_top(mid, lowest_tip);
        self.track_episode(
            &per_item_force,
            f_world.norm(),
            plate_hit,
            any_item_contact,
            low,
            mid,
        );
        self.drop_due_items();
    }

    fn track_episode(
        &mut self,
        per_item: &[f64],
        total: f64,
        plate_hit: bool,
        any_contact: bool,
        low: Option<(usize, f64)>,
        mid: Point3<f64>,
    ) {
        let pose = self.robot.pose;
        let tip_z = mid.z;
        let vz = self.robot.velocity.linear[2];
        // Clear of the plate and of every item's level: a fork that stopped beside an item
        // below its top is still down there.
        let clear =
            !any_contact && !plate_hit && tip_z > self.cfg.plate_surface_z + 0.003 && low.is_none();
        if self.await_clear {
            if clear {
                self.await_clear = false;
            }
            return;
        }
        if self.episode.is_none() {
            // An attempt begins at contact, at the plate, or where the fork comes down
            // beside an item below its top (a skewer that stops at its clearance above the
            // plate beside a thin pod touches nothing, but the experimenter sees it try).
            let descending_beside = low.is_some() && vz < -1e-4;
            if !(any_contact || plate_hit || descending_beside) {
                return;
            }
            self.episode = Some(Episode::default());
        }
        let mut ep = self.episode.take().expect("episode");
        if ep.item.is_none() {
            ep.item = per_item
                .iter()
                .enumerate()
                .filter(|(_, f)| **f > 0.0)
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(i, _)| i);
            if let Some(i) = ep.item {
                let it = &self.items[i];
                let (dx, dy) = (mid.x - it.place.x, mid.y - it.place.y);
                let (s, c) = it.place.yaw.sin_cos();
                ep.first_contact_uv = Some((c * dx + s * dy, -s * dx + c * dy));
            }
        }
        ep.plate_hit |= plate_hit;
        if let Some((i, gap)) = low {
            if ep.beside.is_none_or(|(_, g)| gap < g) {
                ep.beside = Some((i, gap));
            }
        }
        ep.min_z = Some(
            ep.min_z
                .map_or(pose.position[2], |z| z.min(pose.position[2])),
        );
        if total > ep.peak_force {
            ep.peak_force = total;
            ep.pitch_at_peak = pose.pitch;
        }
        let mut pierced = 0u8;
        if let Some(i) = ep.item {
            ep.peak_item_force = ep.peak_item_force.max(per_item[i]);
            let it = &self.items[i];
            pierced = it.tines.iter().filter(|t| t.pierced).count() as u8;
            if pierced > 0 && ep.lateral_error.is_none() {
                let dx = mid.x - it.place.x;
                let dy = mid.y - it.place.y;
                let (s, c) = it.place.yaw.sin_cos();
                let ang = (-s * dx + c * dy).atan2(c * dx + s * dy);
                let rb = it.geom.boundary(ang).max(1e-4);
                let e = (dx * dx + dy * dy).sqrt();
                ep.lateral_error = Some((e / rb, e));
            }
            let engaged = pierced > 0 || per_item[i] > 0.0;
            if engaged && vz < -0.002 {
                ep.max_insert_pitch = ep.max_insert_pitch.max(pose.pitch);
            }
            if engaged
                && self.robot.angled_motion
                && self.robot.status == MotionStatus::Moving
                && pose.pitch > 10f64.to_radians()
            {
                ep.angled = true;
            }
        }
        ep.pierced_max = ep.pierced_max.max(pierced);
        let scooped = pierced >= 2 && pose.pitch >= SCOOP_PITCH;
        let lifted =
            pierced >= 2 && vz > 0.002 && ep.min_z.is_some_and(|z| pose.position[2] > z + 0.003);
        if scooped || lifted {
            self.finalize(ep, scooped);
            return;
        }
        if clear {
            let pressed = ep.plate_hit
                || ep
                    .item
                    .is_some_and(|i| ep.peak_item_force >= 0.8 * self.items[i].phys.pierce_n);
            // A fork that came down to an item's level beside it, or grazed it, and went
            // up again missed it.
            if ep.pierced_max >= 1 || pressed || ep.beside.is_some() {
                self.finalize(ep, false);
            }
            return;
        }
        self.episode = Some(ep);
    }

    fn finalize(&mut self, ep: Episode, scooped: bool) {
        let t_s = self.t_ns as f64 * 1e-9;
        let pitch = if ep.pierced_max > 0 {
            ep.max_insert_pitch
        } else {
            ep.pitch_at_peak.max(ep.max_insert_pitch)
        };
        let primitive = if ep.angled || pitch >= ANGLED_PITCH {
            Primitive::Angled
        } else {
            Primitive::Vertical
        };
        let pressed = ep.plate_hit
            || ep
                .item
                .is_some_and(|i| ep.peak_item_force >= 0.8 * self.items[i].phys.pierce_n);
        let features = AttemptFeatures {
            primitive,
            tines_inserted: ep.pierced_max.min(TINES as u8),
            lateral_error: ep.lateral_error.map(|e| e.0).unwrap_or(1.0),
            pressed,
            extra_slip: self.modifier.as_ref().map(|m| m.1.slip_rate).unwrap_or(0.0),
        };
        // A fork that came down beside an item without touching it, or grazed it without
        // pressing or piercing, missed it. Judged without a random number: every other
        // outcome of a seed stays as it was.
        let missed_beside = match ep.item {
            None => ep.beside.map(|(i, _)| i),
            Some(i) if ep.pierced_max == 0 && !pressed => Some(i),
            Some(_) => None,
        };
        let (outcome, food_name, label, attempts_on_item) = match ep
            .item
            .filter(|_| missed_beside.is_none())
        {
            Some(i) => {
                let food = &self.foods[self.items[i].food];
                let o = sample_outcome(food, &features, &mut self.rng_outcome);
                let (name, label) = (food.name.clone(), food.label);
                let drop_delay = match o {
                    Outcome::Failure(FailureMode::Slip) => Some(self.rng_outcome.range(0.3, 4.5)),
                    Outcome::Failure(FailureMode::Unstable) => {
                        Some(self.rng_outcome.range(0.5, 3.0))
                    }
                    _ => None,
                };
                let fork = self.fork_iso();
                let item_iso = self.item_iso(&self.items[i]);
                let nudge = [
                    self.rng_outcome.normal(0.0, 0.0015),
                    self.rng_outcome.normal(0.0, 0.0015),
                ];
                let it = &mut self.items[i];
                it.attempts += 1;
                if o != Outcome::Success {
                    it.failed += 1;
                }
                it.tines = [TineState::default(); TINES];
                match o {
                    Outcome::Success
                    | Outcome::Failure(FailureMode::Slip)
                    | Outcome::Failure(FailureMode::Unstable) => {
                        let rel = fork.inverse() * item_iso;
                        let drop_at_ns = drop_delay.map(|d| self.t_ns + (d * 1e9) as u64);
                        it.state = ItemState::OnFork { rel, drop_at_ns };
                    }
                    Outcome::Failure(FailureMode::Damage) => {
                        it.damaged = true;
                        it.geom.h *= 0.65;
                        it.geom.a *= 1.1;
                        it.geom.b *= 1.1;
                        it.ghost = true;
                        self.mesh_cache.borrow_mut().invalidate(it.id);
                    }
                    Outcome::Failure(FailureMode::Miss) => {
                        it.place.x += nudge[0];
                        it.place.y += nudge[1];
                        it.ghost = true;
                    }
                    Outcome::Failure(FailureMode::FailToPierce) => {
                        it.ghost = true;
                    }
                }
                (o, name, Some(label), it.attempts)
            }
            None => match missed_beside {
                Some(i) => {
                    // Tines that pushed on it (a quarter of its skin's strength) and came
                    // up without breaking it failed to pierce it (paper, Sec. 5: snow
                    // peas "difficult to pierce"); beside it, or barely touching, missed.
                    let pushed = ep.item == Some(i)
                        && ep.peak_item_force >= 0.25 * self.items[i].phys.pierce_n;
                    let mode = if pushed {
                        FailureMode::FailToPierce
                    } else {
                        FailureMode::Miss
                    };
                    let it = &mut self.items[i];
                    it.attempts += 1;
                    it.failed += 1;
                    let food = &self.foods[it.food];
                    let (name, label) = (food.name.clone(), Some(food.label));
                    (Outcome::Failure(mode), name, label, it.attempts)
                }
                None => (Outcome::Failure(FailureMode::Miss), String::new(), None, 0),
            },
        };
        let attempted = ep.item.or(missed_beside);
        let failure = match outcome {
            Outcome::Success => None,
            Outcome::Failure(m) => Some(m),
        };
        self.record.attempts.push(AttemptRecord {
            index: self.record.attempts.len(),
            t_s,
            item: attempted.map(|i| self.items[i].id),
            food: food_name,
            primitive,
            label,
            outcome,
            failure,
            success: outcome == Outcome::Success,
            attempts_on_item,
            tines_inserted: features.tines_inserted,
            lateral_error_mm: ep.lateral_error.map(|e| e.1 * 1e3).unwrap_or(f64::NAN),
            scooped,
            peak_force_n: ep.peak_force,
            item_thickness_mm: attempted.map_or(f64::NAN, |i| self.items[i].geom.h * 1e3),
            contact_region: ep.item.and_then(|i| {
                let g = &self.items[i].geom;
                let (u, v) = ep.first_contact_uv?;
                (g.shape == crate::catalog::Shape::Floret).then(|| {
                    if g.layer_weight(u, v) > 0.0 {
                        "head".to_string()
                    } else {
                        "stem".to_string()
                    }
                })
            }),
        });
        // Each skewer works the fork a little in its screw mount.
        let sd = self.cfg.fork_drift_mm * 1e-3;
        let lim = self.cfg.fork_drift_max_mm * 1e-3;
        self.drift[0] += self.rng_drift.normal(0.0, sd);
        self.drift[1] += self.rng_drift.normal(0.0, sd);
        let n = (self.drift[0].powi(2) + self.drift[1].powi(2)).sqrt();
        if n > lim {
            self.drift[0] *= lim / n;
            self.drift[1] *= lim / n;
        }
        self.episode = None;
        self.await_clear = true;
    }

    /// The item the fork is down beside: of the items on the plate whose top is above the
    /// lowest tine, the one whose outline is nearest the tines' midpoint `mid`, if that is
    /// within `miss_attribution_mm` (inside a footprint counts as a gap below every gap
    /// outside), with that gap, m. Items the tines are still inside after a judged attempt are left out.
    fn item_below_top(&self, mid: Point3<f64>, lowest_tip: f64) -> Option<(usize, f64)> {
        let reach = self.cfg.miss_attribution_mm.max(0.0) * 1e-3;
        let plate_z = self.cfg.plate_surface_z;
        let mut best: Option<(usize, f64)> = None;
        for (i, it) in self.items.iter().enumerate() {
            if it.state != ItemState::OnPlate || it.ghost || lowest_tip >= plate_z + it.geom.h {
                continue;
            }
            let (dx, dy) = (mid.x - it.place.x, mid.y - it.place.y);
            let e = dx.hypot(dy);
            // The footprint lies within 1.35 bounding radii (`ItemGeom::boundary`).
            if e > it.geom.bound_radius() * 1.35 + reach {
                continue;
            }
            let (s, c) = it.place.yaw.sin_cos();
            let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
            // Inside the footprint (the common case, in contact): no boundary search, a
            // gap below that of any item beside.
            let gap = if it.geom.top(u, v).is_some() {
                e - it.geom.bound_radius() * 1.35
            } else {
                e - it.geom.boundary(v.atan2(u))
            };
            if gap <= reach && best.is_none_or(|(_, g)| gap < g) {
                best = Some((i, gap));
            }
        }
        best
    }

    fn drop_due_items(&mut self) {
        let now = self.t_ns;
        for i in 0..self.items.len() {
            if let ItemState::OnFork {
                drop_at_ns: Some(d),
                ..
            } = self.items[i].state
            {
                if d <= now {
                    self.drop_item(i);
                }
            }
        }
    }

    /// Puts a carried item back on the plate under where it is now.
    pub(crate) fn drop_item(&mut self, i: usize) {
        let iso = self.item_iso(&self.items[i]);
        let c = self.cfg.plate_center;
        let rmax = self.cfg.plate_radius_m - self.items[i].geom.bound_radius() * 0.8;
        let (mut x, mut y) = (iso.translation.x, iso.translation.y);
        let (dx, dy) = (x - c[0], y - c[1]);
        let d = (dx * dx + dy * dy).sqrt();
        if d > rmax && d > 0.0 {
            x = c[0] + dx * rmax / d;
            y = c[1] + dy * rmax / d;
        }
        let yaw = self.rng_outcome.range(0.0, std::f64::consts::TAU);
        let it = &mut self.items[i];
        it.place = Placement { x, y, yaw };
        it.state = ItemState::OnPlate;
        it.ghost = true;
    }
}
