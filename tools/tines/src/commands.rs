//! The subcommands.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use tines_engine::run::{self, RunOptions, RunOutcome, Stuck, Watchdog};
use tines_engine::{LoadError, Loaded, Status, TreeSource};
use tines_host::{Session, SessionOptions};

use crate::args;
use crate::logging::{self, LogOptions};
use crate::signals;

/// Prints a line to stdout; a closed pipe (`tines nodes | head`) ends the command
/// quietly instead of panicking.
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

/// Default of `--tick-deadline` / `engine.tick_deadline_s`: far beyond any sane tick
/// (model inference included), short enough that a hung driver call stops the robot.
pub const DEFAULT_TICK_DEADLINE_S: f64 = 5.0;

/// Exit status when a tick overran the deadline.
pub const EXIT_DEADLINE: u8 = 4;

/// Runs the command `argv` names; an external one (`eval`, ...) by its executable.
pub fn dispatch(argv: &[String]) -> Result<u8, String> {
    if let Some(program) = crate::external::program_for(argv) {
        return crate::external::run(program, argv);
    }
    dispatch_with(argv, &|cmd, _| Err(format!("unknown command `{cmd}`")))
}

/// A command the generic CLI does not run itself: given its name and its matches.
pub type Handler<'h> = &'h dyn Fn(&str, &Cmd) -> Result<u8, String>;

/// Parses `argv` and runs the generic commands; the external ones go to `external`
/// (in `tines-eval`, its own commands).
pub fn dispatch_with(argv: &[String], external: Handler) -> Result<u8, String> {
    let parsed = match args::parse(argv) {
        Ok(p) => p,
        Err(e) => {
            use clap::error::ErrorKind;
            let code = match e.kind() {
                ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
                    if !argv.is_empty() =>
                {
                    0
                }
                _ => 2,
            };
            let _ = e.print();
            return Ok(code);
        }
    };
    let (cmd, m) = parsed
        .matches
        .subcommand()
        .ok_or("a command is required (see tines --help)")?;
    let a = Cmd {
        name: cmd,
        m,
        extra: &parsed.extra,
    };
    if cmd != "completions" {
        a.check_extra()?;
    }
    match cmd {
        "run" => cmd_run(&a),
        "validate" => cmd_validate(&a),
        "show" => cmd_show(&a),
        "nodes" => cmd_nodes(&a),
        "schema" => crate::formats::cmd_schema(&a),
        "convert" => crate::formats::cmd_convert(&a),
        "plugins" => cmd_plugins(&a),
        "bench" => cmd_bench(m),
        "view" => cmd_view(m),
        "completions" => {
            let shell = *m
                .get_one::<clap_complete::Shell>("shell")
                .ok_or("which shell?")?;
            clap_complete::generate(shell, &mut args::cli(), "tines", &mut std::io::stdout());
            Ok(0)
        }
        other => external(other, &a),
    }
}

/// One subcommand's matches and the config-declared flags beside them.
pub struct Cmd<'a> {
    pub name: &'a str,
    pub m: &'a clap::ArgMatches,
    extra: &'a [(String, String)],
}

