//! Tick-start lateness of a 1 kHz real-time loop ticking shape c (301 node-ticks) for
//! `JITTER_SECONDS` (default 10), plain and with the run record on (file and live view
//! channel), alternately in one process: p50 / p99 / max and skipped deadlines.
//!
//! Run: `cargo bench -p tines-record --bench record_jitter` (JITTER_SECONDS=30 for longer)

#[path = "../../../core/engine/benches/common/shapes.rs"]
#[allow(dead_code)]
mod shapes;

use std::sync::Arc;
use std::time::Duration;

use tines_engine::run::Pacer;
use tines_engine::{Registry, TreeSource};
use tines_record::{RecordOptions, Recorder};

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let seconds: f64 = std::env::var("JITTER_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0);
    let dir = std::env::temp_dir().join(format!("tines-record-jitter-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("c.yaml");
    std::fs::write(
        &p,
        shapes::yaml('c', "AlwaysSuccess", "AlwaysSuccess", "AlwaysFailure"),
    )
    .unwrap();
    println!("1 kHz, shape c, {seconds} s per run");
    for round in 0..2 {
        for recorded in [false, true] {
            let mut loaded = TreeSource::read(&p)
                .compile(&Registry::with_builtins())
                .unwrap();
            let mut keep = None;
            if recorded {
                let rec = Recorder::create(
                    Some(&dir.join("c.jsonl")),
                    &loaded.tree,
                    &loaded.outline,
                    &RecordOptions::default(),
                )
                .unwrap();
                let (tx, rx) = crossbeam_channel::bounded::<Arc<str>>(4096);
                rec.attach_view(tx);
                std::thread::spawn(move || for _ in rx {});
                loaded.tree.set_observer(Some(rec.observer()));
                keep = Some(rec);
            }
            let mut pacer = Pacer::new(1000.0, false, Duration::from_micros(200)).unwrap();
            let n = (1000.0 * seconds) as usize;
            let mut late = Vec::with_capacity(n);
            let mut busy = Vec::with_capacity(n);
            for i in 0..n {
                let t = pacer.wait_next();
                let due = pacer.period().mul_f64((i as u64 + pacer.overruns()) as f64);
                late.push(t.saturating_sub(due).as_secs_f64() * 1e6);
                let t0 = std::time::Instant::now();
                loaded.tree.tick(t);
                loaded.tree.tidy();
                busy.push(t0.elapsed().as_secs_f64() * 1e6);
            }
            late.sort_by(f64::total_cmp);
            busy.sort_by(f64::total_cmp);
            let q = |v: &[f64], p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
            println!(
                "round {round} {:<9} lateness p50 {:7.1} us  p99 {:7.1} us  max {:9.1} us  skipped {:4}  | tick p50 {:6.1} us  p99 {:6.1} us",
                if recorded { "recorded" } else { "plain" },
                q(&late, 0.5),
                q(&late, 0.99),
                late.last().unwrap(),
                pacer.overruns(),
                q(&busy, 0.5),
                q(&busy, 0.99)
            );
            drop(keep);
        }
    }
}
