//! The paper's figures (Figs. 4-14) drawn from the CSV outputs of the runs.
//!
//! Every figure is drawn from `timeseries.csv` (and, for the geometry figures 7, 9 and 14,
//! `geometry.csv`) of the case runs it compares, so any single figure can be redrawn from the
//! CSVs alone. Columns are read by name; non-finite values are skipped (a curve is broken
//! there). The PNGs are written to a temporary name and renamed, so a reader never sees a
//! half-written image.

use anyhow::{Context, Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::OnceLock;

/// One drawn figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The PNG written.
    pub file: PathBuf,
    /// The paper's figure number (4..=14).
    pub number: u32,
    /// What it shows, and for which cases.
    pub title: String,
    /// The CSV files it was drawn from.
    pub sources: Vec<PathBuf>,
}

/// Draw every figure whose cases are present in `runs` (case name -> run directory, names
/// "A".."J"), into `out_dir`. Returns the figures drawn.
///
/// Figures whose cases are absent, and geometry figures (7, 9, 14) whose runs wrote no
/// `geometry.csv`, are skipped silently. Any other failure (a missing column, an unreadable
/// file) does not stop the other figures; all failures are reported together as the `Err`
/// after every drawable figure has been attempted.
pub fn draw_all(runs: &BTreeMap<String, PathBuf>, out_dir: &Path) -> Result<Vec<Figure>> {
    let ctx = Ctx::new(runs, out_dir)?;
    let mut drawn = Vec::new();
    let mut failures = Vec::new();
    for number in 4..=14 {
        let Ok(cases) = cases_for(number, runs) else {
            continue;
        };
        if is_geometry(number)
            && cases
                .iter()
                .any(|c| !run_dir(runs, c).is_some_and(|d| d.join(GEOMETRY).is_file()))
        {
            continue;
        }
        match draw_figure(&ctx, number, &cases) {
            Ok(fig) => drawn.push(fig),
            Err(e) => failures.push(format!("Fig. {number}: {e:#}")),
        }
    }
    if failures.is_empty() {
        Ok(drawn)
    } else {
        Err(anyhow!(
            "{} of the figures could not be drawn ({} were):\n{}",
            failures.len(),
            drawn.len(),
            failures.join("\n")
        ))
    }
}

/// Draw one figure by its paper number (4..=14); Err if its cases are missing.
pub fn draw(number: u32, runs: &BTreeMap<String, PathBuf>, out_dir: &Path) -> Result<Figure> {
    let cases = cases_for(number, runs)?;
    let ctx = Ctx::new(runs, out_dir)?;
    draw_figure(&ctx, number, &cases).with_context(|| format!("drawing Fig. {number}"))
}

// ---------------------------------------------------------------------------------------
// Figure catalogue

const TIMESERIES: &str = "timeseries.csv";
const GEOMETRY: &str = "geometry.csv";
/// Hub radius (m), drawn as a circle in the geometry figures.
const HUB_RADIUS_M: f64 = 2.0;
/// Geometry snapshots drawn per case.
const SNAPSHOTS: usize = 5;

fn file_name(number: u32) -> &'static str {
    match number {
        4 => "fig04_newton_caseA.png",
        5 => "fig05_hub_rates_caseA.png",
        6 => "fig06_tether1_caseA.png",
        7 => "fig07_geometry_BC.png",
        8 => "fig08_libration_BC.png",
        9 => "fig09_geometry_DE.png",
        10 => "fig10_tether1_DE.png",
        11 => "fig11_parametric_EFGHI.png",
        12 => "fig12_hub_tension_EFGHI.png",
        13 => "fig13_jammed_EJ.png",
        14 => "fig14_geometry_EJ.png",
        _ => "",
    }
}

fn is_geometry(number: u32) -> bool {
    matches!(number, 7 | 9 | 14)
}

/// The paper's Table 3 settings, for legends.
fn case_label(case: &str) -> String {
    let what = match case {
        "A" => "no deployment, 1 element",
        "B" => "0.2 m/s, no thrust, 1 element",
        "C" => "0.2 m/s, no thrust, multi-element",
        "D" => "0.2 m/s, 0.005 N, 1 element",
        "E" => "0.2 m/s, 0.005 N, multi-element",
        "F" => "0.1 m/s, 0.005 N",
        "G" => "0.4 m/s, 0.005 N",
        "H" => "0.2 m/s, 0.010 N",
        "I" => "0.2 m/s, 0.002 N",
        "J" => "as E, tether 1 jammed at 100 s",
        _ => return format!("case {case}"),
    };
    format!("case {case} ({what})")
}

/// The run directory of a case: exact name first, then ignoring ASCII case.
fn run_dir<'a>(runs: &'a BTreeMap<String, PathBuf>, case: &str) -> Option<&'a PathBuf> {
    runs.get(case).or_else(|| {
        runs.iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(case))
            .map(|(_, v)| v)
    })
}

/// The cases a figure compares, or why it cannot be drawn.
fn cases_for(number: u32, runs: &BTreeMap<String, PathBuf>) -> Result<Vec<&'static str>> {
    let need: &[&'static str] = match number {
        4..=6 => &["A"],
        7 | 8 => &["B", "C"],
        9 | 10 => &["D", "E"],
        13 | 14 => &["E", "J"],
        11 | 12 => {
            let others: Vec<&'static str> = ["F", "G", "H", "I"]
                .into_iter()
                .filter(|c| run_dir(runs, c).is_some())
                .collect();
            if run_dir(runs, "E").is_none() || others.is_empty() {
                bail!(
                    "Fig. {number} needs case E and at least one of F, G, H, I; runs given: {}",
                    list_keys(runs)
                );
            }
            return Ok(std::iter::once("E").chain(others).collect());
        }
        _ => bail!("there is no Fig. {number} to draw: the paper's result figures are 4..=14"),
    };
    let missing: Vec<&str> = need
        .iter()
        .copied()
        .filter(|c| run_dir(runs, c).is_none())
        .collect();
    if !missing.is_empty() {
        bail!(
            "Fig. {number} needs case(s) {}; missing {}; runs given: {}",
            need.join(", "),
            missing.join(", "),
            list_keys(runs)
        );
    }
    Ok(need.to_vec())
}

