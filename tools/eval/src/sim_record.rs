//! Everything the eval knows about the simulated feeding world, in one place: the flags
//! its config declares, plate files' item count (by the world's plate types), and the experimenter's record (JSON
//! lines, one per judged attempt: `plate, seed, index, t_s, item, food, primitive, label,
//! outcome, failure, success, attempts_on_item, ...`). The rest of the crate sees only
//! [`Attempt`] and [`Summary`].

use std::path::Path;

use serde::{Deserialize, Serialize};

/// Config overrides that point one job's world at its plate, seed and record file, and
/// keep the world's shutdown summary off stdout.
pub fn job_overrides(plate: &Path, seed: u64, record: &Path) -> Vec<(String, String)> {
    vec![
        ("plate".into(), plate.display().to_string()),
        ("seed".into(), seed.to_string()),
        ("record".into(), record.display().to_string()),
        ("services.world.config.print_summary".into(), "false".into()),
        // Operator removals and the items left when the world closes, for the counts
        // of items left on the plate.
        ("services.world.config.record_plate".into(), "true".into()),
    ]
}

/// How many items the world places for a plate file, read by the world's own plate
/// types, with its default for a file without `items:`.
pub fn plate_items(plate: &Path) -> Result<u64, String> {
    count_items(plate, None)
}

/// How many items a job's world places: with an `--items N` flag (or
/// `services.world.config.items`) override in place of the plate file's `items:`, as the
/// world applies it.
pub fn job_items(plate: &Path, overrides: &[(String, String)]) -> Result<u64, String> {
    let items = match overrides
        .iter()
        .rev()
        .find(|(k, _)| k == "items" || k == "services.world.config.items")
    {
        Some((k, v)) => Some(
            v.trim()
                .parse()
                .map_err(|_| format!("--{k} {v}: expected a number of items"))?,
        ),
        None => None,
    };
    count_items(plate, items)
}

fn count_items(plate: &Path, items: Option<usize>) -> Result<u64, String> {
    let default = tines_sim::SimConfig::default().default_items;
    tines_sim::plate::item_count_of_file(plate, items, default)
        .map(|n| n as u64)
        .map_err(|e| e.to_string())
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

/// What the record says about the plate besides the attempts (written with
/// `record_plate`): items the operator removed from the plate by hand, and the items still
/// on the plate when the world closed (None when the run's record has no end line).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlateRecord {
    pub removed_by_hand: Vec<u32>,
    pub left_on_plate: Option<Vec<u32>>,
}

#[derive(Deserialize)]
struct PlateLine {
    /// The sim's `OperatorEvent`, e.g. `{"RemovedFromPlate": {"item": 3, ...}}`.
    #[serde(default)]
    operator: Option<serde_json::Value>,
    #[serde(default)]
    left_on_plate: Option<Vec<u32>>,
}

