//! The HTML report: one self-contained file with inline SVG plots (plotters' SVG
//! backend), each plot also written to `plots/NAME.svg`.
//!
//! Plots: success by plate and method (with 95% Wilson intervals); probe peak force
//! against the classifier's p_vertical, coloured by chosen primitive and by the item's
//! true class; the classifier's confusion over every probe; time per node type.
//!
//! The traces carry the probe's peak force, contact height and onset, not the force
//! window itself, so the probe plot shows peak force, not the curves.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;

use crate::results::JobResult;
use crate::sim_record::{self, Attempt};
use crate::stats;
use crate::tables::Tables;
use crate::trace::{self, TraceSummary};

type Res = Result<(), Box<dyn std::error::Error>>;

/// Every probe (an attempt with a probe contact) of every job.
#[derive(Clone, Debug)]
pub struct ProbePoint {
    pub method: String,
    pub peak_force: f64,
    /// The 26-sample force window (N), when the tree logged it.
    pub window: Vec<f64>,
    pub p_vertical: Option<f64>,
    pub decision: Option<String>,
    /// The item's true class, from the experimenter's record (None when no judged attempt
    /// followed the probe).
    pub label: Option<String>,
}

/// What the plots need from every job.
#[derive(Default)]
pub struct ReportData {
    pub tables: Tables,
    pub probes: Vec<ProbePoint>,
    /// Busy time per node type, s (a node's time includes its children's).
    pub node_time: BTreeMap<String, f64>,
    pub jobs_with_trace: usize,
}

/// A job's trace summary: `summary.json`, else read from its run record (or, for a
/// job folder from before run records, `trace.jsonl`).
pub fn job_summary(dir: &Path) -> Option<TraceSummary> {
    if let Some(s) = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
    {
        return Some(s);
    }
    let r = dir.join(crate::eval::RUN_RECORD);
    if let Ok(rec) = tines_record::read(&r) {
        return Some(trace::from_record(&rec, &trace::Anchors::default()));
    }
    let t = dir.join("trace.jsonl");
    t.exists().then(|| trace::read(&t).ok()).flatten()
}

/// Joins a trace's attempts with the record: the true class of each trace attempt.
pub fn labels_of(ts: &TraceSummary, record: &[Attempt], rate_hz: f64) -> Vec<Option<String>> {
    let ticks: Vec<u64> = ts.attempts.iter().map(|a| a.tick).collect();
    let mut out = vec![None; ts.attempts.len()];
    for (r, i) in record.iter().zip(sim_record::pair(&ticks, record, rate_hz)) {
        if let Some(i) = i {
            out[i] = r.label.clone();
        }
    }
    out
}

pub fn collect(dir: &Path, results: &[JobResult]) -> ReportData {
    let mut d = ReportData {
        tables: Tables::of(results),
        ..Default::default()
    };
    // In job-id order, not the order the jobs finished in (results.jsonl is
    // appended as workers finish), so the report's data is the same on every run.
    let mut in_job_order: Vec<&JobResult> = results.iter().collect();
    in_job_order.sort_by(|a, b| a.job.cmp(&b.job));
    for r in in_job_order {
        let jd = dir.join(&r.dir);
        let Some(ts) = job_summary(&jd) else { continue };
        d.jobs_with_trace += 1;
        let record = sim_record::read_record(&jd.join("record.jsonl"));
        let rate = if r.sim_s > 0.0 && r.ticks > 1 {
            ((r.ticks - 1) as f64 / r.sim_s).round()
        } else {
            20.0
        };
        let labels = labels_of(&ts, &record, rate);
        for (a, l) in ts.attempts.iter().zip(labels) {
            if let Some(p) = &a.probe {
                d.probes.push(ProbePoint {
                    method: r.method.clone(),
                    peak_force: p.peak_force,
                    window: a.force_window.clone(),
                    p_vertical: a.p_vertical,
                    decision: a.decision.clone(),
                    label: l,
                });
            }
        }
        for n in &ts.nodes {
            *d.node_time.entry(n.node_type.clone()).or_default() += n.busy_ns as f64 * 1e-9;
        }
    }
    d
}

fn svg(
    w: u32,
    h: u32,
    f: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Res,
) -> Result<String, String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        f(&root).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(s)
}

/// The series' legend in a bordered, nearly opaque box, as every plot draws it.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Res
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .draw()?;
    Ok(())
}

fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    C[i % C.len()]
}

/// The label at integer positions, nothing between.
fn at_integers(names: &[String], x: f64) -> String {
    let i = x.round();
    if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
        names[i as usize].clone()
    } else {
        String::new()
    }
}

pub fn plot_success(t: &Tables) -> Result<String, String> {
    svg(900, 420, |root| {
        let np = t.plates.len().max(1);
        let nm = t.methods.len().max(1);
        let mut chart = ChartBuilder::on(root)
            .caption(
                "Success rate (acquired / attempts) by plate and method, 95% Wilson interval",
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5f64..(np as f64 - 0.5), 0f64..100f64)?;
        let plates = t.plates.clone();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(np.min(20))
            .x_label_formatter(&|x| at_integers(&plates, *x))
            .y_desc("success %")
            .draw()?;
        for (m, name) in t.methods.iter().enumerate() {
            let c = colour(m);
            let w = 0.8 / nm as f64;
            let bars: Vec<_> = (0..t.plates.len())
                .map(|p| {
                    let s = &t.cells[p][m];
                    let x0 = p as f64 - 0.4 + m as f64 * w;
                    Rectangle::new(
                        [
                            (x0, 0.0),
                            (x0 + w * 0.9, stats::percent(s.acquired, s.attempts)),
                        ],
                        c.filled(),
                    )
                })
                .collect();
            chart
                .draw_series(bars)?
                .label(name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], c.filled()));
            let whiskers: Vec<_> = (0..t.plates.len())
                .filter(|&p| t.cells[p][m].attempts > 0)
                .map(|p| {
                    let s = &t.cells[p][m];
                    let (lo, hi) = stats::wilson(s.acquired, s.attempts, stats::Z95);
                    let x = p as f64 - 0.4 + (m as f64 + 0.45) * w;
                    PathElement::new(
                        vec![(x, 100.0 * lo), (x, 100.0 * hi)],
                        BLACK.stroke_width(1),
                    )
                })
                .collect();
            chart.draw_series(whiskers)?;
        }
        legend(&mut chart)?;
        Ok(())
    })
}

/// How a probe is grouped in a plot.
type ProbeKey = fn(&ProbePoint) -> Option<String>;

/// The two panels of the probe plots, left and right: their title and grouping.
const PROBE_PANELS: [(&str, ProbeKey); 2] = [
    ("by chosen primitive", |p| p.decision.clone()),
    ("by the item's true class", |p| p.label.clone()),
];

/// The groups `key` puts `probes` in, sorted, each once.
fn categories<'a>(probes: impl Iterator<Item = &'a ProbePoint>, key: ProbeKey) -> Vec<String> {
    let mut cats: Vec<String> = probes.filter_map(key).collect();
    cats.sort();
    cats.dedup();
    cats
}

pub fn plot_probes(probes: &[ProbePoint]) -> Result<String, String> {
    svg(1000, 420, |root| {
        let panels = root.split_evenly((1, 2));
        let xmax = probes
            .iter()
            .map(|p| p.peak_force)
            .filter(|f| f.is_finite())
            .fold(0.5f64, f64::max)
            * 1.1;
        for (k, area) in panels.iter().enumerate() {
            let (title, key) = PROBE_PANELS[k];
            let cats = categories(probes.iter(), key);
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("Probe peak force vs p_vertical, {title}"),
                    ("sans-serif", 16),
                )
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(45)
                .build_cartesian_2d(0f64..xmax, -0.05f64..1.05f64)?;
            chart
                .configure_mesh()
                .x_desc("probe peak force (N)")
                .y_desc("p_vertical")
                .draw()?;
            for (i, c) in cats.iter().enumerate() {
                let col = colour(i);
                let pts: Vec<_> = probes
                    .iter()
                    .filter(|p| key(p).as_ref() == Some(c))
                    .filter(|p| p.peak_force.is_finite())
                    .map(|p| {
                        Circle::new(
                            (p.peak_force, p.p_vertical.unwrap_or(0.5)),
                            3,
                            col.mix(0.7).filled(),
                        )
                    })
                    .collect();
                chart
                    .draw_series(pts)?
                    .label(c.clone())
                    .legend(move |(x, y)| Circle::new((x + 5, y), 4, col.filled()));
            }
            if !cats.is_empty() {
                legend(&mut chart)?;
            }
        }
        Ok(())
    })
}

