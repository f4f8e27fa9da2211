//! The sim as a plugin, loaded through the real host: its services are looked up by name
//! (a test-only node hands their references over), then driven through the core's and
//! `tines-feeding`'s client types, i.e. through the C vtables a real driver would serve.
//!
//! The engine clock is set as a run loop sets it; each service call steps the world to it.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Duration;

use tines_engine::TreeSource;
use tines_feeding::{Annotator, Operator};
use tines_host::{Session, SessionOptions};
use tines_sdk::abi;
use tines_sdk::services::{
    Camera, ForceTorque, FtHealth, FtSample, Motion, Robot, Service, ToolPose, Twist,
};
use tines_sim::{Catalog, ItemTruth, Plate, SimConfig, World};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// The plugin library cargo builds next to this test (this crate's cdylib, with the
/// `test-nodes` feature the dev-dependency turns on).
fn sim_plugin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let name = format!(
        "{}tines_sim{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    for d in [deps, deps.parent().unwrap()] {
        let p = d.join(&name);
        if p.exists() {
            return p;
        }
    }
    panic!(
        "{name} not found next to {} (cargo builds this crate's cdylib alongside its tests)",
        exe.display()
    );
}

fn scratch(tag: &str) -> PathBuf {
    tines_scratch::unique(tag)
}

/// What a test session is made of.
#[derive(Clone)]
struct Opts {
    seed: u64,
    foods: PathBuf,
    plate: PathBuf,
    record: Option<PathBuf>,
    /// Extra YAML flow-mapping entries for the world's `sim:` settings, e.g. `ft_noise_n: 0`.
    sim: String,
    /// Extra entries of the F/T service's config.
    ft: String,
}

impl Opts {
    fn new(seed: u64) -> Self {
        Opts {
            seed,
            foods: root().join("config/foods.yaml"),
            plate: root().join("config/plates/plate1.yaml"),
            record: None,
            sim: String::new(),
            ft: String::new(),
        }
    }
}

struct Sim {
    robot: Robot,
    ft: ForceTorque,
    overhead: Camera,
    wrist: Camera,
    operator: Operator,
    annotator: Annotator,
    session: Session,
    /// The same world built from the rlib: ground truth for the test only (where items are).
    truth: Vec<ItemTruth>,
    surface_z: f64,
    t: f64,
}

