//! The paper's claims (as the paper states them in its results and conclusion) tested over seeds.
//!
//! Every test is a contrast of cell means written so that the paper's claim says it is
//! positive, e.g. `SR(best distance reward) − SR(best of r_bin, r_base)`. Its 95 % percentile
//! bootstrap interval ([`crate::stats::bootstrap`], 10,000 resamples of each cell's seeds,
//! seeded) decides:
//!
//! - the interval lies above 0: **supported**;
//! - it lies below 0: **contradicted**;
//! - it holds 0: **not decided at n seeds**.
//!
//! A test whose cells are missing, or have fewer than 2 seeds, is not decided, saying which.
//! Claim 1c (the gain at L≥5 larger than at L≥1) is never supported where the distance
//! reward does not gain at L≥5 (1b's mean difference not above 0): a smaller loss is no larger
//! gain, so such a test is not decided; a smaller gain or a larger loss still contradicts it.
//! Welch's t-test is reported beside the interval for two-cell contrasts. "Best" rewards are
//! chosen by their observed mean before testing (the paper's own reading of its tables), which
//! favours the claim a little; only columns without extra reward fields are used.
//!
//! Claims 1 and 2 are tested per model and aggregated over the paper's four models:
//! supported when at least 3 of the 4 are supported, contradicted when at least 2 are
//! contradicted (so that 3 can no longer hold), otherwise not decided.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use crate::paper;
use crate::stats::{self, Contrast, Interval, Welch};
use crate::study::{Bucket, Metric, Table, model_label, value_index};

/// A test's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// The interval excludes 0 in the claimed direction.
    Supported,
    /// The interval excludes 0 in the other direction.
    Contradicted,
    /// The interval holds 0, or the test could not be made.
    NotDecided,
}

/// The verdict of an interval of a contrast that the claim says is positive.
pub fn verdict_of(ci: &Interval) -> Verdict {
    if ci.lo > 0.0 {
        Verdict::Supported
    } else if ci.hi < 0.0 {
        Verdict::Contradicted
    } else {
        Verdict::NotDecided
    }
}

/// The aggregate over per-model verdicts of the paper's `of` models (missing ones count as not
/// decided): supported with ≥ 3 supported, contradicted with ≥ 2 contradicted.
pub fn aggregate(verdicts: &[Verdict], of: usize) -> Verdict {
    let sup = verdicts
        .iter()
        .filter(|v| **v == Verdict::Supported)
        .count();
    let con = verdicts
        .iter()
        .filter(|v| **v == Verdict::Contradicted)
        .count();
    let need = of.saturating_sub(1).max(1);
    if sup >= need {
        Verdict::Supported
    } else if con > of.saturating_sub(need) {
        Verdict::Contradicted
    } else {
        Verdict::NotDecided
    }
}

/// One test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Test {
    /// The model, for a per-model test.
    pub model: Option<String>,
    /// What is tested, in words, claimed positive.
    pub statement: String,
    /// The contrast's observed value (percentage points).
    pub observed: Option<f64>,
    /// The bootstrap interval.
    pub ci: Option<Interval>,
    /// Welch's t-test, for a two-cell contrast with spread.
    pub welch: Option<Welch>,
    /// Seeds per cell used.
    pub seeds: BTreeMap<String, usize>,
    /// The outcome.
    pub verdict: Verdict,
    /// The verdict in words: `supported`, `contradicted`, `not decided at 3 seeds`, or why no
    /// test was made.
    pub reason: String,
}

/// One part of a claim: tests and their aggregate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Part {
    /// What the part tests.
    pub title: String,
    /// The aggregate verdict.
    pub verdict: Verdict,
    /// How the aggregate was formed, in words.
    pub rule: String,
    /// The tests.
    pub tests: Vec<Test>,
}

/// One claim of the paper.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// `1`, `2`, `3`.
    pub id: String,
    /// The claim as the paper words it.
    pub text: String,
    /// Its parts.
    pub parts: Vec<Part>,
}

