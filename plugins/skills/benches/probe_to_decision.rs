//! Probe-to-decision latency in REAL time: from the first contact of the probe to the
//! moment the skewer issues its motion command, with the tree ticked at 1 kHz on the
//! wall clock (`Session::run`, `RunOptions { rate_hz: 1000.0, simulated_time: false }`).
//!
//! ```sh
//! cargo bench -p tines-skills --bench probe_to_decision            # 20 repetitions per model
//! PROBE_BENCH_REPS=5 cargo bench -p tines-skills --bench probe_to_decision
//! ```
//!
//! Each repetition opens a fresh `tines_host::Session` with config/sim.yaml (plate1, seed =
//! the repetition; the world's clock starts at 0 with each real-time run) and the sim,
//! skills and learned plugins (loaded through the host, as `tines run` does), and runs
//!
//! ```text
//! Sequence: TareSensor → Detect → SkeweringPose → MoveTo (2 cm above) → Probe → Classify → Skewer
//! ```
//!
//! with Classify on models/test/hapticvis_tiny.onnx, the shipped width-16 model, the
//! shipped full-width int8 pair (`w64i8`: both halves after the window; `w64i8p`:
//! pipelined, Probe `image_at: contact` and Classify beside it in a Parallel, its image
//! encoder on a worker; `w64i8pi`: the same with the encoder inside the contact tick, as
//! trees/hapticvis_w64.yaml runs it) and, if it exists,
//! .tines/models/hapticvisualnet_full.onnx (`make_test_models.py --full`; it runs on
//! Classify's worker thread; `full/2t` is the same with `threads: 2`). A tracing layer installed here timestamps, on the wall
//! clock, the Probe's `probe contact` event (fired on the tick the 26-sample window is
//! complete; it carries `onset_stamp`, the engine time of the contact-onset sample) and
//! the skewer's first event (`skewer`, logged on the tick it calls `Robot::move_to`), then
//! stops the run. Reported per model, median and p95 over the repetitions:
//!
//! - `onset→skewer`: contact onset to the skewer's command = (skewer event − contact
//!   event, wall) + (engine time of the contact tick − onset_stamp). At least the 26 ms
//!   window; the target is under 26 + 15 ms.
//! - `window→skewer`: the contact event (window complete) to the skewer's command: the
//!   decision's own cost (Classify plus the ticks it takes).
//! - `contact tick lag`: engine time of the contact tick − onset_stamp (≥ the window).
//! - Classify's own `latency_ms` output (preprocessing + ONNX Runtime, CPU, batch 1).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use tines_engine::run::{RunOptions, RunOutcome};
use tines_engine::TreeSource;
use tines_host::{Session, SessionOptions};
use tracing::field::{Field, Visit};
use tracing_subscriber::layer::{Context, SubscriberExt};
use tracing_subscriber::Layer;

#[derive(Default)]
struct Marks {
    /// Wall time of the `probe contact` event, the engine clock then (s), and onset_stamp (s).
    contact: Option<(Instant, f64, f64)>,
    skewer: Option<Instant>,
    /// The last warning or error, to say why a repetition ended early.
    last_warning: Option<String>,
}

struct Shared {
    marks: Mutex<Marks>,
    clock: Mutex<Option<Arc<AtomicU64>>>,
    stop: Mutex<Option<Arc<AtomicBool>>>,
}

static SHARED: Shared = Shared {
    marks: Mutex::new(Marks {
        contact: None,
        skewer: None,
        last_warning: None,
    }),
    clock: Mutex::new(None),
    stop: Mutex::new(None),
};

#[derive(Default)]
struct Text {
    message: String,
    fields: String,
}

impl Visit for Text {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        match field.name() {
            "message" => self.message = format!("{value:?}"),
            // Typed events (`ctx.event`) carry their fields as JSON in `event_fields`.
            "fields" | "event_fields" => self.fields = format!("{value:?}"),
            _ => {}
        }
    }
    fn record_str(&mut self, field: &Field, value: &str) {
        match field.name() {
            "message" => self.message = value.to_string(),
            "fields" | "event_fields" => self.fields = value.to_string(),
            _ => {}
        }
    }
}

/// Timestamps the two events; plugin events reach the host's subscriber with the
/// plugin's message as `message` and its other fields as `k=v` text in `fields`.
struct Stamp;