impl Cmd<'_> {
    pub fn value(&self, id: &str) -> Option<&str> {
        self.m
            .try_get_one::<String>(id)
            .ok()
            .flatten()
            .map(String::as_str)
    }

    pub fn values(&self, id: &str) -> Vec<&str> {
        self.m
            .try_get_many::<String>(id)
            .ok()
            .flatten()
            .map(|v| v.map(String::as_str).collect())
            .unwrap_or_default()
    }

    pub fn get<T: Clone + Send + Sync + 'static>(&self, id: &str) -> Option<T> {
        self.m.try_get_one::<T>(id).ok().flatten().cloned()
    }

    pub fn switch(&self, id: &str) -> bool {
        self.m.try_get_one::<bool>(id).ok().flatten() == Some(&true)
    }

    /// Flags beyond the command's own need a config that declares them; `--set` needs `=`.
    fn check_extra(&self) -> Result<(), String> {
        for kv in self.values("set") {
            match kv.split_once('=') {
                Some((k, _)) if !k.is_empty() => {}
                _ => {
                    return Err(format!(
                        "--set `{kv}`: expected KEY=VALUE, e.g. --set services.world.config.seed=3"
                    ))
                }
            }
        }
        if let (Some((flag, _)), None) = (self.extra.first(), self.value("config")) {
            let known = args::known_flags(self.name);
            let hint = tines_engine::diag::nearest(flag, known.iter().map(String::as_str))
                .map(|n| format!("; did you mean --{n}?"))
                .unwrap_or_default();
            return Err(format!("unknown flag --{flag}{hint} (flags beyond the command's own come from a --config file's `flags:`; see tines {} --help)", self.name));
        }
        Ok(())
    }

    pub fn session_options(&self) -> SessionOptions {
        let mut overrides: Vec<(String, String)> = self
            .values("set")
            .into_iter()
            .filter_map(|kv| {
                kv.split_once('=')
                    .map(|(k, v)| (k.to_string(), v.to_string()))
            })
            .collect();
        overrides.extend(self.extra.iter().cloned());
        SessionOptions {
            config: self.value("config").map(PathBuf::from),
            plugin_path: self
                .values("plugin-path")
                .into_iter()
                .map(PathBuf::from)
                .collect(),
            extra_plugins: vec![],
            overrides,
        }
    }
}

fn print_errors(e: &LoadError, what: &str) {
    for d in &e.diagnostics {
        eprintln!("{d}");
    }
    let n = e.diagnostics.len();
    eprintln!("{n} problem{} in {what}", if n == 1 { "" } else { "s" });
}

/// Opens the session (config, plugins, and the services: started for `run`, only
/// checked otherwise) and compiles the tree in it.
fn load(path: &str, a: &Cmd, start: bool) -> Option<(Session, Loaded)> {
    let source = TreeSource::read(Path::new(path));
    if !source.read_errors().is_empty() {
        print_errors(
            &LoadError {
                diagnostics: source.read_errors().to_vec(),
            },
            path,
        );
        return None;
    }
    let opened = if start {
        Session::open(&a.session_options(), Some(&source))
    } else {
        Session::open_unstarted(&a.session_options(), Some(&source))
    };
    let session = match opened {
        Ok(s) => s,
        Err(e) => {
            print_errors(&e, path);
            return None;
        }
    };
    match session.compile(source) {
        Ok(l) => Some((session, l)),
        Err(e) => {
            print_errors(&e, path);
            None
        }
    }
}

/// The tick deadline: the flag, else the config's `engine.tick_deadline_s`, else the default.
fn tick_deadline(a: &Cmd, session: &Session) -> Result<Duration, String> {
    let (lo, hi) = tines_host::config::TICK_DEADLINE_RANGE;
    let s = match a.get::<f64>("tick-deadline") {
        Some(s) if (lo..=hi).contains(&s) => s,
        Some(s) => {
            return Err(format!(
                "--tick-deadline: expected between {lo} and {hi} seconds, got {s}"
            ))
        }
        None => session
            .config
            .engine
            .tick_deadline_s
            .map_or(DEFAULT_TICK_DEADLINE_S, |(s, _)| s),
    };
    Ok(Duration::from_secs_f64(s))
}