impl Sim {
    fn open(o: &Opts) -> Sim {
        let dir = scratch("cfg");
        let record = o
            .record
            .as_ref()
            .map(|p| format!(", record: {:?}", p.display().to_string()))
            .unwrap_or_default();
        let sim = if o.sim.is_empty() {
            String::new()
        } else {
            format!(", sim: {{{}}}", o.sim)
        };
        let ft = if o.ft.is_empty() {
            String::new()
        } else {
            format!(", {}", o.ft)
        };
        let cfg = format!(
            "plugins: [{plugin:?}]\nservices:\n  world: {{type: SimWorld, config: {{foods: {foods:?}, plate: {plate:?}, seed: {seed}, print_summary: false{record}{sim}}}}}\n  robot: {{type: SimRobot}}\n  overhead_camera: {{type: SimCamera, config: {{camera: overhead}}}}\n  wrist_camera: {{type: SimCamera, config: {{world: world, camera: wrist}}}}\n  ft: {{type: SimForceTorque, config: {{world: world{ft}}}}}\n  operator: {{type: SimOperator}}\n  annotator: {{type: SimAnnotator, config: {{world: world}}}}\n",
            plugin = sim_plugin().display().to_string(),
            foods = o.foods.display().to_string(),
            plate = o.plate.display().to_string(),
            seed = o.seed,
        );
        let cfg_path = dir.join("sim.yaml");
        std::fs::write(&cfg_path, cfg).unwrap();
        let session = Session::open(
            &SessionOptions {
                config: Some(cfg_path),
                ..Default::default()
            },
            None,
        )
        .unwrap_or_else(|e| panic!("session opens: {e}"));
        let tree = dir.join("refs.yaml");
        let mut yaml = String::from("trees:\n  refs:\n    Sequence:\n");
        for (name, iface) in [
            ("robot", "Robot"),
            ("ft", "ForceTorque"),
            ("overhead_camera", "Camera"),
            ("wrist_camera", "Camera"),
            ("operator", "Operator"),
            ("annotator", "Annotator"),
        ] {
            yaml.push_str(&format!("      - SimTestServiceRef: {{service: {name}, interface: {iface}, vtable: \"{{{name}_vt}}\", handle: \"{{{name}_h}}\"}}\n"));
        }
        std::fs::write(&tree, yaml).unwrap();
        let mut l = session
            .compile(TreeSource::read(&tree))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            session.tick(&mut l.tree, Duration::ZERO),
            tines_engine::Status::Success
        );
        let bb = l.tree.blackboard();
        let r = |name: &str| abi::tines_service_ref {
            vtable: bb
                .get_by_name(&format!("{name}_vt"))
                .unwrap()
                .as_int()
                .unwrap() as *const std::ffi::c_void,
            handle: bb
                .get_by_name(&format!("{name}_h"))
                .unwrap()
                .as_int()
                .unwrap() as *mut std::ffi::c_void,
        };
        // SAFETY: the references come from the host for these interfaces; the session
        // (and so the services) outlives the clients, which live in the same struct.
        let (robot, ft, overhead, wrist, operator, annotator) = unsafe {
            (
                Robot::from_ref(r("robot")).unwrap(),
                ForceTorque::from_ref(r("ft")).unwrap(),
                Camera::from_ref(r("overhead_camera")).unwrap(),
                Camera::from_ref(r("wrist_camera")).unwrap(),
                Operator::from_ref(r("operator")).unwrap(),
                Annotator::from_ref(r("annotator")).unwrap(),
            )
        };
        // Service calls from this thread see this session's clock.
        tines_host::enter_session(&session.services);
        let catalog = Catalog::load(&o.foods).unwrap();
        let plate = Plate::load(&o.plate, &catalog).unwrap();
        let world = World::new(&catalog, &plate, o.seed, SimConfig::default());
        let truth = world.annotator().items();
        let surface_z = world.config().plate_surface_z;
        Sim {
            robot,
            ft,
            overhead,
            wrist,
            operator,
            annotator,
            session,
            truth,
            surface_z,
            t: 0.0,
        }
    }

    /// Sets the engine clock, as the run loop does before a tick.
    fn at(&mut self, t: f64) {
        let ns = (t * 1e9).round() as u64;
        // What services read back from the clock (nanoseconds, as seconds).
        self.t = ns as f64 * 1e-9;
        tines_host::enter_session(&self.session.services);
        self.session.services.clock().store(ns, Ordering::Release);
    }

    /// One 20 Hz tick later.
    fn tick(&mut self) {
        let t = self.t + 0.05;
        self.at(t);
    }

    fn read_ft(&self, into: &mut Vec<FtSample>) -> usize {
        self.ft.read(into, 1_000_000, 0.0)
    }

    /// Ticks until the robot's motion is no longer Moving; collects F/T samples meanwhile.
    /// Moves the fork upright to `position` at `speed` (guarded at `force_limit`) and
    /// waits for the motion to end, reading the sensor into `samples`.
    fn move_upright(
        &mut self,
        position: [f64; 3],
        speed: f64,
        force_limit: Option<f64>,
        samples: &mut Vec<FtSample>,
    ) -> tines_sdk::services::RobotState {
        self.robot
            .move_to(
                &ToolPose {
                    position,
                    orientation: [0.0, 0.0, 0.0, 1.0],
                },
                speed,
                1.0,
                force_limit,
            )
            .unwrap();
        self.wait_motion(samples, 10.0)
    }

    fn wait_motion(
        &mut self,
        samples: &mut Vec<FtSample>,
        max_s: f64,
    ) -> tines_sdk::services::RobotState {
        let end = self.t + max_s;
        loop {
            self.tick();
            self.read_ft(samples);
            let s = self.robot.state().unwrap();
            assert_eq!(
                s.stamp, self.t,
                "robot state is stamped on the engine clock"
            );
            if Motion::from_abi(s.motion) != Motion::Moving {
                return s;
            }
            assert!(self.t < end, "motion did not finish within {max_s} s");
        }
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        // Let go of this thread's reference to the services, so they are destroyed with the session.
        tines_host::enter_session(&tines_host::ServiceTable::new());
    }
}

fn frame_hash(c: &Camera) -> (u64, f64) {
    let f = c.capture().unwrap();
    let mut h: u64 = 0xCBF2_9CE4_8422_2325;
    let mut eat = |b: u8| {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01B3);
    };
    f.rgb().as_u8().unwrap().iter().for_each(|b| eat(*b));
    for d in f.depth().unwrap().as_f32().unwrap() {
        d.to_bits().to_le_bytes().into_iter().for_each(&mut eat);
    }
    (h, f.stamp())
}

fn mag(s: &FtSample) -> f64 {
    (s.force[0].powi(2) + s.force[1].powi(2) + s.force[2].powi(2)).sqrt()
}

