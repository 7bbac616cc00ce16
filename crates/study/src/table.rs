//! Tables 1 and 2 in the paper's layout (Markdown, LaTeX, CSV) and the per-room tables.
//!
//! Rows are models, then the random and oracle policies; columns are the rewards of the
//! table at `L ≥ 1`, then at `L ≥ 5`. A cell is `mean (std)` in %, the population standard
//! deviation over seeds. A cell whose seed count differs from the table's most common count
//! carries `n=K` (Markdown `<sup>n=K</sup>`, LaTeX `$^{n=K}$`); the caption states the common
//! count. A cell whose selection differs from the table's most common one carries its label
//! (`<sub>last</sub>`). Within each row and L block the best mean, as displayed (one
//! decimal), is bold, ties all bold; the baselines are never bold.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use nav_env::metrics::MeanStd;
use scene_core::RoomType;

use crate::paper;
use crate::runs::BaselineResult;
use crate::study::{Bucket, Cell, Metric, Table, model_label, values_of};

/// The displayed number: one decimal.
fn round1(x: f64) -> f64 {
    (x * 10.0).round() / 10.0
}

/// For each value, whether it is the best (highest as displayed); ties all best; `None`s
/// never.
pub fn best_mask(values: &[Option<f64>]) -> Vec<bool> {
    let best = values
        .iter()
        .flatten()
        .map(|&v| round1(v))
        .fold(f64::NEG_INFINITY, f64::max);
    values
        .iter()
        .map(|v| v.is_some_and(|v| (round1(v) - best).abs() < 1e-9))
        .collect()
}

/// `33.1 (0.8)`.
pub fn mean_std(m: &MeanStd) -> String {
    format!("{:.1} ({:.1})", m.mean, m.std)
}

/// The table number of a metric: SR is Table 1, SPL Table 2.
pub fn table_number(metric: Metric) -> usize {
    match metric {
        Metric::Sr => 1,
        Metric::Spl => 2,
    }
}

fn metric_title(metric: Metric) -> &'static str {
    match metric {
        Metric::Sr => "success rate (%)",
        Metric::Spl => "SPL (%)",
    }
}

/// One displayed cell.
#[derive(Debug, Clone, PartialEq)]
struct Shown {
    stats: MeanStd,
    /// `n=K` when it differs from the table's common count.
    n_mark: Option<usize>,
    /// The selection label when it differs from the table's common one.
    selection_mark: Option<String>,
    bold: bool,
}

/// One row of a rendered table.
struct Row {
    label: String,
    cells: Vec<Option<Shown>>,
    baseline: bool,
}

/// The most common selection label of a table's cells.
pub fn common_selection(t: &Table) -> String {
    let mut count: BTreeMap<String, usize> = BTreeMap::new();
    for c in t.cells.values() {
        *count.entry(c.selection()).or_default() += 1;
    }
    count
        .into_iter()
        .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
        .map_or_else(String::new, |(s, _)| s)
}

/// The baseline results matching a table's test episode sets: per policy, per set.
pub fn baselines_for<'a>(
    t: &Table,
    baselines: &'a [BaselineResult],
) -> Vec<(String, String, Option<&'a BaselineResult>)> {
    let sets = t.sets();
    let mut out = Vec::new();
    for policy in ["random", "oracle"] {
        for set in &sets {
            let b = baselines.iter().find(|b| {
                b.policy == policy
                    && ((!b.set_hash.is_empty() && &b.set_hash == set)
                        || (b.set_hash.is_empty() && &b.set_label == set))
            });
            out.push((policy.to_owned(), set.clone(), b));
        }
    }
    out
}

