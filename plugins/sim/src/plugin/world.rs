//! `SimWorld`: the one world that the other sim services share, and the experimenter's
//! record file.
//!
//! Why a private service interface: the robot, cameras, sensor and people of one cell
//! must act on the same world, but the world itself must not be reachable by nodes (it
//! holds the ground truth). Its interface name, `tines-sim/World`, is known only to this
//! plugin, and a handle is accepted only if its function table is this very library's,
//! so even a node that guessed the name gets nothing it could use.

use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use tines_sdk::abi;
use tines_sdk::services::{CustomService, Service};
use tines_sdk::Init;

use crate::{AttemptRecord, Catalog, OperatorEvent, Plate, SimConfig, World};

/// The private interface name of `SimWorld`.
pub const WORLD_INTERFACE: &str = "tines-sim/World";

/// Configuration of a `SimWorld` service.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct WorldConfig {
    /// Food catalog file (default `foods.yaml`); a relative path is resolved against the
    /// config file's directory.
    pub foods: String,
    /// Plate file (default `plates/plate1.yaml`), resolved likewise.
    pub plate: String,
    /// Seed of everything random in the world: foods drawn, sizes, layout, lighting,
    /// sensor noise, outcomes (default 0).
    pub seed: u64,
    /// Overrides of the simulation settings (`tines_sim::SimConfig`; unset fields keep
    /// their defaults). Default: none.
    pub sim: Option<SimConfig>,
    /// The experimenter's record: a JSON-lines file, one line per judged attempt, written
    /// and flushed as it happens (an interrupted run keeps what it did). Resolved against
    /// the config file's directory when relative. Default: none.
    pub record: Option<String>,
    /// Also record what the operator did (items taken off the fork, removed from the
    /// plate by hand) and, when the world closes, the items still on the plate: one JSON
    /// line each, with an `operator` or `left_on_plate` field instead of an attempt's
    /// (default false; `tines eval` turns it on to count items left and never attempted).
    pub record_plate: bool,
    /// At shutdown, print a per-item summary of the experimenter's record and
    /// `items acquired / total attempts` (the paper's Table 1) to stdout (default true).
    pub print_summary: bool,
    /// Put this many items on the plate instead of the plate's own number (its counted
    /// foods become weighted ones): short runs for tests and smoke checks. Default: none.
    pub items: Option<usize>,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            foods: "foods.yaml".into(),
            plate: "plates/plate1.yaml".into(),
            seed: 0,
            sim: None,
            record: None,
            record_plate: false,
            print_summary: true,
            items: None,
        }
    }
}

/// One line of the record file: the attempt plus what identifies the run.
#[derive(Serialize)]
struct RecordLine<'a> {
    plate: &'a str,
    seed: u64,
    #[serde(flatten)]
    attempt: &'a AttemptRecord,
}

/// One line of the record file for what the operator did (an item taken off the fork or
/// removed from the plate by hand), so that an eval can tell the items left on the plate.
#[derive(Serialize)]
struct OperatorLine<'a> {
    plate: &'a str,
    seed: u64,
    operator: &'a OperatorEvent,
}

/// The record file's last line, written when the world closes: the items still on the
/// plate (an eval counts them as left; a run that succeeded with some is flagged).
#[derive(Serialize)]
struct EndLine<'a> {
    plate: &'a str,
    seed: u64,
    t_s: f64,
    left_on_plate: Vec<u32>,
}

/// The world and its bookkeeping, behind the service's mutex.
pub struct WorldState {
    pub world: World,
    plate_name: String,
    /// Attempts of the world's record already written to the record file.
    written: usize,
    /// Operator events already written to the record file.
    written_events: usize,
    /// Whether operator events and the end line go to the record (`record_plate`).
    record_plate: bool,
    record: Option<(PathBuf, File)>,
    record_error: Option<String>,
}