/// What one probe shows through the sensors.
#[derive(Debug, PartialEq)]
struct Probe {
    overhead: u64,
    wrist: u64,
    /// Every F/T sample of the descent and the following ticks, as bits.
    samples: Vec<[u64; 7]>,
    /// 26 force magnitudes from first contact (> 0.5 N), as in the paper.
    window: Vec<u64>,
    motion: Motion,
    guard_force: u64,
    pose: [u64; 3],
}

fn bits(s: &FtSample) -> [u64; 7] {
    [
        s.stamp,
        s.force[0],
        s.force[1],
        s.force[2],
        s.torque[0],
        s.torque[1],
        s.torque[2],
    ]
    .map(f64::to_bits)
}

const PROBE_LIMIT: f64 = 1.5;

/// Hovers 1 cm above `item`, tares, descends at 1 cm/s guarded at PROBE_LIMIT, then waits
/// two ticks in contact. Returns the raw samples of the descent too.
fn probe(sim: &mut Sim, item: &ItemTruth) -> (Probe, Vec<FtSample>) {
    sim.at(0.0);
    let (overhead, stamp) = frame_hash(&sim.overhead);
    assert_eq!(stamp, 0.0);
    let top = sim.surface_z + item.height_m;
    let [x, y, _] = item.position;
    let mut junk = Vec::new();
    let s = sim.move_upright([x, y, top + 0.01], 0.2, None, &mut junk);
    assert_eq!(Motion::from_abi(s.motion), Motion::Reached);
    sim.tick();
    sim.ft.tare().unwrap();
    sim.read_ft(&mut junk);
    let mut samples = Vec::new();
    let st = sim.move_upright(
        [x, y, sim.surface_z - 0.005],
        0.01,
        Some(PROBE_LIMIT),
        &mut samples,
    );
    for _ in 0..2 {
        sim.tick();
        sim.read_ft(&mut samples);
    }
    let after = sim.robot.state().unwrap();
    assert_eq!(
        after.pose.position, st.pose.position,
        "the fork stays where the guard stopped it"
    );
    let (wrist, _) = frame_hash(&sim.wrist);
    let first = samples.iter().position(|s| mag(s) > 0.5).expect("contact");
    let window = samples[first..first + 26]
        .iter()
        .map(|s| mag(s).to_bits())
        .collect();
    let p = Probe {
        overhead,
        wrist,
        samples: samples.iter().map(bits).collect(),
        window,
        motion: Motion::from_abi(st.motion),
        guard_force: st.guard_force.to_bits(),
        pose: st.pose.position.map(f64::to_bits),
    };
    (p, samples)
}

/// After a probe: a vertical skewer to the plate and a 5 cm lift. Returns the samples.
fn skewer_and_lift(sim: &mut Sim, item: &ItemTruth) -> Vec<FtSample> {
    let [x, y, _] = item.position;
    let mut samples = Vec::new();
    sim.move_upright(
        [x, y, sim.surface_z + 0.001],
        0.017,
        Some(40.0),
        &mut samples,
    );
    let s = sim.move_upright([x, y, sim.surface_z + 0.06], 0.05, None, &mut samples);
    assert_eq!(Motion::from_abi(s.motion), Motion::Reached);
    for _ in 0..10 {
        sim.tick();
        sim.read_ft(&mut samples);
    }
    samples
}

#[test]
fn the_cdylib_loads_and_serves_every_interface() {
    let sim = Sim::open(&Opts::new(0));
    let p = sim
        .session
        .plugins
        .iter()
        .find(|p| p.path == sim_plugin())
        .expect("the sim plugin is loaded");
    assert_eq!(p.name, "sim");
    let mut list = sim.session.services.list();
    list.sort();
    let got: Vec<(String, String, String)> =
        list.into_iter().map(|(n, i, t, _)| (n, i, t)).collect();
    let want = [
        ("annotator", "Annotator", "SimAnnotator"),
        ("ft", "ForceTorque", "SimForceTorque"),
        ("operator", "Operator", "SimOperator"),
        ("overhead_camera", "Camera", "SimCamera"),
        ("robot", "Robot", "SimRobot"),
        ("world", "tines-sim/World", "SimWorld"),
        ("wrist_camera", "Camera", "SimCamera"),
    ]
    .map(|(a, b, c)| (a.to_string(), b.to_string(), c.to_string()));
    assert_eq!(got, want);
    assert_eq!(sim.ft.rate_hz(), 1000.0);
    let f = sim.overhead.capture().unwrap();
    assert_eq!(f.rgb().shape(), &[480, 640, 3]);
    assert_eq!(f.depth().unwrap().shape(), &[480, 640]);
    let i = f.intrinsics();
    assert_eq!((i.width, i.height, i.fx), (640, 480, 615.0));
    // OpenCV axes: the overhead camera looks straight down (+z of the camera = -z of the robot).
    let down = f.camera_to_robot().rotation * nalgebra::Vector3::z();
    assert!((down.z + 1.0).abs() < 1e-9, "{down:?}");
    let w = sim.wrist.capture().unwrap();
    assert_eq!(w.rgb().shape(), &[240, 320, 3]);
}