fn list_keys(runs: &BTreeMap<String, PathBuf>) -> String {
    if runs.is_empty() {
        "none".to_string()
    } else {
        runs.keys().cloned().collect::<Vec<_>>().join(", ")
    }
}

fn draw_figure(ctx: &Ctx, number: u32, cases: &[&str]) -> Result<Figure> {
    let file = ctx.out_dir.join(file_name(number));
    let (title, sources) = match number {
        4 => fig4(ctx, &file)?,
        5 => fig5(ctx, &file)?,
        6 => fig6(ctx, &file)?,
        7 | 9 | 14 => fig_geometry(ctx, &file, number, cases)?,
        8 => fig8(ctx, &file)?,
        10 => fig10(ctx, &file)?,
        11 => fig11(ctx, &file, cases)?,
        12 => fig12(ctx, &file, cases)?,
        13 => fig13(ctx, &file)?,
        _ => bail!("there is no Fig. {number} to draw"),
    };
    Ok(Figure {
        file,
        number,
        title,
        sources,
    })
}

// ---------------------------------------------------------------------------------------
// The figures

pub(crate) const T_AXIS: &str = "time t (s)";
const L_AXIS: &str = "deployed length p_N − p_1, tether 1 (m)";

fn fig4(ctx: &Ctx, file: &Path) -> Result<(String, Vec<PathBuf>)> {
    let a = ctx.ts("A")?;
    let residual = a.col("newton_residual_max")?;
    let iters = a.col("newton_iters_max")?;
    let t = a.col("t_s")?;
    let panels = vec![
        Panel::new(
            format!(
                "(a) Newton residual ε (max per output interval; overall max {})",
                fmt_max(&residual, |v| format!("{v:.2e}"))
            ),
            T_AXIS,
            "residual ε (–)",
        )
        .log_y()
        .with(Curve::new(&t, &residual, case_label("A"), 0)),
        Panel::new(
            format!(
                "(b) Newton iterations per step (max per output interval; overall max {})",
                fmt_max(&iters, |v| format!("{v:.0}"))
            ),
            T_AXIS,
            "iterations (–)",
        )
        .with(Curve::new(&t, &iters, case_label("A"), 0)),
    ];
    let title = "Fig. 4 — case A: Newton residual and iterations".to_string();
    render_panels(file, (1200, 900), &title, (2, 1), &panels)?;
    Ok((title, vec![a.path.clone()]))
}

fn fig5(ctx: &Ctx, file: &Path) -> Result<(String, Vec<PathBuf>)> {
    let a = ctx.ts("A")?;
    let t = a.col("t_s")?;
    let mut panels = Vec::new();
    for (letter, axis) in [("a", "x"), ("b", "y"), ("c", "z")] {
        let w = a.col(&format!("omega_{axis}_degps"))?;
        panels.push(
            Panel::new(
                format!("({letter}) hub body rate ω_{axis}"),
                T_AXIS,
                &format!("ω_{axis} (deg/s)"),
            )
            .with(Curve::new(&t, &w, case_label("A"), 0)),
        );
    }
    let title = "Fig. 5 — case A: angular velocity of the hub (body frame)".to_string();
    render_panels(file, (1200, 1150), &title, (3, 1), &panels)?;
    Ok((title, vec![a.path.clone()]))
}

fn fig6(ctx: &Ctx, file: &Path) -> Result<(String, Vec<PathBuf>)> {
    let a = ctx.ts("A")?;
    let t = a.col("t_s")?;
    let rows: [(&str, &str, &str); 5] = [
        ("(a) tether length p_N − p_1", "length_m_1", "length (m)"),
        (
            "(b) tension of the hub-side element",
            "tension_hub_n_1",
            "tension (N)",
        ),
        (
            "(c) spin velocity of the remote unit",
            "ru_spin_degps_1",
            "spin rate (deg/s)",
        ),
        ("(d) in-plane libration angle α₁", "alpha_deg_1", "α₁ (deg)"),
        (
            "(e) out-of-plane libration angle β₁",
            "beta_deg_1",
            "β₁ (deg)",
        ),
    ];
    let mut panels = Vec::new();
    for (caption, col, y) in rows {
        let v = a.col(col)?;
        panels.push(Panel::new(caption.to_string(), T_AXIS, y).with(Curve::new(
            &t,
            &v,
            format!("tether 1, {}", case_label("A")),
            0,
        )));
    }
    let title = "Fig. 6 — case A: tether 1".to_string();
    render_panels(file, (1400, 1150), &title, (3, 2), &panels)?;
    Ok((title, vec![a.path.clone()]))
}

