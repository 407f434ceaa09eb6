//! Line plots of per-step metrics (the thesis's Figures 8 and 9) with
//! plotters, text set in the embedded DejaVu Sans.

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

/// Colours of the curves, one per policy in order.
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn register_fonts() -> Result<(), String> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        )
        .map_err(|_| "the embedded DejaVu Sans font is unreadable".to_string());
    });
    result
}

/// Draws with `draw` into a temporary PNG beside `path`, then renames it
/// (the bitmap encoder picks the format from the extension, so the
/// temporary name keeps ".png").
fn write_png_atomically(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), String> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("plot");
    let tmp = path.with_file_name(format!(".{name}.tmp-{}.png", std::process::id()));
    let result = draw(&tmp)
        .map_err(|e| drystack::report(e.as_ref()))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(crate::msg));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("cannot write {}: {e}", path.display()));
    }
    Ok(())
}

/// One curve: a label and its values at t = 1, 2, ….
pub struct Curve<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Mean value at each step, t = 1 first.
    pub values: &'a [f64],
}

/// Draws `curves` against the step t into a PNG at `path` (800 × 500 px),
/// y from 0 to `y_max`, and writes it through a temporary file and a rename.
pub fn line_plot(
    path: &Path,
    title: &str,
    y_label: &str,
    y_max: f64,
    curves: &[Curve],
) -> Result<(), String> {
    register_fonts()?;
    let t_max = curves
        .iter()
        .map(|c| c.values.len())
        .max()
        .unwrap_or(1)
        .max(1);
    write_png_atomically(path, |tmp| {
        let root = BitMapBackend::new(tmp, (800, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(1f64..t_max as f64, 0f64..y_max)?;
        chart
            .configure_mesh()
            .x_desc("step t")
            .y_desc(y_label)
            .label_style(("sans-serif", 15))
            .draw()?;
        for (k, c) in curves.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    c.values
                        .iter()
                        .enumerate()
                        .map(|(t, &v)| ((t + 1) as f64, v)),
                    colour.stroke_width(2),
                ))?
                .label(c.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
        root.present()?;
        Ok(())
    })
}

/// The thesis's Figures 6 and 7: evaluation IoU_30 (left) and AD_30 (right)
/// against updates (or `x_desc`), with the baselines as horizontal lines, in one PNG
/// (1200 × 500 px) written through a temporary file and a rename.
pub fn learning_curve(
    path: &Path,
    points: &[(f64, f64, f64)],
    baselines: &[(&str, f64, f64)],
    x_desc: &str,
) -> Result<(), String> {
    register_fonts()?;
    let x_max = points.iter().map(|p| p.0).fold(1.0, f64::max);
    write_png_atomically(path, |tmp| {
        let root = BitMapBackend::new(tmp, (1200, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, 2));
        for (k, panel) in panels.iter().enumerate() {
            let (title, y_max) = if k == 0 {
                ("evaluation IoU_30", 0.5)
            } else {
                ("evaluation AD_30", 1.0)
            };
            let pick = |p: &(f64, f64, f64)| if k == 0 { p.1 } else { p.2 };
            let mut chart = ChartBuilder::on(panel)
                .caption(title, ("sans-serif", 22))
                .margin(14)
                .x_label_area_size(44)
                .y_label_area_size(56)
                .build_cartesian_2d(0f64..x_max, 0f64..y_max)?;
            chart
                .configure_mesh()
                .x_desc(x_desc)
                .y_desc(if k == 0 { "IoU_30" } else { "AD_30" })
                .label_style(("sans-serif", 14))
                .draw()?;
            let colour = COLOURS[0];
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (p.0, pick(p))),
                    colour.stroke_width(2),
                ))?
                .label("learned (greedy)")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart.draw_series(
                points
                    .iter()
                    .map(|p| Circle::new((p.0, pick(p)), 3, colour.filled())),
            )?;
            for (b, (label, iou, ad)) in baselines.iter().enumerate() {
                let c = COLOURS[(b + 1) % COLOURS.len()];
                let v = if k == 0 { *iou } else { *ad };
                chart
                    .draw_series(LineSeries::new([(0.0, v), (x_max, v)], c.stroke_width(1)))?
                    .label(*label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(1))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .position(SeriesLabelPosition::LowerRight)
                .draw()?;
        }
        root.present()?;
        Ok(())
    })
}

/// A point of [`tradeoff_plot`]: median decision time (s), IoU_30, AD_30, k.
pub type TradeoffPoint = (f64, f64, f64, usize);

