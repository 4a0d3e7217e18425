//! Figures as PNG and SVG: the mean best reward against iteration (the paper's Figures 6-8)
//! and a learned action's clustered time series (Figure 5). Text uses the DejaVu Sans font
//! shipped in `assets/fonts`, so no system fonts are needed.

use crate::output::write_with;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

pub(crate) fn register_font() {
    REGISTER.call_once(|| {
        // The font is compiled in; failure here would be a corrupt asset, reported on first draw.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// One curve of a reward figure: its label, its mean per iteration and the spread around it
/// (lowest and highest per iteration; drawn as a band when it is wider than a line).
pub struct Curve {
    /// The legend's label.
    pub label: String,
    /// The mean best reward per iteration.
    pub mean: Vec<f64>,
    /// The lowest and highest per iteration (empty: no band).
    pub range: Vec<(f64, f64)>,
}

/// The Bayes ceiling line of a reward figure: its value and the objects per score it is for.
#[derive(Clone, Copy, Debug)]
pub struct CeilingLine {
    /// The best expected reward.
    pub reward: f64,
    /// Objects per score.
    pub environments: usize,
}

fn draw_curves<DB: DrawingBackend>(
    area: DrawingArea<DB, Shift>,
    title: &str,
    curves: &[Curve],
    ceiling: Option<CeilingLine>,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    let n = curves.iter().map(|c| c.mean.len()).max().unwrap_or(1).max(1);
    let lo = curves
        .iter()
        .flat_map(|c| c.mean.iter().copied().chain(c.range.iter().map(|r| r.0)))
        .filter(|v| v.is_finite())
        .fold(1.0f64, f64::min)
        .min(0.4);
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(1f64..n as f64, (lo - 0.02)..1.02f64)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("iteration")
        .x_labels(n.min(20)) // whole iterations only
        .y_desc("mean best reward R")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    if let Some(c) = ceiling {
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(DashedLineSeries::new(
                [(1.0, c.reward), (n as f64, c.reward)],
                8,
                5,
                grey.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(format!("Bayes ceiling R on {} objects ({:.3})", c.environments, c.reward))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey.stroke_width(2)));
    }
    for (i, c) in curves.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let x = |k: usize| (k + 1) as f64;
        if c.range.iter().any(|(lo, hi)| lo.is_finite() && hi > lo) {
            let lower = c.range.iter().enumerate().map(|(k, r)| (x(k), r.0));
            let upper = c.range.iter().enumerate().rev().map(|(k, r)| (x(k), r.1));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    lower.chain(upper).collect::<Vec<_>>(),
                    colour.mix(0.15).filled(),
                )))
                .map_err(|e| e.to_string())?;
        }
        let (label, ys) = (&c.label, &c.mean);
        chart
            .draw_series(LineSeries::new(
                ys.iter().enumerate().map(|(k, y)| ((k + 1) as f64, *y)),
                colour.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    area.present().map_err(|e| e.to_string())
}

/// Mean best reward against iteration, one curve per label with its spread over seeds as a
/// band, and the Bayes ceiling as a dashed line; writes `stem.png` and `stem.svg`.
///
/// # Errors
/// [`crate::output::OutputError`] naming the file that could not be drawn.
pub fn reward_curves(stem: &Path, title: &str, curves: &[Curve], ceiling: Option<CeilingLine>) -> Result<(), crate::output::OutputError> {
    register_font();
    let png = stem.with_extension("png");
    write_with(&png, |tmp| {
        draw_curves(BitMapBackend::new(tmp, (800, 520)).into_drawing_area(), title, curves, ceiling).map_err(std::io::Error::other)
    })?;
    let svg = stem.with_extension("svg");
    write_with(&svg, |tmp| {
        draw_curves(SVGBackend::new(tmp, (800, 520)).into_drawing_area(), title, curves, ceiling).map_err(std::io::Error::other)
    })
}

/// One clustered series: samples, cluster label, true class.
pub type LabelledSeries = (Vec<[f32; 3]>, u8, u8);

fn draw_series<DB: DrawingBackend>(area: DrawingArea<DB, Shift>, title: &str, series: &[LabelledSeries], dt: f64) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    // Distance of the object from its first sample, against time.
    let travel = |s: &[[f32; 3]]| -> Vec<f64> {
        let first = s.first().copied().unwrap_or([0.0; 3]);
        s.iter()
            .map(|p| (0..3).map(|k| f64::from(p[k] - first[k]).powi(2)).sum::<f64>().sqrt())
            .collect()
    };
    let curves: Vec<(Vec<f64>, u8, u8)> = series.iter().map(|(s, l, c)| (travel(s), *l, *c)).collect();
    let top = curves.iter().flat_map(|c| c.0.iter().copied()).fold(0.01f64, f64::max) * 1.05;
    let len = series.iter().map(|s| s.0.len()).max().unwrap_or(1);
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0f64..(len as f64 * dt), 0f64..top)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("object travel (m)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    for cluster in 0..2u8 {
        let colour = COLOURS[usize::from(cluster)];
        let mut first = true;
        for (ys, l, _) in curves.iter().filter(|c| c.1 == cluster) {
            let s = chart
                .draw_series(LineSeries::new(
                    ys.iter().enumerate().map(|(k, y)| ((k + 1) as f64 * dt, *y)),
                    colour.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?;
            if first {
                s.label(format!("cluster {l}"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
                first = false;
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    area.present().map_err(|e| e.to_string())
}

/// A learned action's series coloured by cluster (like the paper's Figure 5); writes
/// `stem.png` and `stem.svg`.
///
/// # Errors
/// [`crate::output::OutputError`] naming the file that could not be drawn.
pub fn clustered_series(stem: &Path, title: &str, series: &[LabelledSeries], dt: f64) -> Result<(), crate::output::OutputError> {
    register_font();
    let png = stem.with_extension("png");
    write_with(&png, |tmp| {
        draw_series(BitMapBackend::new(tmp, (800, 520)).into_drawing_area(), title, series, dt).map_err(std::io::Error::other)
    })?;
    let svg = stem.with_extension("svg");
    write_with(&svg, |tmp| {
        draw_series(SVGBackend::new(tmp, (800, 520)).into_drawing_area(), title, series, dt).map_err(std::io::Error::other)
    })
}
