//! Line charts of the sweeps, as SVG (plotters, SVG backend only, to keep the build small).
//!
//! In: a [`Chart`] — named series of `(x, y)` points and axis labels. Out: an SVG file.
//! Logarithmic axes are drawn as `log10` of the values, labelled so.

use std::path::Path;

use plotters::prelude::*;

/// One line of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub log_x: bool,
    pub log_y: bool,
}

fn axis(v: f64, log: bool) -> f64 {
    if log {
        v.max(1e-12).log10()
    } else {
        v
    }
}

/// The range covering `values`, padded by 5 %.
fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(hi.abs() * 0.01).max(1e-9);
    (lo - pad)..(hi + pad)
}

fn label(text: &str, log: bool) -> String {
    if log {
        format!("log10 {text}")
    } else {
        text.to_string()
    }
}

/// Writes `chart` to `path` as SVG.
pub fn write_svg(chart: &Chart, path: &Path) -> Result<(), String> {
    draw(chart, path).map_err(|e| format!("{}: cannot draw chart: {e}", path.display()))
}

fn draw(chart: &Chart, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let points: Vec<Vec<(f64, f64)>> = chart
        .series
        .iter()
        .map(|s| {
            let mut p: Vec<(f64, f64)> = s
                .points
                .iter()
                .map(|&(x, y)| (axis(x, chart.log_x), axis(y, chart.log_y)))
                .collect();
            // Lines run left to right whatever order the runs were made in.
            p.sort_by(|a, b| a.0.total_cmp(&b.0));
            p
        })
        .collect();
    let xs = range(points.iter().flatten().map(|p| p.0));
    let ys = range(points.iter().flatten().map(|p| p.1));
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(&root)
        .caption(&chart.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(72)
        .build_cartesian_2d(xs, ys)?;
    c.configure_mesh()
        .light_line_style(WHITE)
        .x_desc(label(&chart.x_label, chart.log_x))
        .y_desc(label(&chart.y_label, chart.log_y))
        .draw()?;
    for (k, (series, pts)) in chart.series.iter().zip(points).enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        c.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))?
            .label(series.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        c.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, colour.filled())))?;
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    root.present()?;
    Ok(())
}