/// The claims tested on one table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableClaims {
    /// The table's title (reading and variant).
    pub table: String,
    /// The claims.
    pub claims: Vec<Claim>,
}

/// The cells of a table as bootstrap groups.
struct Groups<'a> {
    table: &'a Table,
    groups: Vec<Vec<Vec<f64>>>,
    names: Vec<String>,
    index: BTreeMap<(String, String), usize>,
}

impl<'a> Groups<'a> {
    fn new(table: &'a Table) -> Self {
        Groups {
            table,
            groups: Vec::new(),
            names: Vec::new(),
            index: BTreeMap::new(),
        }
    }

    /// The group of (model, reward), if the table has the cell.
    fn get(&mut self, model: &str, reward: &str) -> Option<usize> {
        let key = (model.to_owned(), reward.to_owned());
        if let Some(&g) = self.index.get(&key) {
            return Some(g);
        }
        let cell = self.table.cell_of(model, reward)?;
        let g = self.groups.len();
        self.groups
            .push(cell.values.iter().map(|v| v.to_vec()).collect());
        self.names.push(format!("{} {reward}", model_label(model)));
        self.index.insert(key, g);
        Some(g)
    }

    fn mean(&mut self, model: &str, reward: &str, metric: Metric, bucket: Bucket) -> Option<f64> {
        let g = self.get(model, reward)?;
        Contrast::default()
            .plus(g, value_index(metric, bucket), 1.0)
            .observed(&self.groups)
    }

