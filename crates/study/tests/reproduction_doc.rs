//! The tables of `docs/REPRODUCTION.md` and the README against the committed records: every
//! row of ours and of the paper's must read as `objnav report results/compact-text
//! results/compact-reference` writes it, so a table cannot go stale when a run lands, nor be
//! edited by hand. Bold is not compared (a table of a few columns bolds its own best), nor are
//! the random and oracle rows (their results are computed by `--baselines`, not committed).
//! Per-room tables (`| model | room | …`) are compared with the report's `rooms.md` alike.
//! The claims table of `docs/REPRODUCTION.md` is held to the report's claim tests the same way:
//! each verdict, and each contrast and interval bound it quotes.
#![allow(clippy::unwrap_used, reason = "a failed setup is a failed test")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::LazyLock;

use study::claims::{Part, TableClaims, Verdict, verdict_name};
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
    labelled_rows(&found[0])
}

/// Whether a table has a `room` column after `model` (the report's `rooms.md`).
fn has_rooms(header: &[String]) -> bool {
    header.get(1).is_some_and(|h| h == "room")
}

/// The label of a per-room row: `model / room`.
fn room_label(model: &str, room: &str) -> String {
    format!("{model} / {room}")
}

/// A row's label: its model, and for a per-room table `model / room`.
fn label_of(row: &[String], rooms: bool) -> String {
    if rooms {
        room_label(&row[0], &row[1])
    } else {
        row[0].clone()
    }
}

/// The rows of a parsed table by label, each a map from column key to cell.
fn labelled_rows(t: &MdTable) -> Rows {
    let rooms = has_rooms(&t.header);
    let skip = usize::from(rooms);
    let keys = column_keys(&t.header[skip..]);
    t.rows
        .iter()
        .map(|r| {
            let by_key = keys
                .iter()
                .cloned()
                .zip(r[1 + skip..].iter().map(|c| normalise(c)))
                .collect();
            (label_of(r, rooms), by_key)
        })
        .collect()
}

