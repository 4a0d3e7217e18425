//! A storyboard of a replay, for readers without a viewer: the arm and the cubes from the side
//! (x-z) and from above (x-y) at the start and at the end of each segment of the action, every
//! replayed environment drawn over the others, each cube and the path of its readings so far in
//! its class colour.

use super::{Frame, Recording, Trial};
use crate::output::{OutputError, write_with};
use crate::plot::register_font;
use crate::world::{Part, Role, Shape};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Pixels of one panel, and of the title band above them.
const PANEL: (u32, u32) = (300, 260);
/// The plotting area of a panel: the panel less its caption, labels and margins.
const PLOT: (u32, u32) = (254, 206);
const TITLE: u32 = 40;
const CLASS: [RGBColor; 2] = [RGBColor(31, 119, 180), RGBColor(255, 127, 14)];

/// The two views: which world axes are the panel's horizontal and vertical ones.
const VIEWS: [(&str, usize, usize); 2] = [("side (x-z)", 0, 2), ("above (x-y)", 0, 1)];

/// The ticks the storyboard shows: the start, the end of every segment, the end of the trial.
pub fn instants(replay: &Recording) -> Vec<usize> {
    let last = replay.trials.iter().map(|t| t.frames.len()).min().unwrap_or(1).saturating_sub(1);
    let seg = replay.segment_ticks.max(1) as usize;
    let mut ticks: Vec<usize> = (0..=replay.segments).map(|k| (k * seg).min(last)).collect();
    ticks.push(last);
    ticks.dedup();
    ticks
}

/// The storyboard's size in pixels for `columns` instants.
pub fn size(columns: usize) -> (u32, u32) {
    (PANEL.0 * columns as u32, TITLE + PANEL.1 * VIEWS.len() as u32)
}