/// Panels of tether-1 quantities against deployed length, one curve per case.
fn versus_length(
    ctx: &Ctx,
    cases: &[&str],
    rows: &[(&str, &str, &str)],
) -> Result<(Vec<Panel>, Vec<PathBuf>)> {
    let mut panels: Vec<Panel> = rows
        .iter()
        .map(|(caption, _, y)| Panel::new(caption.to_string(), L_AXIS, y))
        .collect();
    let mut sources = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let ts = ctx.ts(case)?;
        let len = ts.col("length_m_1")?;
        for (panel, (_, col, _)) in panels.iter_mut().zip(rows) {
            let v = ts.col(col)?;
            panel.curves.push(Curve::new(&len, &v, case_label(case), k));
        }
        sources.push(ts.path.clone());
    }
    Ok((panels, sources))
}

fn fig8(ctx: &Ctx, file: &Path) -> Result<(String, Vec<PathBuf>)> {
    let rows = [
        (
            "(a) in-plane libration angle α₁ (tether 1)",
            "alpha_deg_1",
            "α₁ (deg)",
        ),
        (
            "(b) out-of-plane libration angle β₁ (tether 1)",
            "beta_deg_1",
            "β₁ (deg)",
        ),
        (
            "(c) spin velocity of remote unit 1",
            "ru_spin_degps_1",
            "spin rate (deg/s)",
        ),
    ];
    let (panels, sources) = versus_length(ctx, &["B", "C"], &rows)?;
    let title = "Fig. 8 — cases B and C: tether 1 against deployed length".to_string();
    render_panels(file, (1200, 1150), &title, (3, 1), &panels)?;
    Ok((title, sources))
}

fn fig10(ctx: &Ctx, file: &Path) -> Result<(String, Vec<PathBuf>)> {
    let rows = [
        (
            "(a) in-plane libration angle α₁ (tether 1)",
            "alpha_deg_1",
            "α₁ (deg)",
        ),
        (
            "(b) spin velocity of remote unit 1",
            "ru_spin_degps_1",
            "spin rate (deg/s)",
        ),
        (
            "(c) tension at remote unit 1 (tip element)",
            "tension_tip_n_1",
            "tension (N)",
        ),
    ];
    let (panels, sources) = versus_length(ctx, &["D", "E"], &rows)?;
    let title = "Fig. 10 — cases D and E: tether 1 against deployed length".to_string();
    render_panels(file, (1200, 1150), &title, (3, 1), &panels)?;
    Ok((title, sources))
}

fn fig11(ctx: &Ctx, file: &Path, cases: &[&str]) -> Result<(String, Vec<PathBuf>)> {
    let rows = [
        (
            "(a) in-plane libration angle α₁ (tether 1)",
            "alpha_deg_1",
            "α₁ (deg)",
        ),
        (
            "(b) spin velocity of remote unit 1",
            "ru_spin_degps_1",
            "spin rate (deg/s)",
        ),
    ];
    let (panels, sources) = versus_length(ctx, cases, &rows)?;
    let title = format!(
        "Fig. 11 — parametric study, cases {}: tether 1 against deployed length",
        cases.join(", ")
    );
    render_panels(file, (1200, 1000), &title, (2, 1), &panels)?;
    Ok((title, sources))
}

fn fig12(ctx: &Ctx, file: &Path, cases: &[&str]) -> Result<(String, Vec<PathBuf>)> {
    let mut panels = Vec::new();
    let mut sources = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let ts = ctx.ts(case)?;
        let t = ts.col("t_s")?;
        let v = ts.col("tension_hub_n_1")?;
        let letter = (b'a' + k as u8) as char;
        panels.push(
            Panel::new(
                format!("({letter}) {}", case_label(case)),
                T_AXIS,
                "tension at hub, tether 1 (N)",
            )
            .with(Curve::new(&t, &v, format!("case {case}, tether 1"), k)),
        );
        sources.push(ts.path.clone());
    }
    let title = format!(
        "Fig. 12 — cases {}: tension of tether 1 at the hub (variable-length element)",
        cases.join(", ")
    );
    let n = panels.len() as u32;
    render_panels(
        file,
        (1200, (80 + 290 * n).max(800)),
        &title,
        (panels.len(), 1),
        &panels,
    )?;
    Ok((title, sources))
}

fn fig13(ctx: &Ctx, file: &Path) -> Result<(String, Vec<PathBuf>)> {
    // The paper's (a)-(e) are alpha_1, spin 1, spin 2, tip tension 1, tip tension 2; the
    // hub-side tensions and alpha_2 complete the grid (tether 1 left, tether 2 right).
    let rows: [(&str, &str, &str, &str); 8] = [
        (
            "(a) in-plane libration angle α₁",
            "alpha_deg_1",
            "α₁ (deg)",
            "1",
        ),
        (
            "in-plane libration angle α₂",
            "alpha_deg_2",
            "α₂ (deg)",
            "2",
        ),
        (
            "(b) spin velocity of remote unit 1",
            "ru_spin_degps_1",
            "spin rate (deg/s)",
            "1",
        ),
        (
            "(c) spin velocity of remote unit 2",
            "ru_spin_degps_2",
            "spin rate (deg/s)",
            "2",
        ),
        (
            "(d) tension at remote unit 1",
            "tension_tip_n_1",
            "tension (N)",
            "1",
        ),
        (
            "(e) tension at remote unit 2",
            "tension_tip_n_2",
            "tension (N)",
            "2",
        ),
        (
            "tension at the hub, tether 1",
            "tension_hub_n_1",
            "tension (N)",
            "1",
        ),
        (
            "tension at the hub, tether 2",
            "tension_hub_n_2",
            "tension (N)",
            "2",
        ),
    ];
    let mut panels: Vec<Panel> = rows
        .iter()
        .map(|(caption, _, y, _)| Panel::new(caption.to_string(), T_AXIS, y))
        .collect();
    let mut sources = Vec::new();
    for (k, case) in ["E", "J"].iter().enumerate() {
        let ts = ctx.ts(case)?;
        let t = ts.col("t_s")?;
        for (panel, (_, col, _, tether)) in panels.iter_mut().zip(&rows) {
            let v = ts.col(col)?;
            panel.curves.push(Curve::new(
                &t,
                &v,
                format!("tether {tether}, {}", case_label(case)),
                k,
            ));
        }
        sources.push(ts.path.clone());
    }
    let title = "Fig. 13 — cases E and J (tether 1 jammed at 100 s): tethers 1 and 2".to_string();
    render_panels(file, (1400, 1500), &title, (4, 2), &panels)?;
    Ok((title, sources))
}

