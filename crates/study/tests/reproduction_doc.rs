//! The tables of `docs/REPRODUCTION.md` and the README against the committed records: every
//! row of ours and of the paper's must read as `objnav report results/compact-text
//! results/compact-reference` writes it, so a table cannot go stale when a run lands, nor be
//! edited by hand. Bold is not compared (a table of a few columns bolds its own best), nor are
//! the random and oracle rows (their results are computed by `--baselines`, not committed).
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::LazyLock;

use study::study::{Metric, Reading};
use study::table;

/// A Markdown table: the 1-based line of its header, the section heading it is under, the last
/// line of prose before it, its header cells and its rows' cells.
#[derive(Debug)]
struct MdTable {
    line: usize,
    heading: String,
    context: String,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner.split('|').map(|c| c.trim().to_owned()).collect()
}

/// Every table of `text`, outside code blocks.
fn tables(text: &str) -> Vec<MdTable> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let (mut heading, mut context) = (String::new(), String::new());
    let mut fenced = false;
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        if l.starts_with("```") {
            fenced = !fenced;
        } else if !fenced && l.starts_with('#') {
            heading = l.trim_start_matches('#').trim().to_owned();
        } else if !fenced && l.starts_with('|') {
            let start = i;
            let mut rows = Vec::new();
            while i < lines.len() && lines[i].starts_with('|') {
                rows.push(cells(lines[i]));
                i += 1;
            }
            let header = rows.remove(0);
            if !rows.is_empty() {
                rows.remove(0); // the | --- | separator
            }
            out.push(MdTable {
                line: start + 1,
                heading: heading.clone(),
                context: context.clone(),
                header,
                rows,
            });
            continue;
        } else if !fenced && !l.trim().is_empty() {
            context = l.trim().to_owned();
        }
        i += 1;
    }
    out
}

/// The column keys of a table's header after `model`: `L≥1 r_bin`, `L≥1 r_base`, …, the bucket
/// carried over from the first column of each block.
fn column_keys(header: &[String]) -> Vec<String> {
    let mut bucket = String::new();
    header[1..]
        .iter()
        .map(|h| {
            let reward = match h.split_once(' ') {
                Some((b, r)) if b.starts_with("L≥") => {
                    bucket = b.to_owned();
                    r
                }
                _ => h.as_str(),
            };
            format!("{bucket} {reward}")
        })
        .collect()
}

/// A cell as compared: bold and seed-count marks removed; `—` read as empty.
fn normalise(cell: &str) -> String {
    let mut s = cell.replace("**", "");
    if let Some(at) = s.find("<sup>") {
        s.truncate(at);
    }
    let s = s.trim();
    if s == "—" {
        String::new()
    } else {
        s.to_owned()
    }
}

/// Rows by label, each a map from column key to cell, of a generated Markdown table.
type Rows = BTreeMap<String, BTreeMap<String, String>>;

