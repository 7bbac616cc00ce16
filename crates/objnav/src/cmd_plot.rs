//! `objnav plot`: learning curves of training runs, against episodes, as PNG and SVG.
//!
//! One figure per quantity (success rate, reward terms, episode length, entropy, losses,
//! gradient norm), one line per run. Runs that share a name once a seed suffix is stripped
//! (`x-seed1`, `x_seed-2`, `x_s3`, …), or whose `config.toml` is the same apart from
//! `train.seed`, form a group drawn as its mean with a band (min–max, or ±1 standard deviation
//! with `--band std`) over thin lines for its runs.
//!
//! Text is drawn with DejaVu Sans, compiled in (the `dejavu` crate) and registered with
//! plotters' ab_glyph font backend, so no system font is needed.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use study::plot::{COLORS, Spread, fmt_count};
use trainer::train::LogLine;

/// Arguments of `objnav plot`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Run folders (each with its train.jsonl; config.toml is used to group seeds).
    #[arg(required = true, num_args = 1..)]
    runs: Vec<PathBuf>,
    /// Folder to write the figures into (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// The band drawn around a group's mean: minmax (the runs' range) or std (±1 population
    /// standard deviation).
    #[arg(long, value_enum, default_value_t = Band::MinMax)]
    band: Band,
    /// Draw every run on its own, never a group's mean.
    #[arg(long)]
    no_group: bool,
}

impl Args {
    /// The curves of one run, written into `out`.
    pub(crate) fn of_run(run: PathBuf, out: PathBuf) -> Args {
        Args {
            runs: vec![run],
            out,
            band: Band::MinMax,
            no_group: false,
        }
    }
}

/// The band around a group's mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Band {
    /// From the lowest to the highest run.
    #[value(name = "minmax")]
    MinMax,
    /// Mean ± one population standard deviation.
    Std,
}

/// One run folder's log.
struct Run {
    /// The folder's name.
    name: String,
    /// The name without its seed suffix.
    base: String,
    /// `config.toml` without `train.seed`, where the folder has one that parses.
    config: Option<toml::Table>,
    /// The log, ordered by episodes.
    lines: Vec<LogLine>,
}

/// One plotted quantity.
struct Panel {
    title: &'static str,
    y_label: &'static str,
    value: fn(&LogLine) -> f64,
    /// A fixed y range (success rate in %).
    y_range: Option<(f64, f64)>,
}

/// One output picture: a title and a grid of panels.
struct Figure {
    file: &'static str,
    title: &'static str,
    grid: (usize, usize),
    size: (u32, u32),
    panels: Vec<Panel>,
}

fn panel(title: &'static str, y_label: &'static str, value: fn(&LogLine) -> f64) -> Panel {
    Panel {
        title,
        y_label,
        value,
        y_range: None,
    }
}