fn cmd_run(a: &Cmd) -> Result<u8, String> {
    let file = a.value("tree").ok_or("missing tree file")?;
    let rate = a.get::<f64>("rate").unwrap_or(20.0);
    if !(rate.is_finite() && rate > 0.0 && rate <= 100_000.0) {
        return Err(format!(
            "--rate: expected between 0 and 100000 Hz, got {rate}"
        ));
    }
    let json = a.value("trace-json").map(PathBuf::from);
    let chrome = a.value("trace-chrome").map(PathBuf::from);
    let run_record = a.value("run-record").map(PathBuf::from);
    let view_addr = a.value("view").map(str::to_string);
    let view_hold = match a.get::<f64>("view-hold") {
        Some(s) if s.is_finite() && (0.0..=86_400.0).contains(&s) => s,
        Some(s) => return Err(format!("--view-hold: expected 0 to 86400 seconds, got {s}")),
        None => 0.0,
    };
    if view_hold > 0.0 && view_addr.is_none() {
        return Err("--view-hold: there is no view to hold (add --view ADDR:PORT)".into());
    }
    // The trace files derive from the run record (tines_record::traces): created now,
    // so a bad path is refused before anything starts, and written as the record is.
    let traces = tines_record::traces::TraceFiles::create(json.as_deref(), chrome.as_deref())?;
    let record_events = (run_record.is_some() || view_addr.is_some() || !traces.is_empty())
        .then(tines_record::recorder::RecordLayer::unbound);
    logging::init(&LogOptions {
        filter: a.value("log"),
        record: record_events.clone(),
    })?;
    // Installed before loading: a signal during a long model load still stops the run
    // before its first tick.
    let stop = Arc::new(AtomicBool::new(false));
    signals::install(
        stop.clone(),
        "halting the running nodes, then stopping the robot and the drivers",
    )?;
    let Some((session, mut loaded)) = load(file, a, true) else {
        return Ok(2);
    };
    signals::guard_services(&session.services);
    let deadline = tick_deadline(a, &session)?;
    let main = loaded.tree.main_tree().to_string();
    let opts = RunOptions {
        rate_hz: rate,
        max_ticks: a.get("max-ticks"),
        simulated_time: a.switch("simulated-time"),
        stop: Some(stop),
        watchdog: Some(watchdog(deadline, &session, &main)),
        ..RunOptions::default()
    };
    let recording = match &record_events {
        Some(layer) => Some(start_recording(
            layer,
            &loaded,
            run_record.as_deref(),
            view_addr.as_deref(),
            traces,
            &tines_record::RecordOptions {
                full_tensors: a.switch("full-tensors"),
                tree_file: file.to_string(),
                rate_hz: rate,
                simulated_time: opts.simulated_time,
            },
        )?),
        None => None,
    };
    if let Some((rec, _)) = &recording {
        loaded.tree.set_observer(Some(rec.observer()));
    }
    let report = session.run(&mut loaded.tree, &opts)?;
    if let Some((rec, view)) = &recording {
        rec.finish(&outcome_name(&report.outcome), report.ticks, report.clock)?;
        if let Some(v) = view {
            hold_view(v, view_hold, opts.stop.as_deref());
            // What the view could not show, counted (the tick never waited for it).
            eprintln!(
                "tines: view: {} chunk(s) not taken by the view (channel full), {} frame(s) skipped by slow browsers",
                rec.view_lost(),
                v.history.lost_frames.load(Ordering::Relaxed)
            );
        }
    }
    let clock = if opts.simulated_time {
        "simulated"
    } else {
        "elapsed"
    };
    let when = format!(
        "after {} ticks ({:.3} s {clock}, {:.3} s wall)",
        report.ticks,
        report.clock.as_secs_f64(),
        report.wall.as_secs_f64()
    );
    let code = match (&report.outcome, &report.overrun) {
        (RunOutcome::Interrupted { halted }, Some(o)) => {
            out!("{main}: tick deadline overrun: `{}` took {:.3} s in tick {} (deadline {:.3} s) {when}; halted {halted} running node(s)", o.node, o.elapsed.as_secs_f64(), o.tick, deadline.as_secs_f64());
            EXIT_DEADLINE
        }
        (RunOutcome::Finished(s), _) => {
            out!("{main}: {s} {when}");
            if *s == Status::Success {
                0
            } else {
                1
            }
        }
        (RunOutcome::TickLimit { halted }, _) => {
            out!("{main}: still RUNNING at the tick limit {when}; halted {halted} running node(s)");
            3
        }
        (RunOutcome::Interrupted { halted }, None) => {
            let sig = signals::received().unwrap_or(2);
            out!(
                "{main}: interrupted by {} {when}; halted {halted} running node(s)",
                signals::name(sig)
            );
            (128 + sig) as u8
        }
    };
    if code >= EXIT_DEADLINE {
        for (name, e) in session.stop_robots() {
            eprintln!("tines: robot `{name}` did not accept stop: {e}");
        }
    }
    // Nodes go before the services they use; dropping the services stops the drivers
    // (a Net F/T stops streaming) and prints the world's summary.
    drop(loaded);
    drop(session);
    Ok(code)
}