#[test]
fn the_shipped_config_opens_with_plate_and_seed_flags() {
    let dir = sim_plugin().parent().unwrap().to_path_buf();
    let plate3 = root()
        .join("config/plates/plate3.yaml")
        .display()
        .to_string();
    let opts = SessionOptions {
        config: Some(root().join("config/sim.yaml")),
        plugin_path: vec![dir],
        overrides: vec![
            ("plate".into(), plate3.clone()),
            ("seed".into(), "4".into()),
            ("services.world.config.print_summary".into(), "false".into()),
        ],
        ..Default::default()
    };
    let s = Session::open(&opts, None).unwrap_or_else(|e| panic!("{e}"));
    let mut names: Vec<String> = s.services.list().into_iter().map(|x| x.0).collect();
    names.sort();
    assert_eq!(
        names,
        [
            "annotator",
            "ft",
            "operator",
            "overhead_camera",
            "robot",
            "world",
            "wrist_camera"
        ]
    );
    let w = s
        .config
        .services
        .iter()
        .find(|x| x.name == "world")
        .unwrap();
    assert_eq!(w.config["plate"], serde_json::Value::String(plate3));
    assert_eq!(w.config["seed"], serde_json::json!(4));
    // The smoke tree parses and names the plugins it needs (skills is not built yet).
    let src = TreeSource::read(&root().join("trees/sim_smoke.yaml"));
    assert!(src.read_errors().is_empty(), "{:?}", src.read_errors());
    let names: Vec<String> = src.plugins().into_iter().map(|(p, _)| p.name).collect();
    assert_eq!(names, ["sim", "skills"]);
}

#[test]
fn same_seed_same_sensors_other_seed_differs() {
    let run = |seed: u64| {
        let mut sim = Sim::open(&Opts::new(seed));
        let item = sim.truth[0].clone();
        probe(&mut sim, &item).0
    };
    let a = run(3);
    let b = run(3);
    assert_eq!(a, b, "two sessions with one seed see bit-identical sensors");
    assert_eq!(a.window.len(), 26);
    let c = run(4);
    assert_ne!(
        a.overhead, c.overhead,
        "another seed lays out another plate"
    );
    assert_ne!(a.samples, c.samples);
}

#[test]
fn ft_stream_holds_its_rate_in_simulated_time_on_the_engine_clock() {
    let mut sim = Sim::open(&Opts::new(1));
    sim.at(0.0);
    let mut v = Vec::new();
    assert_eq!(sim.read_ft(&mut v), 0, "no sample before time passes");
    sim.at(1.0);
    assert_eq!(
        sim.read_ft(&mut v),
        1000,
        "1000 samples per simulated second"
    );
    for (k, s) in v.iter().enumerate() {
        assert!(
            (s.stamp - (k + 1) as f64 * 1e-3).abs() < 1e-9,
            "sample {k} at {}",
            s.stamp
        );
    }
    // At 20 Hz ticks: 50 samples each, the newest at the tick's time; reads cap at `max`.
    for _ in 0..40 {
        sim.tick();
        let mut w = Vec::new();
        assert_eq!(sim.read_ft(&mut w), 50);
        assert!((w.last().unwrap().stamp - sim.t).abs() < 1e-9);
        assert!(w
            .windows(2)
            .all(|p| (p[1].stamp - p[0].stamp - 1e-3).abs() < 1e-9));
        assert_eq!(sim.ft.health().0, FtHealth::Healthy);
    }
    sim.tick();
    let mut w = Vec::new();
    assert_eq!(sim.ft.read(&mut w, 20, 0.0), 20);
    assert_eq!(
        sim.ft.read(&mut w, 100, 0.0),
        30,
        "the rest stays unread, oldest first"
    );
    assert!(w.windows(2).all(|p| p[1].stamp > p[0].stamp));
    // Sitting still, the fork's weight is read: about 0.06 kg * 9.81 plus bias, not zero.
    assert!(mag(&w[0]) > 0.3, "{:?}", w[0]);
}