    /// The reward among `candidates` with the highest mean of `metric` at `bucket`.
    fn best(
        &mut self,
        model: &str,
        candidates: &[&'static str],
        metric: Metric,
        bucket: Bucket,
    ) -> Option<&'static str> {
        let mut best: Option<(&'static str, f64)> = None;
        for &r in candidates {
            if let Some(m) = self.mean(model, r, metric, bucket)
                && best.is_none_or(|(_, b)| m > b)
            {
                best = Some((r, m));
            }
        }
        best.map(|b| b.0)
    }

    /// Runs the test of `contrast` (claimed positive); `missing` names cells not in the table.
    fn test(
        &self,
        model: Option<&str>,
        statement: String,
        contrast: Option<Contrast>,
        missing: &[String],
    ) -> Test {
        let mut t = Test {
            model: model.map(str::to_owned),
            statement,
            observed: None,
            ci: None,
            welch: None,
            seeds: BTreeMap::new(),
            verdict: Verdict::NotDecided,
            reason: String::new(),
        };
        let Some(c) = contrast.filter(|_| missing.is_empty()) else {
            t.reason = format!("not decided: missing cells: {}", missing.join(", "));
            return t;
        };
        let mut used: Vec<usize> = c.terms.iter().map(|x| x.group).collect();
        used.sort_unstable();
        used.dedup();
        for &g in &used {
            t.seeds.insert(self.names[g].clone(), self.groups[g].len());
        }
        t.observed = c.observed(&self.groups);
        let few: Vec<String> = used
            .iter()
            .filter(|&&g| self.groups[g].len() < 2)
            .map(|&g| format!("{} (n={})", self.names[g], self.groups[g].len()))
            .collect();
        if !few.is_empty() {
            t.reason = format!("not decided: fewer than 2 seeds in {}", few.join(", "));
            return t;
        }
        if c.terms.len() == 2
            && c.terms[0].column == c.terms[1].column
            && c.terms[0].weight > 0.0
            && c.terms[1].weight < 0.0
        {
            let col = |g: usize| -> Vec<f64> {
                self.groups[g]
                    .iter()
                    .map(|r| r[c.terms[0].column])
                    .collect()
            };
            t.welch = stats::welch(&col(c.terms[0].group), &col(c.terms[1].group));
        }
        t.ci = stats::bootstrap(&self.groups, &c, 0.95, stats::RESAMPLES, stats::SEED);
        let n = used
            .iter()
            .map(|&g| self.groups[g].len())
            .min()
            .unwrap_or(0);
        match &t.ci {
            Some(ci) => {
                t.verdict = verdict_of(ci);
                t.reason = match t.verdict {
                    Verdict::Supported => "supported".to_owned(),
                    Verdict::Contradicted => "contradicted".to_owned(),
                    Verdict::NotDecided => format!("not decided at {n} seeds"),
                };
            }
            None => t.reason = "not decided: the contrast cannot be computed".to_owned(),
        }
        t
    }
}

const DISTANCE: [&str; 2] = ["r_depth", "r_area"];
const SPARSE: [&str; 2] = ["r_bin", "r_base"];

fn part(title: String, tests: Vec<Test>, aggregate_over_models: bool) -> Part {
    let paper_tests = tests
        .iter()
        .filter(|t| {
            t.model
                .as_deref()
                .is_none_or(|m| paper::MODELS.contains(&m))
        })
        .collect::<Vec<&Test>>();
    let tested = paper_tests.iter().filter(|t| t.ci.is_some()).count();
    let paper_tests: Vec<Verdict> = paper_tests.iter().map(|t| t.verdict).collect();
    let (verdict, rule) = if aggregate_over_models {
        (
            aggregate(&paper_tests, paper::MODELS.len()),
            format!(
                "over the paper's {} models (others shown, not counted): supported if ≥ 3 supported, contradicted if ≥ 2 contradicted; {tested} of {} could be tested",
                paper::MODELS.len(),
                paper::MODELS.len()
            ),
        )
    } else {
        (
            paper_tests.first().copied().unwrap_or(Verdict::NotDecided),
            "a single test".to_owned(),
        )
    };
    Part {
        title,
        verdict,
        rule,
        tests,
    }
}

/// Missing-cell names of `rewards` for `model`.
fn missing(g: &mut Groups<'_>, model: &str, rewards: &[&str]) -> Vec<String> {
    rewards
        .iter()
        .filter(|r| g.get(model, r).is_none())
        .map(|r| format!("{} {r}", model_label(model)))
        .collect()
}

/// The gain of the best distance reward over `base` rewards' best at `bucket`, as a contrast;
/// or the names of the missing cells (when neither reward of a pair is present).
fn gain(
    g: &mut Groups<'_>,
    model: &str,
    base: &[&'static str],
    bucket: Bucket,
) -> Result<(Contrast, String), Vec<String>> {
    let d = g.best(model, &DISTANCE, Metric::Sr, bucket);
    let s = g.best(model, base, Metric::Sr, bucket);
    match (d, s) {
        (Some(d), Some(s)) => {
            let (gd, gs) = (g.get(model, d), g.get(model, s));
            let k = value_index(Metric::Sr, bucket);
            match (gd, gs) {
                (Some(a), Some(b)) => Ok((Contrast::difference(a, b, k), format!("{d} − {s}"))),
                _ => Err(missing(g, model, &[d, s])),
            }
        }
        (d, s) => {
            let mut m = Vec::new();
            if d.is_none() {
                m.extend(missing(g, model, &DISTANCE));
            }
            if s.is_none() {
                m.extend(missing(g, model, base));
            }
            Err(m)
        }
    }
}

/// The models to test: the paper's four (present or not, so that missing ones are named),
/// then the table's others.
fn models(t: &Table) -> Vec<String> {
    let mut m: Vec<String> = paper::MODELS.iter().map(|s| (*s).to_owned()).collect();
    m.extend(
        t.models
            .iter()
            .filter(|x| !m.contains(x))
            .cloned()
            .collect::<Vec<_>>(),
    );
    m
}

/// Tests the paper's three claims on one table.
pub fn test_claims(t: &Table) -> TableClaims {
    let mut g = Groups::new(t);
    let models = models(t);
    // Claim 1.
    let mut parts = Vec::new();
    for bucket in Bucket::ALL {
        let tests = models
            .iter()
            .map(|m| {
                let statement = format!(
                    "SR {}: best of r_depth, r_area − best of r_bin, r_base > 0",
                    bucket.name()
                );
                match gain(&mut g, m, &SPARSE, bucket) {
                    Ok((c, which)) => {
                        g.test(Some(m), format!("{statement} ({which})"), Some(c), &[])
                    }
                    Err(miss) => g.test(Some(m), statement, None, &miss),
                }
            })
            .collect();
        parts.push(part(
            format!(
                "1{}: a distance-based reward gives the best SR at {}",
                if bucket == Bucket::All { "a" } else { "b" },
                bucket.name()
            ),
            tests,
            true,
        ));
    }
    let tests = models
        .iter()
        .map(|m| {
            let statement = "SR gain of the best distance reward over the best of r_bin, r_base: at L≥5 − at L≥1 > 0".to_owned();
            match (gain(&mut g, m, &SPARSE, Bucket::Long), gain(&mut g, m, &SPARSE, Bucket::All)) {
                (Ok((c5, w5)), Ok((c1, w1))) => {
                    // "Most of all at L≥5" presupposes a gain there: where the best distance
                    // reward's mean SR at L≥5 is not above the best sparse one's, a smaller
                    // loss than at L≥1 is no larger gain, so the difference is shown but
                    // supports nothing. A smaller gain, or a larger loss, at L≥5 still
                    // contradicts the claim.
                    let gains_at_long = c5.observed(&g.groups).is_some_and(|d| d > 0.0);
                    let mut t = g.test(
                        Some(m),
                        format!("{statement} (L≥5: {w5}; L≥1: {w1})"),
                        Some(c5.add(&c1, -1.0)),
                        &[],
                    );
                    if t.verdict == Verdict::Supported && !gains_at_long {
                        t.verdict = Verdict::NotDecided;
                        t.reason = "not decided: no gain at L≥5 to compare (the distance reward's mean is not above the sparse one's there, 1b)".to_owned();
                    }
                    t
                }
                (Err(miss), _) | (_, Err(miss)) => g.test(Some(m), statement, None, &miss),
            }
        })
        .collect();
    parts.push(part(
        "1c: the gain is larger at L≥5 than at L≥1".to_owned(),
        tests,
        true,
    ));
    let claim1 = Claim {
        id: "1".into(),
        text: "For nearly every model, a distance-based reward gives the best success rate, most of all for long episodes (L ≥ 5).".into(),
        parts,
    };
    // Claim 2.
    let mut parts = Vec::new();
    for base in SPARSE {
        for dist in DISTANCE {
            for bucket in Bucket::ALL {
                let k = value_index(Metric::Spl, bucket);
                let tests = models
                    .iter()
                    .map(|m| {
                        let statement = format!("SPL {}: {base} − {dist} > 0", bucket.name());
                        match (g.get(m, base), g.get(m, dist)) {
                            (Some(a), Some(b)) => {
                                g.test(Some(m), statement, Some(Contrast::difference(a, b, k)), &[])
                            }
                            _ => {
                                let miss = missing(&mut g, m, &[base, dist]);
                                g.test(Some(m), statement, None, &miss)
                            }
                        }
                    })
                    .collect();
                parts.push(part(
                    format!(
                        "2: SPL of {dist} is below that of {base} at {}",
                        bucket.name()
                    ),
                    tests,
                    true,
                ));
            }
        }
    }
    let claim2 = Claim {
        id: "2".into(),
        text: "SPL drops with the distance-based rewards.".into(),
        parts,
    };
    // Claim 3.
    let relation = ["gcn", "mjolnir-o", "mjolnir-r"];
    let mut parts = Vec::new();
    for bucket in Bucket::ALL {
        let statement = format!(
            "SR {}: mean over GCN, MJOLNIR-O, MJOLNIR-R of (best distance − r_bin) − SAVN's (best distance − r_bin) > 0",
            bucket.name()
        );
        let mut miss = Vec::new();
        let mut rel = Vec::new();
        for m in relation {
            match gain(&mut g, m, &["r_bin"], bucket) {
                Ok((c, _)) => rel.push(c),
                Err(x) => miss.extend(x),
            }
        }
        let savn = gain(&mut g, "savn", &["r_bin"], bucket);
        let test = match (savn, rel.is_empty()) {
            (Ok((s, _)), false) => {
                let w = 1.0 / rel.len() as f64;
                let c = rel
                    .iter()
                    .fold(Contrast::default(), |acc, r| acc.add(r, w))
                    .add(&s, -1.0);
                let mut t = g.test(None, statement, Some(c), &[]);
                if !miss.is_empty() {
                    let _ = write!(
                        t.statement,
                        " (relation models without their cells, left out: {})",
                        miss.join(", ")
                    );
                }
                t
            }
            (Err(x), _) => {
                miss.extend(x);
                g.test(None, statement, None, &miss)
            }
            (Ok(_), true) => g.test(None, statement, None, &miss),
        };
        parts.push(part(
            format!("3: the SR gain of distance rewards is larger for relation models than for SAVN at {}", bucket.name()),
            vec![test],
            false,
        ));
    }
    let claim3 = Claim {
        id: "3".into(),
        text: "The denser distance-based rewards help most the models that use object relationships (GCN, MJOLNIR-O/R).".into(),
        parts,
    };
    TableClaims {
        table: t.title(),
        claims: vec![claim1, claim2, claim3],
    }
}

/// A verdict in words.
pub fn verdict_name(v: Verdict) -> &'static str {
    match v {
        Verdict::Supported => "supported",
        Verdict::Contradicted => "contradicted",
        Verdict::NotDecided => "not decided",
    }
}

/// The claims of every table as Markdown.
pub fn markdown(all: &[TableClaims]) -> String {
    let mut s = String::from(
        "# The paper's claims, tested over seeds\n\n\
         Madhavan, Pal, Christensen (2022), arXiv 2207.08021. Each test is a contrast of cell means (percentage points) \
         that the claim says is positive; its 95 % percentile bootstrap interval (10,000 resamples of each cell's seeds, \
         ChaCha8 seeded with 220708021) decides: above 0 → supported, below 0 → contradicted, holding 0 → not decided at n seeds. \
         Cells with fewer than 2 seeds, or missing, are not decided. Welch's t is shown for two-cell contrasts. \
         Claims 1 and 2 aggregate over the paper's four models: supported if ≥ 3 are supported, contradicted if ≥ 2 are contradicted.\n\n",
    );
    for tc in all {
        let _ = writeln!(s, "## {}\n", tc.table);
        for c in &tc.claims {
            let _ = writeln!(s, "### Claim {}: {}\n", c.id, c.text);
            for p in &c.parts {
                let _ = writeln!(
                    s,
                    "**{}** — **{}** ({})\n",
                    p.title,
                    verdict_name(p.verdict),
                    p.rule
                );
                s.push_str("| model | test | difference | 95 % CI | Welch t (df), p | seeds | verdict |\n| --- | --- | --- | --- | --- | --- | --- |\n");
                for t in &p.tests {
                    let ci =
                        t.ci.map_or("—".to_owned(), |c| format!("[{:.2}, {:.2}]", c.lo, c.hi));
                    let w = t.welch.map_or("—".to_owned(), |w| {
                        format!("{:.2} ({:.1}), {:.3}", w.t, w.df, w.p)
                    });
                    let seeds = t
                        .seeds
                        .iter()
                        .map(|(k, n)| format!("{k}: {n}"))
                        .collect::<Vec<_>>()
                        .join("; ");
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {ci} | {w} | {} | {} |",
                        t.model.as_deref().map_or("—".to_owned(), model_label),
                        t.statement,
                        t.observed.map_or("—".to_owned(), |d| format!("{d:+.2}")),
                        if seeds.is_empty() {
                            "—".to_owned()
                        } else {
                            seeds
                        },
                        t.reason
                    );
                }
                s.push('\n');
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runs::{Found, Run};
    use crate::study::build;
    use crate::study::tests::run;

    fn interval(lo: f64, hi: f64) -> Interval {
        Interval {
            observed: (lo + hi) / 2.0,
            lo,
            hi,
            level: 0.95,
            resamples: 10,
        }
    }

    #[test]
    fn verdicts_follow_the_interval() {
        use Verdict::{Contradicted, NotDecided, Supported};
        assert_eq!(verdict_of(&interval(0.5, 2.0)), Supported);
        assert_eq!(verdict_of(&interval(-2.0, -0.1)), Contradicted);
        assert_eq!(verdict_of(&interval(-1.0, 1.0)), NotDecided);
        assert_eq!(
            aggregate(&[Supported, Supported, Supported, NotDecided], 4),
            Supported
        );
        assert_eq!(
            aggregate(&[Supported, Supported, Contradicted, NotDecided], 4),
            NotDecided
        );
        assert_eq!(
            aggregate(&[Supported, Contradicted, Contradicted], 4),
            Contradicted
        );
        assert_eq!(
            aggregate(&[Supported, Supported], 4),
            NotDecided,
            "two models are not enough"
        );
    }

    /// SR of gcn: r_bin ≈ 30, r_depth ≈ 40 (clearly better), r_area ≈ 30; savn: r_bin ≈ 30,
    /// r_depth ≈ 20 (clearly worse); mjolnir-o with one seed.
    fn table() -> crate::study::Study {
        let mut runs = Vec::new();
        for (seed, jitter) in [(1, -0.01), (2, 0.0), (3, 0.01)] {
            runs.push(run("gcn", "kind = \"binary\"", seed, 0.30 + jitter, ""));
            runs.push(run("gcn", "kind = \"depth\"", seed, 0.40 - jitter, ""));
            runs.push(run("gcn", "kind = \"area\"", seed, 0.30 + jitter, ""));
            runs.push(run("savn", "kind = \"binary\"", seed, 0.30 + jitter, ""));
            runs.push(run("savn", "kind = \"depth\"", seed, 0.20 + jitter, ""));
        }
        runs.push(run("mjolnir-o", "kind = \"binary\"", 1, 0.5, ""));
        runs.push(run("mjolnir-o", "kind = \"depth\"", 1, 0.6, ""));
        build(Found {
            runs,
            ..Found::default()
        })
    }

    /// MJOLNIR-R's r_depth in the compact study: two seeds gain more at L≥5 than at L≥1,
    /// one collapses and loses less at L≥5 (fewer long successes to lose), so the difference
    /// of the gains is above 0 in every resample while the mean gain at L≥5 is a loss.
    #[test]
    fn a_smaller_loss_never_supports_1c() {
        let mut runs = Vec::new();
        let with_long = |mut r: Run, long: f64| {
            r.test.summary.long.success = long;
            r
        };
        for (seed, (bin, depth, depth_long)) in
            [(0.65, 0.70, 0.56), (0.66, 0.01, 0.004), (0.64, 0.73, 0.60)]
                .into_iter()
                .enumerate()
        {
            let seed = seed as i64 + 1;
            runs.push(with_long(
                run("mjolnir-r", "kind = \"binary\"", seed, bin, ""),
                0.45,
            ));
            runs.push(with_long(
                run("mjolnir-r", "kind = \"depth\"", seed, depth, ""),
                depth_long,
            ));
        }
        let s = build(Found {
            runs,
            ..Found::default()
        });
        let tc = test_claims(&s.tables[0]);
        let c1b = test_of(&tc.claims[0].parts[1], "mjolnir-r");
        assert!(c1b.observed.unwrap() < 0.0, "{c1b:?}");
        assert_eq!(c1b.verdict, Verdict::NotDecided, "{c1b:?}");
        let c1c = test_of(&tc.claims[0].parts[2], "mjolnir-r");
        assert!(c1c.ci.is_some_and(|ci| ci.lo > 0.0), "{c1c:?}");
        assert_eq!(c1c.verdict, Verdict::NotDecided, "{c1c:?}");
        assert!(c1c.reason.contains("no gain at L≥5"), "{c1c:?}");
    }

    /// The test of model `m` in part `p`.
    fn test_of<'a>(p: &'a Part, m: &str) -> &'a Test {
        p.tests
            .iter()
            .find(|t| t.model.as_deref() == Some(m))
            .unwrap()
    }

    #[test]
    fn claims_give_all_three_outcomes_and_say_why() {
        let s = table();
        let tc = test_claims(&s.tables[0]);
        let c1 = &tc.claims[0].parts[0];
        let by = |m: &str| test_of(c1, m);
        assert_eq!(by("gcn").verdict, Verdict::Supported, "{:?}", by("gcn"));
        assert!((by("gcn").observed.unwrap() - 10.0).abs() < 1e-9);
        assert!(by("gcn").welch.is_some());
        assert_eq!(
            by("savn").verdict,
            Verdict::Contradicted,
            "{:?}",
            by("savn")
        );
        assert!(
            by("mjolnir-o").reason.contains("fewer than 2 seeds"),
            "{:?}",
            by("mjolnir-o")
        );
        assert!(
            by("mjolnir-r").reason.contains("missing cells: MJOLNIR-R"),
            "{:?}",
            by("mjolnir-r")
        );
        assert_eq!(c1.verdict, Verdict::NotDecided);
        // 1c (L≥5 numbers are 0.8 of L≥1's): gcn gains +10 at L≥1 and +8 at L≥5, a smaller
        // gain, so contradicted; savn loses 10 and 8, a smaller loss but no gain, so its +2
        // is shown and decides nothing.
        let c1c = &tc.claims[0].parts[2];
        assert!(c1c.title.starts_with("1c"), "{}", c1c.title);
        let by = |m: &str| test_of(c1c, m);
        assert_eq!(by("gcn").verdict, Verdict::Contradicted, "{:?}", by("gcn"));
        assert!((by("gcn").observed.unwrap() + 2.0).abs() < 1e-9);
        let savn = by("savn");
        assert!((savn.observed.unwrap() - 2.0).abs() < 1e-9, "{savn:?}");
        assert!(savn.ci.is_some_and(|ci| ci.lo > 0.0), "{savn:?}");
        assert_eq!(savn.verdict, Verdict::NotDecided, "{savn:?}");
        assert!(savn.reason.contains("no gain at L≥5"), "{savn:?}");
        // SPL is half of SR: gcn's r_area equals r_bin, so r_bin − r_area holds 0.
        let c2 = tc.claims[1]
            .parts
            .iter()
            .find(|p| p.title.contains("r_area is below that of r_bin at L≥1"))
            .unwrap();
        let gcn = test_of(c2, "gcn");
        assert_eq!(gcn.verdict, Verdict::NotDecided);
        assert_eq!(gcn.reason, "not decided at 3 seeds");
        // Claim 3: gcn gains +10, savn −10; mjolnir-o has one seed, so not decided.
        let c3 = &tc.claims[2].parts[0];
        assert!(
            c3.tests[0].reason.contains("fewer than 2 seeds"),
            "{:?}",
            c3.tests[0]
        );
        let md = markdown(std::slice::from_ref(&tc));
        assert!(md.contains("### Claim 3"), "{md}");
        let json = serde_json::to_string(&tc).unwrap();
        assert!(json.contains("\"verdict\":\"supported\""));
    }
}
