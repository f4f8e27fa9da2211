//! The tables: the paper's Table 1 (rows plates, columns methods, cells
//! `items acquired / total attempts`, an overall success row), the success rates with 95%
//! Wilson intervals, and failure modes per method.

use std::fmt::Write as _;

use crate::results::JobResult;
use crate::sim_record::{Summary, FAILURE_MODES};
use crate::stats;

/// Results folded by plate and method, in job-list order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tables {
    pub methods: Vec<String>,
    pub plates: Vec<String>,
    /// `cells[plate][method]`.
    pub cells: Vec<Vec<Summary>>,
    pub seeds: Vec<u64>,
}

impl Tables {
    pub fn of(results: &[JobResult]) -> Tables {
        let mut rs: Vec<&JobResult> = results.iter().collect();
        rs.sort_by_key(|r| r.index);
        let mut t = Tables::default();
        for r in &rs {
            if !t.methods.contains(&r.method) {
                t.methods.push(r.method.clone());
            }
            if !t.plates.contains(&r.plate) {
                t.plates.push(r.plate.clone());
            }
            if !t.seeds.contains(&r.seed) {
                t.seeds.push(r.seed);
            }
        }
        t.cells = vec![vec![Summary::default(); t.methods.len()]; t.plates.len()];
        for r in rs {
            let p = t.plates.iter().position(|x| *x == r.plate).unwrap_or(0);
            let m = t.methods.iter().position(|x| *x == r.method).unwrap_or(0);
            t.cells[p][m].add(&r.summary);
        }
        t
    }

    /// A method's total over every plate.
    /// Each method's total over the plates, in method order.
    fn method_totals(&self) -> Vec<Summary> {
        (0..self.methods.len())
            .map(|m| self.method_total(m))
            .collect()
    }

    /// A table row `label` of `cell` on each method's total.
    fn totals_row(&self, label: &str, cell: impl Fn(&Summary) -> String) -> (String, Vec<String>) {
        (
            label.into(),
            self.method_totals().iter().map(cell).collect(),
        )
    }

    /// A row of `cell` per plate, then the `overall` row of `cell` on the methods' totals.
    fn rows_and_overall(&self, cell: impl Fn(&Summary) -> String) -> Vec<(String, Vec<String>)> {
        let mut rows: Vec<(String, Vec<String>)> = self
            .plates
            .iter()
            .zip(&self.cells)
            .map(|(p, row)| (p.clone(), row.iter().map(&cell).collect()))
            .collect();
        rows.push(self.totals_row("overall", cell));
        rows
    }

    pub fn method_total(&self, m: usize) -> Summary {
        let mut s = Summary::default();
        for row in &self.cells {
            s.add(&row[m]);
        }
        s
    }