#[test]
fn a_stalled_stream_reads_stale() {
    let mut o = Opts::new(2);
    o.ft = "stale_after: 0.1, stop_streaming_at: 0.5".into();
    let mut sim = Sim::open(&o);
    sim.at(0.4);
    assert_eq!(sim.ft.health().0, FtHealth::Healthy);
    sim.at(0.55);
    assert_eq!(
        sim.ft.health().0,
        FtHealth::Healthy,
        "51 ms old is fresh enough"
    );
    sim.at(0.7);
    let (h, detail) = sim.ft.health();
    assert_eq!(h, FtHealth::Stale, "{detail}");
    assert!(detail.contains("ms old"), "{detail}");
    let mut v = Vec::new();
    sim.read_ft(&mut v);
    assert_eq!(v.len(), 499);
    assert!(v.last().unwrap().stamp < 0.5);
}

/// A slow guarded move sideways from where the fork starts: 4 s at 1 cm/s.
fn slow_guarded_move(sim: &Sim, force_limit: Option<f64>) -> Result<(), String> {
    let p = sim.robot.state().unwrap().pose;
    let target = ToolPose {
        position: [p.position[0] - 0.04, p.position[1], p.position[2]],
        ..p
    };
    sim.robot.move_to(&target, 0.01, 1.0, force_limit)
}

#[test]
fn a_stalled_stream_stops_the_force_guarded_robot_and_refuses_guarded_moves() {
    let mut o = Opts::new(2);
    o.ft = "stale_after: 0.1, stop_streaming_at: 1.0".into();
    let mut sim = Sim::open(&o);
    sim.at(0.2);
    slow_guarded_move(&sim, Some(20.0)).expect("a fresh sensor guards the move");
    let mut v = Vec::new();
    let s = sim.wait_motion(&mut v, 3.0);
    assert_eq!(
        Motion::from_abi(s.motion),
        Motion::Fault,
        "the guard's sensor died during the move: the robot stops with a fault"
    );
    // Newest sample at 0.999 s, stale after 0.1 s: the fault is raised in the physics step
    // after 1.099 s, seen at the first 20 Hz tick after that.
    assert!(
        sim.t > 1.099 && sim.t <= 1.099 + 0.05 + 1e-9,
        "noticed at {} s",
        sim.t
    );
    let moved = sim.robot.state().unwrap();
    sim.tick();
    assert_eq!(
        sim.robot.state().unwrap().pose.position,
        moved.pose.position,
        "it stays where it stopped"
    );
    let e = slow_guarded_move(&sim, Some(20.0)).unwrap_err();
    assert!(
        e.contains("force sensor is stale") && e.contains("20.0 N"),
        "{e}"
    );
    let e = sim
        .robot
        .move_velocity(
            &Twist {
                linear: [0.0, 0.0, -0.01],
                angular: [0.0; 3],
            },
            1.0,
            Some(5.0),
        )
        .unwrap_err();
    assert!(e.contains("force sensor is stale"), "{e}");
    // An unguarded move does not depend on the sensor.
    slow_guarded_move(&sim, None).expect("an unguarded move is accepted");
    assert_eq!(sim.ft.health().0, FtHealth::Stale);
}

#[test]
fn a_guarded_move_with_a_live_stream_is_not_faulted() {
    let mut sim = Sim::open(&Opts::new(2));
    sim.at(0.2);
    slow_guarded_move(&sim, Some(20.0)).unwrap();
    let mut v = Vec::new();
    let s = sim.wait_motion(&mut v, 6.0);
    assert_eq!(Motion::from_abi(s.motion), Motion::Reached);
}

#[test]
fn a_force_guarded_move_stops_within_one_physics_step() {
    let mut o = Opts::new(3);
    // A noise-free, drift-free sensor, so each sample is exactly what the guard compares.
    o.sim = "ft_noise_n: 0.0, ft_noise_nm: 0.0, ft_drift_n_per_sqrt_s: 0.0".into();
    let mut sim = Sim::open(&o);
    let item = sim
        .truth
        .iter()
        .find(|i| i.food == "raw_carrot" || i.food == "raw_zucchini")
        .or(sim.truth.first())
        .unwrap()
        .clone();
    let (p, samples) = probe(&mut sim, &item);
    assert_eq!(p.motion, Motion::GuardTripped);
    let guard_force = f64::from_bits(p.guard_force);
    assert!(guard_force > PROBE_LIMIT, "{guard_force}");
    let j = samples
        .iter()
        .position(|s| mag(s) > PROBE_LIMIT)
        .expect("a sample over the limit");
    assert!(mag(&samples[j - 1]) <= PROBE_LIMIT);
    assert!(
        (mag(&samples[j]) - guard_force).abs() < 1e-9,
        "the guard tripped on the sample that first exceeded the limit: {} vs {guard_force}",
        mag(&samples[j])
    );
    // The fork stopped in that step: the force holds from then on (no further travel).
    for s in &samples[j..] {
        assert!(
            (mag(s) - guard_force).abs() < 1e-6,
            "force moved on after the trip: {} vs {guard_force}",
            mag(s)
        );
    }
    let rise = mag(&samples[j]) - mag(&samples[j - 1]);
    assert!(
        rise > 0.0 && rise < 0.5,
        "one physics step of travel at 1 cm/s: {rise} N"
    );
}

