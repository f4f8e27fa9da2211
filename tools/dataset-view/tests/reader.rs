//! The viewer reads what the skills plugin's dataset writer writes: its draw, its
//! manifest line and force values, and refuses what is not a dataset.

use std::path::PathBuf;
use std::process::Command;

use tines_skills::dataset::{DatasetWriter, Record, Sample};

fn tmp(tag: &str) -> PathBuf {
    tines_scratch::fresh(tag)
}

fn record(split: &str, label: &str) -> Record {
    Record {
        index: 0,
        split: split.into(),
        label: label.into(),
        class: 0,
        plate: Some("plate1".into()),
        seed: Some("7".into()),
        pose: vec![0.5, 0.0, 0.02, 0.0, 0.0, 0.0, 1.0],
        peak_force: None,
        time: None,
        food: None,
        item_height_mm: None,
    }
}

fn view(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_tines-dataset-view"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn reads_what_the_writer_writes() {
    let root = tmp("rt");
    let (w, h) = (16usize, 8usize);
    let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 251) as u8).collect();
    let force = [0.5f32, 1.25, 13.0, 2.0];
    let mut wr = DatasetWriter::open(&root).unwrap();
    let s = Sample {
        rgb: &rgb,
        width: w,
        height: h,
        force: &force,
    };
    wr.write(record("train", "vertical"), &s).unwrap();
    wr.write(record("train", "angled"), &s).unwrap();
    drop(wr);
    let png = root.join("r.png");
    let (code, out, err) = view(&[
        root.to_str().unwrap(),
        "--index",
        "1",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("train/00001: label angled (class 1), plate plate1, seed 7"),
        "{out}"
    );
    assert!(out.contains("force (N): 0.50 1.25 13.00 2.00"), "{out}");
    assert!(out.contains("label file: 2 (1-based)"), "{out}");
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));

    // A record that is not there, a truncated force file, a folder that is no dataset.
    let (code, _, err) = view(&[root.to_str().unwrap(), "--index", "5"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("no complete record train/00005") && err.contains("(2 in train)"),
        "{err}"
    );
    let f = root.join("train/force/00000.npy");
    let b = std::fs::read(&f).unwrap();
    std::fs::write(&f, &b[..b.len() - 3]).unwrap();
    let (code, _, err) = view(&[root.to_str().unwrap(), "--out", png.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("00000.npy") && err.contains("bytes"), "{err}");
    let (code, _, err) = view(&[root.join("train").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("not a dataset"), "{err}");
    std::fs::remove_dir_all(&root).unwrap();
}