impl WorldState {
    /// Steps the world to engine time `now` (seconds; never backwards) and writes any
    /// attempt judged meanwhile to the record file.
    pub fn advance_to(&mut self, now: f64) {
        let ns = if now.is_finite() && now > 0.0 {
            (now * 1e9).round() as u64
        } else {
            0
        };
        let t = Duration::from_nanos(ns);
        if t > self.world.time() {
            self.world.step_to(t);
        }
        self.write_new_attempts();
    }

    fn write_new_attempts(&mut self) {
        let rec = self.world.experimenter_record();
        let (attempts, events) = (&rec.attempts, &rec.operator_events[..]);
        let events = if self.record_plate { events } else { &[] };
        if self.written >= attempts.len() && self.written_events >= events.len() {
            return;
        }
        if let Some((path, f)) = &mut self.record {
            let (plate, seed) = (&self.plate_name, self.world.seed());
            let lines =
                attempts[self.written.min(attempts.len())..]
                    .iter()
                    .map(|attempt| {
                        serde_json::to_string(&RecordLine {
                            plate,
                            seed,
                            attempt,
                        })
                    })
                    .chain(events[self.written_events.min(events.len())..].iter().map(
                        |operator| {
                            serde_json::to_string(&OperatorLine {
                                plate,
                                seed,
                                operator,
                            })
                        },
                    ));
            for line in lines {
                let r = line.map_err(std::io::Error::other).and_then(|mut s| {
                    s.push('\n');
                    f.write_all(s.as_bytes())?;
                    f.flush()
                });
                if let Err(e) = r {
                    if self.record_error.is_none() {
                        eprintln!("tines-sim: cannot write the record {}: {e}", path.display());
                        self.record_error = Some(e.to_string());
                    }
                }
            }
        }
        self.written = attempts.len();
        self.written_events = events.len();
    }

    /// Writes the [`EndLine`] to the record file, if there is one.
    fn write_end(&mut self) {
        if !self.record_plate {
            return;
        }
        let left_on_plate: Vec<u32> = self
            .world
            .annotator()
            .items()
            .iter()
            .filter(|it| !it.on_fork)
            .map(|it| it.id)
            .collect();
        let line = EndLine {
            plate: &self.plate_name,
            seed: self.world.seed(),
            t_s: self.world.time().as_secs_f64(),
            left_on_plate,
        };
        if let Some((path, f)) = &mut self.record {
            let r = serde_json::to_string(&line)
                .map_err(std::io::Error::other)
                .and_then(|mut s| {
                    s.push('\n');
                    f.write_all(s.as_bytes())?;
                    f.flush()
                });
            if let Err(e) = r {
                eprintln!("tines-sim: cannot write the record {}: {e}", path.display());
            }
        }
    }

    /// The per-item summary printed at shutdown.
    pub fn summary(&self) -> String {
        use std::fmt::Write as _;
        let w = &self.world;
        let rec = w.experimenter_record();
        let mut s = String::new();
        let _ = writeln!(
            s,
            "tines-sim: plate {} seed {} at t = {:.2} s",
            self.plate_name,
            w.seed(),
            w.time().as_secs_f64()
        );
        for it in &w.items {
            let tries: Vec<&AttemptRecord> = rec
                .attempts
                .iter()
                .filter(|a| a.item == Some(it.id))
                .collect();
            let results: Vec<String> = tries
                .iter()
                .map(|a| match a.failure {
                    None => format!("success ({:?})", a.primitive).to_lowercase(),
                    Some(m) => format!("{m:?} ({:?})", a.primitive).to_lowercase(),
                })
                .collect();
            let acquired = tries.iter().any(|a| a.success);
            let fate = match &it.state {
                crate::world::ItemState::Removed if acquired => "acquired",
                crate::world::ItemState::Removed => "removed by hand",
                crate::world::ItemState::OnFork { .. } => "on the fork",
                crate::world::ItemState::OnPlate if acquired => "acquired, back on the plate",
                crate::world::ItemState::OnPlate => "on the plate",
            };
            let food = &w.foods[it.food].name;
            let _ = writeln!(
                s,
                "  item {:2} {:<24} {} attempt{}: {}{}",
                it.id,
                food,
                tries.len(),
                if tries.len() == 1 { "" } else { "s" },
                fate,
                if results.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", results.join(", "))
                }
            );
        }
        let bare = rec.attempts.iter().filter(|a| a.item.is_none()).count();
        if bare > 0 {
            let _ = writeln!(s, "  {bare} attempt(s) on bare plate");
        }
        let (ok, n) = rec.summary();
        let _ = writeln!(s, "  items acquired / total attempts: {ok}/{n}");
        s
    }
}

