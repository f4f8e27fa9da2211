//! `tines eval --slurm` and `tines eval status` against a real one-node Slurm cluster
//! (`tools/slurm-cluster`, started and stopped by this test): a small sweep submitted as
//! an array job, one array task cancelled with `scancel`, status naming it, a
//! re-submission of only that shard, and merged tables equal to the same sweep run
//! locally.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::out;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// One cluster at a time: the tests of this file take turns.
static ONE_CLUSTER: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// In the system's temporary folder, not under target/: the cluster's daemons run as
/// other users (munge, slurm), who cannot reach a checkout inside a private folder.
fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tines-slurm-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn plugin_dir() -> PathBuf {
    std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Stops the cluster when the test ends, however it ends.
struct Cluster {
    dir: PathBuf,
    conf: String,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let o = Command::new(root().join("tools/slurm-cluster"))
            .arg("start")
            .arg(dir)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "cannot start the test cluster (tools/run-tests installs Slurm; it needs root):\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let out = String::from_utf8_lossy(&o.stdout);
        let conf = out
            .trim()
            .strip_prefix("export SLURM_CONF=")
            .unwrap()
            .to_owned();
        Cluster {
            dir: dir.to_path_buf(),
            conf,
        }
    }

    fn cmd(&self, prog: &str) -> Command {
        let mut c = Command::new(prog);
        // The plugins are built beside this test binary (dev-dependencies); sbatch passes
        // the environment on to the array tasks.
        c.env("SLURM_CONF", &self.conf)
            .env("TINES_PLUGIN_PATH", plugin_dir())
            .current_dir(root());
        c
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(root().join("tools/slurm-cluster"))
            .arg("stop")
            .arg(&self.dir)
            .status();
    }
}

/// The merge job id of the last submission printed by `--slurm` or `--resubmit`.
fn ids(text: &str) -> (String, String) {
    let l = text
        .lines()
        .find(|l| l.starts_with("submitted array job"))
        .unwrap_or_else(|| panic!("no submission in:\n{text}"));
    let w: Vec<&str> = l.split_whitespace().collect();
    let merge = w.iter().position(|x| *x == "merge").unwrap() + 2;
    (w[3].to_owned(), w[merge].to_owned())
}

fn wait_gone(c: &Cluster, job: &str) {
    let t = Instant::now();
    loop {
        let (_, q, _) = out(c.cmd("squeue").args(["-h", "-j", job]));
        if q.trim().is_empty() {
            return;
        }
        assert!(
            t.elapsed() < Duration::from_secs(240),
            "job {job} still queued:\n{q}"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

const SWEEP: [&str; 14] = [
    "--trees",
    "trees/sim_smoke.yaml",
    "--plates",
    "config/plates/plate1.yaml",
    "--items",
    "2",
    "--seeds",
    "3",
    "--jobs",
    "1",
    "--config",
    "config/sim.yaml",
    "--max-ticks",
    "4000",
];

#[test]
fn a_slurm_sweep_with_a_cancelled_task_resubmits_it_and_merges_like_a_local_run() {
    common::tines_eval_beside();
    let _turn = ONE_CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let d = scratch("sweep");
    let cluster = Cluster::start(&d.join("cluster"));
    let tines = env!("CARGO_BIN_EXE_tines");

    // The reference: the same sweep, run here.
    let local = d.join("local");
    let (code, _, err) = out(cluster
        .cmd(tines)
        .arg("eval")
        .args(SWEEP)
        .arg("--no-report")
        .arg("--out")
        .arg(&local));
    assert_eq!(code, 0, "{err}");

    // Submitted as 3 array tasks; hold the array so that task 2 can be cancelled before
    // it starts, as a user's scancel or a preemption would end it.
    let sweep = d.join("sweep");
    let (code, text, err) = out(cluster
        .cmd(tines)
        .arg("eval")
        .args(SWEEP)
        .args(["--out", sweep.to_str().unwrap(), "--slurm", "--shards", "3"])
        .args(["--slurm-opt", "hold"]));
    assert_eq!(code, 0, "{err}");
    let (array, merge) = ids(&text);
    assert!(sweep.join("slurm/array.sbatch").exists());
    let (code, _, err) = out(cluster.cmd("scancel").arg(format!("{array}_2")));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = out(cluster.cmd("scontrol").args(["release", &array]));
    assert_eq!(code, 0, "{err}");
    wait_gone(&cluster, &merge);

    // The merge ran anyway (afterany) and says what is missing; status names the shard.
    assert!(sweep.join("merged/results.jsonl").exists());
    let merged_first = std::fs::read_to_string(sweep.join("merged/results.jsonl")).unwrap();
    assert_eq!(merged_first.lines().count(), 2, "{merged_first}");
    let (code, text, _) = out(cluster.cmd(tines).args(["eval", "status"]).arg(&sweep));
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("    2  missing") || text.contains("    2  failed"),
        "{text}"
    );
    assert!(text.contains("2 done"), "{text}");

    // Re-submit: only shard 2 runs again, then a new merge.
    let (code, text, err) = out(cluster
        .cmd(tines)
        .args(["eval", "status"])
        .arg(&sweep)
        .arg("--resubmit"));
    assert_eq!(code, 1, "{text}{err}");
    assert!(text.contains("(1 tasks: shards 2)"), "{text}");
    let (_, merge2) = ids(&text);
    wait_gone(&cluster, &merge2);
    let (code, text, _) = out(cluster.cmd(tines).args(["eval", "status"]).arg(&sweep));
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("3 done"), "{text}");

    // The merged tables are the local run's.
    let a = std::fs::read_to_string(local.join("tables.txt")).unwrap();
    let b = std::fs::read_to_string(sweep.join("merged/tables.txt")).unwrap();
    assert_eq!(a, b);

    // Shards of another sweep are refused by the merge.
    let other = d.join("other");
    let (code, _, err) = out(cluster
        .cmd(tines)
        .arg("eval")
        .args(SWEEP)
        .args([
            "--set",
            "services.world.config.sim.ft_noise_n=0.5",
            "--shard",
            "1/3",
            "--no-report",
        ])
        .arg("--out")
        .arg(&other));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = out(cluster
        .cmd(tines)
        .args(["eval", "merge"])
        .arg(sweep.join("shards/1"))
        .arg(&other)
        .arg("--out")
        .arg(d.join("mixed")));
    assert_ne!(code, 0);
    assert!(err.contains("not shards of the same sweep"), "{err}");
}

#[test]
fn dry_run_prints_the_scripts_and_submits_nothing() {
    common::tines_eval_beside();
    let d = scratch("dry");
    let (code, text, err) = out(Command::new(env!("CARGO_BIN_EXE_tines"))
        .current_dir(root())
        .arg("eval")
        .args(SWEEP)
        .args(["--out", d.join("dry").to_str().unwrap(), "--slurm"])
        .args([
            "--slurm-opt",
            "partition=cpu",
            "--slurm-opt",
            "time=01:00:00",
            "--dry-run",
        ])
        .args(["--shards", "2"]));
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains("#SBATCH --partition=cpu") && text.contains("#SBATCH --time=01:00:00"),
        "{text}"
    );
    assert!(text.contains("--shard \"$shard/2\" --resume"), "{text}");
    assert!(text.contains("sbatch --parsable --array=1-2"), "{text}");
    assert!(text.contains("--dependency=afterany:"), "{text}");
    assert!(!d.join("dry/slurm").exists(), "a dry run wrote files");
}