fn fig_geometry(
    ctx: &Ctx,
    file: &Path,
    number: u32,
    cases: &[&str],
) -> Result<(String, Vec<PathBuf>)> {
    let mut panels = Vec::new();
    let mut sources = Vec::new();
    for case in cases {
        let path = ctx.dir(case)?.join(GEOMETRY);
        if !path.is_file() {
            bail!(
                "Fig. {number} needs the node geometry of case {case}, but {} does not exist \
                 (set output.geometry_interval_s in the case to write it)",
                path.display()
            );
        }
        let all = read_geometry(&path)?;
        let snapshots = pick_evenly(all, SNAPSHOTS);
        panels.push(GeoPanel {
            caption: format!("{}: tethers in the spin plane", case_label(case)),
            snapshots,
        });
        sources.push(path);
    }
    let title = format!(
        "Fig. {number} — cases {}: tether geometry snapshots (hub frame, projected on the spin plane)",
        cases.join(" and ")
    );
    let n = panels.len() as u32;
    render_geometry(file, (820 * n, 900), &title, &panels)?;
    Ok((title, sources))
}

// ---------------------------------------------------------------------------------------
// Reading the CSVs

struct Ctx<'a> {
    runs: &'a BTreeMap<String, PathBuf>,
    out_dir: &'a Path,
    cache: RefCell<HashMap<String, Rc<Table>>>,
}

impl<'a> Ctx<'a> {
    fn new(runs: &'a BTreeMap<String, PathBuf>, out_dir: &'a Path) -> Result<Self> {
        std::fs::create_dir_all(out_dir)
            .with_context(|| format!("creating the figure directory {}", out_dir.display()))?;
        Ok(Self {
            runs,
            out_dir,
            cache: RefCell::new(HashMap::new()),
        })
    }

    fn dir(&self, case: &str) -> Result<&'a PathBuf> {
        run_dir(self.runs, case).ok_or_else(|| anyhow!("no run directory given for case {case}"))
    }

    /// The timeseries of a case, read once per `draw`/`draw_all` call.
    fn ts(&self, case: &str) -> Result<Rc<Table>> {
        if let Some(t) = self.cache.borrow().get(case) {
            return Ok(t.clone());
        }
        let path = self.dir(case)?.join(TIMESERIES);
        let table = Rc::new(Table::read(&path).with_context(|| format!("case {case}"))?);
        self.cache
            .borrow_mut()
            .insert(case.to_string(), table.clone());
        Ok(table)
    }
}

/// A CSV file kept as text records; columns are parsed by name on demand.
struct Table {
    path: PathBuf,
    headers: Vec<String>,
    rows: Vec<csv::StringRecord>,
}

impl Table {
    fn read(path: &Path) -> Result<Self> {
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_path(path)
            .with_context(|| format!("opening {}", path.display()))?;
        let headers: Vec<String> = rdr
            .headers()
            .with_context(|| format!("reading the header of {}", path.display()))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for rec in rdr.records() {
            let rec = rec.with_context(|| format!("reading {}", path.display()))?;
            // A row with another field count is a line torn by a run still writing (or
            // killed): skip it rather than misread its columns.
            if rec.len() == headers.len() {
                rows.push(rec);
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            headers,
            rows,
        })
    }

    fn index(&self, name: &str) -> Result<usize> {
        self.headers.iter().position(|h| h == name).ok_or_else(|| {
            anyhow!(
                "{} has no column `{name}` (its columns: {})",
                self.path.display(),
                self.headers.join(", ")
            )
        })
    }

    /// A column as numbers; empty fields are NaN. An unparsable field is an error, except in
    /// the last row, which may be torn (then NaN).
    fn col(&self, name: &str) -> Result<Vec<f64>> {
        let i = self.index(name)?;
        let last = self.rows.len().saturating_sub(1);
        self.rows
            .iter()
            .enumerate()
            .map(|(r, rec)| {
                parse_field(&rec[i], r == last).with_context(|| {
                    format!(
                        "{}, data row {}, column `{name}`",
                        self.path.display(),
                        r + 1
                    )
                })
            })
            .collect()
    }
}

fn parse_field(s: &str, lenient: bool) -> Result<f64> {
    if s.is_empty() {
        return Ok(f64::NAN);
    }
    match s.parse::<f64>() {
        Ok(v) => Ok(v),
        Err(_) if lenient => Ok(f64::NAN),
        Err(_) => Err(anyhow!("cannot read `{s}` as a number")),
    }
}

/// Node positions of every tether at one snapshot time.
struct Snapshot {
    t: f64,
    /// (tether number, its nodes' (x, y) in node order)
    tethers: Vec<(u32, Vec<(f64, f64)>)>,
}

