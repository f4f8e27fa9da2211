//! The sweep manifest: `--resume` refuses a different sweep and names what differs, key by
//! key (a `--set`, the trees, a tree's content, an included subtree's content, the seeds);
//! `eval merge` refuses folders of different sweeps. One job each, on the two-item plate.

mod common;

use std::path::{Path, PathBuf};

use common::root;
use tines_eval::eval::{self, EvalOptions};
use tines_eval::{results, sweep};

/// [`common::scratch`], created.
fn scratch(name: &str) -> PathBuf {
    let d = common::scratch(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A copy of trees/spanet_heuristic.yaml (as spanet.yaml) with its include, so that the test may edit both.
fn tree_copy(dir: &Path) -> PathBuf {
    let t = dir.join("trees");
    std::fs::create_dir_all(t.join("common")).unwrap();
    // The heuristic SPANet: a tree that needs no model file beside it.
    std::fs::copy(
        root().join("trees/spanet_heuristic.yaml"),
        t.join("spanet.yaml"),
    )
    .unwrap();
    std::fs::copy(
        root().join("trees/common/acquire.yaml"),
        t.join("common/acquire.yaml"),
    )
    .unwrap();
    t.join("spanet.yaml")
}

fn options(tree: &Path, out: &Path) -> EvalOptions {
    let r = root();
    EvalOptions {
        trees: vec![tree.to_path_buf()],
        plates: vec![r.join("tools/eval/tests/fixtures/tiny.yaml")],
        seeds: 2,
        jobs: 1,
        config: Some(r.join("config/sim.yaml")),
        out: out.to_path_buf(),
        rate_hz: 20.0,
        max_ticks: Some(4000),
        max_jobs: Some(1),
        ..EvalOptions::default()
    }
}

fn refused(o: &EvalOptions) -> String {
    match eval::run(o) {
        Err(e) => e,
        Ok(r) => panic!("resumed a different sweep: {r:?}"),
    }
}

#[test]
fn resume_refuses_a_different_sweep_and_says_what_differs() {
    let dir = scratch("resume");
    let tree = tree_copy(&dir);
    let out = dir.join("out");
    let first = options(&tree, &out);
    let rep = eval::run(&first).unwrap();
    assert_eq!((rep.ran, rep.remaining), (1, 1));
    let m = sweep::read(&out)
        .unwrap()
        .expect("eval.json written at the start");
    for k in [
        "tines version",
        "tree spanet",
        "tree spanet > common/acquire.yaml",
        "plate tiny",
        "seeds",
        "config",
        "config > foods.yaml",
        "jobs",
    ] {
        assert!(m.sweep.contains_key(k), "{k} in {:?}", m.sweep.keys());
    }
    let resume = EvalOptions {
        resume: true,
        ..first.clone()
    };

    // A --set that changes the world, as in the issue: refused, naming the key.
    let e = refused(&EvalOptions {
        overrides: vec![("services.world.config.sim.ft_noise_n".into(), "5.0".into())],
        ..resume.clone()
    });
    assert!(
        e.contains("different sweep")
            && e.contains(
                "--set services.world.config.sim.ft_noise_n: absent in the folder, 5.0 in this run"
            ),
        "{e}"
    );
    // Other trees: refused, both differences named.
    let e = refused(&EvalOptions {
        trees: vec![tree.clone(), root().join("trees/haptic.yaml")],
        ..resume.clone()
    });
    assert!(
        e.contains("tree haptic: absent in the folder") && e.contains("jobs: 2 in the folder, 4"),
        "{e}"
    );
    // More seeds: refused.
    let e = refused(&EvalOptions {
        seeds: 3,
        ..resume.clone()
    });
    assert!(e.contains("seeds: 2 in the folder, 3 in this run"), "{e}");
    // A shard of it: refused.
    let e = refused(&EvalOptions {
        shard: Some((1, 2)),
        ..resume.clone()
    });
    assert!(e.contains("shard: none in the folder, 1/2"), "{e}");

    // An edited included subtree: refused, naming the file.
    let acquire = tree.parent().unwrap().join("common/acquire.yaml");
    let original = std::fs::read_to_string(&acquire).unwrap();
    std::fs::write(
        &acquire,
        original.replace("num_attempts: 3", "num_attempts: 2"),
    )
    .unwrap();
    let e = refused(&resume);
    assert!(e.contains("tree spanet > common/acquire.yaml: "), "{e}");
    assert!(
        !e.contains("tree spanet: "),
        "the tree file itself is unchanged: {e}"
    );
    std::fs::write(&acquire, &original).unwrap();

    // Nothing was run or overwritten by the refusals; the same sweep resumes.
    assert_eq!(results::read(&out).len(), 1);
    assert_eq!(sweep::read(&out).unwrap().unwrap(), m);
    let rep = eval::run(&EvalOptions {
        max_jobs: None,
        ..resume
    })
    .unwrap();
    assert_eq!((rep.ran, rep.skipped, rep.remaining), (1, 1, 0));
}

#[test]
fn results_without_a_manifest_are_not_resumed() {
    let dir = scratch("legacy");
    let tree = tree_copy(&dir);
    let out = dir.join("out");
    eval::run(&options(&tree, &out)).unwrap();
    std::fs::remove_file(out.join(sweep::MANIFEST)).unwrap();
    let e = refused(&EvalOptions {
        resume: true,
        ..options(&tree, &out)
    });
    assert!(e.contains("no sweep manifest"), "{e}");
}

#[test]
fn merge_refuses_shards_of_different_sweeps() {
    let dir = scratch("merge");
    let tree = tree_copy(&dir);
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    eval::run(&EvalOptions {
        shard: Some((1, 2)),
        ..options(&tree, &a)
    })
    .unwrap();
    eval::run(&EvalOptions {
        shard: Some((2, 2)),
        overrides: vec![("items".into(), "1".into())],
        ..options(&tree, &b)
    })
    .unwrap();
    let e = eval::merge(&[a.clone(), b.clone()], &dir.join("m1")).unwrap_err();
    assert!(
        e.contains("not shards of the same sweep") && e.contains("--set items: absent in"),
        "{e}"
    );
    assert!(
        !dir.join("m1").join(results::RESULTS).exists(),
        "nothing merged"
    );
    // The matching shard merges; the merged folder says which job is missing.
    eval::run(&EvalOptions {
        shard: Some((2, 2)),
        ..options(&tree, &c)
    })
    .unwrap();
    let m = eval::merge(&[a.clone(), c.clone()], &dir.join("m2")).unwrap();
    assert_eq!((m.results.len(), m.missing), (2, 0));
    let merged = sweep::read(&dir.join("m2")).unwrap().unwrap();
    assert_eq!(merged.shard, None);
    assert_eq!(merged.merged_from.len(), 2);
    let m = eval::merge(std::slice::from_ref(&a), &dir.join("m3")).unwrap();
    assert_eq!((m.results.len(), m.missing), (1, 1));
    // A folder without a manifest is not merged.
    std::fs::remove_file(c.join(sweep::MANIFEST)).unwrap();
    let e = eval::merge(&[a, c], &dir.join("m4")).unwrap_err();
    assert!(e.contains("no sweep manifest"), "{e}");
}