fn figures() -> Vec<Figure> {
    let single = (1, 1);
    let size = (1000, 620);
    vec![
        Figure {
            file: "success",
            title: "Success rate",
            grid: single,
            size,
            panels: vec![Panel {
                y_range: Some((0.0, 100.0)),
                ..panel("", "success rate (%)", |l| 100.0 * l.success)
            }],
        },
        Figure {
            file: "reward_terms",
            title: "Reward per episode, by term",
            grid: (2, 3),
            size: (1500, 900),
            panels: vec![
                panel("return (all terms)", "reward per episode", |l| l.reward),
                panel("step penalty", "reward per episode", |l| {
                    l.terms.step_penalty
                }),
                panel("success", "reward per episode", |l| l.terms.success),
                panel("partial: target", "reward per episode", |l| {
                    l.terms.partial_target
                }),
                panel("partial: parents", "reward per episode", |l| {
                    l.terms.partial_parents
                }),
                panel("shaping", "reward per episode", |l| l.terms.shaping),
            ],
        },
        Figure {
            file: "length",
            title: "Episode length",
            grid: single,
            size,
            panels: vec![panel("", "actions per episode", |l| l.length)],
        },
        Figure {
            file: "entropy",
            title: "Policy entropy",
            grid: single,
            size,
            panels: vec![panel("", "entropy per step (nats)", |l| l.entropy)],
        },
        Figure {
            file: "losses",
            title: "Losses (mean per update)",
            grid: (1, 3),
            size: (1500, 520),
            panels: vec![
                panel("total", "loss", |l| l.loss),
                panel("policy", "loss", |l| l.policy_loss),
                panel("value", "loss", |l| l.value_loss),
            ],
        },
        Figure {
            file: "grad_norm",
            title: "Gradient norm before clipping",
            grid: single,
            size,
            panels: vec![panel("", "global L2 norm", |l| l.grad_norm)],
        },
    ]
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| anyhow!("the embedded DejaVu Sans font does not load"))?;
    let runs = args
        .runs
        .iter()
        .map(|d| load_run(d))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let groups = if args.no_group {
        (0..runs.len()).map(|i| vec![i]).collect()
    } else {
        group(&runs)
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut stdout = std::io::stdout().lock();
    for fig in figures() {
        let curves: Vec<Vec<Curve>> = fig
            .panels
            .iter()
            .map(|p| curves(&runs, &groups, p.value, args.band))
            .collect();
        let (w, h) = fig.size;
        let png = args.out.join(format!("{}.png", fig.file));
        let mut buf = vec![0u8; w as usize * h as usize * 3];
        draw(
            BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area(),
            &fig,
            &curves,
        )
        .with_context(|| format!("cannot draw {}", png.display()))?;
        write_png(&png, &buf, (w, h)).with_context(|| format!("cannot write {}", png.display()))?;
        let svg = args.out.join(format!("{}.svg", fig.file));
        let mut text = String::new();
        draw(
            SVGBackend::with_string(&mut text, (w, h)).into_drawing_area(),
            &fig,
            &curves,
        )
        .with_context(|| format!("cannot draw {}", svg.display()))?;
        scene_core::temp::write_atomic(&svg, text.as_bytes())
            .with_context(|| format!("cannot write {}", svg.display()))?;
        writeln!(stdout, "wrote {} and {}", png.display(), svg.display())?;
    }
    Ok(())
}

/// Writes an RGB buffer as a PNG, compressed hard (the curves' flat colours shrink well).
fn write_png(path: &Path, rgb: &[u8], (w, h): (u32, u32)) -> anyhow::Result<()> {
    use image::ImageEncoder as _;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive)
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)?;
    scene_core::temp::write_atomic(path, &bytes)?;
    Ok(())
}

/// Reads a run folder's `train.jsonl` (every line must parse; errors name the file and line)
/// and its `config.toml`, if any.
fn load_run(dir: &Path) -> anyhow::Result<Run> {
    let path = dir.join("train.jsonl");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let l: LogLine = serde_json::from_str(line)
            .map_err(|e| anyhow!("{}:{}: not a training log line: {e}", path.display(), i + 1))?;
        lines.push(l);
    }
    if lines.is_empty() {
        bail!("{}: no log lines yet", path.display());
    }
    lines.sort_by_key(|l| l.episodes);
    let name = folder_name(dir);
    let base = match strip_seed(&name) {
        Some(b) => b.to_owned(),
        // A folder named only by its seed (`runs/x/seed-1`): its parent names the runs.
        None => std::fs::canonicalize(dir)
            .ok()
            .and_then(|p| p.parent().map(folder_name))
            .unwrap_or_else(|| name.clone()),
    };
    let config = std::fs::read_to_string(dir.join("config.toml"))
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .map(|mut t| {
            if let Some(toml::Value::Table(train)) = t.get_mut("train") {
                train.remove("seed");
            }
            t
        });
    Ok(Run {
        name,
        base,
        config,
        lines,
    })
}

fn folder_name(dir: &Path) -> String {
    let named = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned());
    named(dir)
        .or_else(|| std::fs::canonicalize(dir).ok().and_then(|p| named(&p)))
        .unwrap_or_else(|| dir.display().to_string())
}

/// The folder name without a seed suffix (`-seed<N>`, `seed-<N>`, `_seed<N>`, `_s<N>`, `-s<N>`),
/// `None` when nothing is left; the name itself when it has no such suffix.
fn strip_seed(name: &str) -> Option<&str> {
    let head = name.trim_end_matches(|c: char| c.is_ascii_digit());
    if head.len() == name.len() {
        return Some(name);
    }
    let base = ["seed-", "seed_", "seed", "_s", "-s"]
        .iter()
        .find_map(|s| head.strip_suffix(s))
        .map(|b| b.trim_end_matches(['-', '_']));
    match base {
        Some("") => None,
        Some(b) => Some(b),
        None => Some(name),
    }
}