fn read_geometry(path: &Path) -> Result<Vec<Snapshot>> {
    let table = Table::read(path)?;
    let [it, itether, inode, ix, iy] =
        ["t_s", "tether", "node", "x_m", "y_m"].map(|c| table.index(c));
    let (it, itether, inode, ix, iy) = (it?, itether?, inode?, ix?, iy?);
    let last = table.rows.len().saturating_sub(1);
    let mut points: Vec<(f64, u32, u32, f64, f64)> = Vec::with_capacity(table.rows.len());
    for (r, rec) in table.rows.iter().enumerate() {
        let field = |i: usize| {
            parse_field(&rec[i], r == last).with_context(|| {
                format!(
                    "{}, data row {}, column `{}`",
                    path.display(),
                    r + 1,
                    table.headers[i]
                )
            })
        };
        let (t, tether, node) = (field(it)?, field(itether)?, field(inode)?);
        if !(t.is_finite() && tether.is_finite() && node.is_finite()) {
            continue;
        }
        points.push((t, tether as u32, node as u32, field(ix)?, field(iy)?));
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut snapshots: Vec<Snapshot> = Vec::new();
    for (t, tether, _node, x, y) in points {
        if snapshots.last().is_none_or(|s| s.t != t) {
            snapshots.push(Snapshot {
                t,
                tethers: Vec::new(),
            });
        }
        let snap = snapshots.last_mut().expect("pushed above");
        if snap.tethers.last().is_none_or(|(j, _)| *j != tether) {
            snap.tethers.push((tether, Vec::new()));
        }
        snap.tethers
            .last_mut()
            .expect("pushed above")
            .1
            .push((x, y));
    }
    Ok(snapshots)
}

/// Up to `k` snapshots evenly spaced in index, the first and the last included.
fn pick_evenly(all: Vec<Snapshot>, k: usize) -> Vec<Snapshot> {
    let n = all.len();
    if n <= k {
        return all;
    }
    let wanted: Vec<usize> = (0..k)
        .map(|i| ((i * (n - 1)) as f64 / (k - 1) as f64).round() as usize)
        .collect();
    all.into_iter()
        .enumerate()
        .filter(|(i, _)| wanted.contains(i))
        .map(|(_, s)| s)
        .collect()
}

// ---------------------------------------------------------------------------------------
// Drawing

pub(crate) const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));

fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        bail!("the vendored font assets/fonts/DejaVuSans.ttf could not be loaded")
    }
}

/// Tableau-10 colours.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

pub(crate) fn pe<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Draw into a PNG at `path` through a temporary file renamed at the end.
pub(crate) fn with_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<()>,
) -> Result<()> {
    ensure_font()?;
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("figure.png");
    // The encoder picks the format from the extension: keep `.png` last.
    let tmp = path.with_file_name(format!(".{name}.tmp.png"));
    let result = (|| {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(pe)?;
        draw(&root)?;
        root.present().map_err(pe)
    })();
    match result {
        Ok(()) => {
            std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e.context(format!("drawing {}", path.display())))
        }
    }
}

pub(crate) struct Curve {
    pub(crate) label: String,
    pub(crate) colour: RGBColor,
    pub(crate) points: Vec<(f64, f64)>,
    /// Stroke width and dash pattern (dash, gap in pixels; None: solid).
    width: u32,
    dash: Option<(u32, u32)>,
}

/// Line styles of the curves of one kind (the tethers of a sail): drawn in order, each
/// thinner and more broken than the one before, so that where curves coincide (identical
/// tethers) every one still shows between the dashes of those on top of it.
const STYLES: [(u32, Option<(u32, u32)>); 4] = [
    (5, None),
    (3, Some((16, 6))),
    (2, Some((7, 7))),
    (2, Some((2, 5))),
];

impl Curve {
    pub(crate) fn new(x: &[f64], y: &[f64], label: String, k: usize) -> Self {
        Self {
            label,
            colour: colour(k),
            points: x.iter().copied().zip(y.iter().copied()).collect(),
            width: 2,
            dash: None,
        }
    }

    /// Curve `k` of several alike (tether `k + 1`): its colour and a line style of its own.
    pub(crate) fn styled(x: &[f64], y: &[f64], label: String, k: usize) -> Self {
        let (width, dash) = STYLES[k % STYLES.len()];
        Self {
            width,
            dash,
            ..Self::new(x, y, label, k)
        }
    }
}

/// A panel with more curves than this lists only some in its legend.
const MAX_LEGEND: usize = 6;

/// The legend entries of `n` curves: all of them, or for many the first three, the last,
/// and one line for those between.
fn legend_entries(n: usize) -> usize {
    if n > MAX_LEGEND { 5 } else { n }
}

/// Whether curve `k` of `n` has its own legend entry.
fn in_legend(k: usize, n: usize) -> bool {
    n <= MAX_LEGEND || k < 3 || k + 1 == n
}

/// An offset to take off a value axis whose range is a sliver of its magnitude (the hub's x
/// rate, 1.141e-5 +- 1e-12 deg/s), so that its ticks read `2e-12`, not `1.141000002e-5`
/// (labels that long overwrote the axis description).
fn axis_offset(lo: f64, hi: f64) -> Option<f64> {
    let big = lo.abs().max(hi.abs());
    let width = hi - lo;
    if !(width > 0.0 && big > 0.0 && width < 1e-3 * big) {
        return None;
    }
    // The middle, rounded in decimal to the digit above the width: few digits to print.
    let mid = 0.5 * (lo + hi);
    let digits = (mid.abs().log10().floor() - width.log10().ceil()).max(0.0) as usize;
    format!("{mid:.digits$e}").parse().ok()
}