/// The `SimWorld` service: the world behind a mutex, shared by the other sim services.
pub struct SimWorld {
    state: Arc<Mutex<WorldState>>,
    print_summary: bool,
}

impl SimWorld {
    /// A shared handle on the world (what the device services keep).
    pub fn shared(&self) -> Arc<Mutex<WorldState>> {
        self.state.clone()
    }
}

/// Locks the world after stepping it to the engine clock.
pub fn advance(state: &Mutex<WorldState>) -> (MutexGuard<'_, WorldState>, f64) {
    let now = tines_sdk::host::now();
    let mut g = state.lock().unwrap_or_else(|e| e.into_inner());
    g.advance_to(now);
    (g, now)
}

/// Most items a plate may hold: placement checks every pair, and no plate comes close.
pub const MAX_ITEMS: usize = 500;
/// Largest camera image side, px.
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// Range checks of a world's settings, before anything is built from them. Each message
/// names its key in backquotes, one problem per line, (`` `sim.physics_hz` ``) so the host can point at the
/// line of the config, or at the flag, that set it.
pub fn check_world_config(cfg: &WorldConfig) -> Result<(), String> {
    let mut bad = Vec::new();
    let mut count = |key: &str, n: usize| {
        if n > MAX_ITEMS {
            bad.push(format!(
                "`{key}` must be between 0 and {MAX_ITEMS}, got {n}"
            ));
        }
    };
    if let Some(n) = cfg.items {
        count("items", n);
    }
    if let Some(s) = &cfg.sim {
        count("sim.default_items", s.default_items);
    }
    let mut range = |key: &str, v: f64, lo: f64, hi: f64, unit: &str| {
        if !(v.is_finite() && v >= lo && v <= hi) {
            bad.push(format!(
                "`{key}` must be between {lo} and {hi}{unit}, got {v}"
            ));
        }
    };
    if let Some(s) = &cfg.sim {
        let k = |name: &str| format!("sim.{name}");
        range(&k("physics_hz"), s.physics_hz, 1.0, 100_000.0, " Hz");
        range(&k("ft_rate_hz"), s.ft_rate_hz, 1.0, 100_000.0, " Hz");
        for (name, v) in [
            ("ft_noise_n", s.ft_noise_n),
            ("ft_noise_nm", s.ft_noise_nm),
            ("ft_drift_n_per_sqrt_s", s.ft_drift_n_per_sqrt_s),
            ("fork_drift_mm", s.fork_drift_mm),
            ("fork_drift_max_mm", s.fork_drift_max_mm),
            ("miss_attribution_mm", s.miss_attribution_mm),
            ("operator_reach_mm", s.operator_reach_mm),
            ("tine_confinement_mm", s.tine_confinement_mm),
            ("tool_mass_kg", s.tool_mass_kg),
        ] {
            range(&k(name), v, 0.0, 1e6, "");
        }
        range(&k("lighting_variation"), s.lighting_variation, 0.0, 1.0, "");
        range(&k("sensor_to_tip_m"), s.sensor_to_tip_m, 1e-4, 10.0, " m");
        range(&k("plate_radius_m"), s.plate_radius_m, 1e-3, 10.0, " m");
        range(
            &k("plate_stiffness_n_per_mm"),
            s.plate_stiffness_n_per_mm,
            1e-6,
            1e9,
            " N/mm",
        );
        range(&k("max_speed_m_s"), s.max_speed_m_s, 1e-6, 10.0, " m/s");
        // 0 is documented as a rigid fork; a negative or absurd stiffness is a mistake.
        range(
            &k("fork_stiffness_n_per_mm"),
            s.fork_stiffness_n_per_mm,
            0.0,
            1e9,
            " N/mm (0 = rigid)",
        );
        range(
            &k("tine_height_sd_mm"),
            s.tine_height_sd_mm,
            0.0,
            10.0,
            " mm",
        );
        range(
            &k("max_angular_speed_rad_s"),
            s.max_angular_speed_rad_s,
            1e-6,
            100.0,
            " rad/s",
        );
        for (name, v) in [
            ("ft_bias_n", &s.ft_bias_n[..]),
            ("ft_bias_nm", &s.ft_bias_nm[..]),
            ("plate_center", &s.plate_center[..]),
            ("workspace_min", &s.workspace_min[..]),
            ("workspace_max", &s.workspace_max[..]),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                bad.push(format!("`{}` must be finite numbers, got {v:?}", k(name)));
            }
        }
        if !s.plate_surface_z.is_finite() {
            bad.push(format!(
                "`{}` must be a finite number",
                k("plate_surface_z")
            ));
        }
        if (0..3).any(|i| s.workspace_min[i] >= s.workspace_max[i]) {
            bad.push(format!(
                "`{}` must be below `{}` on every axis, got {:?} and {:?}",
                k("workspace_min"),
                k("workspace_max"),
                s.workspace_min,
                s.workspace_max
            ));
        }
        for (cam, c) in [("overhead", &s.overhead), ("wrist", &s.wrist)] {
            for (name, v) in [("width", c.width), ("height", c.height)] {
                if v == 0 || v > MAX_IMAGE_SIDE {
                    bad.push(format!(
                        "`sim.{cam}.{name}` must be between 1 and {MAX_IMAGE_SIDE} px, got {v}"
                    ));
                }
            }
            for (name, v) in [("fx", c.fx), ("fy", c.fy)] {
                if !(v.is_finite() && v > 0.0) {
                    bad.push(format!(
                        "`sim.{cam}.{name}` must be a positive focal length in px, got {v}"
                    ));
                }
            }
            for (name, v) in [("cx", c.cx), ("cy", c.cy)] {
                if !v.is_finite() {
                    bad.push(format!(
                        "`sim.{cam}.{name}` must be a finite number, got {v}"
                    ));
                }
            }
            let p: Vec<f64> = c
                .position
                .iter()
                .chain(&c.look_at)
                .chain(&c.up)
                .copied()
                .collect();
            if p.iter().any(|x| !x.is_finite()) || c.position == c.look_at {
                bad.push(format!(
                    "`sim.{cam}.position` and `look_at` must be finite and distinct points"
                ));
            }
        }
        let [x0, y0, side] = s.wrist_crop;
        if side == 0
            || x0.saturating_add(side) > s.wrist.width
            || y0.saturating_add(side) > s.wrist.height
        {
            bad.push(format!(
                "`sim.wrist_crop` [x0, y0, size] must lie inside the {}x{} wrist image, got {:?}",
                s.wrist.width, s.wrist.height, s.wrist_crop
            ));
        }
    }
    if bad.is_empty() {
        Ok(())
    } else {
        // One line per problem: the host reports each at its own key.
        Err(bad.join("\n"))
    }
}

