//! `tines collect`'s runs: a run whose sensor dies fails (exit 1, named, not marked
//! finished, recorded again next time); a finished collection re-run records nothing; a
//! dataset held by another writer fails the run naming the holder. trees/collect.yaml on
//! one training plate cut to two items.

mod common;

use std::path::Path;

use common::{root, scratch};
use tines_eval::collect::{self, CollectOptions};
use tines_skills::dataset::{DatasetReader, DatasetWriter};

fn options(dataset: &Path, overrides: &[(&str, &str)]) -> CollectOptions {
    let r = root();
    CollectOptions {
        tree: r.join("trees/collect.yaml"),
        plates: vec![r.join("config/plates/train_a.yaml")],
        seeds: vec![0],
        dataset: dataset.to_path_buf(),
        config: Some(r.join("config/sim.yaml")),
        plugin_path: vec![],
        overrides: [("items", "2")]
            .iter()
            .chain(overrides)
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        rate_hz: 20.0,
        max_ticks: Some(20_000),
        stop: None,
        shard: None,
    }
}

// One test, because the runs set the process's environment (TINES_PLATE, ...).
#[test]
fn failed_runs_are_named_and_redone_finished_ones_skipped_and_a_held_dataset_refused() {
    let ds = scratch("ds");
    // The F/T stream dies 3 s in: the run fails, exit 1, and is not marked finished.
    let rep = collect::run(&options(
        &ds,
        &[("services.ft.config.stop_streaming_at", "3.0")],
    ))
    .unwrap();
    assert_eq!(rep.exit_code(), 1, "{rep:?}");
    assert_eq!(rep.failed.len(), 1);
    assert_eq!((rep.failed[0].0.as_str(), rep.failed[0].1), ("train_a", 0));
    assert!(rep.failed[0].2.contains("FAILURE"), "{rep:?}");
    assert!(collect::finished_runs(&ds).is_empty());

    // With a live sensor it is recorded now, from the start.
    let rep = collect::run(&options(&ds, &[])).unwrap();
    assert_eq!(rep.exit_code(), 0, "{rep:?}");
    assert_eq!(rep.recorded.len(), 1);
    let n = rep.recorded[0].2;
    assert!(n >= 1, "{rep:?}");
    let records = DatasetReader::open(&ds).unwrap().records;
    assert_eq!(records.len() as u64, n, "nothing left of the failed run");

    // Re-run: skipped, said so, nothing recorded twice.
    let rep = collect::run(&options(&ds, &[])).unwrap();
    assert_eq!(rep.exit_code(), 0);
    assert_eq!((rep.recorded.len(), rep.skipped.len()), (0, 1));
    assert_eq!(
        DatasetReader::open(&ds).unwrap().records,
        records,
        "the dataset is unchanged"
    );

    // Another writer holds the dataset: the run fails, naming it.
    let _other = DatasetWriter::open(&ds).unwrap();
    let rep = collect::run(&CollectOptions {
        seeds: vec![1],
        ..options(&ds, &[])
    })
    .unwrap();
    assert_eq!(rep.exit_code(), 1, "{rep:?}");
    assert!(
        rep.failed[0].2.contains("is being written by")
            && rep.failed[0]
                .2
                .contains(&format!("pid {}", std::process::id())),
        "{rep:?}"
    );
}
