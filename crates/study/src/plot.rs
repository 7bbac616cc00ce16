//! Learning curves: per table and model, success rate and reward per episode against training
//! episodes, one line per reward (the mean over seeds) with a band of ±1 population standard
//! deviation, as PNG and SVG. Each run's log is linearly interpolated at every logged episode
//! count that all runs of the cell cover.
//!
//! Text is drawn with DejaVu Sans, compiled in (the `dejavu` crate), so no system font is
//! needed. [`mean_band`], [`fmt_count`] and [`COLORS`] are shared with `objnav plot`.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::runs::Run;
use crate::study::{Table, model_label};
use crate::{Error, Result};

/// A curve: a label, the mean and the band (x, lo, hi).
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// The reward column and seed count.
    pub label: String,
    /// Mean over seeds.
    pub mean: Vec<(f64, f64)>,
    /// Mean ± std.
    pub band: Vec<(f64, f64, f64)>,
}

/// The value of a piecewise-linear series at `x` (clamped to its ends).
pub fn interpolate(s: &[(f64, f64)], x: f64) -> f64 {
    let i = s.partition_point(|p| p.0 < x);
    match (i.checked_sub(1).map(|j| s[j]), s.get(i)) {
        (_, Some(&(x1, y1))) if x1 <= x => y1,
        (Some((x0, y0)), Some(&(x1, y1))) => y0 + (y1 - y0) * (x - x0) / (x1 - x0),
        (Some((_, y0)), None) => y0,
        (None, Some(&(_, y1))) => y1,
        (None, None) => f64::NAN,
    }
}

/// A mean line and its band `(x, lo, hi)`.
pub type MeanBand = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);

/// The band drawn around a mean of several runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spread {
    /// From the lowest run to the highest.
    MinMax,
    /// Mean ± one population standard deviation.
    Std,
}

/// The mean and band of several series over the episodes they all cover, each linearly
/// interpolated at every x any of them logged there; `None` without overlap or without
/// series.
pub fn mean_band(series: &[Vec<(f64, f64)>], spread: Spread) -> Option<MeanBand> {
    if series.is_empty() || series.iter().any(Vec::is_empty) {
        return None;
    }
    let lo = series
        .iter()
        .map(|s| s[0].0)
        .fold(f64::NEG_INFINITY, f64::max);
    let hi = series
        .iter()
        .map(|s| s[s.len() - 1].0)
        .fold(f64::INFINITY, f64::min);
    if lo > hi {
        return None;
    }
    let mut xs: Vec<f64> = series
        .iter()
        .flatten()
        .map(|p| p.0)
        .filter(|&x| x >= lo && x <= hi)
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let mut mean = Vec::with_capacity(xs.len());
    let mut band = Vec::with_capacity(xs.len());
    for x in xs {
        let ys: Vec<f64> = series.iter().map(|s| interpolate(s, x)).collect();
        let n = ys.len() as f64;
        let m = ys.iter().sum::<f64>() / n;
        let (a, b) = match spread {
            Spread::MinMax => (
                ys.iter().copied().fold(f64::INFINITY, f64::min),
                ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
            Spread::Std => {
                let sd = (ys.iter().map(|y| (y - m).powi(2)).sum::<f64>() / n).sqrt();
                (m - sd, m + sd)
            }
        };
        mean.push((x, m));
        band.push((x, a, b));
    }
    Some((mean, band))
}

/// The curves of one model of a table for one quantity; cells without logs are left out.
pub fn curves(
    t: &Table,
    runs: &[Run],
    model: &str,
    value: fn(&crate::views::LogPoint) -> f64,
) -> Vec<Curve> {
    let mut out = Vec::new();
    for column in &t.columns {
        let Some(cell) = t.cell(model, column) else {
            continue;
        };
        let series: Vec<Vec<(f64, f64)>> = cell
            .runs
            .iter()
            .map(|&i| {
                runs[i]
                    .log
                    .iter()
                    .map(|p| (p.episodes as f64, value(p)))
                    .collect()
            })
            .filter(|s: &Vec<(f64, f64)>| !s.is_empty())
            .collect();
        if let Some((mean, band)) = mean_band(&series, Spread::Std) {
            out.push(Curve {
                label: format!("{} (n={})", column.label(), series.len()),
                mean,
                band,
            });
        }
    }
    out
}

/// `12000` as `12k`, `1500000` as `1.5M`, `250` as `250`.
pub fn fmt_count(x: f64) -> String {
    let (v, unit) = match x.abs() {
        a if a >= 1e6 => (x / 1e6, "M"),
        a if a >= 1e3 => (x / 1e3, "k"),
        _ => (x, ""),
    };
    let t = format!("{v:.1}");
    format!("{}{unit}", t.strip_suffix(".0").unwrap_or(&t))
}

/// The tab10 palette.
pub const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// A padded axis range over the finite `values`: 5 % of the span on each side; a flat series
/// gets a frame of ±10 % of its value, or ±1 around zero (a term a run never pays); no finite
/// value gives `(0, 1)`. Shared by `objnav report` and `objnav plot`.
pub fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = if hi - lo > 1e-9 * hi.abs().max(lo.abs()) {
        0.05 * (hi - lo)
    } else if lo == 0.0 {
        1.0
    } else {
        0.1 * lo.abs()
    };
    (lo - pad, hi + pad)
}

