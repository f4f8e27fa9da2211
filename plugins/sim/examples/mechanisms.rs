//! Failure tables by mechanism, from a `tines eval` output folder's experimenter records:
//! for each method, how often it chose the wrong primitive and how often it succeeded, on
//! the cases the paper names (raw broccoli probed on its head vs its stem, thin vs thick
//! banana slices, raw vs boiled butternut squash) and on everything.
//!
//! `cargo run --release -p tines-sim --example mechanisms -- EVAL_DIR`

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Default, Clone, Copy)]
struct Cell {
    attempts: usize,
    wrong: usize,
    success: usize,
}

fn records(dir: &Path, out: &mut Vec<(String, serde_json::Value)>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            records(&p, out);
        } else if p.file_name().is_some_and(|n| n == "record.jsonl") {
            let job = p.parent().and_then(|d| d.file_name()).unwrap_or_default();
            let method = job
                .to_string_lossy()
                .rsplit_once("-s")
                .map(|(m, _)| m.to_string())
                .unwrap_or_default();
            for line in std::fs::read_to_string(&p).unwrap_or_default().lines() {
                if let Ok(v) = serde_json::from_str::<serde_json::Value>(line) {
                    if v.get("outcome").is_some() {
                        out.push((method.clone(), v));
                    }
                }
            }
        }
    }
}

fn case(v: &serde_json::Value) -> Option<&'static str> {
    let food = v["food"].as_str()?;
    let thick = v["item_thickness_mm"].as_f64().unwrap_or(f64::NAN);
    Some(match (food, v["contact_region"].as_str()) {
        ("raw_broccoli", Some("head")) => "raw broccoli, head",
        ("raw_broccoli", Some("stem")) => "raw broccoli, stem",
        ("banana", _) if thick < 5.0 => "banana < 5 mm",
        ("banana", _) => "banana >= 5 mm",
        ("raw_butternut_squash", _) => "raw squash",
        ("boiled_butternut_squash", _) => "boiled squash",
        _ => return None,
    })
}

fn main() {
    let dir = PathBuf::from(std::env::args().nth(1).expect("usage: mechanisms EVAL_DIR"));
    let mut all = Vec::new();
    records(&dir.join("jobs"), &mut all);
    let mut table: BTreeMap<(&str, String), Cell> = BTreeMap::new();
    let mut methods: Vec<String> = Vec::new();
    for (m, v) in &all {
        if !methods.contains(m) {
            methods.push(m.clone());
        }
        let wrong = v["label"]
            .as_str()
            .is_some_and(|l| Some(l) != v["primitive"].as_str());
        let ok = v["success"].as_bool().unwrap_or(false);
        for c in case(v).into_iter().chain(Some("all attempts")) {
            let e = table.entry((c, m.clone())).or_default();
            e.attempts += 1;
            e.wrong += usize::from(wrong);
            e.success += usize::from(ok);
        }
    }
    methods.sort();
    let cases = [
        "raw broccoli, head",
        "raw broccoli, stem",
        "banana < 5 mm",
        "banana >= 5 mm",
        "raw squash",
        "boiled squash",
        "all attempts",
    ];
    println!("wrong primitive / attempts (success %), by case and method");
    print!("| case |");
    for m in &methods {
        print!(" {m} |");
    }
    println!();
    print!("|---|");
    for _ in &methods {
        print!("---|");
    }
    println!();
    for c in cases {
        print!("| {c} |");
        for m in &methods {
            let e = table.get(&(c, m.clone())).copied().unwrap_or_default();
            if e.attempts == 0 {
                print!(" - |");
            } else {
                print!(
                    " {}/{} ({:.0}%) |",
                    e.wrong,
                    e.attempts,
                    100.0 * e.success as f64 / e.attempts as f64
                );
            }
        }
        println!();
    }
}