fn load_error(what: &str, path: &std::path::Path, e: impl std::fmt::Display) -> String {
    format!("cannot load the {what} {}: {e}", path.display())
}

impl CustomService for SimWorld {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: WorldConfig = init.config()?;
        check_world_config(&cfg)?;
        let foods = init.resolve_path(&cfg.foods);
        let catalog = Catalog::load(&foods).map_err(|e| load_error("food catalog", &foods, e))?;
        let plate_path = init.resolve_path(&cfg.plate);
        let mut plate =
            Plate::load(&plate_path, &catalog).map_err(|e| load_error("plate", &plate_path, e))?;
        if let Some(n) = cfg.items {
            plate.items = Some(n);
            for e in &mut plate.entries {
                if e.count.take().is_some() {
                    e.weight = 1.0;
                }
            }
        }
        let world = World::new(
            &catalog,
            &plate,
            cfg.seed,
            cfg.sim.clone().unwrap_or_default(),
        );
        let record = match &cfg.record {
            Some(r) => {
                let p = init.resolve_path(r);
                if let Some(dir) = p.parent() {
                    std::fs::create_dir_all(dir)
                        .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
                }
                let f = File::create(&p)
                    .map_err(|e| format!("cannot create the record {}: {e}", p.display()))?;
                Some((p, f))
            }
            None => None,
        };
        // The world starts at time 0 and catches up with the engine clock on the first call.
        let st = WorldState {
            world,
            plate_name: plate.name.clone(),
            written: 0,
            written_events: 0,
            record_plate: cfg.record_plate,
            record,
            record_error: None,
        };
        Ok(SimWorld {
            state: Arc::new(Mutex::new(st)),
            print_summary: cfg.print_summary,
        })
    }
}