fn rows_of(markdown: &str) -> Rows {
    let found = tables(markdown);
    assert_eq!(found.len(), 1, "one table in\n{markdown}");
    let t = &found[0];
    let keys = column_keys(&t.header);
    t.rows
        .iter()
        .map(|r| {
            let by_key = keys
                .iter()
                .cloned()
                .zip(r[1..].iter().map(|c| normalise(c)))
                .collect();
            (r[0].clone(), by_key)
        })
        .collect()
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The report's tables of the committed compact records, by (reading, metric), and the paper's
/// by metric.
type Generated = (BTreeMap<(Reading, Metric), Rows>, BTreeMap<Metric, Rows>);

/// [`generated`], built once for all the tests of this file (it reads every record).
static GENERATED: LazyLock<Generated> = LazyLock::new(generated);

fn generated() -> Generated {
    let roots = ["results/compact-text", "results/compact-reference"].map(|r| repo().join(r));
    let study = study::study::build(study::runs::discover(&roots));
    assert!(
        study.skipped.is_empty(),
        "records that the report skips: {:?}",
        study.skipped
    );
    let mut ours = BTreeMap::new();
    for t in &study.tables {
        assert!(
            t.variant.is_empty(),
            "a table with a variant: {}",
            t.title()
        );
        for metric in Metric::ALL {
            ours.insert(
                (t.reading, metric),
                rows_of(&table::markdown(t, metric, &[])),
            );
        }
    }
    let paper = Metric::ALL
        .into_iter()
        .map(|m| (m, rows_of(&table::paper_markdown(m))))
        .collect();
    (ours, paper)
}

/// What a row of a document's table stands for.
enum Source {
    Ours(Reading, String),
    Paper(String),
    Baseline,
}

fn source(label: &str, section: Option<Reading>) -> Option<Source> {
    if matches!(label, "random" | "oracle") {
        return Some(Source::Baseline);
    }
    if let Some(model) = label.strip_suffix(", the paper") {
        return Some(Source::Paper(model.to_owned()));
    }
    if let Some(model) = label.strip_suffix(", the code's reading") {
        return Some(Source::Ours(Reading::ReferenceCode, model.to_owned()));
    }
    if let Some(model) = label.strip_suffix(", the text's reading") {
        return Some(Source::Ours(Reading::PaperText, model.to_owned()));
    }
    section.map(|r| Source::Ours(r, label.to_owned()))
}

/// Checks every `| model | …` table of `file`; returns the rows compared.
fn check(
    file: &str,
    ours: &BTreeMap<(Reading, Metric), Rows>,
    paper: &BTreeMap<Metric, Rows>,
) -> usize {
    let text = std::fs::read_to_string(repo().join(file)).unwrap();
    let mut compared = 0;
    let mut problems = Vec::new();
    for t in tables(&text).iter().filter(|t| t.header[0] == "model") {
        let at = format!("{file}:{} (\"{}\")", t.line, t.heading);
        let metric = if t.context.starts_with("Success rate") {
            Metric::Sr
        } else if t.context.starts_with("SPL") {
            Metric::Spl
        } else {
            problems.push(format!(
                "{at}: the line before the table, {:?}, says neither \"Success rate\" nor \"SPL\"",
                t.context
            ));
            continue;
        };
        let section = if t.heading.contains("reference code's reading") {
            Some(Reading::ReferenceCode)
        } else if t.heading.contains("text's reading") {
            Some(Reading::PaperText)
        } else {
            None
        };
        let keys = column_keys(&t.header);
        let mut rows_here = 0;
        for row in &t.rows {
            let label = &row[0];
            let want = match source(label, section) {
                Some(Source::Baseline) => continue,
                Some(Source::Paper(model)) => paper[&metric].get(&model),
                Some(Source::Ours(reading, model)) => ours
                    .get(&(reading, metric))
                    .and_then(|rows| rows.get(&model)),
                None => {
                    problems.push(format!(
                        "{at}: row {label:?}: the heading names no reading and the label none"
                    ));
                    continue;
                }
            };
            let Some(want) = want else {
                problems.push(format!("{at}: row {label:?}: the report has no such row"));
                continue;
            };
            for (key, cell) in keys.iter().zip(&row[1..]) {
                let have = normalise(cell);
                let expected = want.get(key).cloned().unwrap_or_default();
                if have != expected {
                    problems.push(format!(
                        "{at}: row {label:?}, column {key:?}: {have:?}, the report gives {expected:?}"
                    ));
                }
            }
            rows_here += 1;
        }
        if rows_here == 0 {
            problems.push(format!("{at}: no row compared"));
        }
        compared += rows_here;
    }
    assert!(
        problems.is_empty(),
        "{} differ from `objnav report results/compact-text results/compact-reference`:\n{}",
        file,
        problems.join("\n")
    );
    compared
}

#[test]
fn the_documents_tables_read_as_the_report_of_the_committed_records() {
    let (ours, paper) = &*GENERATED;
    let compared = check("docs/REPRODUCTION.md", ours, paper) + check("README.md", ours, paper);
    // The sections of GCN, MJOLNIR-O and MJOLNIR-R under both readings and SAVN's hold 30
    // such rows (random and oracle not counted); fewer means the parser stopped seeing them.
    assert!(compared >= 30, "only {compared} rows compared");
}

#[test]
fn a_changed_cell_is_caught() {
    let (ours, paper) = &*GENERATED;
    let text = std::fs::read_to_string(repo().join("docs/REPRODUCTION.md")).unwrap();
    let row = text
        .lines()
        .find(|l| l.starts_with("| GCN | "))
        .expect("a GCN row");
    let cell = cells(row)[1].clone();
    let changed = text.replacen(row, &row.replacen(&cell, "99.9 (9.9)", 1), 1);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("doc.md"), changed).unwrap();
    let file = dir.path().join("doc.md");
    let caught = std::panic::catch_unwind(|| {
        // `check` reads relative to the repository; an absolute path replaces it.
        check(file.to_str().unwrap(), ours, paper)
    });
    let message = caught.expect_err("the changed cell is caught");
    let message = message
        .downcast_ref::<String>()
        .cloned()
        .unwrap_or_default();
    assert!(message.contains("99.9 (9.9)"), "{message}");
}

#[test]
fn column_keys_carry_the_bucket_over() {
    let header: Vec<String> = ["model", "L≥1 r_bin", "r_base", "L≥5 r_bin", "r_base"]
        .map(String::from)
        .to_vec();
    assert_eq!(
        column_keys(&header),
        ["L≥1 r_bin", "L≥1 r_base", "L≥5 r_bin", "L≥5 r_base"]
    );
    assert_eq!(normalise("**35.3 (0.0)** <sup>n=1</sup>"), "35.3 (0.0)");
    assert_eq!(normalise("—"), "");
}