/// Quality against time: IoU_30 (left) and AD_30 (right) against the median
/// decision time (s, log scale), one line per series of (time, IoU, AD, k)
/// points, each point labelled with its k; one PNG (1200 × 500 px).
pub fn tradeoff_plot(path: &Path, series: &[(String, Vec<TradeoffPoint>)]) -> Result<(), String> {
    register_fonts()?;
    let all = series.iter().flat_map(|s| s.1.iter());
    let (lo, hi) = all.fold((f64::INFINITY, 0f64), |(lo, hi), p| {
        (lo.min(p.0), hi.max(p.0))
    });
    let (lo, hi) = if lo.is_finite() && hi > 0.0 {
        (lo / 1.5, hi * 1.5)
    } else {
        (0.01, 10.0)
    };
    let y_range = |k: usize| {
        let vals: Vec<f64> = series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| if k == 0 { p.1 } else { p.2 }))
            .collect();
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() && hi.is_finite() {
            let pad = ((hi - lo) * 0.15).max(0.005);
            (lo - pad)..(hi + pad)
        } else {
            0.0..1.0
        }
    };
    write_png_atomically(path, |tmp| {
        let root = BitMapBackend::new(tmp, (1200, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, 2));
        for (k, panel) in panels.iter().enumerate() {
            let title = if k == 0 { "IoU_30" } else { "AD_30" };
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("{title} against decision time"), ("sans-serif", 22))
                .margin(14)
                .x_label_area_size(44)
                .y_label_area_size(60)
                .build_cartesian_2d((lo..hi).log_scale(), y_range(k))?;
            chart
                .configure_mesh()
                .x_desc("median decision time, s")
                .x_label_formatter(&|x| format!("{x:.2}"))
                .y_desc(title)
                .label_style(("sans-serif", 14))
                .draw()?;
            for (s, (label, pts)) in series.iter().enumerate() {
                let colour = COLOURS[s % COLOURS.len()];
                let pick = move |p: &TradeoffPoint| (p.0, if k == 0 { p.1 } else { p.2 });
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().map(pick),
                        colour.stroke_width(2),
                    ))?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                chart.draw_series(pts.iter().map(|p| {
                    EmptyElement::at(pick(p))
                        + Circle::new((0, 0), 4, colour.filled())
                        + Text::new(format!("k={}", p.3), (6, -14), ("sans-serif", 13))
                }))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::LowerRight)
                .draw()?;
        }
        root.present()?;
        Ok(())
    })
}

/// A point of [`band_plot`]: x, then IoU_30 and its standard error, then
/// AD_30 and its standard error.
pub type BandPoint = (f64, f64, f64, f64, f64);

/// IoU_30 (left) and AD_30 (right) against `x_label`, one line per series
/// with a band of ± one standard error around it; one PNG (1200 × 500 px).
pub fn band_plot(
    path: &Path,
    x_label: &str,
    series: &[(String, Vec<BandPoint>)],
) -> Result<(), String> {
    register_fonts()?;
    let xs = series.iter().flat_map(|s| s.1.iter().map(|p| p.0));
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
        (lo.min(x), hi.max(x))
    });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let y_range = |k: usize| {
        let vals: Vec<f64> = series
            .iter()
            .flat_map(|s| {
                s.1.iter().flat_map(move |p| {
                    let (m, e) = if k == 0 { (p.1, p.2) } else { (p.3, p.4) };
                    [m - e, m + e]
                })
            })
            .collect();
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() && hi.is_finite() {
            let pad = ((hi - lo) * 0.1).max(0.005);
            (lo - pad)..(hi + pad)
        } else {
            0.0..1.0
        }
    };
    write_png_atomically(path, |tmp| {
        let root = BitMapBackend::new(tmp, (1200, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, 2));
        for (k, panel) in panels.iter().enumerate() {
            let title = if k == 0 { "IoU_30" } else { "AD_30" };
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{title} against the placement error"),
                    ("sans-serif", 22),
                )
                .margin(14)
                .x_label_area_size(44)
                .y_label_area_size(60)
                .build_cartesian_2d(lo..hi, y_range(k))?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(title)
                .label_style(("sans-serif", 14))
                .draw()?;
            for (s, (label, pts)) in series.iter().enumerate() {
                let colour = COLOURS[s % COLOURS.len()];
                let pick = move |p: &BandPoint| if k == 0 { (p.1, p.2) } else { (p.3, p.4) };
                let mut band: Vec<(f64, f64)> =
                    pts.iter().map(|p| (p.0, pick(p).0 + pick(p).1)).collect();
                band.extend(pts.iter().rev().map(|p| (p.0, pick(p).0 - pick(p).1)));
                chart.draw_series(std::iter::once(Polygon::new(
                    band,
                    colour.mix(0.18).filled(),
                )))?;
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().map(|p| (p.0, pick(p).0)),
                        colour.stroke_width(2),
                    ))?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                chart.draw_series(
                    pts.iter()
                        .map(|p| Circle::new((p.0, pick(p).0), 4, colour.filled())),
                )?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::LowerLeft)
                .draw()?;
        }
        root.present()?;
        Ok(())
    })
}
