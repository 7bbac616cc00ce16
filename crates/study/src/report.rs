//! Writing a study's report folder: Tables 1 and 2 (Markdown, LaTeX, CSV), the per-room
//! tables, the claims, the learning curves and the index `report.md`.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::claims::{self, TableClaims};
use crate::paper;
use crate::study::{Metric, Study, model_label};
use crate::table;
use crate::{Error, Result};

/// An episode set that runs were tested on and that lacks a baseline result.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BaselineNeed {
    /// `random` or `oracle`.
    pub policy: String,
    /// The set's hash.
    pub set_hash: String,
    /// The set's label.
    pub set_label: String,
    /// A run tested on it (its configuration gives the scenes and perception).
    pub run: PathBuf,
    /// The run's test result file.
    pub result: Option<PathBuf>,
}

/// The (policy, episode set) pairs of the runs' test results that no baseline result covers.
pub fn baseline_needs(study: &Study) -> Vec<BaselineNeed> {
    let mut out: Vec<BaselineNeed> = Vec::new();
    for run in &study.runs {
        let t = &run.test;
        if t.set_hash.is_empty() {
            continue;
        }
        for policy in ["random", "oracle"] {
            let have = study
                .baselines
                .iter()
                .any(|b| b.policy == policy && b.set_hash == t.set_hash);
            let listed = out
                .iter()
                .any(|n| n.policy == policy && n.set_hash == t.set_hash);
            if !have && !listed {
                out.push(BaselineNeed {
                    policy: policy.to_owned(),
                    set_hash: t.set_hash.clone(),
                    set_label: t.set_label.clone(),
                    run: run.dir.clone(),
                    result: t.file.clone(),
                });
            }
        }
    }
    out
}

fn write(path: &Path, text: &str, written: &mut Vec<PathBuf>) -> Result<()> {
    scene_core::temp::write_atomic(path, text.as_bytes()).map_err(Error::io(path))?;
    written.push(path.to_owned());
    Ok(())
}

/// Writes the report of `study` into `out` (created if missing); `roots` are the folders
/// searched, for the index. Returns the files written.
///
/// # Errors
/// [`Error::Io`] or [`Error::Plot`] naming the file that could not be written.
pub fn write_report(study: &Study, roots: &[PathBuf], out: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).map_err(Error::io(out))?;
    let mut written = Vec::new();
    for metric in Metric::ALL {
        let k = table::table_number(metric);
        let mut md = format!(
            "# Table {k}: {} (objnav report)\n\nOne table per reading and variant; `report.md` says how each was made.\n\n",
            match metric {
                Metric::Sr => "success rate (%)",
                Metric::Spl => "SPL (%)",
            }
        );
        let mut tex = String::new();
        let mut csv = String::from(table::CSV_HEADER);
        for t in &study.tables {
            md.push_str(&table::markdown(t, metric, &study.baselines));
            md.push('\n');
            tex.push_str(&table::latex(t, metric, &study.baselines));
            tex.push('\n');
            csv.push_str(&table::csv(t, metric, &study.baselines));
        }
        if study.tables.is_empty() {
            md.push_str("No run could be used; see `report.md`.\n\n");
        }
        md.push_str("## The paper's numbers\n\n");
        md.push_str(&table::paper_markdown(metric));
        write(&out.join(format!("table{k}.md")), &md, &mut written)?;
        write(&out.join(format!("table{k}.tex")), &tex, &mut written)?;
        write(&out.join(format!("table{k}.csv")), &csv, &mut written)?;
    }
    let mut rooms = String::from(
        "# SR and SPL per room type (objnav report)\n\nThe cells of Tables 1 and 2 split by the room type of the test episodes; mean (std) in % over the seeds whose test set has episodes of that room.\n\n",
    );
    let mut rooms_csv = String::from(table::ROOMS_CSV_HEADER);
    for t in &study.tables {
        rooms.push_str(&table::rooms_markdown(t, &study.baselines));
        rooms_csv.push_str(&table::rooms_csv(t, &study.baselines));
    }
    write(&out.join("rooms.md"), &rooms, &mut written)?;
    write(&out.join("rooms.csv"), &rooms_csv, &mut written)?;
    let tested: Vec<TableClaims> = study.tables.iter().map(claims::test_claims).collect();
    write(
        &out.join("claims.md"),
        &claims::markdown(&tested),
        &mut written,
    )?;
    let json = serde_json::to_string_pretty(&tested).map_err(|e| {
        Error::field(
            &out.join("claims.json"),
            "-",
            format!("cannot serialise: {e}"),
        )
    })?;
    write(&out.join("claims.json"), &json, &mut written)?;
    let curves = out.join("curves");
    let mut figures: Vec<(String, String, Vec<PathBuf>)> = Vec::new();
    for t in &study.tables {
        for model in &t.models {
            std::fs::create_dir_all(&curves).map_err(Error::io(&curves))?;
            let stem = format!("{}-{model}", t.slug());
            let files = crate::plot::learning_curves(t, &study.runs, model, &curves, &stem)?;
            figures.push((t.title(), model.clone(), files.clone()));
            written.extend(files);
        }
    }
    let index = index(study, roots, &tested, &figures, out);
    write(&out.join("report.md"), &index, &mut written)?;
    Ok(written)
}