fn rows(t: &Table, metric: Metric, baselines: &[BaselineResult]) -> Vec<Row> {
    let common_n = t.common_seeds();
    let common_sel = common_selection(t);
    let mut out = Vec::new();
    for model in &t.models {
        let mut cells: Vec<Option<Shown>> = Vec::new();
        for bucket in Bucket::ALL {
            let block: Vec<Option<&Cell>> = t.columns.iter().map(|c| t.cell(model, c)).collect();
            let means: Vec<Option<f64>> = block
                .iter()
                .map(|c| c.map(|c| c.stats(metric, bucket).mean))
                .collect();
            let bold = best_mask(&means);
            for (c, b) in block.into_iter().zip(bold) {
                cells.push(c.map(|c| {
                    let sel = c.selection();
                    Shown {
                        stats: c.stats(metric, bucket),
                        n_mark: (c.runs.len() != common_n).then_some(c.runs.len()),
                        selection_mark: (sel != common_sel).then_some(sel),
                        bold: b,
                    }
                }));
            }
        }
        out.push(Row {
            label: model_label(model),
            cells,
            baseline: false,
        });
    }
    let sets = t.sets();
    for (policy, set, b) in baselines_for(t, baselines) {
        let label = if sets.len() > 1 {
            format!("{policy} (set {set})")
        } else {
            policy.clone()
        };
        let cells = Bucket::ALL
            .iter()
            .flat_map(|&bucket| {
                t.columns.iter().map(move |_| {
                    b.map(|b| {
                        let v = values_of(&b.summary.all, &b.summary.long);
                        Shown {
                            stats: MeanStd {
                                mean: v[crate::study::value_index(metric, bucket)],
                                std: 0.0,
                                runs: 1,
                            },
                            n_mark: None,
                            selection_mark: None,
                            bold: false,
                        }
                    })
                })
            })
            .collect();
        out.push(Row {
            label,
            cells,
            baseline: true,
        });
    }
    out
}

/// A cell's number: the mean for a baseline row (one evaluation), mean (std) otherwise.
fn cell_text(s: &Shown, baseline: bool) -> String {
    if baseline {
        format!("{:.1}", s.stats.mean)
    } else {
        mean_std(&s.stats)
    }
}

fn md_cell(s: &Option<Shown>, baseline: bool) -> String {
    let Some(s) = s else {
        return "—".to_owned();
    };
    let mut text = cell_text(s, baseline);
    if s.bold {
        text = format!("**{text}**");
    }
    if let Some(n) = s.n_mark {
        let _ = write!(text, " <sup>n={n}</sup>");
    }
    if let Some(sel) = &s.selection_mark {
        let _ = write!(text, " <sub>{sel}</sub>");
    }
    text
}

fn header_md(t: &Table) -> String {
    let mut h = String::from("| model |");
    for bucket in Bucket::ALL {
        for (i, c) in t.columns.iter().enumerate() {
            if i == 0 {
                let _ = write!(h, " {} {} |", bucket.name(), c.label());
            } else {
                let _ = write!(h, " {} |", c.label());
            }
        }
    }
    h.push('\n');
    h.push_str("| --- |");
    for _ in 0..2 * t.columns.len() {
        h.push_str(" --- |");
    }
    h.push('\n');
    h
}

/// What the caption says of a table: seeds, selection, episode sets.
fn caption(t: &Table) -> String {
    let n = t.common_seeds();
    let counts = t.seed_counts();
    let mut s = format!(
        "Each cell: mean (std) in % over {n} seed{} (population std){}.",
        if n == 1 { "" } else { "s" },
        if counts.len() > 1 {
            "; a cell with another count is marked n=K"
        } else {
            ""
        }
    );
    let sels = t.selections();
    let common = common_selection(t);
    if sels.len() > 1 {
        let _ = write!(
            s,
            " Model selection: {common}, except the cells marked with their own."
        );
    } else {
        let _ = write!(s, " Model selection: {common}.");
    }
    let sets: Vec<String> = t.sets().into_iter().collect();
    if !sets.is_empty() {
        let _ = write!(s, " Test episode set(s): {}.", sets.join(", "));
    }
    s.push_str(" Bold: the best of each row within each L block (as displayed; ties all bold).");
    s
}