impl<S: tracing::Subscriber> Layer<S> for Stamp {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: Context<'_, S>) {
        let now = Instant::now();
        let mut t = Text::default();
        event.record(&mut t);
        match t.message.as_str() {
            "probe_contact" | "probe contact" => {
                let engine = SHARED
                    .clock
                    .lock()
                    .unwrap()
                    .as_ref()
                    .map(|c| c.load(Ordering::Acquire) as f64 * 1e-9)
                    .unwrap_or(f64::NAN);
                // `onset_stamp=1.2` (text fields) or `"onset_stamp":1.2` (JSON).
                let onset = ["onset_stamp=", "\"onset_stamp\":"]
                    .iter()
                    .find_map(|key| {
                        let rest = &t.fields[t.fields.find(key)? + key.len()..];
                        let end = rest
                            .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
                            .unwrap_or(rest.len());
                        rest[..end].parse::<f64>().ok()
                    })
                    .unwrap_or(f64::NAN);
                SHARED.marks.lock().unwrap().contact = Some((now, engine, onset));
            }
            "skewer" => {
                let mut m = SHARED.marks.lock().unwrap();
                if m.skewer.is_none() {
                    m.skewer = Some(now);
                    if let Some(s) = SHARED.stop.lock().unwrap().as_ref() {
                        s.store(true, Ordering::SeqCst);
                    }
                }
            }
            _ if *event.metadata().level() <= tracing::Level::WARN => {
                SHARED.marks.lock().unwrap().last_warning =
                    Some(format!("{} {}", t.message, t.fields));
            }
            _ => {}
        }
    }
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn lib(stem: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let name = format!(
        "{}{stem}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    [deps, deps.parent().unwrap()]
        .iter()
        .map(|d| d.join(&name))
        .find(|p| p.exists())
        .unwrap_or_else(|| panic!("{name} not found next to {}", exe.display()))
}

fn pct(v: &[f64], p: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() as f64 - 1.0) * p).round() as usize]
}

struct Rep {
    onset_to_skewer_ms: f64,
    window_to_skewer_ms: f64,
    contact_lag_ms: f64,
    classify_ms: f64,
}