impl Drop for SimWorld {
    fn drop(&mut self) {
        let mut g = self.state.lock().unwrap_or_else(|e| e.into_inner());
        g.write_new_attempts();
        g.write_end();
        if self.print_summary {
            print!("{}", g.summary());
            let _ = std::io::stdout().flush();
        }
    }
}

/// The `tines-sim/World` function table. It has no functions: the other sim services,
/// built into the same library, use the handle directly; `identity` proves that a table
/// is this library's.
#[repr(C)]
pub struct WorldVtable {
    pub struct_size: u32,
    pub identity: *const u8,
}

// SAFETY: the table is immutable; `identity` only points at a static.
unsafe impl Sync for WorldVtable {}

static IDENTITY: u8 = 0;

pub(crate) static VTABLE: WorldVtable = WorldVtable {
    struct_size: std::mem::size_of::<WorldVtable>() as u32,
    identity: &IDENTITY,
};

/// A looked-up `SimWorld`: `init.service::<WorldClient>("world")`.
pub struct WorldClient {
    pub state: Arc<Mutex<WorldState>>,
}

impl Service for WorldClient {
    const INTERFACE: &'static str = WORLD_INTERFACE;
    const VERSION: u32 = 1;
    type Vtable = WorldVtable;
    unsafe fn from_ref(r: abi::tines_service_ref) -> Result<Self, String> {
        let vt = r.vtable as *const WorldVtable;
        // Only this library's own table is accepted, compared by address before it is
        // read, so `identity` is read from our static `VTABLE`.
        if vt.is_null() || r.handle.is_null() || !std::ptr::eq(vt, &VTABLE) || {
            // SAFETY: `vt` is `&VTABLE` (checked just above), a static of this library.
            !std::ptr::eq(unsafe { (*vt).identity }, &IDENTITY)
        } {
            return Err(format!("the {WORLD_INTERFACE} service comes from another build of the sim plugin; configure the world and its devices from one library"));
        }
        // SAFETY: the table is ours, so the handle is a `SimWorld` this library created,
        // alive while the session's services are.
        let w = unsafe { &*(r.handle as *const SimWorld) };
        Ok(WorldClient { state: w.shared() })
    }
}

/// Reads the `world: NAME` setting common to the device services and looks it up.
pub(crate) fn lookup_world(init: &Init, name: &str) -> Result<Arc<Mutex<WorldState>>, String> {
    init.service::<WorldClient>(name).map(|c| c.state).map_err(|e| format!("{e} (configure a SimWorld service named `{name}` before this one, or set `world:`)"))
}