/// The paper's table of `metric` as Markdown.
pub fn paper_markdown(metric: Metric) -> String {
    let mut s = format!(
        "The paper's Table {} ({}; Madhavan, Pal, Christensen 2022, arXiv 2207.08021), mean (std) over {} seeds:\n\n",
        table_number(metric),
        metric_title(metric),
        paper::SEEDS
    );
    s.push_str("| model |");
    for bucket in Bucket::ALL {
        for (i, r) in paper::REWARDS.iter().enumerate() {
            if i == 0 {
                let _ = write!(s, " {} {r} |", bucket.name());
            } else {
                let _ = write!(s, " {r} |");
            }
        }
    }
    s.push_str("\n| --- |");
    for _ in 0..8 {
        s.push_str(" --- |");
    }
    s.push('\n');
    for model in paper::MODELS {
        let _ = write!(s, "| {} |", model_label(model));
        for bucket in Bucket::ALL {
            let vals: Vec<Option<(f64, f64)>> = paper::REWARDS
                .iter()
                .map(|r| paper::lookup(metric, model, r, bucket))
                .collect();
            let bold = best_mask(&vals.iter().map(|v| v.map(|v| v.0)).collect::<Vec<_>>());
            for (v, b) in vals.iter().zip(bold) {
                let text = v.map_or("—".to_owned(), |(m, sd)| format!("{m:.1} ({sd:.1})"));
                if b {
                    let _ = write!(s, " **{text}** |");
                } else {
                    let _ = write!(s, " {text} |");
                }
            }
        }
        s.push('\n');
    }
    s
}

/// One table of `metric` as Markdown: a heading, the caption, our table, notes on missing
/// baselines.
pub fn markdown(t: &Table, metric: Metric, baselines: &[BaselineResult]) -> String {
    let mut s = format!(
        "## Table {}: {}, {}\n\n{}\n\n",
        table_number(metric),
        metric_title(metric),
        t.title(),
        caption(t)
    );
    s.push_str(&header_md(t));
    for row in rows(t, metric, baselines) {
        let _ = write!(s, "| {} |", row.label);
        for c in &row.cells {
            let _ = write!(s, " {} |", md_cell(c, row.baseline));
        }
        s.push('\n');
    }
    s.push('\n');
    for (policy, set, b) in baselines_for(t, baselines) {
        if b.is_none() {
            let _ = writeln!(
                s,
                "- No {policy} result for episode set {set}: `objnav report --baselines` computes it (see docs/EXPERIMENTS.md, Reports).",
            );
        }
    }
    if t.sets().is_empty() {
        s.push_str("- The runs' results name no episode set, so no baseline can be matched.\n");
    }
    s
}

/// LaTeX special characters escaped.
pub fn tex_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '_' | '%' | '&' | '#' | '$' | '{' | '}' => {
                out.push('\\');
                out.push(c);
            }
            '≥' => out.push_str("$\\geq$"),
            '\\' => out.push_str("\\textbackslash{}"),
            '~' => out.push_str("\\textasciitilde{}"),
            '^' => out.push_str("\\textasciicircum{}"),
            c => out.push(c),
        }
    }
    out
}

fn tex_column(label: &str) -> String {
    match label.strip_prefix("r_") {
        Some(rest) if rest.chars().all(|c| c.is_ascii_alphabetic()) => {
            format!("$r_{{\\mathrm{{{rest}}}}}$")
        }
        _ => tex_escape(label),
    }
}