/// `config/foods.yaml` with every label swapped, or every outcome's rates replaced by `outcome`.
fn perturbed_foods(dir: &Path, swap_labels: bool, outcome: Option<&str>) -> PathBuf {
    let text = std::fs::read_to_string(root().join("config/foods.yaml")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let l = if swap_labels && line.trim() == "label: vertical" {
            line.replace("vertical", "angled")
        } else if swap_labels && line.trim() == "label: angled" {
            line.replace("angled", "vertical")
        } else if let (Some(o), true) = (
            outcome,
            line.starts_with("      vertical: {") || line.starts_with("      angled: {"),
        ) {
            let key = line.trim_start().split(':').next().unwrap();
            format!("      {key}: {{{o}}}")
        } else {
            line.to_string()
        };
        out.push_str(&l);
        out.push('\n');
    }
    let p = dir.join("foods.yaml");
    std::fs::write(&p, out).unwrap();
    p
}

fn record_lines(p: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(p)
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is JSON"))
        .collect()
}

/// Everything the sensors show over a probe, a skewer, a lift and a second of holding.
fn full_run(o: &Opts) -> (Probe, Vec<[u64; 7]>, u64, Vec<serde_json::Value>) {
    let mut sim = Sim::open(o);
    let item = sim.truth[0].clone();
    let (p, _) = probe(&mut sim, &item);
    let after = skewer_and_lift(&mut sim, &item);
    let (wrist, _) = frame_hash(&sim.wrist);
    let rec = record_lines(o.record.as_ref().unwrap());
    (p, after.iter().map(bits).collect(), wrist, rec)
}

#[test]
fn state_no_sensor_sees_does_not_change_what_the_sensors_show() {
    let dir = scratch("honest");
    // 1. Labels: only the annotator and the record know them.
    let mut a = Opts::new(5);
    a.record = Some(dir.join("a.jsonl"));
    let mut b = a.clone();
    b.foods = perturbed_foods(&scratch("swapped"), true, None);
    b.record = Some(dir.join("b.jsonl"));
    let (pa, sa, wa, ra) = full_run(&a);
    let (pb, sb, wb, rb) = full_run(&b);
    assert_eq!(pa, pb, "probe sensors are bit-identical");
    assert_eq!(sa, sb, "skewer and lift F/T are bit-identical");
    assert_eq!(wa, wb, "the wrist image is bit-identical");
    assert_eq!(ra.len(), 1, "{ra:?}");
    assert_ne!(
        ra[0]["label"], rb[0]["label"],
        "the experimenter's record knows the label"
    );
    let strip = |v: &serde_json::Value| {
        let mut v = v.clone();
        v.as_object_mut().unwrap().remove("label");
        v
    };
    assert_eq!(strip(&ra[0]), strip(&rb[0]));

    // 2. Outcome rates: hidden until the outcome becomes physical (the item rides the fork or not).
    let mut c = Opts::new(5);
    c.foods = perturbed_foods(&scratch("succeed"), false, Some("success: 1.0"));
    c.record = Some(dir.join("c.jsonl"));
    let mut d = c.clone();
    d.foods = perturbed_foods(&scratch("miss"), false, Some("success: 0.0, miss: 1.0"));
    d.record = Some(dir.join("d.jsonl"));
    let (pc, sc, _, rc) = full_run(&c);
    let (pd, sd, _, rd) = full_run(&d);
    assert_eq!(
        pc, pd,
        "probe sensors are bit-identical whatever the outcome rates"
    );
    assert_eq!(rc[0]["success"], serde_json::json!(true), "{rc:?}");
    assert_eq!(rd[0]["success"], serde_json::json!(false), "{rd:?}");
    let judged = rc[0]["t_s"].as_f64().unwrap();
    assert_eq!(judged, rd[0]["t_s"].as_f64().unwrap());
    let before = |s: &[[u64; 7]]| {
        s.iter()
            .filter(|x| f64::from_bits(x[0]) < judged)
            .cloned()
            .collect::<Vec<_>>()
    };
    assert!(!before(&sc).is_empty());
    assert_eq!(
        before(&sc),
        before(&sd),
        "F/T bit-identical up to the moment the attempt is judged"
    );
    assert_ne!(sc, sd, "afterwards the acquired item's weight shows");
}

