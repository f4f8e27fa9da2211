//! The results file: one JSON line per finished job, appended and flushed as each job
//! finishes, so an interrupted eval keeps everything done.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::sim_record::Summary;

/// One finished job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobResult {
    /// `method/plate/seed`: unique within an eval.
    pub job: String,
    /// Position in the full (unsharded) job list.
    pub index: usize,
    pub method: String,
    pub tree: String,
    pub plate: String,
    pub seed: u64,
    /// SUCCESS, FAILURE or TICK_LIMIT.
    pub status: String,
    pub ticks: u64,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall-clock seconds the job took.
    pub wall_s: f64,
    /// The job's folder, relative to the eval's output folder.
    pub dir: String,
    #[serde(flatten)]
    pub summary: Summary,
}

impl JobResult {
    /// The result without what varies between identical runs (wall time).
    pub fn comparable(&self) -> JobResult {
        JobResult {
            wall_s: 0.0,
            ..self.clone()
        }
    }
}

pub const RESULTS: &str = "results.jsonl";

/// Reads a results file, skipping a torn last line; the first result for a job wins.
pub fn read(dir: &Path) -> Vec<JobResult> {
    let text = std::fs::read_to_string(dir.join(RESULTS)).unwrap_or_default();
    let mut out: Vec<JobResult> = Vec::new();
    for l in text.lines() {
        if let Ok(r) = serde_json::from_str::<JobResult>(l) {
            if !out.iter().any(|o| o.job == r.job) {
                out.push(r);
            }
        }
    }
    out
}

/// An append-only results file.
pub struct Appender {
    f: std::fs::File,
}

impl Appender {
    pub fn open(dir: &Path) -> Result<Appender, String> {
        let p = dir.join(RESULTS);
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .read(true)
            .open(&p)
            .map_err(|e| format!("cannot open {}: {e}", p.display()))?;
        // A torn last line (the process died mid-write) is ended so the next one parses.
        let text = std::fs::read(&p).unwrap_or_default();
        if text.last().is_some_and(|b| *b != b'\n') {
            f.write_all(b"\n").map_err(|e| e.to_string())?;
        }
        Ok(Appender { f })
    }

    pub fn append(&mut self, r: &JobResult) -> Result<(), String> {
        let mut s = serde_json::to_string(r).map_err(|e| e.to_string())?;
        s.push('\n');
        self.f
            .write_all(s.as_bytes())
            .and_then(|_| self.f.flush())
            .map_err(|e| format!("cannot write {RESULTS}: {e}"))
    }
}