/// Starts the run record and, if asked, the live view (whose address is printed).
fn start_recording(
    layer: &tines_record::recorder::RecordLayer,
    loaded: &Loaded,
    path: Option<&Path>,
    view: Option<&str>,
    traces: tines_record::traces::TraceFiles,
    o: &tines_record::RecordOptions,
) -> Result<(tines_record::Recorder, Option<tines_record::view::View>), String> {
    let rec = tines_record::Recorder::create(path, &loaded.tree, &loaded.outline, o)?;
    layer.bind(&rec);
    if !traces.is_empty() {
        rec.attach_traces(traces);
    }
    let view = match view {
        Some(addr) => {
            let (v, tx) = tines_record::view::serve_live(addr, rec.head())?;
            rec.attach_view(tx);
            eprintln!("tines: live view at http://{}/", v.addr);
            Some(v)
        }
        None => None,
    };
    Ok((rec, view))
}

/// Keeps the view served `secs` after the run (a stop request ends it sooner).
fn hold_view(v: &tines_record::view::View, secs: f64, stop: Option<&AtomicBool>) {
    if secs <= 0.0 {
        return;
    }
    eprintln!(
        "tines: serving the view at http://{}/ for {secs} s more",
        v.addr
    );
    let until = std::time::Instant::now() + Duration::from_secs_f64(secs);
    while std::time::Instant::now() < until && !stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `tines view FILE`: serves a recorded run until Ctrl-C.
fn cmd_view(m: &clap::ArgMatches) -> Result<u8, String> {
    let file = Path::new(
        m.get_one::<String>("file")
            .ok_or("view: RUN-RECORD is required")?,
    );
    let file = run_record_file(file);
    // Read and checked first: a file that is not a run record is refused here, with
    // the line at fault, not drawn as an empty page.
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let rec = tines_record::RunRecord::parse(&text, &file.display().to_string())?;
    let json = m.get_one::<String>("export-json").map(Path::new);
    let chrome = m.get_one::<String>("export-chrome").map(Path::new);
    if json.is_some() || chrome.is_some() {
        // The same derivation `tines run --trace-json/--trace-chrome` runs live.
        let events = tines_record::traces::export(&rec, json, chrome)?;
        for (flag, p) in [("JSON lines", json), ("Chrome trace", chrome)] {
            if let Some(p) = p {
                out!("{}: {flag} written", p.display());
            }
        }
        if chrome.is_some() {
            out!("{events} Chrome events");
        }
        return Ok(0);
    }
    let addr = m
        .get_one::<String>("addr")
        .map_or("127.0.0.1:8765", String::as_str);
    let stop = Arc::new(AtomicBool::new(false));
    signals::install(stop.clone(), "stopping the view")?;
    let v = tines_record::view::serve_file(addr, text)?;
    out!(
        "{}: {} records{}; view at http://{}/ (Ctrl-C ends)",
        file.display(),
        rec.records.len(),
        if rec.truncated {
            ", last line cut short"
        } else {
            ""
        },
        v.addr
    );
    while !stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(100));
    }
    Ok(0)
}