/// Groups the runs (indices, in the order given): two runs are together when their names
/// without the seed suffix are equal or their configurations are equal apart from the seed.
fn group(runs: &[Run]) -> Vec<Vec<usize>> {
    let mut of: Vec<usize> = (0..runs.len()).collect();
    fn root(of: &mut [usize], mut i: usize) -> usize {
        while of[i] != i {
            of[i] = of[of[i]];
            i = of[i];
        }
        i
    }
    for i in 0..runs.len() {
        for j in 0..i {
            let same_config = runs[i].config.is_some() && runs[i].config == runs[j].config;
            if runs[i].base == runs[j].base || same_config {
                let (a, b) = (root(&mut of, i), root(&mut of, j));
                of[a.max(b)] = a.min(b);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut index_of = vec![usize::MAX; runs.len()];
    for i in 0..runs.len() {
        let r = root(&mut of, i);
        if index_of[r] == usize::MAX {
            index_of[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[index_of[r]].push(i);
    }
    groups
}

/// What a panel draws for one group: its runs' lines and, for a group of several, the mean and
/// band.
struct Curve {
    label: String,
    color: RGBColor,
    runs: Vec<Vec<(f64, f64)>>,
    mean: Option<Mean>,
}

struct Mean {
    line: Vec<(f64, f64)>,
    band: Vec<(f64, f64, f64)>,
}

fn curves(
    runs: &[Run],
    groups: &[Vec<usize>],
    value: fn(&LogLine) -> f64,
    band: Band,
) -> Vec<Curve> {
    groups
        .iter()
        .enumerate()
        .map(|(g, members)| {
            let series: Vec<Vec<(f64, f64)>> = members
                .iter()
                .map(|&i| {
                    runs[i]
                        .lines
                        .iter()
                        .map(|l| (l.episodes as f64, value(l)))
                        .filter(|(_, y)| y.is_finite())
                        .collect()
                })
                .collect();
            let color = COLORS[g % COLORS.len()];
            let mean = (series.len() > 1)
                .then(|| mean_band(&series, band))
                .flatten();
            let label = if members.len() == 1 {
                runs[members[0]].name.clone()
            } else {
                let mut names: Vec<&str> = members.iter().map(|&i| runs[i].base.as_str()).collect();
                names.dedup();
                let how = match band {
                    Band::MinMax => "band min–max",
                    Band::Std => "band ±1 std",
                };
                match mean {
                    Some(_) => format!(
                        "{}: mean of {} runs, {how}",
                        names.join(" + "),
                        members.len()
                    ),
                    None => format!(
                        "{}: {} runs (no common episodes)",
                        names.join(" + "),
                        members.len()
                    ),
                }
            };
            Curve {
                label,
                color,
                runs: series,
                mean,
            }
        })
        .collect()
}

/// The mean and band of several runs over the episodes they all cover, each run linearly
/// interpolated at every logged episode count of any of them; `None` without overlap
/// (`study::plot::mean_band`, shared with `objnav report`).
fn mean_band(series: &[Vec<(f64, f64)>], band: Band) -> Option<Mean> {
    let spread = match band {
        Band::MinMax => Spread::MinMax,
        Band::Std => Spread::Std,
    };
    study::plot::mean_band(series, spread).map(|(line, band)| Mean { line, band })
}

/// An axis value, short: `0.25`, `-0.05`, `100`, `1.2k`, `2.5e-7`.
fn fmt_value(y: f64) -> String {
    if y.abs() >= 1e4 {
        return fmt_count(y);
    }
    if y != 0.0 && y.abs() < 1e-3 {
        return format!("{y:.1e}");
    }
    let t = format!("{y:.3}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".to_owned()
    } else {
        t.to_owned()
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
    curves: &[Vec<Curve>],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(fig.title, ("sans-serif", 30))?;
    let areas = root.split_evenly(fig.grid);
    let many = fig.panels.len() > 1;
    for (k, ((area, p), curves)) in areas.iter().zip(&fig.panels).zip(curves).enumerate() {
        let points = || curves.iter().flat_map(|c| c.runs.iter().flatten());
        let (x0, x1) = study::plot::range(points().map(|p| p.0));
        let (x0, x1) = (x0.max(0.0), x1);
        let (y0, y1) = p.y_range.unwrap_or_else(|| {
            study::plot::range(
                points().map(|p| p.1).chain(
                    curves
                        .iter()
                        .filter_map(|c| c.mean.as_ref())
                        .flat_map(|m| m.band.iter().flat_map(|b| [b.1, b.2])),
                ),
            )
        });
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(80);
        if !p.title.is_empty() {
            builder.caption(p.title, ("sans-serif", 22));
        }
        let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("episodes")
            .y_desc(p.y_label)
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|x| fmt_count(*x))
            .y_label_formatter(&|y| fmt_value(*y))
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()?;
        for c in curves {
            let color = c.color;
            if let Some(m) = &c.mean {
                let mut outline: Vec<(f64, f64)> = m.band.iter().map(|b| (b.0, b.2)).collect();
                outline.extend(m.band.iter().rev().map(|b| (b.0, b.1)));
                chart.draw_series(std::iter::once(Polygon::new(
                    outline,
                    color.mix(0.18).filled(),
                )))?;
            }
            let labelled = c.mean.is_none();
            for (i, s) in c.runs.iter().enumerate() {
                let style = if labelled {
                    color.stroke_width(3)
                } else {
                    color.mix(0.45).stroke_width(1)
                };
                if s.len() == 1 {
                    chart.draw_series(s.iter().map(|&p| Circle::new(p, 4, style.filled())))?;
                }
                let anno = chart.draw_series(LineSeries::new(s.iter().copied(), style))?;
                if labelled && i == 0 {
                    anno.label(c.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                    });
                }
            }
            if let Some(m) = &c.mean {
                chart
                    .draw_series(LineSeries::new(
                        m.line.iter().copied(),
                        color.stroke_width(3),
                    ))?
                    .label(c.label.as_str())
                    .legend(move |c| {
                        EmptyElement::at(c)
                            + Rectangle::new([(0, -6), (24, 6)], color.mix(0.18).filled())
                            + PathElement::new(vec![(0, 0), (24, 0)], color.stroke_width(3))
                    });
            }
        }
        if !many || k == 0 {
            chart
                .configure_series_labels()
                .position(legend_position(curves, y0, y1))
                .margin(12)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font(("sans-serif", 16))
                .draw()?;
        }
    }
    root.present()?;
    Ok(())
}

/// Lower right when the curves end in the upper half of the panel, upper right otherwise.
fn legend_position(curves: &[Curve], y0: f64, y1: f64) -> SeriesLabelPosition {
    let ends: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.runs.iter().filter_map(|s| s.last().map(|p| p.1)))
        .collect();
    let mean = ends.iter().sum::<f64>() / ends.len().max(1) as f64;
    if mean > 0.5 * (y0 + y1) {
        SeriesLabelPosition::LowerRight
    } else {
        SeriesLabelPosition::UpperRight
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_suffixes_are_stripped() {
        assert_eq!(strip_seed("quick-seed1"), Some("quick"));
        assert_eq!(strip_seed("quick-seed-12"), Some("quick"));
        assert_eq!(strip_seed("quick_seed_3"), Some("quick"));
        assert_eq!(strip_seed("depth_s4"), Some("depth"));
        assert_eq!(strip_seed("depth-s4"), Some("depth"));
        assert_eq!(strip_seed("seed-1"), None);
        assert_eq!(strip_seed("quick"), Some("quick"));
        assert_eq!(strip_seed("a3c2"), Some("a3c2"));
    }

    #[test]
    fn means_interpolate_over_the_common_episodes() {
        let a = vec![(0.0, 0.0), (10.0, 10.0)];
        let b = vec![(0.0, 2.0), (5.0, 2.0), (20.0, 2.0)];
        let m = mean_band(&[a, b], Band::MinMax).unwrap();
        let xs: Vec<f64> = m.line.iter().map(|p| p.0).collect();
        assert_eq!(xs, vec![0.0, 5.0, 10.0]);
        assert!((m.line[1].1 - 3.5).abs() < 1e-12);
        assert!((m.band[1].1 - 2.0).abs() < 1e-12 && (m.band[1].2 - 5.0).abs() < 1e-12);
        assert!(mean_band(&[vec![(0.0, 1.0)], vec![(5.0, 1.0)]], Band::Std).is_none());
    }

    #[test]
    fn counts_are_short() {
        assert_eq!(fmt_count(4000.0), "4k");
        assert_eq!(fmt_count(1_500_000.0), "1.5M");
        assert_eq!(fmt_count(250.0), "250");
        assert_eq!(fmt_value(100.0), "100");
        assert_eq!(fmt_value(-0.05), "-0.05");
        assert_eq!(fmt_value(2.5e-7), "2.5e-7");
        assert_eq!(fmt_value(-0.0), "0");
    }
}