/// One table of `metric` as a booktabs LaTeX table.
pub fn latex(t: &Table, metric: Metric, baselines: &[BaselineResult]) -> String {
    let k = t.columns.len();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "% Table {}: {}, {} (objnav report)",
        table_number(metric),
        metric_title(metric),
        t.title()
    );
    s.push_str("\\begin{table}[t]\n\\centering\n\\small\n");
    let _ = writeln!(
        s,
        "\\caption{{{} ({}). {}}}",
        tex_escape(&capitalise(metric_title(metric))),
        tex_escape(&t.title()),
        tex_escape(&caption(t))
    );
    let _ = writeln!(
        s,
        "\\begin{{tabular}}{{l {} {}}}",
        "c".repeat(k),
        "c".repeat(k)
    );
    s.push_str("\\toprule\n");
    let _ = writeln!(
        s,
        " & \\multicolumn{{{k}}}{{c}}{{$L \\geq 1$}} & \\multicolumn{{{k}}}{{c}}{{$L \\geq 5$}} \\\\"
    );
    let _ = writeln!(
        s,
        "\\cmidrule(lr){{2-{}}}\\cmidrule(lr){{{}-{}}}",
        1 + k,
        2 + k,
        1 + 2 * k
    );
    s.push_str("Model");
    for _ in Bucket::ALL {
        for c in &t.columns {
            let _ = write!(s, " & {}", tex_column(&c.label()));
        }
    }
    s.push_str(" \\\\\n\\midrule\n");
    let mut in_baselines = false;
    for row in rows(t, metric, baselines) {
        if row.baseline && !in_baselines {
            s.push_str("\\midrule\n");
            in_baselines = true;
        }
        s.push_str(&tex_escape(&row.label));
        for c in &row.cells {
            let text = match c {
                None => "--".to_owned(),
                Some(shown) => {
                    let mut text = cell_text(shown, row.baseline);
                    if shown.bold {
                        text = format!("\\textbf{{{text}}}");
                    }
                    if let Some(n) = shown.n_mark {
                        let _ = write!(text, "$^{{n={n}}}$");
                    }
                    if let Some(sel) = &shown.selection_mark {
                        let _ = write!(text, "$_{{\\mathrm{{{}}}}}$", tex_escape(sel));
                    }
                    text
                }
            };
            let _ = write!(s, " & {text}");
        }
        s.push_str(" \\\\\n");
    }
    s.push_str("\\bottomrule\n\\end{tabular}\n\\end{table}\n");
    s
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next().map_or_else(String::new, |f| {
        f.to_uppercase().collect::<String>() + c.as_str()
    })
}

/// A CSV field, quoted when it needs to be.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

fn csv_line(fields: &[String]) -> String {
    let mut line = fields
        .iter()
        .map(|f| csv_field(f))
        .collect::<Vec<_>>()
        .join(",");
    line.push('\n');
    line
}

/// The header of the tables' CSV.
pub const CSV_HEADER: &str =
    "reading,variant,model,reward,metric,bucket,mean,std,n,selection,paper_mean,paper_std\n";

/// One table of `metric` as CSV rows (no header): one row per cell and per baseline, numbers
/// in %; the paper's number where it has the cell (baselines: reward `*`).
pub fn csv(t: &Table, metric: Metric, baselines: &[BaselineResult]) -> String {
    let mut s = String::new();
    let num = |x: f64| format!("{x:.4}");
    for model in &t.models {
        for column in &t.columns {
            let Some(cell) = t.cell(model, column) else {
                continue;
            };
            for bucket in Bucket::ALL {
                let m = cell.stats(metric, bucket);
                let paper = paper::lookup(metric, model, &column.reward, bucket);
                s.push_str(&csv_line(&[
                    t.reading.name().to_owned(),
                    t.variant.clone(),
                    model.clone(),
                    column.label(),
                    metric.name().to_owned(),
                    bucket.ascii().to_owned(),
                    num(m.mean),
                    num(m.std),
                    m.runs.to_string(),
                    cell.selection(),
                    paper.map_or_else(String::new, |p| format!("{:.1}", p.0)),
                    paper.map_or_else(String::new, |p| format!("{:.1}", p.1)),
                ]));
            }
        }
    }
    for (policy, set, b) in baselines_for(t, baselines) {
        let Some(b) = b else { continue };
        let v = values_of(&b.summary.all, &b.summary.long);
        for bucket in Bucket::ALL {
            s.push_str(&csv_line(&[
                t.reading.name().to_owned(),
                t.variant.clone(),
                policy.clone(),
                "*".to_owned(),
                metric.name().to_owned(),
                bucket.ascii().to_owned(),
                num(v[crate::study::value_index(metric, bucket)]),
                num(0.0),
                "1".to_owned(),
                format!("set {set}"),
                String::new(),
                String::new(),
            ]));
        }
    }
    s
}