#[test]
fn the_record_is_written_line_by_line_as_attempts_happen() {
    let dir = scratch("record");
    let mut o = Opts::new(6);
    o.record = Some(dir.join("sub/record.jsonl"));
    let path = o.record.clone().unwrap();
    let mut sim = Sim::open(&o);
    assert!(path.exists(), "created when the world is");
    assert!(record_lines(&path).is_empty());
    for k in 0..2 {
        let item = sim.truth[k].clone();
        let t0 = sim.t;
        // Probe from where the last attempt left the fork.
        let top = sim.surface_z + item.height_m;
        let [x, y, _] = item.position;
        let mut junk = Vec::new();
        sim.move_upright([x, y, top + 0.01], 0.2, None, &mut junk);
        sim.tick();
        sim.ft.tare().unwrap();
        sim.move_upright(
            [x, y, sim.surface_z - 0.005],
            0.01,
            Some(PROBE_LIMIT),
            &mut junk,
        );
        skewer_and_lift(&mut sim, &item);
        // Read while the session is alive: the line is already on disk.
        let lines = record_lines(&path);
        assert_eq!(lines.len(), k + 1, "{lines:?}");
        let l = &lines[k];
        assert_eq!(l["index"], serde_json::json!(k));
        assert_eq!(l["item"], serde_json::json!(item.id));
        assert_eq!(l["food"], serde_json::json!(item.food));
        assert_eq!(l["plate"], serde_json::json!("plate1"));
        assert_eq!(l["seed"], serde_json::json!(6));
        let t = l["t_s"].as_f64().unwrap();
        assert!(t > t0 && t <= sim.t, "judged during this attempt: {t}");
        if l["success"] == serde_json::json!(true) {
            sim.operator.remove_from_fork().unwrap();
        }
        sim.move_upright([x, y, sim.surface_z + 0.1], 0.2, None, &mut junk);
    }
}

#[test]
fn operator_and_annotator_work_through_the_feeding_interfaces() {
    let dir = scratch("people");
    let mut o = Opts::new(7);
    o.foods = perturbed_foods(&dir, false, Some("success: 1.0"));
    o.record = Some(dir.join("r.jsonl"));
    let mut sim = Sim::open(&o);
    sim.at(0.0);
    let catalog = Catalog::load(&o.foods).unwrap();
    for it in &sim.truth {
        let want = match catalog.get(&it.food).unwrap().label {
            tines_sim::Primitive::Vertical => "vertical",
            tines_sim::Primitive::Angled => "angled",
        };
        assert_eq!(
            sim.annotator.label_at(it.position).unwrap(),
            want,
            "{}",
            it.food
        );
    }
    let e = sim.annotator.label_at([0.9, 0.9, 0.0]).unwrap_err();
    assert!(e.contains("no item"), "{e}");
    // The food and height: dataset metadata from the world's truth, through the C table.
    for it in &sim.truth {
        let a = sim
            .annotator
            .item_at(it.position)
            .unwrap()
            .expect("the world knows");
        assert_eq!(a.food, it.food);
        assert!((a.height_m - it.height_m).abs() < 1e-9, "{}", it.food);
    }
    let e = sim.annotator.item_at([0.9, 0.9, 0.0]).unwrap_err();
    assert!(e.contains("no item"), "{e}");
    let e = sim.operator.remove_from_fork().unwrap_err();
    assert!(e.contains("nothing on the fork"), "{e}");
    // Acquire item 0 (every outcome is a success in this catalog), then hand it over.
    let first = sim.truth[0].clone();
    probe(&mut sim, &first);
    skewer_and_lift(&mut sim, &first);
    assert_eq!(
        record_lines(o.record.as_ref().unwrap())[0]["success"],
        serde_json::json!(true)
    );
    let mut before = Vec::new();
    sim.tick();
    sim.read_ft(&mut before);
    sim.operator.remove_from_fork().unwrap();
    assert!(
        sim.operator.remove_from_fork().is_err(),
        "only one item was on the fork"
    );
    // Remove item 1 by hand: nothing is left to label there.
    let second = sim.truth[1].clone();
    sim.operator.remove_item_at(second.position).unwrap();
    assert!(sim.annotator.label_at(second.position).is_err());
    assert!(sim.operator.remove_item_at([0.9, 0.9, 0.0]).is_err());
}

