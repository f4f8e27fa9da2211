//! Everything the eval knows about the simulated feeding world, in one place: the flags
//! its config declares, plate files' item count, and the experimenter's record (JSON
//! lines, one per judged attempt: `plate, seed, index, t_s, item, food, primitive, label,
//! outcome, failure, success, attempts_on_item, ...`). The rest of the crate sees only
//! [`Attempt`] and [`Summary`].

use std::path::Path;

use serde::{Deserialize, Serialize};

/// Items a plate file without `items:` gets (tines_sim::SimConfig::default_items).
const DEFAULT_ITEMS: u64 = 10;

/// Config overrides that point one job's world at its plate, seed and record file, and
/// keep the world's shutdown summary off stdout.
pub fn job_overrides(plate: &Path, seed: u64, record: &Path) -> Vec<(String, String)> {
    vec![
        ("plate".into(), plate.display().to_string()),
        ("seed".into(), seed.to_string()),
        ("record".into(), record.display().to_string()),
        ("services.world.config.print_summary".into(), "false".into()),
    ]
}

/// How many items the sim places for a plate file (its `items:` line).
pub fn plate_items(plate: &Path) -> u64 {
    let text = std::fs::read_to_string(plate).unwrap_or_default();
    text.lines()
        .filter_map(|l| l.strip_prefix("items:"))
        .filter_map(|v| v.split('#').next().and_then(|v| v.trim().parse().ok()))
        .next()
        .unwrap_or(DEFAULT_ITEMS)
}

/// How many items a job's world places: an `--items N` flag (or
/// `services.world.config.items`) override if given, else the plate file's count.
pub fn job_items(plate: &Path, overrides: &[(String, String)]) -> u64 {
    overrides
        .iter()
        .rev()
        .find(|(k, _)| k == "items" || k == "services.world.config.items")
        .and_then(|(_, v)| v.trim().parse().ok())
        .unwrap_or_else(|| plate_items(plate))
}

/// One judged attempt.
#[derive(Clone, Debug, PartialEq)]
pub struct Attempt {
    /// Simulated time of the judgement, s.
    pub t_s: f64,
    pub item: Option<u32>,
    pub food: String,
    /// The primitive the fork performed: "vertical" or "angled".
    pub primitive: String,
    /// The item's true class (what an annotator would choose).
    pub label: Option<String>,
    /// `slip`, `unstable`, `damage`, `fail_to_pierce`, `miss`; None on success.
    pub failure: Option<String>,
    pub success: bool,
}

#[derive(Deserialize)]
struct Line {
    t_s: f64,
    item: Option<u32>,
    #[serde(default)]
    food: String,
    primitive: String,
    label: Option<String>,
    failure: Option<String>,
    success: bool,
}

/// Reads a record file; a missing file is an empty record, a torn last line is skipped.
pub fn read_record(path: &Path) -> Vec<Attempt> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .filter_map(|l| serde_json::from_str::<Line>(l).ok())
        .map(|l| Attempt {
            t_s: l.t_s,
            item: l.item,
            food: l.food,
            primitive: l.primitive,
            label: l.label,
            failure: l.failure,
            success: l.success,
        })
        .collect()
}

/// The failure-mode columns: (key, heading). Per attempt: slip (drop/slip), unstable,
/// damage, fail to pierce, miss (fewer than two tines in the item: the paper has no
/// column for it). Per item: 3+ tries (three failed attempts, then removed by hand) and
/// detection failure (never attempted).
pub const FAILURE_MODES: [(&str, &str); 7] = [
    ("three_plus", "3+ tries"),
    ("slip", "drop/slip"),
    ("unstable", "unstable"),
    ("damage", "damage"),
    ("fail_to_pierce", "fail to pierce"),
    ("miss", "miss"),
    ("detection", "detection failure"),
];

/// One run's (or many runs') counts, as the tables need them.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Summary {
    pub items: u64,
    pub attempted_items: u64,
    pub acquired: u64,
    pub attempts: u64,
    pub three_plus: u64,
    pub slip: u64,
    pub unstable: u64,
    pub damage: u64,
    pub fail_to_pierce: u64,
    pub miss: u64,
    pub detection: u64,
}

impl Summary {
    pub fn of(attempts: &[Attempt], items: u64) -> Summary {
        let mut s = Summary {
            items,
            attempts: attempts.len() as u64,
            ..Summary::default()
        };
        let mut ids: Vec<u32> = attempts.iter().filter_map(|a| a.item).collect();
        ids.sort_unstable();
        ids.dedup();
        s.attempted_items = ids.len() as u64;
        s.detection = items.saturating_sub(s.attempted_items);
        for a in attempts {
            if a.success {
                s.acquired += 1;
            }
            match a.failure.as_deref() {
                Some("slip") => s.slip += 1,
                Some("unstable") => s.unstable += 1,
                Some("damage") => s.damage += 1,
                Some("fail_to_pierce") => s.fail_to_pierce += 1,
                Some("miss") => s.miss += 1,
                _ => {}
            }
        }
        for id in ids {
            let on: Vec<&Attempt> = attempts.iter().filter(|a| a.item == Some(id)).collect();
            if on.len() >= 3 && !on.iter().any(|a| a.success) {
                s.three_plus += 1;
            }
        }
        s
    }