/// `1.141e-5` for an offset, shortest first.
fn offset_text(o: f64) -> String {
    (1..=15)
        .map(|d| format!("{o:.d$e}", d = d - 1))
        .find(|s| s.parse::<f64>().is_ok_and(|x| x == o))
        .unwrap_or_else(|| format!("{o:e}"))
        .replace("e0", "")
}

pub(crate) struct Panel {
    caption: String,
    x_desc: String,
    y_desc: String,
    log_y: bool,
    pub(crate) curves: Vec<Curve>,
}

impl Panel {
    pub(crate) fn new(caption: String, x_desc: &str, y_desc: &str) -> Self {
        Self {
            caption,
            x_desc: x_desc.to_string(),
            y_desc: y_desc.to_string(),
            log_y: false,
            curves: Vec::new(),
        }
    }

    pub(crate) fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    pub(crate) fn with(mut self, c: Curve) -> Self {
        self.curves.push(c);
        self
    }

    /// Whether a point can be drawn on this panel.
    fn drawable(&self, (x, y): (f64, f64)) -> bool {
        x.is_finite() && y.is_finite() && (!self.log_y || y > 0.0)
    }
}

pub(crate) fn render_panels(
    path: &Path,
    size: (u32, u32),
    title: &str,
    grid: (usize, usize),
    panels: &[Panel],
) -> Result<()> {
    with_png(path, size, |root| {
        let body = root.titled(title, (FONT, 28)).map_err(pe)?;
        for (area, panel) in body.split_evenly(grid).iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        Ok(())
    })
}

const MARGIN: u32 = 12;
const X_LABEL_AREA: u32 = 58;
const Y_LABEL_AREA: u32 = 118;
const LEGEND_FONT: u32 = 16;

fn chart_builder<'a, 'b>(area: &'a Area<'b>) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
    let mut b = ChartBuilder::on(area);
    b.margin(MARGIN)
        .margin_right(MARGIN + 14)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    b
}

/// The plotting area's size in pixels (the chart is not drawn).
fn plot_dims(area: &Area) -> Result<(u32, u32)> {
    let probe = chart_builder(area)
        .build_cartesian_2d(0f64..1f64, 0f64..1f64)
        .map_err(pe)?;
    Ok(probe.plotting_area().dim_in_pixel())
}

fn draw_panel(area: &Area, p: &Panel) -> Result<()> {
    let area = area.titled(&p.caption, (FONT, 20)).map_err(pe)?;
    let pts = || {
        p.curves
            .iter()
            .flat_map(|c| c.points.iter().copied())
            .filter(|&q| p.drawable(q))
    };
    let (x0, x1) = span(pts().map(|q| q.0)).unwrap_or((0.0, 1.0));
    let (x0, x1) = widen(x0, x1, 0.0);
    let (_, plot_h) = plot_dims(&area)?;
    // Room at the top for the legend, so that it never hides a curve.
    let legend_px = legend_entries(p.curves.len()) as f64 * (LEGEND_FONT as f64 + 8.0) + 18.0;
    let head = (legend_px / plot_h.max(1) as f64).min(0.6);
    let fx = tick_formatter(x0, x1);
    if p.log_y {
        let (y0, y1) = span(pts().map(|q| q.1.log10())).unwrap_or((-16.0, 0.0));
        let (y0, y1) = if y1 - y0 < 1e-9 {
            (y0 - 1.0, y1 + 1.0)
        } else {
            let pad = 0.05 * (y1 - y0);
            (y0 - pad, y1 + pad)
        };
        let y1 = y0 + (y1 - y0) / (1.0 - head);
        let yr = (10f64.powf(y0)..10f64.powf(y1)).log_scale();
        let mut chart = chart_builder(&area)
            .build_cartesian_2d(x0..x1, yr)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc(p.x_desc.as_str())
            .y_desc(p.y_desc.as_str())
            .x_label_formatter(&fx)
            .y_label_formatter(&|v: &f64| format!("{v:.0e}"))
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(242, 242, 242))
            .draw()
            .map_err(pe)?;
        draw_curves(&mut chart, p, 0.0)?;
    } else {
        let (y0, y1) = span(pts().map(|q| q.1)).unwrap_or((0.0, 1.0));
        let (y0, y1) = widen(y0, y1, 0.05);
        let y1 = y0 + (y1 - y0) / (1.0 - head);
        let offset = axis_offset(y0, y1);
        let shift = offset.unwrap_or(0.0);
        let (y0, y1) = (y0 - shift, y1 - shift);
        let y_desc = match offset {
            Some(o) if o < 0.0 => format!("{} + {}", p.y_desc, offset_text(-o)),
            Some(o) => format!("{} − {}", p.y_desc, offset_text(o)),
            None => p.y_desc.clone(),
        };
        let fy = tick_formatter(y0, y1);
        let mut chart = chart_builder(&area)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc(p.x_desc.as_str())
            .y_desc(y_desc.as_str())
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(242, 242, 242))
            .draw()
            .map_err(pe)?;
        draw_curves(&mut chart, p, shift)?;
    }
    Ok(())
}