/// The probes' force windows over their 26 ms, coloured by the chosen primitive (left)
/// and by the item's true class (right), on the paper's 0-12 N axis.
pub fn plot_force_curves(probes: &[ProbePoint]) -> Result<String, String> {
    svg(1000, 420, |root| {
        let panels = root.split_evenly((1, 2));
        for (k, area) in panels.iter().enumerate() {
            let (title, key) = PROBE_PANELS[k];
            let cats = categories(probes.iter().filter(|p| !p.window.is_empty()), key);
            let mut chart = ChartBuilder::on(area)
                .caption(format!("Probe force windows, {title}"), ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(45)
                .build_cartesian_2d(0f64..25f64, 0f64..12f64)?;
            chart
                .configure_mesh()
                .x_desc("time after contact (ms)")
                .y_desc("force magnitude (N)")
                .draw()?;
            for (i, c) in cats.iter().enumerate() {
                let col = colour(i);
                let mut first = true;
                for p in probes
                    .iter()
                    .filter(|p| key(p).as_ref() == Some(c) && !p.window.is_empty())
                {
                    let line = LineSeries::new(
                        p.window
                            .iter()
                            .enumerate()
                            .map(|(t, f)| (t as f64, f.clamp(0.0, 12.0))),
                        col.mix(0.35).stroke_width(1),
                    );
                    let s = chart.draw_series(line)?;
                    if first {
                        s.label(c.clone()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 12, y)], col.stroke_width(2))
                        });
                        first = false;
                    }
                }
            }
            if !cats.is_empty() {
                legend(&mut chart)?;
            }
        }
        Ok(())
    })
}

/// Confusion counts per method: (method, true classes, decisions, counts[decision][class]).
/// One method's confusion: (method, true classes, decisions, counts[decision][class]).
pub type Confusion = (String, Vec<String>, Vec<String>, Vec<Vec<u64>>);

pub fn confusion(probes: &[ProbePoint]) -> Vec<Confusion> {
    let mut methods: Vec<String> = Vec::new();
    for p in probes {
        if !methods.contains(&p.method) {
            methods.push(p.method.clone());
        }
    }
    methods
        .into_iter()
        .map(|m| {
            let ps: Vec<&ProbePoint> = probes
                .iter()
                .filter(|p| p.method == m && p.label.is_some() && p.decision.is_some())
                .collect();
            let mut classes: Vec<String> = ps.iter().filter_map(|p| p.label.clone()).collect();
            let mut decisions: Vec<String> = ps.iter().filter_map(|p| p.decision.clone()).collect();
            for v in [&mut classes, &mut decisions] {
                v.extend(["angled".to_string(), "vertical".to_string()]);
                v.sort();
                v.dedup();
            }
            let mut counts = vec![vec![0u64; classes.len()]; decisions.len()];
            for p in ps {
                let d = decisions
                    .iter()
                    .position(|x| Some(x) == p.decision.as_ref())
                    .unwrap_or(0);
                let c = classes
                    .iter()
                    .position(|x| Some(x) == p.label.as_ref())
                    .unwrap_or(0);
                counts[d][c] += 1;
            }
            (m, classes, decisions, counts)
        })
        .collect()
}

pub fn plot_confusion(probes: &[ProbePoint]) -> Result<String, String> {
    let conf = confusion(probes);
    let n = conf.len().max(1);
    svg(320 * n as u32, 340, |root| {
        let panels = root.split_evenly((1, n));
        for ((m, classes, decisions, counts), area) in conf.iter().zip(panels.iter()) {
            let max = counts.iter().flatten().copied().max().unwrap_or(0).max(1) as f64;
            let total: u64 = counts.iter().flatten().sum();
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{m}: {total} probes"), ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(
                    -0.5f64..(classes.len() as f64 - 0.5),
                    -0.5f64..(decisions.len() as f64 - 0.5),
                )?;
            let (cl, de) = (classes.clone(), decisions.clone());
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(classes.len())
                .y_labels(decisions.len())
                .x_label_formatter(&|x| at_integers(&cl, *x))
                .y_label_formatter(&|y| at_integers(&de, *y))
                .x_desc("true class")
                .y_desc("decision")
                .draw()?;
            let mut cells = Vec::new();
            let mut texts = Vec::new();
            for (d, row) in counts.iter().enumerate() {
                for (c, &k) in row.iter().enumerate() {
                    let shade = 1.0 - 0.75 * k as f64 / max;
                    let g = (255.0 * shade) as u8;
                    cells.push(Rectangle::new(
                        [
                            (c as f64 - 0.5, d as f64 - 0.5),
                            (c as f64 + 0.5, d as f64 + 0.5),
                        ],
                        RGBColor(g, g, 255).filled(),
                    ));
                    texts.push(Text::new(
                        k.to_string(),
                        (c as f64 - 0.05, d as f64),
                        ("sans-serif", 18).into_font().color(&BLACK),
                    ));
                }
            }
            chart.draw_series(cells)?;
            chart.draw_series(texts)?;
        }
        Ok(())
    })
}

