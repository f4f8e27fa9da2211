//! kill -9 at random moments: a recording (`tines collect`'s code) and an eval are each
//! run in a child process (this test executable, re-run with `TINES_KILL_CHILD` set),
//! killed with SIGKILL at random moments, and resumed, ten kills each; then resumed to the
//! end and compared with an uninterrupted run: the same records (manifest lines and file
//! bytes) and the same results, none lost, none twice.
//!
//! Kept short for the test command: two plates cut to two items, one seed, for the
//! recording; one tree × two seeds on a one-item plate for the eval; simulated time;
//! both killed side by side. The seed of
//! the kill moments is printed (`TINES_KILL_SEED` repeats a run).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use common::{root, scratch};
use tines_eval::collect::{self, CollectOptions};
use tines_eval::eval::{self, EvalOptions};
use tines_eval::results;

const CHILD: &str = "TINES_KILL_CHILD";
const KILLS_EACH: usize = 10;

/// Plugins lie next to this executable (target/<profile>/deps) as dev-dependencies.
fn plugin_path() -> Vec<PathBuf> {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap().to_path_buf();
    vec![deps.clone(), deps.parent().unwrap().to_path_buf()]
}

fn collect_options(dataset: &Path) -> CollectOptions {
    let r = root();
    CollectOptions {
        tree: r.join("trees/collect.yaml"),
        plates: vec![
            r.join("config/plates/train_a.yaml"),
            r.join("config/plates/train_b.yaml"),
        ],
        seeds: vec![0],
        dataset: dataset.to_path_buf(),
        config: Some(r.join("config/sim.yaml")),
        plugin_path: plugin_path(),
        overrides: vec![("items".into(), "2".into())],
        rate_hz: 20.0,
        max_ticks: Some(20_000),
        stop: None,
        shard: None,
    }
}

fn eval_options(out: &Path, resume: bool) -> EvalOptions {
    let r = root();
    EvalOptions {
        trees: vec![r.join("trees/spanet.yaml")],
        plates: vec![r.join("tools/eval/tests/fixtures/tiny.yaml")],
        seeds: 2,
        jobs: 1,
        overrides: vec![("items".into(), "1".into())],
        config: Some(r.join("config/sim.yaml")),
        plugin_path: plugin_path(),
        out: out.to_path_buf(),
        resume,
        rate_hz: 20.0,
        max_ticks: Some(4000),
        ..EvalOptions::default()
    }
}

/// The child: one collection or one eval, to the end unless killed.
fn child(what: &str, dir: &Path) -> ! {
    let code = match what {
        "collect" => match collect::run(&collect_options(dir)) {
            Ok(rep) => rep.exit_code() as i32,
            Err(e) => {
                eprintln!("collect: {e}");
                2
            }
        },
        "eval" => match eval::run(&eval_options(dir, true)) {
            Ok(rep) if rep.errors.is_empty() => 0,
            Ok(rep) => {
                eprintln!("eval: {:?}", rep.errors);
                1
            }
            Err(e) => {
                eprintln!("eval: {e}");
                2
            }
        },
        _ => 2,
    };
    std::process::exit(code)
}

fn spawn(what: &str, dir: &Path) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .env(CHILD, what)
        .env("TINES_KILL_DIR", dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

fn run_to_end(what: &str, dir: &Path) {
    let st = spawn(what, dir).wait().unwrap();
    assert!(st.success(), "{what} in {} ended {st}", dir.display());
}

/// xorshift64*, enough for kill moments.
struct Rng(u64);
impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) % n.max(1)
    }
}

/// Kills `what` in `dir` `KILLS_EACH` times at moments up to `span`; returns the kills
/// that hit a running child (a child that finished first is not a kill, and the next one
/// starts over on the finished work, which must then be a no-op).
fn kill_repeatedly(what: &str, dir: &Path, span: Duration, rng: &mut Rng) -> usize {
    let mut kills = 0;
    let mut tries = 0;
    while kills < KILLS_EACH && tries < 4 * KILLS_EACH {
        tries += 1;
        let mut c = spawn(what, dir);
        // Up to half the uninterrupted time: killed runs keep what they finished, so the
        // work moves on and the kills land in every phase (start-up, mid-run, writing).
        let at = Duration::from_millis(100 + rng.below(span.as_millis() as u64 / 2));
        let t0 = Instant::now();
        while t0.elapsed() < at {
            if c.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if c.try_wait().unwrap().is_none() {
            c.kill().unwrap(); // SIGKILL
            c.wait().unwrap();
            kills += 1;
        } else {
            // Finished before the kill: start again from an empty folder so that the
            // remaining kills still land mid-work.
            let _ = std::fs::remove_dir_all(dir);
        }
    }
    kills
}

/// Every file of a dataset (path → bytes), the lock file aside.
fn tree_bytes(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                if rel != tines_skills::dataset::LOCK {
                    out.insert(rel, std::fs::read(&p).unwrap());
                }
            }
        }
    }
    out
}