/// The curves of `p`, their values less `shift`, and their legend.
fn draw_curves<'a, X, Y>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
    p: &Panel,
    shift: f64,
) -> Result<()>
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    let n = p.curves.len();
    for (k, c) in p.curves.iter().enumerate() {
        let style = ShapeStyle::from(&c.colour).stroke_width(c.width);
        if in_legend(k, n) {
            let series = chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(pe)?
                .label(c.label.as_str());
            let line = move |(x, y): (i32, i32)| vec![(x, y), (x + 28, y)];
            match c.dash {
                Some((dash, gap)) => series.legend(move |at| {
                    plotters::element::DashedPathElement::new(line(at), dash, gap, style)
                }),
                None => series.legend(move |at| PathElement::new(line(at), style)),
            };
        }
        if n > MAX_LEGEND && k == 3 {
            // One entry for the curves not listed: no line of its own.
            chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(pe)?
                .label(format!(
                    "... {} more, one colour and line style each",
                    n - 4
                ))
                .legend(|(x, y)| PathElement::new(vec![(x, y)], WHITE));
        }
        let points: Vec<(f64, f64)> = c.points.iter().map(|&(x, y)| (x, y - shift)).collect();
        for seg in segments(&points, |(x, y)| p.drawable((x, y + shift))) {
            if seg.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(seg[0], 2, style.filled())))
                    .map_err(pe)?;
            } else if let Some((dash, gap)) = c.dash {
                chart
                    .draw_series(DashedLineSeries::new(seg, dash, gap, style))
                    .map_err(pe)?;
            } else {
                chart.draw_series(LineSeries::new(seg, style)).map_err(pe)?;
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .label_font((FONT, LEGEND_FONT))
        .draw()
        .map_err(pe)?;
    Ok(())
}

/// Runs of consecutive drawable points.
fn segments(points: &[(f64, f64)], ok: impl Fn((f64, f64)) -> bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for &q in points {
        if ok(q) {
            cur.push(q);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Min and max of the finite values, None if there are none.
fn span(vals: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    vals.filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Pad a range by `frac` of its width on each side; give an empty or round-off-thin range a
/// usable width.
fn widen(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let mid = 0.5 * (lo + hi);
    let min_width = 1e-9 * mid.abs();
    let w = hi - lo;
    if w <= 0.0 || w < min_width {
        let half = if mid == 0.0 {
            1.0
        } else {
            (0.01 * mid.abs()).max(0.5 * min_width)
        };
        return (mid - half, mid + half);
    }
    (lo - frac * w, hi + frac * w)
}

/// Tick labels with as many digits as the tick spacing needs; scientific notation for very
/// small or very large magnitudes.
fn tick_formatter(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let step = (hi - lo).abs() / 8.0;
    let big = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e6).contains(&big);
    let step_exp = if step > 0.0 {
        step.log10().floor() as i32
    } else {
        0
    };
    // Scientific: the same number of digits on every tick, enough for the spacing.
    let digits = if big > 0.0 {
        (big.log10().floor() as i32 - step_exp).clamp(0, 10) as usize
    } else {
        0
    };
    move |v: &f64| {
        let v = *v;
        if step > 0.0 && v.abs() < 1e-6 * step {
            return "0".to_string();
        }
        if scientific {
            format!("{v:.digits$e}")
        } else {
            let decimals = (-step_exp).clamp(0, 12) as usize;
            format!("{v:.decimals$}")
        }
    }
}

/// The largest finite value, formatted, or "n/a".
fn fmt_max(v: &[f64], fmt: impl Fn(f64) -> String) -> String {
    span(v.iter().copied()).map_or_else(|| "n/a".to_string(), |(_, hi)| fmt(hi))
}

struct GeoPanel {
    caption: String,
    snapshots: Vec<Snapshot>,
}

const GEO_LEGEND_W: u32 = 150;

fn render_geometry(path: &Path, size: (u32, u32), title: &str, panels: &[GeoPanel]) -> Result<()> {
    with_png(path, size, |root| {
        let body = root.titled(title, (FONT, 26)).map_err(pe)?;
        for (area, panel) in body.split_evenly((1, panels.len())).iter().zip(panels) {
            draw_geometry_panel(area, panel)?;
        }
        Ok(())
    })
}

fn draw_geometry_panel(area: &Area, p: &GeoPanel) -> Result<()> {
    let area = area.titled(&p.caption, (FONT, 20)).map_err(pe)?;
    let (w, _) = area.dim_in_pixel();
    let (plot, legend) = area.split_horizontally(w.saturating_sub(GEO_LEGEND_W));
    let hub: Vec<(f64, f64)> = (0..=120)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 120.0;
            (HUB_RADIUS_M * a.cos(), HUB_RADIUS_M * a.sin())
        })
        .collect();
    let all = || {
        p.snapshots
            .iter()
            .flat_map(|s| s.tethers.iter().flat_map(|(_, n)| n.iter().copied()))
            .chain(hub.iter().copied())
            .filter(|q| q.0.is_finite() && q.1.is_finite())
    };
    let (x0, x1) = span(all().map(|q| q.0)).unwrap_or((-1.0, 1.0));
    let (y0, y1) = span(all().map(|q| q.1)).unwrap_or((-1.0, 1.0));
    let (x0, x1) = widen(x0, x1, 0.05);
    let (y0, y1) = widen(y0, y1, 0.05);
    // Equal scaling: metres per pixel the same on both axes.
    let (pw, ph) = plot_dims(&plot)?;
    let scale = ((x1 - x0) / pw.max(1) as f64).max((y1 - y0) / ph.max(1) as f64);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hx, hy) = (0.5 * scale * pw as f64, 0.5 * scale * ph as f64);
    let (x0, x1, y0, y1) = (cx - hx, cx + hx, cy - hy, cy + hy);
    let (fx, fy) = (tick_formatter(x0, x1), tick_formatter(y0, y1));
    let mut chart = chart_builder(&plot)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_desc("x_b, hub frame (m)")
        .y_desc("y_b, hub frame (m)")
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .draw()
        .map_err(pe)?;
    chart
        .draw_series(std::iter::once(Polygon::new(
            hub.clone(),
            RGBColor(200, 200, 200).filled(),
        )))
        .map_err(pe)?;
    chart
        .draw_series(LineSeries::new(hub, RGBColor(90, 90, 90)))
        .map_err(pe)?;
    let finite = |q: (f64, f64)| q.0.is_finite() && q.1.is_finite();
    for (k, snap) in p.snapshots.iter().enumerate() {
        let style = ShapeStyle::from(&colour(k)).stroke_width(2);
        for (_, nodes) in &snap.tethers {
            for seg in segments(nodes, finite) {
                chart.draw_series(LineSeries::new(seg, style)).map_err(pe)?;
            }
            if let Some(&tip) = nodes.last().filter(|&&q| finite(q)) {
                chart
                    .draw_series(std::iter::once(Circle::new(tip, 4, style.filled())))
                    .map_err(pe)?;
            }
        }
    }
    // Legend beside the plot, so that it hides no tether.
    let text = TextStyle::from((FONT, 17).into_font()).color(&BLACK);
    let top = MARGIN as i32 + 10;
    legend
        .draw(&Text::new("snapshots", (8, top), text.clone()))
        .map_err(pe)?;
    for (k, snap) in p.snapshots.iter().enumerate() {
        let y = top + 32 + 26 * k as i32;
        let style = ShapeStyle::from(&colour(k)).stroke_width(3);
        legend
            .draw(&PathElement::new(vec![(8, y + 8), (36, y + 8)], style))
            .map_err(pe)?;
        legend
            .draw(&Text::new(fmt_time(snap.t), (44, y), text.clone()))
            .map_err(pe)?;
    }
    let y = top + 32 + 26 * p.snapshots.len() as i32 + 12;
    legend
        .draw(&Circle::new((14, y + 8), 4, BLACK.filled()))
        .map_err(pe)?;
    legend
        .draw(&Text::new("remote unit", (28, y), text.clone()))
        .map_err(pe)?;
    legend
        .draw(&Rectangle::new(
            [(8, y + 30), (20, y + 42)],
            RGBColor(200, 200, 200).filled(),
        ))
        .map_err(pe)?;
    legend
        .draw(&Text::new(
            format!("hub, r = {HUB_RADIUS_M} m"),
            (28, y + 26),
            text.clone(),
        ))
        .map_err(pe)?;
    if p.snapshots.is_empty() {
        legend
            .draw(&Text::new("(no snapshots)", (8, y + 56), text))
            .map_err(pe)?;
    }
    Ok(())
}

