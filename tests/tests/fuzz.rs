//! Mutation fuzzing of the tree loader, the config loader and the script language
//! (parser, checker and evaluator), on the stable toolchain.
//!
//! A small in-tree driver: it starts from the seed corpus in `tests/fuzz/corpus/<target>/`,
//! and mutates bytes and YAML tokens (flip, insert, delete, duplicate, splice between
//! seeds, insert a token from a YAML/tines dictionary), keeping every input that produced a
//! diagnostic not seen before as a new seed (a cheap stand-in for coverage feedback:
//! distinct error messages track distinct code paths in a loader). Each input is loaded
//! as a user's file would be; a panic, or a load slower than [`SLOW`], is a finding: the
//! input is written to `target/fuzz-findings/<target>/` and the test fails.
//!
//! In `cargo test` each target runs a short bounded time (`TINES_FUZZ_SECONDS`, default
//! 3 s). Longer runs: `TINES_FUZZ_SECONDS=1800 cargo test --release -p tines-tests --test
//! fuzz -- --nocapture` (the README records the last one).
//!
//! Coverage-guided, still on stable: built with `RUSTFLAGS="-C instrument-coverage --cfg
//! tines_fuzz_coverage"` (a target directory of its own), the driver also reads LLVM's
//! coverage counters around each load and keeps every input that reaches a counter, or a
//! hit-count bucket of one, never reached before (AFL's feedback). Run one target per
//! process then (`--exact fuzz_tree_loader`): the counters are global to the process.

use std::collections::HashSet;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use tines_engine::{Registry, TreeSource};

/// A load slower than this is reported as a hang.
const SLOW: Duration = Duration::from_secs(5);

const DICTIONARY: &[&str] = &[
    ": ",
    "- ",
    "\n",
    "\n  ",
    "\n    - ",
    "{",
    "}",
    "[",
    "]",
    ",",
    "\"",
    "'",
    "~",
    "&a ",
    "*a",
    "!!str ",
    "!ms ",
    "<<: *a",
    "---\n",
    "...\n",
    "#",
    "|\n  ",
    ">\n  ",
    "{item}",
    "{{item}}",
    "\"{item\"",
    "_autoremap: true",
    "SubTree",
    "tree: ",
    "include: ",
    "main: ",
    "trees:",
    "plugins: ",
    "services:",
    "type: ",
    "config: ",
    "flags:",
    "engine: ",
    "tick_deadline_s: ",
    "Sequence",
    "Fallback",
    "Parallel",
    "Retry",
    "num_attempts: ",
    "Repeat",
    "Loop",
    "queue: ",
    "Timeout",
    "msec: ",
    "Sleep",
    "AlwaysSuccess",
    "AlwaysFailure",
    "SetBlackboard",
    "value: ",
    "output_key: ",
    "child: ",
    "children: ",
    "-1",
    "0",
    "1e308",
    "-0.0",
    ".nan",
    ".inf",
    "99999999999999999999999",
    "9223372036854775807",
    "true",
    "null",
    "\u{0}",
    "\u{feff}",
    "\t",
    "\r\n",
    "é",
    "/dev/zero",
    "..",
    "sha256: ",
];

/// Code-coverage feedback from LLVM's source-based coverage counters (`-C
/// instrument-coverage`, stable rustc): one 64-bit counter per code region, in a section
/// the profiler runtime brackets with two functions.
#[cfg(tines_fuzz_coverage)]
mod coverage {
    unsafe extern "C" {
        fn __llvm_profile_begin_counters() -> *mut u64;
        fn __llvm_profile_end_counters() -> *mut u64;
    }

    pub struct Coverage {
        begin: *mut u64,
        len: usize,
        /// Per counter, the hit-count buckets (bit k: a count in 2^k..2^(k+1)) seen so far.
        seen: Vec<u32>,
    }

    impl Coverage {
        pub fn new() -> Self {
            // SAFETY: the profiler runtime, linked by -C instrument-coverage, defines both
            // functions; they return the bounds of the counter section.
            let (begin, end) = unsafe {
                (
                    __llvm_profile_begin_counters(),
                    __llvm_profile_end_counters(),
                )
            };
            let len = (end as usize - begin as usize) / 8;
            Coverage {
                begin,
                len,
                seen: vec![0; len],
            }
        }