/// Reads the operator and end lines of a record file (see [`PlateRecord`]).
pub fn read_plate_record(path: &Path) -> PlateRecord {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut r = PlateRecord::default();
    for l in text.lines() {
        let Ok(p) = serde_json::from_str::<PlateLine>(l) else {
            continue;
        };
        let removed = p
            .operator
            .as_ref()
            .and_then(|o| o.get("RemovedFromPlate")?.get("item")?.as_u64());
        if let Some(item) = removed {
            r.removed_by_hand.push(item as u32);
        }
        if let Some(left) = p.left_on_plate {
            r.left_on_plate = Some(left);
        }
    }
    r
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
    /// Items still on the plate when the run ended (neither acquired nor removed).
    #[serde(default)]
    pub left_on_plate: u64,
    /// Items the operator removed from the plate by hand, and those of them never
    /// attempted (removed with 0 judged attempts).
    #[serde(default)]
    pub removed_by_hand: u64,
    #[serde(default)]
    pub removed_unattempted: u64,
    /// Runs that ended SUCCESS with food still on the plate (each one is a fault: the
    /// tree claimed an empty plate).
    #[serde(default)]
    pub success_with_food_left: u64,
    /// Runs counted in this summary.
    #[serde(default)]
    pub runs: u64,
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
        self.left_on_plate += o.left_on_plate;
        self.removed_by_hand += o.removed_by_hand;
        self.removed_unattempted += o.removed_unattempted;
        self.success_with_food_left += o.success_with_food_left;
        self.runs += o.runs;
    }

    /// Adds the plate's end state (from [`read_plate_record`]) and the run's status to a
    /// one-run summary. Without an end line, the items left are those neither acquired
    /// nor removed by hand.
    pub fn with_plate(mut self, attempts: &[Attempt], plate: &PlateRecord, status: &str) -> Self {
        let attempted: std::collections::BTreeSet<u32> =
            attempts.iter().filter_map(|a| a.item).collect();
        let mut removed = plate.removed_by_hand.clone();
        removed.sort_unstable();
        removed.dedup();
        self.removed_by_hand = removed.len() as u64;
        self.removed_unattempted = removed.iter().filter(|i| !attempted.contains(i)).count() as u64;
        self.left_on_plate = match &plate.left_on_plate {
            Some(left) => left.len() as u64,
            None => {
                let acquired: std::collections::BTreeSet<u32> = attempts
                    .iter()
                    .filter(|a| a.success)
                    .filter_map(|a| a.item)
                    .collect();
                let gone = acquired.union(&removed.iter().copied().collect()).count() as u64;
                self.items.saturating_sub(gone)
            }
        };
        self.success_with_food_left = u64::from(status == "SUCCESS" && self.left_on_plate > 0);
        self.runs = 1;
        self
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
    fn items_left_and_removed_come_from_the_operator_and_end_lines() {
        let d = tines_scratch::fresh("plate");
        let p = d.join("r.jsonl");
        // What the sim writes with record_plate: an attempt, the operator's removals (one
        // of an item never attempted), a bite taken off the fork, and the end line.
        std::fs::write(&p, concat!(
            r#"{"plate":"p","seed":0,"index":0,"t_s":6.5,"item":1,"food":"f","primitive":"angled","label":"vertical","outcome":"success","failure":null,"success":true,"attempts_on_item":1}"#, "\n",
            r#"{"plate":"p","seed":0,"operator":{"RemovedFromFork":{"t_s":7.0,"item":1,"food":"f"}}}"#, "\n",
            r#"{"plate":"p","seed":0,"index":1,"t_s":9.0,"item":2,"food":"f","primitive":"angled","label":"vertical","outcome":{"failure":"slip"},"failure":"slip","success":false,"attempts_on_item":1}"#, "\n",
            r#"{"plate":"p","seed":0,"operator":{"RemovedFromPlate":{"t_s":30.0,"item":2,"food":"f","failed_attempts":3}}}"#, "\n",
            r#"{"plate":"p","seed":0,"operator":{"RemovedFromPlate":{"t_s":40.0,"item":3,"food":"f","failed_attempts":0}}}"#, "\n",
            r#"{"plate":"p","seed":0,"t_s":50.0,"left_on_plate":[0,4]}"#, "\n",
        )).unwrap();
        let rec = read_record(&p);
        assert_eq!(rec.len(), 2, "operator and end lines are not attempts");
        let plate = read_plate_record(&p);
        assert_eq!(plate.removed_by_hand, vec![2, 3]);
        assert_eq!(plate.left_on_plate, Some(vec![0, 4]));
        let s = Summary::of(&rec, 5).with_plate(&rec, &plate, "SUCCESS");
        assert_eq!(
            (s.left_on_plate, s.removed_by_hand, s.removed_unattempted),
            (2, 2, 1)
        );
        assert_eq!(s.detection, 3, "items 0, 3 and 4 never attempted");
        assert_eq!(
            s.success_with_food_left, 1,
            "SUCCESS with food left is flagged"
        );
        let f = Summary::of(&rec, 5).with_plate(&rec, &plate, "FAILURE");
        assert_eq!(f.success_with_food_left, 0);
        // Without an end line: left = items neither acquired nor removed (0 and 4).
        let no_end = PlateRecord {
            left_on_plate: None,
            ..plate.clone()
        };
        assert_eq!(
            Summary::of(&rec, 5)
                .with_plate(&rec, &no_end, "FAILURE")
                .left_on_plate,
            2
        );
        let clean = PlateRecord {
            left_on_plate: Some(vec![]),
            ..plate
        };
        assert_eq!(
            Summary::of(&rec, 5)
                .with_plate(&rec, &clean, "SUCCESS")
                .success_with_food_left,
            0
        );
    }

    #[test]
    fn record_lines_parse() {
        let d = tines_scratch::fresh("rec");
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
        let plate_text = "name: p\nitems: 3  # three\nfoods:\n  - {food: raw_broccoli}\n";
        std::fs::write(&plate, plate_text).unwrap();
        assert_eq!(plate_items(&plate), Ok(3));
        std::fs::write(&plate, "name: p\nfoods:\n  - {food: raw_broccoli}\n").unwrap();
        assert_eq!(plate_items(&plate), Ok(10), "the world's default");
        assert_eq!(job_items(&plate, &[("items".into(), "4".into())]), Ok(4));
        // Exact counts are what the world places, whatever `items:` says.
        std::fs::write(
            &plate,
            "name: p\nitems: 3\nfoods:\n  - {food: raw_broccoli, count: 5}\n",
        )
        .unwrap();
        assert_eq!(plate_items(&plate), Ok(5));
        // A plate that is no plate, or a bad override, is an error naming it.
        std::fs::write(&plate, "name: p\nitems: 3\nfood: []\n").unwrap();
        assert!(plate_items(&plate).unwrap_err().contains("p.yaml"));
        let bad = job_items(&plate, &[("items".into(), "many".into())]).unwrap_err();
        assert!(bad.contains("--items many"), "{bad}");
    }
}