    pub fn add(&mut self, o: &Summary) {
        self.items += o.items;
        self.attempted_items += o.attempted_items;
        self.acquired += o.acquired;
        self.attempts += o.attempts;
        self.three_plus += o.three_plus;
        self.slip += o.slip;
        self.unstable += o.unstable;
        self.damage += o.damage;
        self.fail_to_pierce += o.fail_to_pierce;
        self.miss += o.miss;
        self.detection += o.detection;
    }

    /// The count of a [`FAILURE_MODES`] key.
    pub fn mode(&self, key: &str) -> u64 {
        match key {
            "three_plus" => self.three_plus,
            "slip" => self.slip,
            "unstable" => self.unstable,
            "damage" => self.damage,
            "fail_to_pierce" => self.fail_to_pierce,
            "miss" => self.miss,
            "detection" => self.detection,
            _ => 0,
        }
    }
}

/// For each judged attempt, the trace attempt it belongs to: the last one begun (at tick
/// `ticks[i]`, ticking at `rate_hz` from t = 0 on simulated time) before its judgement.
pub fn pair(ticks: &[u64], record: &[Attempt], rate_hz: f64) -> Vec<Option<usize>> {
    record
        .iter()
        .map(|r| {
            let tick_at = r.t_s * rate_hz + 1.0 + 1e-6;
            ticks.iter().rposition(|&t| (t as f64) <= tick_at)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn pairing_by_time() {
        let rec: Vec<Attempt> = [6.5, 20.9, 21.0]
            .iter()
            .map(|&t| Attempt {
                t_s: t,
                ..a(Some(1), None)
            })
            .collect();
        assert_eq!(
            pair(&[30, 122, 409], &rec, 20.0),
            vec![Some(1), Some(2), Some(2)]
        );
        assert_eq!(pair(&[400], &rec[..1], 20.0), vec![None]);
    }

    use super::*;

    fn a(item: Option<u32>, failure: Option<&str>) -> Attempt {
        Attempt {
            t_s: 0.0,
            item,
            food: "f".into(),
            primitive: "angled".into(),
            label: Some("vertical".into()),
            failure: failure.map(String::from),
            success: failure.is_none(),
        }
    }

    #[test]
    fn summary_counts_modes_per_attempt_and_per_item() {
        let rec = vec![
            a(Some(0), None),
            a(Some(1), Some("slip")),
            a(Some(1), Some("unstable")),
            a(Some(1), Some("slip")),
            a(Some(2), Some("fail_to_pierce")),
            a(Some(2), None),
            a(None, Some("miss")),
        ];
        let s = Summary::of(&rec, 5);
        assert_eq!((s.acquired, s.attempts, s.attempted_items), (2, 7, 3));
        assert_eq!(
            (s.slip, s.unstable, s.fail_to_pierce, s.miss, s.damage),
            (2, 1, 1, 1, 0)
        );
        assert_eq!(s.three_plus, 1, "item 1 failed three times");
        assert_eq!(s.detection, 2, "items 3 and 4 never attempted");
    }

    #[test]
    fn record_lines_parse() {
        let d = std::env::temp_dir().join(format!("tines-eval-rec-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("r.jsonl");
        std::fs::write(&p, concat!(
            r#"{"plate":"plate1","seed":0,"index":0,"t_s":6.5,"item":1,"food":"raw_broccoli","primitive":"angled","label":"vertical","outcome":"success","failure":null,"success":true,"attempts_on_item":1}"#, "\n",
            r#"{"plate":"plate1","seed":0,"index":1,"t_s":20.8,"item":6,"food":"raw_broccoli","primitive":"angled","label":"vertical","outcome":{"failure":"unstable"},"failure":"unstable","success":false,"attempts_on_item":1}"#, "\n",
            r#"{"plate":"pla"#
        )).unwrap();
        let r = read_record(&p);
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].failure.as_deref(), Some("unstable"));
        assert_eq!(r[0].label.as_deref(), Some("vertical"));
        let plate = d.join("p.yaml");
        std::fs::write(&plate, "name: p\nitems: 3  # three\nfoods: []\n").unwrap();
        assert_eq!(plate_items(&plate), 3);
        std::fs::write(&plate, "name: p\nfoods: []\n").unwrap();
        assert_eq!(plate_items(&plate), 10);
        assert_eq!(job_items(&plate, &[("items".into(), "4".into())]), 4);
    }
}