/// The per-room tables of one study table as Markdown: per metric, rows model × room type,
/// then the matching baselines × room type, the same columns as Tables 1 and 2.
pub fn rooms_markdown(t: &Table, baselines: &[BaselineResult]) -> String {
    let mut s = format!("## {}\n\n{}\n\n", t.title(), caption(t));
    for metric in Metric::ALL {
        let _ = writeln!(s, "### {}\n", metric_title(metric));
        s.push_str(
            &header_md(t)
                .replacen("| model |", "| model | room |", 1)
                .replacen("| --- |", "| --- | --- |", 1),
        );
        for model in &t.models {
            for room in RoomType::ALL {
                let mut row = format!("| {} | {} |", model_label(model), room_label(room));
                let mut any = false;
                for bucket in Bucket::ALL {
                    for c in &t.columns {
                        let m = t
                            .cell(model, c)
                            .and_then(|cell| cell.room_stats(room, metric, bucket));
                        any |= m.is_some();
                        let _ = write!(row, " {} |", m.map_or("—".to_owned(), |m| mean_std(&m)));
                    }
                }
                if any {
                    s.push_str(&row);
                    s.push('\n');
                }
            }
        }
        let many = t.sets().len() > 1;
        for (policy, set, b) in baselines_for(t, baselines) {
            let Some(b) = b else { continue };
            let name = if many {
                format!("{policy} (set {set})")
            } else {
                policy
            };
            for room in RoomType::ALL {
                let Some((a, l)) = b.summary.per_room.get(&room) else {
                    continue;
                };
                let v = values_of(a, l);
                let _ = write!(s, "| {name} | {} |", room_label(room));
                for bucket in Bucket::ALL {
                    for _ in &t.columns {
                        let _ = write!(s, " {:.1} |", v[crate::study::value_index(metric, bucket)]);
                    }
                }
                s.push('\n');
            }
        }
        s.push('\n');
    }
    s
}

/// The paper's names of the room types.
pub fn room_label(room: RoomType) -> &'static str {
    match room {
        RoomType::Kitchen => "Kitchen",
        RoomType::LivingRoom => "LivingRoom",
        RoomType::Bedroom => "Bedroom",
        RoomType::Bathroom => "Bathroom",
    }
}

/// The header of the per-room CSV.
pub const ROOMS_CSV_HEADER: &str = "reading,variant,model,reward,room,metric,bucket,mean,std,n\n";