/// The report's per-room tables (`rooms.md`) of one reading, by metric.
fn room_rows(t: &study::study::Table) -> BTreeMap<Metric, Rows> {
    tables(&table::rooms_markdown(t, &[]))
        .iter()
        .map(|found| {
            let metric = if found.heading.starts_with("SPL") {
                Metric::Spl
            } else {
                Metric::Sr
            };
            (metric, labelled_rows(found))
        })
        .collect()
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The study of the committed compact records, built once for all the tests of this file (it
/// reads every record).
static STUDY: LazyLock<study::study::Study> = LazyLock::new(|| {
    let roots = ["results/compact-text", "results/compact-reference"].map(|r| repo().join(r));
    let study = study::study::build(study::runs::discover(&roots));
    assert!(
        study.skipped.is_empty(),
        "records that the report skips: {:?}",
        study.skipped
    );
    study
});

/// The report's tables of the committed compact records, by (reading, metric), and the paper's
/// by metric.
type Generated = (BTreeMap<(Reading, Metric), Rows>, BTreeMap<Metric, Rows>);

/// The report's per-room rows of the committed compact records, by (reading, metric).
static ROOMS: LazyLock<BTreeMap<(Reading, Metric), Rows>> = LazyLock::new(|| {
    STUDY
        .tables
        .iter()
        .flat_map(|t| {
            room_rows(t)
                .into_iter()
                .map(|(metric, rows)| ((t.reading, metric), rows))
        })
        .collect()
});

/// [`generated`], built once for all the tests of this file.
static GENERATED: LazyLock<Generated> = LazyLock::new(generated);

fn generated() -> Generated {
    let study = &*STUDY;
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
        let rooms = has_rooms(&t.header);
        let skip = usize::from(rooms);
        let keys = column_keys(&t.header[skip..]);
        let mut rows_here = 0;
        for row in &t.rows {
            let label = &row[0];
            let want = match source(label, section) {
                Some(Source::Baseline) => continue,
                Some(Source::Paper(_)) if rooms => {
                    problems.push(format!("{at}: row {label:?}: the paper has no rooms"));
                    continue;
                }
                Some(Source::Paper(model)) => paper[&metric].get(&model),
                Some(Source::Ours(reading, model)) if rooms => ROOMS
                    .get(&(reading, metric))
                    .and_then(|rows| rows.get(&room_label(&model, &row[1]))),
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
            for (key, cell) in keys.iter().zip(&row[1 + skip..]) {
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

/// The message of a check that must have failed.
fn panic_message<T>(caught: std::thread::Result<T>) -> String {
    let Err(payload) = caught else {
        panic!("the change was not caught");
    };
    payload
        .downcast_ref::<String>()
        .cloned()
        .unwrap_or_default()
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
    let message = panic_message(std::panic::catch_unwind(|| {
        // `check` reads relative to the repository; an absolute path replaces it.
        check(file.to_str().unwrap(), ours, paper)
    }));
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

/// The claims the report tests on the committed records, by reading, built once for the
/// tests of this file (each bootstraps every contrast).
static CLAIMS: LazyLock<BTreeMap<Reading, TableClaims>> = LazyLock::new(|| {
    STUDY
        .tables
        .iter()
        .map(|t| (t.reading, study::claims::test_claims(t)))
        .collect()
});

/// The parts of `claims` a row of the documents' claims table stands for, from its `test`
/// cell: `SR L≥1, best distance − best sparse` is 1a, `SPL L≥5, r_bin − r_area` the part
/// "2: SPL of r_area is below that of r_bin at L≥5", and so on.
fn parts_of<'a>(test: &str, claims: &'a TableClaims) -> Vec<&'a Part> {
    let test = test.replace('−', "-");
    // The start of the parts' titles (a claim-2 part's whole title, which no other extends).
    let title = if test.starts_with("SR L≥1, best distance") {
        "1a:".to_owned()
    } else if test.starts_with("SR L≥5, best distance") {
        "1b:".to_owned()
    } else if test.starts_with("(L≥5 gain) - (L≥1 gain)") {
        "1c:".to_owned()
    } else if test.starts_with("SR gain") {
        "3:".to_owned()
    } else if let Some(rest) = test.strip_prefix("SPL ")
        && let Some((bucket, pair)) = rest.split_once(", ")
        && let Some((base, dist)) = pair.split_once(" - ")
    {
        format!("2: SPL of {dist} is below that of {base} at {bucket}")
    } else {
        return Vec::new();
    };
    claims
        .claims
        .iter()
        .flat_map(|c| &c.parts)
        .filter(|p| p.title.starts_with(&title))
        .collect()
}

/// The signed numbers of a cell (`+0.4`, `−64.2`), which must each be a contrast or an interval
/// bound of the row's tests.
fn signed_numbers(cell: &str) -> Vec<f64> {
    let chars: Vec<char> = cell.chars().collect();
    let mut out = Vec::new();
    for (i, &c) in chars.iter().enumerate() {
        if !matches!(c, '+' | '−') {
            continue;
        }
        let digits: String = chars[i + 1..]
            .iter()
            .take_while(|d| d.is_ascii_digit() || **d == '.')
            .collect();
        if let Ok(v) = digits.parse::<f64>()
            && digits.contains('.')
        {
            out.push(if c == '−' { -v } else { v });
        }
    }
    out
}

/// Checks the claims table of `file` (the table whose header starts `claim | test`) against
/// the report's tests: each reading's cell must open with the part's aggregate verdict in bold
/// (all parts of the row alike), or say `not tested` where the report could test nothing, and
/// every signed number in it must be one of the row's contrasts or interval bounds (within
/// rounding); a cell that gives numbers gives every per-model contrast. Returns the cells
/// compared.
fn check_claims(file: &str, by_reading: &BTreeMap<Reading, TableClaims>) -> usize {
    let text = std::fs::read_to_string(repo().join(file)).unwrap();
    let Some(t) = tables(&text)
        .into_iter()
        .find(|t| t.header.len() >= 3 && t.header[0] == "claim" && t.header[1] == "test")
    else {
        panic!("{file}: no claims table (header `| claim | test | …`)");
    };
    let columns: Vec<(usize, Reading)> = t
        .header
        .iter()
        .enumerate()
        .filter_map(|(i, h)| {
            if h.starts_with("the text's reading") {
                Some((i, Reading::PaperText))
            } else if h.starts_with("the code's reading") {
                Some((i, Reading::ReferenceCode))
            } else {
                None
            }
        })
        .collect();
    assert_eq!(columns.len(), 2, "{file}:{}: the readings' columns", t.line);
    let close = |a: f64, b: f64| (a - b).abs() < 0.051;
    let mut problems = Vec::new();
    let mut compared = 0;
    for row in &t.rows {
        for &(col, reading) in &columns {
            let at = format!("{file}:{}: row {:?}, {reading:?}", t.line, row[1]);
            let cell = &row[col];
            let parts = parts_of(&row[1], &by_reading[&reading]);
            if parts.is_empty() {
                problems.push(format!("{at}: the report has no such test"));
                continue;
            }
            let tests: Vec<_> = parts.iter().flat_map(|p| &p.tests).collect();
            if cell.starts_with("not tested") {
                if tests.iter().any(|t| t.ci.is_some()) {
                    problems.push(format!("{at}: says not tested, the report tests it"));
                }
                compared += 1;
                continue;
            }
            let said = cell
                .strip_prefix("**")
                .and_then(|c| c.split_once("**"))
                .map(|(v, _)| v);
            let verdicts: Vec<Verdict> = parts.iter().map(|p| p.verdict).collect();
            match said {
                Some(v) if verdicts.iter().all(|p| verdict_name(*p) == v) => {}
                _ => problems.push(format!(
                    "{at}: {:?}, the report's verdict is {:?}",
                    said,
                    verdicts
                        .iter()
                        .map(|v| verdict_name(*v))
                        .collect::<Vec<_>>()
                )),
            }
            let numbers = signed_numbers(cell);
            let intervals: Vec<_> = tests.iter().filter_map(|t| t.ci.as_ref()).collect();
            let allowed: Vec<f64> = intervals
                .iter()
                .flat_map(|ci| [ci.observed, ci.lo, ci.hi])
                .collect();
            for n in &numbers {
                if !allowed.iter().any(|a| close(*a, *n)) {
                    problems.push(format!(
                        "{at}: {n:+.1} is none of the report's {allowed:.1?}"
                    ));
                }
            }
            if !numbers.is_empty() {
                for ci in &intervals {
                    if !numbers.iter().any(|n| close(*n, ci.observed)) {
                        problems.push(format!("{at}: the contrast {:+.1} is missing", ci.observed));
                    }
                }
            }
            compared += 1;
        }
    }
    assert!(
        problems.is_empty(),
        "{file}'s claims table differs from the report's claims of the committed records:\n{}",
        problems.join("\n")
    );
    compared
}

#[test]
fn the_claims_table_reads_as_the_report_of_the_committed_records() {
    let compared = check_claims("docs/REPRODUCTION.md", &CLAIMS);
    // 8 rows × 2 readings.
    assert!(compared >= 16, "only {compared} cells compared");
}

#[test]
fn a_changed_verdict_or_contrast_in_the_claims_table_is_caught() {
    let text = std::fs::read_to_string(repo().join("docs/REPRODUCTION.md")).unwrap();
    let row = text
        .lines()
        .find(|l| l.starts_with("| 2: SPL drops with r_depth |"))
        .expect("the r_depth SPL row");
    let dir = tempfile::tempdir().unwrap();
    for (changed_row, needle) in [
        (
            row.replacen("**supported**", "**contradicted**", 1),
            "contradicted",
        ),
        (row.replacen("+9.1", "+9.4", 1), "+9.4"),
    ] {
        let file = dir.path().join("doc.md");
        std::fs::write(&file, text.replacen(row, &changed_row, 1)).unwrap();
        let message = panic_message(std::panic::catch_unwind(|| {
            check_claims(file.to_str().unwrap(), &CLAIMS)
        }));
        assert!(message.contains(needle), "{message}");
    }
}