fn recording(rng: &mut Rng) -> usize {
    let clean = scratch("dataset-clean");
    let t0 = Instant::now();
    run_to_end("collect", &clean);
    let collect_time = t0.elapsed();
    eprintln!(
        "recording uninterrupted: {:.1} s",
        collect_time.as_secs_f64()
    );
    let want = tree_bytes(&clean);
    let manifest = String::from_utf8(want["manifest.jsonl"].clone()).unwrap();
    assert!(
        manifest.lines().count() >= 2,
        "the uninterrupted collection records something: {manifest}"
    );
    let killed = scratch("dataset-killed");
    let k1 = kill_repeatedly("collect", &killed, collect_time, rng);
    run_to_end("collect", &killed);
    let got = tree_bytes(&killed);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "the same files after {k1} kills"
    );
    for (k, v) in &want {
        assert!(got[k] == *v, "{k} differs after {k1} kills");
    }
    eprintln!(
        "recording: {k1} kills, {} records identical to the uninterrupted run",
        manifest.lines().count()
    );
    k1
}

fn evaluation(rng: &mut Rng) -> usize {
    let clean = scratch("eval-clean");
    let t0 = Instant::now();
    run_to_end("eval", &clean);
    let eval_time = t0.elapsed();
    eprintln!("eval uninterrupted: {:.1} s", eval_time.as_secs_f64());
    let want = results::read(&clean);
    assert_eq!(want.len(), 2);
    let killed = scratch("eval-killed");
    let k2 = kill_repeatedly("eval", &killed, eval_time, rng);
    run_to_end("eval", &killed);
    let got = results::read(&killed);
    let lines = std::fs::read_to_string(killed.join(results::RESULTS)).unwrap();
    assert_eq!(
        lines.lines().filter(|l| !l.trim().is_empty()).count(),
        2,
        "each job once in results.jsonl after {k2} kills: {lines}"
    );
    let cmp = |rs: &[results::JobResult]| {
        let mut v: Vec<_> = rs.iter().map(|r| r.comparable()).collect();
        v.sort_by_key(|r| r.index);
        v
    };
    assert_eq!(cmp(&got), cmp(&want), "the same results after {k2} kills");
    eprintln!("eval: {k2} kills, 2 jobs identical to the uninterrupted run");
    k2
}

fn main() {
    if let Ok(what) = std::env::var(CHILD) {
        let dir = PathBuf::from(std::env::var("TINES_KILL_DIR").unwrap());
        child(&what, &dir);
    }
    // `cargo test -- --list` and filters: this file holds one test.
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--list") {
        println!("kill_9_at_random_moments_loses_and_duplicates_nothing: test");
        return;
    }
    if args.iter().any(|a| {
        !a.starts_with('-')
            && !"kill_9_at_random_moments_loses_and_duplicates_nothing".contains(a.as_str())
    }) {
        return;
    }
    let seed: u64 = std::env::var("TINES_KILL_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
                | 1
        });
    eprintln!("kill moments: TINES_KILL_SEED={seed}");
    // The recording and the eval are killed side by side (two cores).
    let rec = std::thread::spawn(move || recording(&mut Rng(seed)));
    let k2 = evaluation(&mut Rng(seed ^ 0x9E37_79B9_7F4A_7C15));
    let k1 = rec.join().expect("the recording part passes");
    assert!(
        k1 + k2 >= 20,
        "at least 20 kills landed mid-work ({k1} + {k2})"
    );
    let _ = std::fs::remove_dir_all(scratch(""));
    println!("test kill_9_at_random_moments_loses_and_duplicates_nothing ... ok");
}