/// The tick watchdog of `tines run`: an overrun stops the robot at once; a tick that
/// still does not return (or ignores a stop request) ends the process.
fn watchdog(deadline: Duration, session: &Session, main: &str) -> Watchdog {
    // Weak: the closures live in the run options, and must not keep the services alive
    // past the session's normal shutdown (which stops the drivers).
    let services = Arc::downgrade(&session.services);
    let on_overrun = move |node: &str, elapsed: Duration| {
        let Some(services) = services.upgrade() else {
            return;
        };
        tracing::error!(target: "tines::run", node, "tick deadline overrun");
        eprintln!(
            "tines: tick deadline overrun: `{node}` has run {:.3} s (deadline {:.3} s); stopping the robot",
            elapsed.as_secs_f64(),
            deadline.as_secs_f64()
        );
        for (name, e) in services.stop_robots() {
            eprintln!("tines: robot `{name}` did not accept stop: {e}");
        }
    };
    let services = Arc::downgrade(&session.services);
    let main = main.to_string();
    let on_stuck = move |s: Stuck<'_>| {
        let Some(services) = services.upgrade() else {
            return;
        };
        let (why, code) = match signals::received() {
            Some(sig) if s.stop_requested => {
                (format!("{} received", signals::name(sig)), 128 + sig)
            }
            _ => ("tick deadline overrun".to_string(), EXIT_DEADLINE as i32),
        };
        out!(
            "{main}: {why}: `{}` has not returned from its tick after {:.3} s; exiting without halting it",
            s.node,
            s.elapsed.as_secs_f64()
        );
        tracing::error!(target: "tines::run", node = s.node, "tick never returned; exiting");
        for (name, e) in services.stop_robots() {
            eprintln!("tines: robot `{name}` did not accept stop: {e}");
        }
        // Stop the drivers too (a Net F/T stops streaming), unless that hangs as well:
        // the stuck tick may hold a lock a driver's shutdown needs.
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        let svc = services.clone();
        let _ = std::thread::Builder::new()
            .name("tines-shutdown".into())
            .spawn(move || {
                svc.shut_down();
                let _ = done_tx.send(());
            });
        if done_rx.recv_timeout(Duration::from_secs(2)).is_err() {
            eprintln!("tines: the services did not shut down within 2 s");
        }
        std::process::exit(code);
    };
    Watchdog {
        deadline,
        grace: Duration::from_secs(1),
        on_overrun: Arc::new(on_overrun),
        on_stuck: Arc::new(on_stuck),
    }
}

fn cmd_validate(a: &Cmd) -> Result<u8, String> {
    let file = a.value("tree").ok_or("missing tree file")?;
    // Model nodes check their files against their contracts without building ONNX
    // Runtime sessions (see tines_learned::model::CHECK_ONLY_ENV): validating a tree
    // takes milliseconds, not the tens it takes to load the runtime and its sessions.
    // TINES_MODELS_CHECK_ONLY=0 in the environment builds them as a run would.
    if std::env::var_os("TINES_MODELS_CHECK_ONLY").is_none() {
        std::env::set_var("TINES_MODELS_CHECK_ONLY", "1");
    }
    Ok(match load(file, a, false) {
        Some((_, l)) => {
            out!("{file}: ok (main tree `{}`)", l.tree.main_tree());
            0
        }
        None => 1,
    })
}

fn cmd_show(a: &Cmd) -> Result<u8, String> {
    let file = a.value("tree").ok_or("missing tree file")?;
    let format = a.value("format").unwrap_or("text");
    let Some((_, l)) = load(file, a, false) else {
        return Ok(2);
    };
    match format {
        "text" => out!("{}", l.outline.to_text().trim_end()),
        "dot" => out!("{}", l.outline.to_dot().trim_end()),
        _ => out!("{}", l.outline.to_mermaid().trim_end()),
    }
    Ok(0)
}

/// A session with every plugin on the search path loaded, for listing; its services are
/// checked against the config but never started.
pub(crate) fn everything(a: &Cmd) -> Result<(Session, Vec<String>), String> {
    let mut opts = a.session_options();
    let search = tines_host::SearchPath::new(&opts.plugin_path, &[]);
    let (found, bad) = tines_host::scan(&search);
    opts.extra_plugins = found
        .into_iter()
        .map(|p| p.path.canonicalize().unwrap_or(p.path))
        .collect();
    let s = Session::open_unstarted(&opts, None).map_err(|e| e.to_string())?;
    Ok((s, bad))
}