        /// Zeroes the counters before a load.
        pub fn reset(&mut self) {
            // SAFETY: `begin..begin+len` is the counter section, writable data; the load
            // that updates it runs on this thread, after this call.
            unsafe { std::ptr::write_bytes(self.begin, 0, self.len) }
        }

        /// Whether the load since `reset` reached a counter or bucket not seen before.
        pub fn new_coverage(&mut self) -> bool {
            let mut new = false;
            for (i, seen) in self.seen.iter_mut().enumerate() {
                // SAFETY: `i < len`, inside the counter section; volatile because the
                // instrumented code writes it behind the compiler's back.
                let count = unsafe { std::ptr::read_volatile(self.begin.add(i)) };
                if count != 0 {
                    let bucket = 1u32 << (63 - count.leading_zeros()).min(31);
                    if *seen & bucket == 0 {
                        *seen |= bucket;
                        new = true;
                    }
                }
            }
            new
        }

        pub fn summary(&self) -> String {
            let hit = self.seen.iter().filter(|s| **s != 0).count();
            format!(", coverage {hit} of {} counters", self.len)
        }
    }
}

/// Without instrumentation: no coverage feedback, distinct diagnostics only.
#[cfg(not(tines_fuzz_coverage))]
mod coverage {
    pub struct Coverage;

    impl Coverage {
        pub fn new() -> Self {
            Coverage
        }
        pub fn reset(&mut self) {}
        pub fn new_coverage(&mut self) -> bool {
            false
        }
        pub fn summary(&self) -> String {
            String::new()
        }
    }
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

fn mutate(rng: &mut Rng, corpus: &[Vec<u8>]) -> Vec<u8> {
    let mut d = corpus[rng.below(corpus.len())].clone();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(d.len() + 1);
        match rng.below(7) {
            0 if !d.is_empty() => {
                let i = rng.below(d.len());
                d[i] ^= 1 << rng.below(8);
            }
            1 => d.insert(at, rng.next() as u8),
            2 if !d.is_empty() => {
                let len = rng.below(16).min(d.len() - at.min(d.len()));
                d.drain(at.min(d.len())..at.min(d.len()) + len);
            }
            3 if !d.is_empty() => {
                let lo = rng.below(d.len());
                let hi = (lo + rng.below(64)).min(d.len());
                let chunk = d[lo..hi].to_vec();
                d.splice(at..at, chunk);
            }
            4 => {
                let other = &corpus[rng.below(corpus.len())];
                if !other.is_empty() {
                    let lo = rng.below(other.len());
                    let hi = (lo + rng.below(128)).min(other.len());
                    d.splice(at..at, other[lo..hi].iter().copied());
                }
            }
            _ => {
                let t = DICTIONARY[rng.below(DICTIONARY.len())].as_bytes();
                d.splice(at..at, t.iter().copied());
            }
        }
    }
    d.truncate(1 << 16);
    d
}

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("seed corpus {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files.iter().map(|f| std::fs::read(f).unwrap()).collect()
}

fn findings_dir(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target/fuzz-findings")
        .join(target)
}