    fn grid(&self, title: &str, corner: &str, rows: &[(String, Vec<String>)]) -> String {
        let heads: Vec<&str> = self.methods.iter().map(String::as_str).collect();
        let w0 = rows
            .iter()
            .map(|r| r.0.len())
            .chain([corner.len(), 7])
            .max()
            .unwrap_or(7);
        let widths: Vec<usize> = (0..heads.len())
            .map(|i| {
                rows.iter()
                    .map(|r| r.1[i].len())
                    .chain([heads[i].len()])
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut s = format!("{title}\n");
        let _ = write!(s, "{corner:<w0$}");
        for (h, w) in heads.iter().zip(&widths) {
            let _ = write!(s, "  {h:>w$}");
        }
        s.push('\n');
        for (name, cells) in rows {
            let _ = write!(s, "{name:<w0$}");
            for (c, w) in cells.iter().zip(&widths) {
                let _ = write!(s, "  {c:>w$}");
            }
            s.push('\n');
        }
        s
    }

    /// Table 1: `acquired/attempts` per plate and method, and overall success %.
    pub fn table1(&self) -> String {
        let mut rows = self.rows_and_overall(|c| format!("{}/{}", c.acquired, c.attempts));
        rows.push(self.totals_row("success", |t| {
            format!("{:.1}%", stats::percent(t.acquired, t.attempts))
        }));
        self.grid(
            &format!(
                "Table 1: items acquired / total attempts ({} seed{})",
                self.seeds.len(),
                if self.seeds.len() == 1 { "" } else { "s" }
            ),
            "plate",
            &rows,
        )
    }

    /// Success rates with 95% Wilson intervals.
    pub fn wilson(&self) -> String {
        let rows = self.rows_and_overall(|c| stats::rate_with_interval(c.acquired, c.attempts));
        self.grid(
            "Success rate (acquired / attempts) with 95% Wilson interval",
            "plate",
            &rows,
        )
    }

    /// Failure modes per method (rows modes, columns methods).
    pub fn failure_modes(&self) -> String {
        let totals = self.method_totals();
        let mut rows: Vec<(String, Vec<String>)> = FAILURE_MODES
            .iter()
            .map(|(k, h)| {
                (
                    h.to_string(),
                    totals.iter().map(|t| t.mode(k).to_string()).collect(),
                )
            })
            .collect();
        rows.push((
            "items".into(),
            totals.iter().map(|t| t.items.to_string()).collect(),
        ));
        rows.push((
            "attempts".into(),
            totals.iter().map(|t| t.attempts.to_string()).collect(),
        ));
        self.grid("Failure modes (per attempt: drop/slip, unstable, damage, fail to pierce, miss; per item: 3+ tries, detection failure = never attempted)", "mode", &rows)
    }

    /// Whether each plate was cleared, per plate and method: items never attempted and
    /// items left on the plate (of all items), items removed by hand, and the runs that
    /// ended SUCCESS with food still on the plate (flagged `!`: the tree claimed an empty
    /// plate).
    pub fn clearing(&self) -> String {
        let cell = |c: &Summary| {
            format!(
                "{}/{} never, {} left, {} by hand{}",
                c.detection,
                c.items,
                c.left_on_plate,
                c.removed_by_hand,
                if c.success_with_food_left > 0 {
                    format!(
                        ", {}/{} runs SUCCESS with food left !",
                        c.success_with_food_left, c.runs
                    )
                } else {
                    String::new()
                }
            )
        };
        let mut rows = self.rows_and_overall(cell);
        rows.push(self.totals_row("never attempted", |t| {
            format!("{:.1}%", stats::percent(t.detection, t.items))
        }));
        self.grid(
            "Plate clearing: items never attempted / items, items left on the plate at the end, removed by hand after failed attempts",
            "plate",
            &rows,
        )
    }

    pub fn render(&self) -> String {
        format!(
            "{}\n{}\n{}\n{}",
            self.table1(),
            self.wilson(),
            self.failure_modes(),
            self.clearing()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(
        index: usize,
        method: &str,
        plate: &str,
        seed: u64,
        acquired: u64,
        attempts: u64,
    ) -> JobResult {
        JobResult {
            job: format!("{method}/{plate}/{seed}"),
            index,
            method: method.into(),
            tree: String::new(),
            plate: plate.into(),
            seed,
            status: "SUCCESS".into(),
            ticks: 0,
            sim_s: 0.0,
            wall_s: 0.0,
            dir: String::new(),
            summary: Summary {
                items: 10,
                attempted_items: 10,
                acquired,
                attempts,
                slip: attempts - acquired,
                ..Summary::default()
            },
        }
    }

    #[test]
    fn table1_sums_cells_and_overall() {
        let rs = vec![
            r(0, "hv", "p1", 0, 6, 21),
            r(1, "hv", "p1", 1, 4, 4),
            r(2, "hv", "p2", 0, 10, 10),
            r(3, "sp", "p1", 0, 1, 2),
            r(4, "sp", "p2", 0, 0, 5),
        ];
        let t = Tables::of(&rs);
        assert_eq!(t.methods, ["hv", "sp"]);
        assert_eq!(t.plates, ["p1", "p2"]);
        assert_eq!((t.cells[0][0].acquired, t.cells[0][0].attempts), (10, 25));
        let tot = t.method_total(0);
        assert_eq!((tot.acquired, tot.attempts), (20, 35));
        let text = t.table1();
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].contains("2 seeds"), "{text}");
        assert!(
            lines[2].starts_with("p1") && lines[2].contains("10/25") && lines[2].contains("1/2"),
            "{text}"
        );
        assert!(
            lines[4].starts_with("overall")
                && lines[4].contains("20/35")
                && lines[4].contains("1/7"),
            "{text}"
        );
        // 20/35 = 57.142857%, 1/7 = 14.285714%.
        assert!(
            lines[5].contains("57.1%") && lines[5].contains("14.3%"),
            "{text}"
        );
        // Wilson for 10/10 is [72.2, 100.0] (0.277533 from the stats tests).
        assert!(
            t.wilson().contains("100.0% [72.2, 100.0]"),
            "{}",
            t.wilson()
        );
        let fm = t.failure_modes();
        assert!(
            fm.lines()
                .any(|l| l.starts_with("drop/slip") && l.contains("15") && l.contains("6")),
            "{fm}"
        );
    }

    #[test]
    fn clearing_counts_items_left_and_flags_success_with_food_left() {
        let mut a = r(0, "hv", "p1", 0, 8, 10);
        a.summary.detection = 2;
        a.summary.left_on_plate = 1;
        a.summary.removed_by_hand = 1;
        a.summary.success_with_food_left = 1;
        a.summary.runs = 1;
        let mut b = r(1, "hv", "p1", 1, 10, 10);
        b.summary.runs = 1;
        let t = Tables::of(&[a, b]);
        let c = t.clearing();
        assert!(
            c.contains("2/20 never, 1 left, 1 by hand, 1/2 runs SUCCESS with food left !"),
            "{c}"
        );
        assert!(c.contains("10.0%"), "{c}");
        assert!(t.render().contains("Plate clearing"));
    }
}
