//! `map.png`: the outcome of a sweep over its first two swept keys (circle: completed, cross:
//! wrapped, triangle: failed or crashed; colour: max |alpha| over all tethers, from the
//! smallest to the largest of the sweep, so that a few degrees of difference show), or with
//! one swept key, max |alpha| against it.

use crate::figures::{Area, FONT, pe, with_png};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// One finished run, as the map draws it: its swept values, how it ended, its max |alpha|.
#[derive(Debug, Clone)]
pub struct Row {
    pub values: Vec<String>,
    pub status: String,
    pub max_alpha_deg: Option<f64>,
}

/// The range of max |alpha| the colours span: the sweep's own, so that runs a few degrees
/// apart get different colours (on a fixed 0-90 deg scale 2 and 5 deg looked alike).
#[derive(Clone, Copy)]
struct Scale {
    lo: f64,
    hi: f64,
}

impl Scale {
    fn of(alphas: impl Iterator<Item = f64>) -> Self {
        let (lo, hi) = alphas
            .filter(|a| a.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| {
                (lo.min(a), hi.max(a))
            });
        if !lo.is_finite() {
            return Self { lo: 0.0, hi: 90.0 };
        }
        // Runs all alike: a band around their value, not a division by zero.
        let half = if hi - lo > 1e-9 * hi.abs().max(1e-9) {
            0.0
        } else {
            0.05 * lo.abs().max(1e-3)
        };
        Self {
            lo: lo - half,
            hi: hi + half,
        }
    }

    /// Where `alpha` lies on the scale, 0 to 1.
    fn at(self, alpha: f64) -> f64 {
        ((alpha - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }

    /// A colour bar label: as many digits as the range needs.
    fn label(self, alpha: f64) -> String {
        let step = (self.hi - self.lo) / 10.0;
        let decimals = (-step.log10().floor()).clamp(0.0, 6.0) as usize;
        format!("{alpha:.decimals$}")
    }
}

/// Blue (the scale's low end) through yellow to red (its high end).
fn heat(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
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
    let scale = Scale::of(points.iter().map(|p| p.alpha));
    with_png(path, (1000, 720), |root| {
        plot(root, &title, &keys[0], &y_label, two, &points, scale)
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
    scale: Scale,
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
            heat(scale.at(p.alpha))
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
    legend(&side, scale)
}

/// The colour bar and the marker key beside the plot.
fn legend(side: &Area, scale: Scale) -> Result<()> {
    let text = TextStyle::from((FONT, 15).into_font()).color(&BLACK);
    side.draw(&Text::new("max |alpha| (deg)", (4, 40), text.clone()))
        .map_err(pe)?;
    let (top, height) = (70, 360);
    for k in 0..height {
        let t = 1.0 - k as f64 / (height - 1) as f64;
        side.draw(&Rectangle::new(
            [(20, top + k), (50, top + k + 1)],
            heat(t).filled(),
        ))
        .map_err(pe)?;
    }
    let mid = 0.5 * (scale.lo + scale.hi);
    for (alpha, k) in [(scale.hi, 0), (mid, height / 2), (scale.lo, height - 1)] {
        side.draw(&Text::new(
            scale.label(alpha),
            (56, top + k - 7),
            text.clone(),
        ))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_colours_span_the_sweeps_own_range() {
        let scale = Scale::of([2.0, 3.5, 5.0].into_iter());
        // A few degrees apart: the two ends of the colour bar, not two near-identical blues.
        assert_eq!(heat(scale.at(2.0)), heat(0.0));
        assert_eq!(heat(scale.at(5.0)), heat(1.0));
        assert_eq!(scale.label(5.0), "5.0");
        // Runs all alike still get a scale.
        let flat = Scale::of([4.0, 4.0].into_iter());
        assert!(flat.lo < 4.0 && flat.hi > 4.0);
        let none = Scale::of([f64::NAN].into_iter());
        assert_eq!((none.lo, none.hi), (0.0, 90.0));
    }
}