fn fmt_time(t: f64) -> String {
    if (t - t.round()).abs() < 1e-6 {
        format!("t = {t:.0} s")
    } else {
        format!("t = {t:.1} s")
    }
}

// ---------------------------------------------------------------------------------------
// One run

/// The standard panels of one run from its `timeseries.csv`: alpha and beta of every
/// tether against time and against deployed length, hub-side tension, remote-unit spin, hub
/// rates and Newton iterations, into the PNG `file`.
pub fn plot_run(run_dir: &Path, file: &Path) -> Result<PathBuf> {
    let ts = Table::read(&run_dir.join(TIMESERIES))?;
    let tethers = (1..)
        .take_while(|j| ts.headers.iter().any(|h| h == &format!("alpha_deg_{j}")))
        .count();
    anyhow::ensure!(
        tethers > 0,
        "{} has no tether columns (alpha_deg_1, ...)",
        ts.path.display()
    );
    let t = ts.col("t_s")?;
    let per_tether = |caption: &str, col: &str, x_col: Option<&str>, y: &str| -> Result<Panel> {
        let x_desc = if x_col.is_some() {
            "deployed length p_N − p_1 (m)"
        } else {
            T_AXIS
        };
        let mut p = Panel::new(caption.to_string(), x_desc, y);
        for j in 1..=tethers {
            let x = match x_col {
                Some(c) => ts.col(&format!("{c}_{j}"))?,
                None => t.clone(),
            };
            let v = ts.col(&format!("{col}_{j}"))?;
            p = p.with(Curve::styled(&x, &v, format!("tether {j}"), j - 1));
        }
        Ok(p)
    };
    let mut hub = Panel::new("(g) hub body rates".into(), T_AXIS, "ω (deg/s)");
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let w = ts.col(&format!("omega_{axis}_degps"))?;
        hub = hub.with(Curve::new(&t, &w, format!("ω_{axis}"), k));
    }
    let iters = ts.col("newton_iters_max")?;
    let newton = Panel::new(
        "(h) Newton iterations per step (max per output interval)".into(),
        T_AXIS,
        "iterations (–)",
    )
    .with(Curve::new(&t, &iters, "Newton".into(), 0));
    let panels = vec![
        per_tether("(a) in-plane libration α", "alpha_deg", None, "α (deg)")?,
        per_tether("(b) out-of-plane libration β", "beta_deg", None, "β (deg)")?,
        per_tether(
            "(c) α against deployed length",
            "alpha_deg",
            Some("length_m"),
            "α (deg)",
        )?,
        per_tether(
            "(d) β against deployed length",
            "beta_deg",
            Some("length_m"),
            "β (deg)",
        )?,
        per_tether(
            "(e) tension of the hub-side element",
            "tension_hub_n",
            None,
            "tension (N)",
        )?,
        per_tether(
            "(f) remote-unit spin rate",
            "ru_spin_degps",
            None,
            "spin (deg/s)",
        )?,
        hub,
        newton,
    ];
    if let Some(parent) = file.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    let title = format!("esail run {}", run_dir.display());
    render_panels(file, (1400, 1600), &title, (4, 2), &panels)?;
    Ok(file.to_path_buf())
}

#[cfg(test)]
mod tests;