/// The learned and skills plugins must see the sim only through the service interfaces:
/// no normal or build dependency on tines-sim, and no code that names it. (A
/// dev-dependency is allowed so that cargo builds the sim's cdylib for their tests, which
/// load it through the host like any plugin.)
#[test]
fn skills_and_learned_do_not_depend_on_tines_sim() {
    for name in ["skills", "learned"] {
        let dir = root().join("plugins").join(name);
        let p = dir.join("Cargo.toml");
        let Ok(text) = std::fs::read_to_string(&p) else {
            println!("note: {} does not exist yet; nothing to check", p.display());
            continue;
        };
        let mut linked = false;
        for (n, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap().trim();
            if line.starts_with('[') {
                linked = line == "[dependencies]"
                    || line == "[build-dependencies]"
                    || line.starts_with("[dependencies.")
                    || line.starts_with("[build-dependencies.");
                assert!(
                    !(linked && (line.contains("tines-sim") || line.contains("tines_sim"))),
                    "{}:{}: depends on tines-sim",
                    p.display(),
                    n + 1
                );
                continue;
            }
            if linked {
                let key = line.split('=').next().unwrap().trim().trim_matches('"');
                let bad = key == "tines-sim"
                    || key == "tines_sim"
                    || line.contains("plugins/sim")
                    || line.contains("../sim\"")
                    || line.contains("package = \"tines-sim\"");
                assert!(
                    !bad,
                    "{}:{}: depends on tines-sim: {raw}",
                    p.display(),
                    n + 1
                );
            }
        }
        for sub in ["src", "tests", "benches"] {
            let mut stack = vec![dir.join(sub)];
            while let Some(d) = stack.pop() {
                let Ok(rd) = std::fs::read_dir(&d) else {
                    continue;
                };
                for e in rd.flatten() {
                    let f = e.path();
                    if f.is_dir() {
                        stack.push(f);
                    } else if f.extension().is_some_and(|x| x == "rs") {
                        let code = std::fs::read_to_string(&f).unwrap();
                        assert!(
                            !code.contains("tines_sim::") && !code.contains("use tines_sim"),
                            "{} names the tines_sim crate",
                            f.display()
                        );
                    }
                }
            }
        }
    }
}

/// The Robot interface is Cartesian; the sim robot reads its tool pose as a fork
/// (`tines_feeding::fork`): roll and pitch go through the quaternion and come back.
#[test]
fn the_sim_robot_takes_tool_poses_in_the_fork_convention_and_refuses_others() {
    use tines_feeding::fork::{ForkPose, ForkRates, ForkRobot};
    let mut sim = Sim::open(&Opts::new(4));
    sim.at(0.0);
    let start = sim.robot.fork_state().unwrap().pose;
    assert!(
        start.roll.abs() < 1e-12 && start.pitch.abs() < 1e-12,
        "{start:?}"
    );
    let target = ForkPose::new([0.0, 0.0, start.position[2] + 0.01], 0.7, 0.3);
    sim.robot.move_fork(&target, 0.2, 2.0, None).unwrap();
    let mut junk = Vec::new();
    let s = sim.wait_motion(&mut junk, 10.0);
    assert_eq!(Motion::from_abi(s.motion), Motion::Reached);
    let got = ForkPose::from_tool(&s.pose);
    assert!(
        (got.roll - 0.7).abs() < 1e-9 && (got.pitch - 0.3).abs() < 1e-9,
        "{got:?}"
    );
    let q = s.pose.orientation;
    assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
    // A pitch rate turns the tines about their row, at the roll of the moment.
    let rates = ForkRates {
        roll_rate: 0.0,
        pitch_rate: 0.2,
    };
    sim.robot
        .move_fork_velocity([0.0; 3], rates, 0.5, None)
        .unwrap();
    let s = sim.wait_motion(&mut junk, 2.0);
    let after = ForkPose::from_tool(&s.pose);
    assert!((after.roll - 0.7).abs() < 1e-9, "{after:?}");
    assert!((after.pitch - 0.4).abs() < 0.02, "{after:?}");
    // Not a unit quaternion: refused before it reaches the world.
    let bad = ToolPose {
        position: s.pose.position,
        orientation: [0.0, 0.0, 0.0, 2.0],
    };
    let e = sim.robot.move_to(&bad, 0.1, 1.0, None).unwrap_err();
    assert!(e.contains("not a unit quaternion"), "{e}");
    let e = sim
        .robot
        .move_to(
            &ToolPose {
                orientation: [f64::NAN, 0.0, 0.0, 1.0],
                ..bad
            },
            0.1,
            1.0,
            None,
        )
        .unwrap_err();
    assert!(e.contains("non-finite"), "{e}");
    // A turn about the axis across the tines is no fork motion.
    let e = sim
        .robot
        .move_velocity(
            &Twist {
                linear: [0.0; 3],
                angular: [0.7f64.cos() * 0.1, 0.7f64.sin() * 0.1, 0.0],
            },
            0.5,
            None,
        )
        .unwrap_err();
    assert!(e.contains("about the axis across the tines"), "{e}");
}