/// The per-room numbers of one study table as CSV rows (no header), in %; the matching
/// baselines follow with reward `*`.
pub fn rooms_csv(t: &Table, baselines: &[BaselineResult]) -> String {
    let mut s = String::new();
    for (policy, _, b) in baselines_for(t, baselines) {
        let Some(b) = b else { continue };
        for (room, (a, l)) in &b.summary.per_room {
            let v = values_of(a, l);
            for metric in Metric::ALL {
                for bucket in Bucket::ALL {
                    s.push_str(&csv_line(&[
                        t.reading.name().to_owned(),
                        t.variant.clone(),
                        policy.clone(),
                        "*".to_owned(),
                        room_label(*room).to_owned(),
                        metric.name().to_owned(),
                        bucket.ascii().to_owned(),
                        format!("{:.4}", v[crate::study::value_index(metric, bucket)]),
                        format!("{:.4}", 0.0),
                        "1".to_owned(),
                    ]));
                }
            }
        }
    }
    for model in &t.models {
        for column in &t.columns {
            let Some(cell) = t.cell(model, column) else {
                continue;
            };
            for room in RoomType::ALL {
                for metric in Metric::ALL {
                    for bucket in Bucket::ALL {
                        let Some(m) = cell.room_stats(room, metric, bucket) else {
                            continue;
                        };
                        s.push_str(&csv_line(&[
                            t.reading.name().to_owned(),
                            t.variant.clone(),
                            model.clone(),
                            column.label(),
                            room_label(room).to_owned(),
                            metric.name().to_owned(),
                            bucket.ascii().to_owned(),
                            format!("{:.4}", m.mean),
                            format!("{:.4}", m.std),
                            m.runs.to_string(),
                        ]));
                    }
                }
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runs::Found;
    use crate::study::build;
    use crate::study::tests::run;

    #[test]
    fn bold_marks_the_best_and_every_tie() {
        assert_eq!(
            best_mask(&[Some(1.0), Some(3.04), None, Some(2.96)]),
            [false, true, false, true],
            "3.04 and 2.96 both show as 3.0"
        );
        assert_eq!(best_mask(&[None, None]), [false, false]);
        assert_eq!(best_mask(&[Some(5.0), Some(4.0)]), [true, false]);
    }

    fn table() -> (crate::study::Study, Vec<BaselineResult>) {
        let mut runs = Vec::new();
        for seed in 1..=3 {
            runs.push(run(
                "gcn",
                "kind = \"binary\"",
                seed,
                0.30 + 0.01 * seed as f64,
                "",
            ));
            runs.push(run("gcn", "kind = \"depth\"", seed, 0.40, ""));
        }
        runs.push(run("gcn", "kind = \"area\"", 1, 0.40, ""));
        let s = build(Found {
            runs,
            ..Found::default()
        });
        let b = BaselineResult {
            policy: "oracle".into(),
            file: "b.json".into(),
            set_label: "eps".into(),
            set_hash: "abcd".into(),
            summary: s.runs[0].test.summary.clone(),
        };
        (s, vec![b])
    }

    #[test]
    fn the_layout_of_tables_one_and_two() {
        let (s, b) = table();
        let t = &s.tables[0];
        let md = markdown(t, Metric::Sr, &b);
        assert!(
            md.contains("| model | L≥1 r_bin | r_depth | r_area | L≥5 r_bin | r_depth | r_area |"),
            "{md}"
        );
        // gcn: r_bin 31, 32, 33 → 32.0 (0.8); r_depth 40.0 (0.0) and r_area 40.0 tie, both bold.
        assert!(
            md.contains("| GCN | 32.0 (0.8) | **40.0 (0.0)** | **40.0 (0.0)** <sup>n=1</sup> |"),
            "{md}"
        );
        assert!(md.contains("| oracle | 31.0 |"), "{md}");
        assert!(md.contains("No random result for episode set abcd"), "{md}");
        assert!(md.contains("over 3 seeds"), "{md}");
        let tex = latex(t, Metric::Spl, &b);
        assert!(
            tex.contains("\\toprule") && tex.contains("\\bottomrule"),
            "{tex}"
        );
        assert!(tex.contains("\\textbf{20.0 (0.0)}$^{n=1}$"), "{tex}");
        assert!(tex.contains("$r_{\\mathrm{depth}}$"), "{tex}");
        let rows = csv(t, Metric::Sr, &b);
        assert!(
            rows.contains("paper-text,,gcn,r_bin,SR,L>=1,32.0000,0.8165,3,last,33.1,0.8\n"),
            "{rows}"
        );
        assert!(
            rows.contains("paper-text,,oracle,*,SR,L>=5,24.8000,"),
            "{rows}"
        );
        let paper = paper_markdown(Metric::Sr);
        assert!(
            paper.contains("| GCN | 33.1 (0.8) | 33.3 (1.4) | 31.7 (0.7) | **35.3 (0.5)** |"),
            "{paper}"
        );
        let rooms = rooms_markdown(t, &b);
        assert!(rooms.contains("| GCN | Kitchen | 32.0 (0.8) |"), "{rooms}");
        assert!(rooms.contains("| oracle | Kitchen | 31.0 |"), "{rooms}");
        assert!(rooms_csv(t, &b).contains("paper-text,,oracle,*,Kitchen,SR,L>=1,31.0000"));
        assert!(rooms_csv(t, &b).contains("gcn,r_depth,Kitchen,SPL,L>=1,20.0000,0.0000,3"));
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(tex_escape("a_b ≥ 5%"), "a\\_b $\\geq$ 5\\%");
    }
}