fn rel(path: &Path, base: &Path) -> String {
    path.strip_prefix(base)
        .unwrap_or(path)
        .display()
        .to_string()
}

fn index(
    study: &Study,
    roots: &[PathBuf],
    tested: &[TableClaims],
    figures: &[(String, String, Vec<PathBuf>)],
    out: &Path,
) -> String {
    let mut s = String::from("# Study report (objnav report)\n\n");
    let roots: Vec<String> = roots.iter().map(|r| format!("`{}`", r.display())).collect();
    let _ = writeln!(
        s,
        "Runs found under {}: {} used, {} skipped. The paper: Madhavan, Pal, Christensen (2022), \"Role of reward shaping in object-goal navigation\", arXiv 2207.08021 (its Tables 1 and 2 are shown beside ours).\n",
        roots.join(", "),
        study.runs.len(),
        study.skipped.len()
    );
    s.push_str("## Files\n\n");
    s.push_str("- [table1.md](table1.md), [table1.tex](table1.tex), [table1.csv](table1.csv): Table 1, success rate (%)\n");
    s.push_str("- [table2.md](table2.md), [table2.tex](table2.tex), [table2.csv](table2.csv): Table 2, SPL (%)\n");
    s.push_str("- [rooms.md](rooms.md), [rooms.csv](rooms.csv): SR and SPL per room type\n");
    s.push_str("- [claims.md](claims.md), [claims.json](claims.json): the paper's claims tested over seeds\n");
    s.push_str("- `curves/`: learning curves, PNG and SVG\n\n");
    s.push_str("## Tables\n\n");
    if study.tables.is_empty() {
        s.push_str("No table: no run could be used.\n\n");
    }
    for t in &study.tables {
        let _ = writeln!(s, "### {}\n", t.title());
        let runs: BTreeSet<usize> = t
            .cells
            .values()
            .flat_map(|c| c.runs.iter().copied())
            .collect();
        let seeds: BTreeSet<i64> = t
            .cells
            .values()
            .flat_map(|c| c.seeds.iter().copied())
            .collect();
        let _ = writeln!(
            s,
            "- reading: {}; variant: {}",
            t.reading.name(),
            if t.variant.is_empty() {
                "all runs agree on the other fields"
            } else {
                &t.variant
            }
        );
        let _ = writeln!(
            s,
            "- {} runs in {} cells; seeds {}; seeds per cell: {}",
            runs.len(),
            t.cells.len(),
            seeds
                .iter()
                .map(i64::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            t.seed_counts()
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(
            s,
            "- models: {}; rewards: {}",
            t.models
                .iter()
                .map(|m| model_label(m))
                .collect::<Vec<_>>()
                .join(", "),
            t.columns
                .iter()
                .map(|c| c.label())
                .collect::<Vec<_>>()
                .join(", ")
        );
        let sels = t.selections();
        let _ = writeln!(
            s,
            "- model selection: {}{}",
            sels.iter().cloned().collect::<Vec<_>>().join(", "),
            if sels.len() > 1 {
                " (mixed: cells whose selection differs from the table's most common one carry their label)"
            } else {
                ""
            }
        );
        let missing: Vec<String> = paper::MODELS
            .iter()
            .flat_map(|m| {
                paper::REWARDS
                    .iter()
                    .filter(move |r| t.cell_of(m, r).is_none())
                    .map(move |r| format!("{} {r}", model_label(m)))
            })
            .collect();
        if !missing.is_empty() {
            let _ = writeln!(
                s,
                "- cells of the paper's tables not present: {}",
                missing.join(", ")
            );
        }
        let sets: Vec<String> = t.sets().into_iter().collect();
        let _ = writeln!(
            s,
            "- test episode sets: {}",
            if sets.is_empty() {
                "unknown".to_owned()
            } else {
                sets.join(", ")
            }
        );
        for (policy, set, b) in table::baselines_for(t, &study.baselines) {
            let _ = writeln!(
                s,
                "- {policy} on {set}: {}",
                b.map_or("no result".to_owned(), |b| format!(
                    "`{}`",
                    b.file.display()
                ))
            );
        }
        if let Some(tc) = tested.iter().find(|c| c.table == t.title()) {
            for c in &tc.claims {
                let verdicts: Vec<String> = c
                    .parts
                    .iter()
                    .map(|p| format!("{}: {}", p.title, claims::verdict_name(p.verdict)))
                    .collect();
                let _ = writeln!(s, "- claim {}: {}", c.id, verdicts.join("; "));
            }
        }
        for (title, model, files) in figures {
            if *title != t.title() {
                continue;
            }
            match files
                .iter()
                .find(|f| f.extension().is_some_and(|e| e == "png"))
            {
                Some(png) => {
                    let _ = writeln!(
                        s,
                        "\n![{} learning curves]({})",
                        model_label(model),
                        rel(png, out)
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "- {}: no learning curve (no run of it has a training log)",
                        model_label(model)
                    );
                }
            }
        }
        s.push('\n');
    }
    s.push_str("## Runs\n\n| run | model | reward | seed | selection | trained episodes | test result |\n| --- | --- | --- | --- | --- | --- | --- |\n");
    for r in &study.runs {
        let flat = crate::study::flatten(&r.config);
        let reward = match flat.get("reward.variant") {
            Some(v) => format!(
                "{} ({v})",
                flat.get("reward.kind").map_or("", String::as_str)
            ),
            None => flat.get("reward.kind").cloned().unwrap_or_default(),
        };
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} | {} | {} | {} |",
            r.dir.display(),
            flat.get("model.kind").cloned().unwrap_or_default(),
            reward,
            r.seed().map_or("-".to_owned(), |x| x.to_string()),
            r.test.selection.name(),
            r.test.trained_episodes,
            r.test
                .file
                .as_ref()
                .map_or("selection.json".to_owned(), |f| format!(
                    "`{}`",
                    rel(f, &r.dir)
                ))
        );
    }
    s.push_str("\n## Skipped\n\n");
    if study.skipped.is_empty() {
        s.push_str("Nothing was skipped.\n");
    }
    for k in &study.skipped {
        let _ = writeln!(s, "- `{}`: {}", k.path.display(), k.reason);
    }
    s.push_str("\n## Notes\n\n");
    if study.notes.is_empty() {
        s.push_str("None.\n");
    }
    for n in &study.notes {
        let _ = writeln!(s, "- `{}`: {}", n.path.display(), n.reason);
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
    fn a_report_folder_has_every_file_and_lists_the_skipped() {
        let mut runs = Vec::new();
        for seed in 1..=2 {
            runs.push(run("savn", "kind = \"binary\"", seed, 0.3, ""));
        }
        let mut found = Found {
            runs,
            ..Found::default()
        };
        found.skipped.push(crate::runs::Skipped {
            path: "runs/broken".into(),
            reason: "no test result".into(),
        });
        let s = build(found);
        let needs = baseline_needs(&s);
        assert_eq!(needs.len(), 2, "random and oracle for the one set");
        let dir = tempfile::tempdir().unwrap();
        let files = write_report(&s, &["runs".into()], dir.path()).unwrap();
        for name in [
            "table1.md",
            "table2.tex",
            "table1.csv",
            "rooms.md",
            "rooms.csv",
            "claims.md",
            "claims.json",
            "report.md",
        ] {
            assert!(files.iter().any(|f| f.ends_with(name)), "{name}");
        }
        let index = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
        assert!(index.contains("`runs/broken`: no test result"), "{index}");
        assert!(index.contains("model selection: last"), "{index}");
    }
}