type Panel<'a> = (&'a str, &'a [Curve], Option<(f64, f64)>);

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel<'_>],
) -> std::result::Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(e)?;
    let areas = root.split_evenly((1, panels.len()));
    for (area, (y_label, curves, fixed)) in areas.iter().zip(panels) {
        let (x0, x1) = range(curves.iter().flat_map(|c| c.mean.iter().map(|p| p.0)));
        let (y0, y1) = fixed.unwrap_or_else(|| {
            range(
                curves
                    .iter()
                    .flat_map(|c| c.band.iter().flat_map(|b| [b.1, b.2])),
            )
        });
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x0.max(0.0)..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("training episodes")
            .x_label_formatter(&|x| fmt_count(*x))
            .y_desc(*y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()
            .map_err(e)?;
        for (k, c) in curves.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            let mut outline: Vec<(f64, f64)> = c.band.iter().map(|b| (b.0, b.2)).collect();
            outline.extend(c.band.iter().rev().map(|b| (b.0, b.1)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    color.mix(0.18).filled(),
                )))
                .map_err(e)?;
            chart
                .draw_series(LineSeries::new(
                    c.mean.iter().copied(),
                    color.stroke_width(3),
                ))
                .map_err(e)?
                .label(c.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font always loads; if it did not, plotters would report the text error.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Writes `<out>/<stem>.png` and `.svg`: success rate (%) and reward per episode of one model
/// of a table. Returns the files written; none when no cell of the model has a log.
///
/// # Errors
/// [`Error::Plot`] or [`Error::Io`] naming the file.
pub fn learning_curves(
    t: &Table,
    runs: &[Run],
    model: &str,
    out: &Path,
    stem: &str,
) -> Result<Vec<PathBuf>> {
    let sr = curves(t, runs, model, |p| 100.0 * p.success);
    let reward = curves(t, runs, model, |p| p.reward);
    if sr.is_empty() {
        return Ok(Vec::new());
    }
    register_font();
    let title = format!("{}: {}", model_label(model), t.title());
    let panels: [Panel<'_>; 2] = [
        ("success rate (%)", &sr, Some((0.0, 100.0))),
        ("reward per episode", &reward, None),
    ];
    let (w, h) = (1400u32, 560u32);
    let png = out.join(format!("{stem}.png"));
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    draw(
        BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area(),
        &title,
        &panels,
    )
    .map_err(|reason| Error::Plot {
        path: png.clone(),
        reason,
    })?;
    let mut bytes = Vec::new();
    image::RgbImage::from_raw(w, h, buf)
        .expect("the buffer holds w × h RGB pixels")
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::Plot {
            path: png.clone(),
            reason: e.to_string(),
        })?;
    scene_core::temp::write_atomic(&png, &bytes).map_err(Error::io(&png))?;
    let svg = out.join(format!("{stem}.svg"));
    let mut text = String::new();
    draw(
        SVGBackend::with_string(&mut text, (w, h)).into_drawing_area(),
        &title,
        &panels,
    )
    .map_err(|reason| Error::Plot {
        path: svg.clone(),
        reason,
    })?;
    scene_core::temp::write_atomic(&svg, text.as_bytes()).map_err(Error::io(&svg))?;
    Ok(vec![png, svg])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runs::Found;
    use crate::study::build;
    use crate::study::tests::run;
    use crate::views::LogPoint;

    #[test]
    fn axis_ranges_pad_the_span_and_frame_a_flat_series() {
        let close = |a: (f64, f64), b: (f64, f64)| {
            assert!(
                (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12,
                "{a:?} {b:?}"
            );
        };
        close(range([0.0, 10.0].into_iter()), (-0.5, 10.5));
        close(range([0.0, 0.0].into_iter()), (-1.0, 1.0));
        // A near-flat non-zero series is framed by its size, not by its tiny span.
        close(range([2.0, 2.0 + 1e-12].into_iter()), (1.8, 2.2 + 1e-12));
        close(range([f64::NAN].into_iter()), (0.0, 1.0));
        close(range(std::iter::empty()), (0.0, 1.0));
    }

    #[test]
    fn bands_cover_the_common_episodes() {
        let a = vec![(0.0, 0.0), (10.0, 10.0)];
        let b = vec![(0.0, 2.0), (5.0, 2.0), (20.0, 2.0)];
        let (m, band) = mean_band(&[a.clone(), b.clone()], Spread::Std).unwrap();
        assert_eq!(m.iter().map(|p| p.0).collect::<Vec<_>>(), [0.0, 5.0, 10.0]);
        assert!((m[1].1 - 3.5).abs() < 1e-12);
        assert!((band[1].1 - 2.0).abs() < 1e-12 && (band[1].2 - 5.0).abs() < 1e-12);
        let (_, range) = mean_band(&[a, b], Spread::MinMax).unwrap();
        assert!((range[1].1 - 2.0).abs() < 1e-12 && (range[1].2 - 5.0).abs() < 1e-12);
        assert!(mean_band(&[vec![(0.0, 1.0)], vec![(5.0, 1.0)]], Spread::Std).is_none());
        assert!(mean_band(&[], Spread::MinMax).is_none());
        assert_eq!(fmt_count(4000.0), "4k");
        assert_eq!(fmt_count(1_500_000.0), "1.5M");
        assert_eq!(fmt_count(250.0), "250");
    }

    #[test]
    fn figures_are_written_as_png_and_svg() {
        let mut runs = Vec::new();
        for seed in 1..=2 {
            let mut r = run("gcn", "kind = \"binary\"", seed, 0.3, "");
            r.log = (1..=4)
                .map(|k| LogPoint {
                    episodes: 100 * k,
                    success: 0.1 * k as f64 + 0.01 * seed as f64,
                    reward: k as f64,
                })
                .collect();
            runs.push(r);
        }
        let s = build(Found {
            runs,
            ..Found::default()
        });
        let dir = tempfile::tempdir().unwrap();
        let files = learning_curves(&s.tables[0], &s.runs, "gcn", dir.path(), "curves").unwrap();
        assert_eq!(files.len(), 2);
        assert_eq!(&std::fs::read(&files[0]).unwrap()[1..4], b"PNG");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("r_bin (n=2)"), "the legend names the reward");
        assert!(
            learning_curves(&s.tables[0], &s.runs, "savn", dir.path(), "none")
                .unwrap()
                .is_empty()
        );
    }
}