/// The corners of a box part, in the world frame.
fn corners(part: &Part, half: [f32; 3]) -> Vec<[f32; 3]> {
    let [qx, qy, qz, qw] = part.pose.rotation;
    let rotate = |v: [f32; 3]| {
        // v + 2 q x (q x v + w v), the rotation of v by the unit quaternion (x, y, z, w).
        let q = [qx, qy, qz];
        let cross = |a: [f32; 3], b: [f32; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
        let c = cross(q, v);
        let t = [c[0] + qw * v[0], c[1] + qw * v[1], c[2] + qw * v[2]];
        let d = cross(q, t);
        [v[0] + 2.0 * d[0], v[1] + 2.0 * d[1], v[2] + 2.0 * d[2]]
    };
    let p = part.pose.position;
    (0..8)
        .map(|k| {
            let s = |bit: usize, h: f32| if k & bit == 0 { -h } else { h };
            let r = rotate([s(1, half[0]), s(2, half[1]), s(4, half[2])]);
            [p[0] + r[0], p[1] + r[1], p[2] + r[2]]
        })
        .collect()
}

/// The convex hull of points (Andrew's monotone chain), counter-clockwise.
fn hull(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(pts.len() + 1);
    for pass in 0..2 {
        let start = out.len();
        let seq: Vec<(f64, f64)> = if pass == 0 {
            pts.clone()
        } else {
            pts.iter().rev().copied().collect()
        };
        for p in seq {
            while out.len() >= start + 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0 {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
    }
    out
}

/// The panels' world extent: the arm and the cubes over the shown frames, with a margin (the
/// ground and the rover body are drawn where they fall inside it).
fn extent(replay: &Recording, ticks: &[usize]) -> [(f64, f64); 3] {
    let mut lo = [f64::MAX; 3];
    let mut hi = [f64::MIN; 3];
    for t in &replay.trials {
        for &k in ticks {
            for part in t.frames[k].parts.iter().filter(|p| matches!(p.role, Role::Arm | Role::Cube)) {
                let pts = match part.shape {
                    Shape::Box(h) => corners(part, h),
                    _ => vec![part.pose.position],
                };
                for p in pts {
                    for a in 0..3 {
                        lo[a] = lo[a].min(f64::from(p[a]));
                        hi[a] = hi[a].max(f64::from(p[a]));
                    }
                }
            }
        }
    }
    let mut e = [(0.0, 1.0); 3];
    for a in 0..3 {
        let pad = 0.08 * (hi[a] - lo[a]).max(0.5);
        e[a] = (lo[a].min(0.0) - pad, hi[a] + pad);
    }
    e
}

/// `e`'s ranges on axes `ax` (across) and `ay` (up) widened to one scale in both directions,
/// so that a cube looks square: about their centres, but up from the ground in a side view.
fn same_scale(e: &[(f64, f64); 3], ax: usize, ay: usize) -> ((f64, f64), (f64, f64)) {
    let (px, py) = (f64::from(PLOT.0), f64::from(PLOT.1));
    let (x, y) = (e[ax], e[ay]);
    let scale = ((x.1 - x.0) / px).max((y.1 - y.0) / py);
    let about = |r: (f64, f64), n: f64| ((r.0 + r.1 - scale * n) / 2.0, (r.0 + r.1 + scale * n) / 2.0);
    let up = if ay == 2 { (y.0, y.0 + scale * py) } else { about(y, py) };
    (about(x, px), up)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    replay: &Recording,
    (view, ax, ay): (&str, usize, usize),
    tick: usize,
    e: &[(f64, f64); 3],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let time = tick as f64 * f64::from(replay.dt);
    let (xr, yr) = same_scale(e, ax, ay);
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{view}, t = {time:.2} s"), ("sans-serif", 15))
        .margin(6)
        .x_label_area_size(22)
        .y_label_area_size(34)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(|er| er.to_string())?;
    chart
        .configure_mesh()
        .x_labels(4)
        .y_labels(4)
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(|er| er.to_string())?;
    if ay == 2 {
        let ground = vec![(xr.0, 0.0), (xr.1, 0.0)];
        chart
            .draw_series(std::iter::once(PathElement::new(ground, RGBColor(140, 100, 60).stroke_width(2))))
            .map_err(|er| er.to_string())?;
    }
    for t in &replay.trials {
        draw_trial(&mut chart, t, &t.frames[tick], tick, replay.sample_every as usize, (ax, ay))?;
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

fn draw_trial<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    t: &Trial,
    frame: &Frame,
    tick: usize,
    every: usize,
    (ax, ay): (usize, usize),
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let colour = CLASS[usize::from(t.environment.class != 0)];
    let flat = |p: [f32; 3]| (f64::from(p[ax]), f64::from(p[ay]));
    for part in frame.parts.iter().filter(|p| p.role != Role::Ground) {
        let style = match part.role {
            Role::Cube => colour.mix(0.35).filled(),
            Role::Rover => RGBColor(80, 80, 84).mix(0.6).filled(),
            _ => RGBColor(90, 92, 98).mix(0.3).filled(),
        };
        match part.shape {
            Shape::Box(h) => {
                let outline = hull(corners(part, h).into_iter().map(flat).collect());
                chart
                    .draw_series(std::iter::once(Polygon::new(outline, style)))
                    .map_err(|e| e.to_string())?;
            }
            Shape::Ball(_) => {
                chart
                    .draw_series(std::iter::once(Circle::new(flat(part.pose.position), 4, style)))
                    .map_err(|e| e.to_string())?;
            }
            Shape::Other => {}
        }
    }
    // Sample s is read after tick (s + 1) * every: the readings up to this tick.
    let read = (tick / every.max(1)).min(t.series.samples().len());
    let path: Vec<(f64, f64)> = t.series.samples()[..read].iter().map(|s| flat(*s)).collect();
    if path.len() > 1 {
        chart
            .draw_series(std::iter::once(PathElement::new(path, colour.stroke_width(2))))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Draws the storyboard of `replay` on `area` (its size: [`size`] of [`instants`]).
///
/// # Errors
/// The backend's error, as text.
pub fn draw<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, replay: &Recording, title: &str) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    register_font();
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    let ticks = instants(replay);
    let (top, body) = area.split_vertically(TITLE);
    top.draw(&Text::new(title.to_string(), (10, 10), ("sans-serif", 17)))
        .map_err(|e| e.to_string())?;
    let e = extent(replay, &ticks);
    let cells = body.split_evenly((VIEWS.len(), ticks.len()));
    for (i, cell) in cells.iter().enumerate() {
        let (row, col) = (i / ticks.len(), i % ticks.len());
        panel(cell, replay, VIEWS[row], ticks[col], &e)?;
    }
    Ok(())
}

/// Writes the storyboard of `replay` as a PNG file (atomically).
///
/// # Errors
/// [`OutputError`] when the file cannot be drawn or written.
pub fn write_png(path: &Path, replay: &Recording, title: &str) -> Result<(), OutputError> {
    let (w, h) = size(instants(replay).len());
    write_with(path, |tmp| {
        let area = BitMapBackend::new(tmp, (w, h)).into_drawing_area();
        draw(&area, replay, title).map_err(std::io::Error::other)?;
        area.present().map_err(std::io::Error::other)
    })
}

/// The storyboard of `replay` as RGB pixels (`size` wide and high, row by row), for checks.
///
/// # Errors
/// The backend's error, as text.
pub fn pixels(replay: &Recording, title: &str) -> Result<(Vec<u8>, (u32, u32)), String> {
    let (w, h) = size(instants(replay).len());
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&area, replay, title)?;
        area.present().map_err(|e| e.to_string())?;
    }
    Ok((buf, (w, h)))
}