pub fn plot_node_time(node_time: &BTreeMap<String, f64>) -> Result<String, String> {
    let mut v: Vec<(String, f64)> = node_time.iter().map(|(k, t)| (k.clone(), *t)).collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1));
    v.truncate(20);
    v.reverse();
    let names: Vec<String> = v.iter().map(|x| x.0.clone()).collect();
    let xmax = v.iter().map(|x| x.1).fold(1e-6, f64::max) * 1.1;
    svg(900, 80 + 24 * v.len().max(1) as u32, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(
                "Wall time in each node type's ticks (children included), all jobs",
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(170)
            .build_cartesian_2d(0f64..xmax, -0.5f64..(v.len().max(1) as f64 - 0.5))?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(v.len().max(1))
            .y_label_formatter(&|y| at_integers(&names, *y))
            .x_desc("seconds")
            .draw()?;
        chart.draw_series(v.iter().enumerate().map(|(i, (_, t))| {
            Rectangle::new(
                [(0.0, i as f64 - 0.35), (*t, i as f64 + 0.35)],
                colour(0).filled(),
            )
        }))?;
        Ok(())
    })
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The plots: name (file stem and HTML id) and title, in report order.
pub const PLOTS: [(&str, &str); 5] = [
    ("success_by_plate", "Success by plate and method"),
    (
        "probe_curves",
        "Probe force curves, by chosen primitive and by true class",
    ),
    (
        "probe_force",
        "Probes: peak force and p_vertical, by chosen primitive and by true class",
    ),
    (
        "confusion",
        "Classifier decisions against the true class, every probe",
    ),
    ("node_time", "Time per node type"),
];

/// Writes `report.html` and `plots/*.svg` under `dir`.
pub fn write(dir: &Path, results: &[JobResult]) -> Result<PathBuf, String> {
    let d = collect(dir, results);
    // In the order of [`PLOTS`].
    let svgs = [
        plot_success(&d.tables)?,
        plot_force_curves(&d.probes)?,
        plot_probes(&d.probes)?,
        plot_confusion(&d.probes)?,
        plot_node_time(&d.node_time)?,
    ];
    let pd = dir.join("plots");
    std::fs::create_dir_all(&pd).map_err(|e| format!("cannot create {}: {e}", pd.display()))?;
    let mut html = String::from("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>tines eval report</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:1100px}pre{background:#f6f6f6;padding:1em;overflow-x:auto}figure{margin:2em 0}</style></head><body>\n<h1>tines eval report</h1>\n");
    html.push_str(&format!(
        "<p>{} jobs ({} with a trace), {} probes; methods: {}; plates: {}.</p>\n",
        results.len(),
        d.jobs_with_trace,
        d.probes.len(),
        esc(&d.tables.methods.join(", ")),
        esc(&d.tables.plates.join(", "))
    ));
    html.push_str(&format!(
        "<h2>Tables</h2>\n<pre>{}</pre>\n",
        esc(&d.tables.render())
    ));
    for ((id, title), s) in PLOTS.iter().zip(&svgs) {
        std::fs::write(pd.join(format!("{id}.svg")), s)
            .map_err(|e| format!("cannot write plots/{id}.svg: {e}"))?;
        html.push_str(&format!(
            "<figure id=\"{id}\"><h2>{}</h2>\n{}\n</figure>\n",
            esc(title),
            s.trim_start_matches(|c| c != '<')
                .trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>")
        ));
    }
    html.push_str("</body></html>\n");
    let p = dir.join("report.html");
    std::fs::write(&p, html).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    Ok(p)
}