fn cmd_nodes(a: &Cmd) -> Result<u8, String> {
    let (session, bad) = everything(a)?;
    if a.value("format") == Some("groot") {
        let which = if a.switch("no-btcpp-builtins") {
            tines_formats::groot::Palette::NotInBtcpp
        } else {
            tines_formats::groot::Palette::All
        };
        print!(
            "{}",
            tines_formats::groot::palette(&session.registry, which)
        );
        for b in bad {
            eprintln!("warning: {b}");
        }
        return Ok(0);
    }
    for r in session.registry.iter() {
        let s = &r.spec;
        out!("{} ({}, {}) — {}", s.name, s.kind.name(), r.origin, s.doc);
        for p in &s.ports {
            let default = match (&p.default, p.required()) {
                (Some(d), _) => format!(" = {d}"),
                (None, true) => " (required)".into(),
                (None, false) => " (optional)".into(),
            };
            out!(
                "    {:<5} {:<16} {:<7}{default}  {}",
                p.dir.name(),
                p.name,
                p.ty.name(),
                p.doc
            );
        }
    }
    for b in bad {
        eprintln!("warning: {b}");
    }
    Ok(0)
}

fn cmd_plugins(a: &Cmd) -> Result<u8, String> {
    let (session, bad) = everything(a)?;
    if session.plugins.is_empty() {
        out!("no plugins found; searched:");
        for (d, why) in &session.search.dirs {
            out!("  {} ({why})", d.display());
        }
    }
    for p in &session.plugins {
        out!("{} {} — {}", p.name, p.version, p.path.display());
        let nodes: Vec<&str> = p.nodes.iter().map(|n| n.spec.name.as_str()).collect();
        out!(
            "    nodes: {}",
            if nodes.is_empty() {
                "-".into()
            } else {
                nodes.join(", ")
            }
        );
        let svcs: Vec<String> = p
            .services
            .iter()
            .map(|s| format!("{} ({})", s.name, s.interface))
            .collect();
        out!(
            "    services: {}",
            if svcs.is_empty() {
                "-".into()
            } else {
                svcs.join(", ")
            }
        );
    }
    for b in &bad {
        eprintln!("warning: {b}");
    }
    Ok(if bad.is_empty() { 0 } else { 1 })
}

fn cmd_bench(m: &clap::ArgMatches) -> Result<u8, String> {
    let m = match m.subcommand() {
        Some(("jitter", m)) => m,
        Some(("engine", m)) => return crate::bench::engine(m),
        Some(("tree-rss", m)) => return crate::bench::tree_rss(m),
        _ => return Err("usage: tines bench engine|jitter".into()),
    };
    let rate = *m.get_one::<f64>("rate").unwrap_or(&1000.0);
    let seconds = *m.get_one::<f64>("seconds").unwrap_or(&10.0);
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0) {
        return Err(format!(
            "--seconds: expected between 0 and 86400, got {seconds}"
        ));
    }
    let spin = m
        .get_one::<u64>("spin-us")
        .map(|us| Duration::from_micros(*us))
        .unwrap_or(RunOptions::default().spin);
    let r = run::measure_jitter(rate, seconds, spin)?;
    out!(
        "tick-period jitter at {rate} Hz over {seconds} s ({} ticks): p50 {:.1} us, p99 {:.1} us, max {:.1} us late against absolute deadlines; {} deadlines skipped",
        r.ticks, r.p50_us, r.p99_us, r.max_us, r.overruns
    );
    Ok(0)
}

/// The outcome as a run record and results name it: SUCCESS, FAILURE, TICK_LIMIT,
/// INTERRUPTED.
pub fn outcome_name(o: &RunOutcome) -> String {
    match o {
        RunOutcome::Finished(s) => s.as_str().to_string(),
        RunOutcome::TickLimit { .. } => "TICK_LIMIT".into(),
        RunOutcome::Interrupted { .. } => "INTERRUPTED".into(),
    }
}

/// The run record's file name in a job folder.
pub const RUN_RECORD: &str = "run-record.jsonl";

/// The file of a run: the file itself, or in a job folder its run record (else, in a
/// folder from before run records, `trace.jsonl`).
pub fn run_record_file(run: &Path) -> PathBuf {
    if run.is_dir() {
        let rec = run.join(RUN_RECORD);
        if rec.exists() {
            return rec;
        }
        run.join("trace.jsonl")
    } else {
        run.to_path_buf()
    }
}
