//! `map.png`: the outcome of a sweep over its first two swept keys (circle: completed, cross:
//! wrapped, triangle: failed or crashed; colour: max |alpha| over all tethers, 0 to 90 deg),
//! or with one swept key, max |alpha| against it.

use super::collect::Row;
use crate::output::figures::{Area, FONT, pe, with_png};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// Blue (0 deg) through yellow to red (90 deg and beyond: a wrap).
fn heat(alpha_deg: f64) -> RGBColor {
    let t = (alpha_deg / 90.0).clamp(0.0, 1.0);
    let stops = [
        (49.0, 54.0, 149.0),
        (254.0, 224.0, 144.0),
        (165.0, 0.0, 38.0),
    ];
    let (a, b, u) = if t < 0.5 {
        (stops[0], stops[1], t * 2.0)
    } else {
        (stops[1], stops[2], t * 2.0 - 1.0)
    };
    let mix = |x: f64, y: f64| (x + (y - x) * u).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
        (lo.min(x), hi.max(x))
    });
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.1 * lo.abs().max(1e-3)
    };
    (lo - pad, hi + pad)
}

/// A point of the map: its coordinates, status and colour value.
struct Point {
    x: f64,
    y: f64,
    status: String,
    alpha: f64,
}

/// Draws the map; `Err` says why there is none (no rows, a non-numeric key).
pub fn draw(keys: &[String], rows: &[Row], path: &Path) -> Result<(), String> {
    if rows.is_empty() {
        return Err("no finished runs to draw".into());
    }
    let axis = |k: usize| -> Result<Vec<f64>, String> {
        rows.iter()
            .map(|r| {
                r.values[k]
                    .parse::<f64>()
                    .map_err(|_| format!("`{}` is not numeric ({})", keys[k], r.values[k]))
            })
            .collect()
    };
    let xs = axis(0)?;
    let two = keys.len() >= 2;
    let points: Vec<Point> = if two {
        let ys = axis(1)?;
        rows.iter()
            .zip(xs.iter().zip(ys))
            .map(|(r, (&x, y))| Point {
                x,
                y,
                status: r.status.clone(),
                alpha: r.max_alpha_deg.unwrap_or(f64::NAN),
            })
            .collect()
    } else {
        rows.iter()
            .zip(&xs)
            .filter_map(|(r, &x)| {
                r.max_alpha_deg.map(|a| Point {
                    x,
                    y: a,
                    status: r.status.clone(),
                    alpha: a,
                })
            })
            .collect()
    };
    if points.is_empty() {
        return Err("no run wrote a timeseries to draw".into());
    }
    let title = if keys.len() > 2 {
        format!(
            "sweep outcome over the first 2 of {} swept keys",
            keys.len()
        )
    } else {
        "sweep outcome".to_string()
    };
    let y_label = if two {
        keys[1].clone()
    } else {
        "max |alpha| over all tethers (deg)".to_string()
    };
    with_png(path, (1000, 720), |root| {
        plot(root, &title, &keys[0], &y_label, two, &points)
    })
    .map_err(|e| format!("{e:#}"))
}

fn plot(
    root: &Area,
    title: &str,
    x_label: &str,
    y_label: &str,
    two: bool,
    points: &[Point],
) -> Result<()> {
    let (main, side) = root.split_horizontally(850);
    let (x0, x1) = span(points.iter().map(|p| p.x));
    let (y0, y1) = span(points.iter().map(|p| p.y).filter(|y| y.is_finite()));
    let mut chart = ChartBuilder::on(&main)
        .caption(title, (FONT, 22))
        .margin(16)
        .x_label_area_size(56)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(pe)?;
    if !two {
        let mut line: Vec<(f64, f64)> = points.iter().map(|p| (p.x, p.y)).collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(line, BLACK.stroke_width(1)))
            .map_err(pe)?;
    }
    for p in points.iter().filter(|p| p.y.is_finite()) {
        let colour = if p.alpha.is_finite() {
            heat(p.alpha)
        } else {
            RGBColor(128, 128, 128)
        };
        let at = (p.x, p.y);
        match p.status.as_str() {
            "completed" => chart
                .draw_series(std::iter::once(Circle::new(at, 8, colour.filled())))
                .map(|_| ()),
            "wrapped" => chart
                .draw_series(std::iter::once(Cross::new(at, 8, colour.stroke_width(4))))
                .map(|_| ()),
            _ => chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    at,
                    9,
                    BLACK.stroke_width(2),
                )))
                .map(|_| ()),
        }
        .map_err(pe)?;
    }
    legend(&side)
}

/// The colour bar and the marker key beside the plot.
fn legend(side: &Area) -> Result<()> {
    let text = TextStyle::from((FONT, 15).into_font()).color(&BLACK);
    side.draw(&Text::new("max |alpha|", (10, 40), text.clone()))
        .map_err(pe)?;
    let (top, height) = (70, 360);
    for k in 0..height {
        let alpha = 90.0 * (1.0 - k as f64 / (height - 1) as f64);
        side.draw(&Rectangle::new(
            [(20, top + k), (50, top + k + 1)],
            heat(alpha).filled(),
        ))
        .map_err(pe)?;
    }
    for (label, k) in [("90 deg", 0), ("45", height / 2), ("0", height - 1)] {
        side.draw(&Text::new(label, (56, top + k - 7), text.clone()))
            .map_err(pe)?;
    }
    let y = top + height + 40;
    let grey = RGBColor(90, 90, 90);
    side.draw(&Circle::new((26, y), 7, grey.filled()))
        .map_err(pe)?;
    side.draw(&Text::new("completed", (42, y - 8), text.clone()))
        .map_err(pe)?;
    side.draw(&Cross::new((26, y + 30), 7, grey.stroke_width(4)))
        .map_err(pe)?;
    side.draw(&Text::new("wrapped", (42, y + 22), text.clone()))
        .map_err(pe)?;
    side.draw(&TriangleMarker::new((26, y + 60), 8, BLACK.stroke_width(2)))
        .map_err(pe)?;
    side.draw(&Text::new("failed", (42, y + 52), text))
        .map_err(pe)?;
    Ok(())
}