/// Runs `load` (returning its diagnostics as text) on mutated inputs for the time
/// budget; panics with the findings, if any.
fn fuzz(target: &str, load: fn(&Path) -> Vec<String>) {
    let seconds: f64 = std::env::var("TINES_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    let seed = std::env::var("TINES_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5eed_u64 ^ target.len() as u64);
    let mut rng = Rng(seed | 1);
    let mut corpus = corpus(target);
    let work = std::env::temp_dir().join(format!("tines-fuzz-{}-{target}", std::process::id()));
    std::fs::create_dir_all(&work).unwrap();
    let input = work.join("input.yaml");
    let mut seen: HashSet<String> = HashSet::new();
    let mut findings = Vec::new();
    let start = Instant::now();
    let mut runs = 0u64;
    let mut coverage = coverage::Coverage::new();
    // Panics are findings, not noise on stderr.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    while start.elapsed().as_secs_f64() < seconds {
        let data = if runs < corpus.len() as u64 {
            corpus[runs as usize].clone()
        } else {
            mutate(&mut rng, &corpus)
        };
        runs += 1;
        std::fs::write(&input, &data).unwrap();
        coverage.reset();
        let t0 = Instant::now();
        let r = std::panic::catch_unwind(AssertUnwindSafe(|| load(&input)));
        let took = t0.elapsed();
        let problem = match r {
            Err(p) => Some(format!(
                "panic: {}",
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            )),
            Ok(_) if took > SLOW => Some(format!("slow: {took:?}")),
            Ok(diags) => {
                // New kinds of message (positions and quoted names stripped) grow the corpus.
                let mut new = coverage.new_coverage();
                for d in diags {
                    let shape: String = d
                        .split('`')
                        .step_by(2)
                        .collect::<String>()
                        .chars()
                        .filter(|c| !c.is_ascii_digit())
                        .collect();
                    new |= seen.insert(shape);
                }
                if new && corpus.len() < 4096 {
                    corpus.push(data.clone());
                }
                None
            }
        };
        if let Some(p) = problem {
            let dir = findings_dir(target);
            std::fs::create_dir_all(&dir).unwrap();
            let f = dir.join(format!("finding-{}.yaml", findings.len()));
            std::fs::write(&f, &data).unwrap();
            findings.push(format!("{p} ({})", f.display()));
            if findings.len() >= 20 {
                break;
            }
        }
    }
    std::panic::set_hook(hook);
    let _ = std::fs::remove_dir_all(&work);
    eprintln!(
        "fuzz {target}: {runs} inputs in {:.1} s, corpus {} ({} distinct messages{}), {} findings",
        start.elapsed().as_secs_f64(),
        corpus.len(),
        seen.len(),
        coverage.summary(),
        findings.len()
    );
    assert!(findings.is_empty(), "fuzz {target}: {findings:#?}");
}

fn load_tree(p: &Path) -> Vec<String> {
    let registry = Registry::with_builtins();
    match TreeSource::read(p).compile(&registry) {
        Ok(_) => vec![],
        Err(e) => e.diagnostics.iter().map(|d| d.message.clone()).collect(),
    }
}

fn load_config(p: &Path) -> Vec<String> {
    match tines_host::Config::load(p) {
        Ok((mut c, _)) => {
            // Overrides go through the same checks as the command line's.
            let mut out = vec![];
            for (k, v) in [
                ("seed", "-1"),
                ("services.world.config.sim.physics_hz", "1e10"),
            ] {
                if let Err(e) = c.apply_override(k, v) {
                    out.push(e);
                }
            }
            out
        }
        Err(e) => e.diagnostics.iter().map(|d| d.message.clone()).collect(),
    }
}

/// The input is a script: it is loaded as the code of a Script and a ScriptCondition
/// (the parser and the load-time checker), and a tree that loads is ticked a few times
/// (the evaluator).
fn load_script(p: &Path) -> Vec<String> {
    let code = String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
    // A JSON string is a valid YAML double-quoted scalar.
    let quoted = serde_json::Value::String(code).to_string();
    let tree = format!(
        "trees:\n  t:\n    Sequence:\n      - Script: {{code: {quoted}}}\n      - ScriptCondition: {{code: {quoted}}}\n      - Precondition: {{if: {quoted}, child: {{AlwaysSuccess: {{}}}}}}\n"
    );
    let file = p.with_extension("tree.yaml");
    std::fs::write(&file, tree).unwrap();
    let registry = Registry::with_builtins();
    match TreeSource::read(&file).compile(&registry) {
        Ok(mut l) => {
            for i in 0..3 {
                l.tree.tick(Duration::from_millis(50 * i));
            }
            vec![]
        }
        Err(e) => e.diagnostics.iter().map(|d| d.message.clone()).collect(),
    }
}

#[test]
fn fuzz_script_language() {
    fuzz("script", load_script);
}

#[test]
fn fuzz_tree_loader() {
    fuzz("tree", load_tree);
}

#[test]
fn fuzz_config_loader() {
    fuzz("config", load_config);
}