fn one(model: &Path, extra: &str, pipelined: bool, seed: u64, dir: &Path) -> Result<Rep, String> {
    let opts = SessionOptions {
        config: Some(repo().join("config/sim.yaml")),
        plugin_path: vec![lib("tines_sim").parent().unwrap().to_path_buf()],
        extra_plugins: vec![lib("tines_skills"), lib("tines_learned")],
        overrides: vec![
            (
                "plate".into(),
                repo()
                    .join("config/plates/plate1.yaml")
                    .display()
                    .to_string(),
            ),
            ("seed".into(), seed.to_string()),
            ("services.world.config.print_summary".into(), "false".into()),
        ],
    };
    let s = Session::open(&opts, None).map_err(|e| e.to_string())?;
    let tree = dir.join("probe_to_decision.yaml");
    let classify = format!(
        "Classify: {{ image: \"{{image}}\", haptic: \"{{force_window}}\", model: {:?}{extra}, primitive: \"{{primitive}}\", latency_ms: \"{{classify_ms}}\" }}",
        model.display().to_string()
    );
    let probe = "Probe: { pose: \"{pose}\", force_window: \"{force_window}\", image: \"{image}\"";
    // Pipelined: the image at contact, Classify ticked beside the probe (its image
    // encoder runs during the window), as trees/hapticvis_w64.yaml does.
    let probe_and_classify = if pipelined {
        format!("      - Parallel:\n          children:\n            - {probe}, image_at: contact }}\n            - {classify}")
    } else {
        format!("      - {probe} }}\n      - {classify}")
    };
    std::fs::write(
        &tree,
        format!(
            "trees:
  main:
    Sequence:
      - TareSensor: {{}}
      - Detect: {{ first: \"{{item}}\" }}
      - SkeweringPose: {{ item: \"{{item}}\", pose: \"{{pose}}\", plate_z: \"{{plate_z}}\" }}
      - MoveTo: {{ pose: \"{{pose}}\", height: 0.02, speed: 0.2 }}
{probe_and_classify}
      - Skewer: {{ pose: \"{{pose}}\", plate_z: \"{{plate_z}}\", primitive: \"{{primitive}}\" }}
"
        ),
    )
    .unwrap();
    let mut l = s
        .compile(TreeSource::read(&tree))
        .map_err(|e| e.to_string())?;
    let stop = Arc::new(AtomicBool::new(false));
    *SHARED.marks.lock().unwrap() = Marks::default();
    *SHARED.clock.lock().unwrap() = Some(s.services.clock());
    *SHARED.stop.lock().unwrap() = Some(stop.clone());
    let r = s.run(
        &mut l.tree,
        &RunOptions {
            rate_hz: 1000.0,
            simulated_time: false,
            max_ticks: Some(30_000),
            stop: Some(stop),
            ..Default::default()
        },
    )?;
    *SHARED.stop.lock().unwrap() = None;
    let m = std::mem::take(&mut *SHARED.marks.lock().unwrap());
    let (Some((tc, engine, onset)), Some(ts)) = (m.contact, m.skewer) else {
        return Err(format!(
            "the tree ended ({:?}) without both a probe contact and a skewer; last warning: {}",
            r.outcome,
            m.last_warning.as_deref().unwrap_or("none")
        ));
    };
    if !matches!(r.outcome, RunOutcome::Interrupted { .. }) {
        return Err(format!("unexpected end {:?}", r.outcome));
    }
    let classify_ms = l
        .tree
        .blackboard()
        .get_by_name("classify_ms")
        .and_then(|v| v.as_f64())
        .unwrap_or(f64::NAN);
    let window = ts.duration_since(tc).as_secs_f64() * 1e3;
    let lag = (engine - onset) * 1e3;
    Ok(Rep {
        onset_to_skewer_ms: window + lag,
        window_to_skewer_ms: window,
        contact_lag_ms: lag,
        classify_ms,
    })
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let subscriber = tracing_subscriber::registry()
        .with(Stamp.with_filter(tracing_subscriber::filter::LevelFilter::INFO));
    tracing::subscriber::set_global_default(subscriber).expect("a tracing subscriber");
    let reps: u64 = std::env::var("PROBE_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    let dir = std::env::temp_dir().join(format!("tines-probe-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut models = vec![
        (
            "tiny",
            repo().join("models/test/hapticvis_tiny.onnx"),
            String::new(),
            false,
        ),
        (
            "shipped",
            repo().join("models/hapticvisualnet.onnx"),
            ", inline_below_ms: 1000".to_string(),
            false,
        ),
    ];
    // The shipped full-width int8 pair: both halves after the window, then pipelined.
    let wide = repo().join("models/hapticvisualnet_w64_int8_head.onnx");
    let wide_image = format!(
        ", image_model: {:?}",
        repo()
            .join("models/hapticvisualnet_w64_int8_image.onnx")
            .display()
            .to_string()
    );
    models.push((
        "w64i8",
        wide.clone(),
        format!("{wide_image}, inline_below_ms: 1000"),
        false,
    ));
    models.push((
        "w64i8p",
        wide.clone(),
        format!("{wide_image}, wait_s: 5.0"),
        true,
    ));
    // Pipelined with the encoder inside the contact tick (the loop's own thread).
    models.push((
        "w64i8pi",
        wide,
        format!("{wide_image}, wait_s: 5.0, inline_below_ms: 1000"),
        true,
    ));
    let full = repo().join(".tines/models/hapticvisualnet_full.onnx");
    if full.is_file() {
        models.push(("full", full.clone(), String::new(), false));
        models.push(("full/2t", full, ", threads: 2".to_string(), false));
    } else {
        println!(
            "(no {}: run make_test_models.py --full for the full-size model)",
            full.display()
        );
    }
    println!("probe-to-decision, real time at 1 kHz, {reps} repetitions per model (plate1, seeds 0..{reps})");
    println!(
        "{:<7} {:>3} | {:>22} | {:>22} | {:>18} | {:>18}",
        "model",
        "n",
        "onset→skewer ms p50/p95",
        "window→skewer p50/p95",
        "contact lag p50/p95",
        "Classify ms p50/p95"
    );
    for (label, model, extra, pipelined) in &models {
        let mut v = Vec::new();
        let mut failed = Vec::new();
        for seed in 0..reps {
            match one(model, extra, *pipelined, seed, &dir) {
                Ok(r) => v.push(r),
                Err(e) => failed.push(format!("seed {seed}: {e}")),
            }
        }
        if v.is_empty() {
            println!("{label}: no repetition completed: {failed:?}");
            continue;
        }
        let col = |f: fn(&Rep) -> f64| {
            let xs: Vec<f64> = v.iter().map(f).collect();
            format!("{:>9.2} / {:>9.2}", pct(&xs, 0.5), pct(&xs, 0.95))
        };
        println!(
            "{:<7} {:>3} | {:>22} | {:>22} | {:>18} | {:>18}",
            label,
            v.len(),
            col(|r| r.onset_to_skewer_ms),
            col(|r| r.window_to_skewer_ms),
            col(|r| r.contact_lag_ms),
            col(|r| r.classify_ms)
        );
        let over = v.iter().filter(|r| r.onset_to_skewer_ms >= 41.0).count();
        println!(
            "       target < 26 + 15 = 41 ms: {} of {} repetitions over",
            over,
            v.len()
        );
        for f in &failed {
            println!("       skipped {f}");
        }
    }
}