/// Every file under `dir`, relative, with its bytes (the lock file aside).
fn tree_bytes(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n != ".lock") {
                out.push((
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_slurm_recording_merges_into_the_dataset_one_collection_writes() {
    common::tines_eval_beside();
    let _turn = ONE_CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let d = scratch("collect");
    let cluster = Cluster::start(&d.join("cluster"));
    let tines = env!("CARGO_BIN_EXE_tines");
    let rec = [
        "collect",
        "trees/collect.yaml",
        "--plates",
        "config/plates/train_a.yaml,config/plates/train_b.yaml",
        "--seeds",
        "0-1",
        "--config",
        "config/sim.yaml",
        "--items",
        "2",
        "--max-ticks",
        "20000",
    ];
    let local = d.join("local");
    let (code, _, err) = out(cluster.cmd(tines).args(rec).arg("--dataset").arg(&local));
    assert_eq!(code, 0, "{err}");

    let sharded = d.join("sharded");
    let (code, text, err) = out(cluster
        .cmd(tines)
        .args(rec)
        .arg("--dataset")
        .arg(&sharded)
        .args(["--slurm", "--shards", "3"]));
    assert_eq!(code, 0, "{err}");
    let (_, merge) = ids(&text);
    wait_gone(&cluster, &merge);
    let (code, text, _) = out(cluster.cmd(tines).args(["eval", "status"]).arg(&sharded));
    assert_eq!(code, 0, "{text}");
    // The merge renumbers in the collection's own order: the same files, byte for byte,
    // as the unsharded recording.
    let a = tree_bytes(&local);
    let b = tree_bytes(&sharded.join("merged"));
    assert!(!a.is_empty());
    assert_eq!(
        a.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>(),
        b.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>()
    );
    assert!(a == b, "the merged dataset differs from the unsharded one");

    // A run in two parts is refused, and so is a part of another collection.
    let (code, _, err) = out(cluster
        .cmd(tines)
        .args(["collect", "merge"])
        .arg(sharded.join("shards/1"))
        .arg(&local)
        .arg("--dataset")
        .arg(d.join("twice")));
    assert_ne!(code, 0);
    assert!(err.contains("is finished in both"), "{err}");
    let other = d.join("other");
    let (code, _, err) = out(cluster
        .cmd(tines)
        .args(rec)
        .args([
            "--set",
            "services.world.config.sim.ft_noise_n=0.5",
            "--shard",
            "2/3",
        ])
        .arg("--dataset")
        .arg(&other));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = out(cluster
        .cmd(tines)
        .args(["collect", "merge"])
        .arg(sharded.join("shards/1"))
        .arg(&other)
        .arg("--dataset")
        .arg(d.join("mixed")));
    assert_ne!(code, 0);
    assert!(err.contains("not parts of the same collection"), "{err}");
}
