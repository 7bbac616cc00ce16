//! Runs grouped into tables and cells.
//!
//! - A **reading** is how the paper's reward names map to configurations: the paper's text
//!   (`binary` → r_bin, `parent` → r_base, `depth` → r_depth, `area` → r_area) or the
//!   reference code's (`reference-code` with `variant` `sparse` → r_base, `dense-depth` →
//!   r_depth, `dense-bbox` → r_area). `binary` (r_bin) and `potential` (r_pot) belong to
//!   both readings; any other reward kind is an extra column of both, named by its kind.
//! - A **variant** is a set of runs that agree on every configuration field other than the
//!   model, the reward and `train.seed`. Fields that differ between runs label the variant
//!   as `key=value,key=value` (as sweep folders are named); each (reading, variant) is one
//!   [`Table`].
//! - Within a reward kind, reward fields that differ between runs (e.g. `reward.k`) label the
//!   column (`r_depth [reward.k=2]`), so no cell holds runs of different configurations.
//! - A **cell** holds the runs of one (model, column) of a table: configurations equal but for
//!   `train.seed`. A second run with the same seed in a cell is skipped as a duplicate.

use std::collections::{BTreeMap, BTreeSet};

use nav_env::metrics::{MeanStd, Rates, Summary};
use scene_core::RoomType;
use serde::Serialize;

use crate::runs::{BaselineResult, Found, Note, Run, Skipped};

/// A headline metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Metric {
    /// Success rate.
    Sr,
    /// Success weighted by path length.
    Spl,
}

impl Metric {
    /// Both, in table order (Table 1, Table 2).
    pub const ALL: [Metric; 2] = [Metric::Sr, Metric::Spl];

    /// `SR` or `SPL`.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Sr => "SR",
            Metric::Spl => "SPL",
        }
    }
}

/// An episode bucket by optimal length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Bucket {
    /// All episodes (`L ≥ 1`).
    All,
    /// `L ≥ 5`.
    Long,
}

impl Bucket {
    /// Both, in table order.
    pub const ALL: [Bucket; 2] = [Bucket::All, Bucket::Long];

    /// `L≥1` or `L≥5`.
    pub fn name(self) -> &'static str {
        match self {
            Bucket::All => "L≥1",
            Bucket::Long => "L≥5",
        }
    }

    /// `L>=1` or `L>=5`, for CSV and LaTeX-free contexts.
    pub fn ascii(self) -> &'static str {
        match self {
            Bucket::All => "L>=1",
            Bucket::Long => "L>=5",
        }
    }
}

/// The column of a run's numbers in [`Cell::values`]: SR L≥1, SR L≥5, SPL L≥1, SPL L≥5.
pub fn value_index(metric: Metric, bucket: Bucket) -> usize {
    (metric as usize) * 2 + bucket as usize
}

/// SR and SPL of both buckets, in %, in [`value_index`] order.
pub fn values_of(all: &Rates, long: &Rates) -> [f64; 4] {
    [
        100.0 * all.success,
        100.0 * long.success,
        100.0 * all.spl,
        100.0 * long.spl,
    ]
}

/// How reward names map to configurations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Reading {
    /// The paper's text: `binary`, `parent`, `depth`, `area`.
    PaperText,
    /// The reference code's: `reference-code` with `sparse`, `dense-depth`, `dense-bbox`.
    ReferenceCode,
}

impl Reading {
    /// `paper-text` or `reference-code`.
    pub fn name(self) -> &'static str {
        match self {
            Reading::PaperText => "paper-text",
            Reading::ReferenceCode => "reference-code",
        }
    }
}

/// The paper's column name of a `[reward]` section and the readings it belongs to.
pub fn reward_column(kind: &str, variant: Option<&str>) -> (String, Vec<Reading>) {
    use Reading::{PaperText as T, ReferenceCode as C};
    let (name, readings): (&str, Vec<Reading>) = match (kind, variant) {
        ("binary", _) => ("r_bin", vec![T, C]),
        ("parent", _) => ("r_base", vec![T]),
        ("depth", _) => ("r_depth", vec![T]),
        ("area", _) => ("r_area", vec![T]),
        ("potential", _) => ("r_pot", vec![T, C]),
        ("reference-code", Some("sparse")) => ("r_base", vec![C]),
        ("reference-code", Some("dense-depth")) => ("r_depth", vec![C]),
        ("reference-code", Some("dense-bbox")) => ("r_area", vec![C]),
        ("reference-code", v) => {
            return (format!("reference-code:{}", v.unwrap_or("sparse")), vec![C]);
        }
        (other, _) => return (other.to_owned(), vec![T, C]),
    };
    (name.to_owned(), readings)
}

/// The order of reward columns: the paper's four, r_pot, then others by name.
fn reward_rank(name: &str) -> usize {
    ["r_bin", "r_base", "r_depth", "r_area", "r_pot"]
        .iter()
        .position(|r| *r == name)
        .unwrap_or(5)
}

/// A table's column: a reward and, when runs of that reward differ in its fields, the fields.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize)]
pub struct Column {
    /// `r_bin`, `r_base`, `r_depth`, `r_area`, `r_pot`, or another reward kind.
    pub reward: String,
    /// `reward.k=2,…` when runs of this reward differ in other fields; empty otherwise.
    pub params: String,
}

impl Column {
    /// `r_depth` or `r_depth [reward.k=2]`.
    pub fn label(&self) -> String {
        if self.params.is_empty() {
            self.reward.clone()
        } else {
            format!("{} [{}]", self.reward, self.params)
        }
    }

    /// Whether the reward is distance-based (r_depth or r_area).
    pub fn is_distance(&self) -> bool {
        matches!(self.reward.as_str(), "r_depth" | "r_area")
    }
}

impl PartialOrd for Column {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Column {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (reward_rank(&self.reward), &self.reward, &self.params).cmp(&(
            reward_rank(&other.reward),
            &other.reward,
            &other.params,
        ))
    }
}

/// The order of models: the paper's four, then others by name.
pub fn model_rank(model: &str) -> (usize, String) {
    let rank = crate::paper::MODELS
        .iter()
        .position(|m| *m == model)
        .unwrap_or(crate::paper::MODELS.len());
    (rank, model.to_owned())
}

/// A model's name as the paper writes it: `GCN`, `SAVN`, `MJOLNIR-O`, `MJOLNIR-R`, `A3C`.
pub fn model_label(model: &str) -> String {
    model.to_uppercase()
}

/// The runs of one (model, column) of a table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Cell {
    /// Indices into [`Study::runs`], by seed.
    pub runs: Vec<usize>,
    /// Their seeds.
    pub seeds: Vec<i64>,
    /// Per run: SR and SPL at `L ≥ 1` and `L ≥ 5`, in % ([`value_index`]).
    pub values: Vec<[f64; 4]>,
    /// Per room type, per run that has episodes of it: the same four numbers.
    pub rooms: BTreeMap<RoomType, Vec<[f64; 4]>>,
    /// The selection labels of its runs (`val`, `test`, `last`).
    pub selections: BTreeSet<String>,
    /// The test episode sets (hash, or label where the hash is unknown) of its runs.
    pub sets: BTreeSet<String>,
}

impl Cell {
    /// The runs' values of one metric and bucket.
    pub fn column(&self, metric: Metric, bucket: Bucket) -> Vec<f64> {
        let k = value_index(metric, bucket);
        self.values.iter().map(|v| v[k]).collect()
    }

    /// Mean and population standard deviation over seeds.
    pub fn stats(&self, metric: Metric, bucket: Bucket) -> MeanStd {
        MeanStd::of(&self.column(metric, bucket))
    }

    /// The same for one room type (`None` when no run has episodes of it).
    pub fn room_stats(&self, room: RoomType, metric: Metric, bucket: Bucket) -> Option<MeanStd> {
        let k = value_index(metric, bucket);
        let rs = self.rooms.get(&room)?;
        Some(MeanStd::of(&rs.iter().map(|v| v[k]).collect::<Vec<_>>()))
    }

    /// The selection of its runs: one label, or `mixed(…)`.
    pub fn selection(&self) -> String {
        let v: Vec<&str> = self.selections.iter().map(String::as_str).collect();
        if v.len() == 1 {
            v[0].to_owned()
        } else {
            format!("mixed({})", v.join("+"))
        }
    }
}

/// One table: the cells of one reading and variant.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The reading.
    pub reading: Reading,
    /// The variant's label (`key=value,…`; empty when all runs agree).
    pub variant: String,
    /// Models present, in row order.
    pub models: Vec<String>,
    /// Columns present, in order.
    pub columns: Vec<Column>,
    /// The cells, by (model, column).
    pub cells: BTreeMap<(String, Column), Cell>,
}

impl Table {
    /// A short title: `paper-text` or `paper-text, a3c.lr=0.001`.
    pub fn title(&self) -> String {
        if self.variant.is_empty() {
            self.reading.name().to_owned()
        } else {
            format!("{}, {}", self.reading.name(), self.variant)
        }
    }

    /// A file-name-safe slug of [`Table::title`].
    pub fn slug(&self) -> String {
        self.title()
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_' | '=') {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    }

    /// The cell of a model and column.
    pub fn cell(&self, model: &str, column: &Column) -> Option<&Cell> {
        self.cells.get(&(model.to_owned(), column.clone()))
    }

    /// The cell of a model and an unlabelled reward column.
    pub fn cell_of(&self, model: &str, reward: &str) -> Option<&Cell> {
        self.cell(
            model,
            &Column {
                reward: reward.to_owned(),
                params: String::new(),
            },
        )
    }

    /// The seed counts of its cells.
    pub fn seed_counts(&self) -> BTreeSet<usize> {
        self.cells.values().map(|c| c.runs.len()).collect()
    }

    /// The most common seed count (the largest among equals); 0 without cells.
    pub fn common_seeds(&self) -> usize {
        let mut count: BTreeMap<usize, usize> = BTreeMap::new();
        for c in self.cells.values() {
            *count.entry(c.runs.len()).or_default() += 1;
        }
        count
            .into_iter()
            .max_by_key(|&(n, k)| (k, n))
            .map_or(0, |(n, _)| n)
    }

    /// The selection labels of its cells.
    pub fn selections(&self) -> BTreeSet<String> {
        self.cells.values().map(Cell::selection).collect()
    }

    /// The test episode sets of its cells.
    pub fn sets(&self) -> BTreeSet<String> {
        self.cells
            .values()
            .flat_map(|c| c.sets.iter().cloned())
            .collect()
    }
}

/// The runs, their tables and what was left out.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Study {
    /// The usable runs.
    pub runs: Vec<Run>,
    /// One table per (reading, variant) with cells.
    pub tables: Vec<Table>,
    /// Baseline results.
    pub baselines: Vec<BaselineResult>,
    /// Runs and files not used, with the reason.
    pub skipped: Vec<Skipped>,
    /// Problems that left runs usable.
    pub notes: Vec<Note>,
}

/// `config` flattened to dotted keys, values as TOML text (strings without quotes).
pub fn flatten(config: &toml::Table) -> BTreeMap<String, String> {
    fn go(prefix: &str, t: &toml::Table, out: &mut BTreeMap<String, String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(inner) => go(&key, inner, out),
                toml::Value::String(s) => {
                    out.insert(key, s.clone());
                }
                other => {
                    out.insert(key, other.to_string());
                }
            }
        }
    }
    let mut out = BTreeMap::new();
    go("", config, &mut out);
    out
}

/// Keys whose values differ between the maps (a key missing from some counts as differing).
fn varying(maps: &[&BTreeMap<String, String>]) -> BTreeSet<String> {
    let keys: BTreeSet<&String> = maps.iter().flat_map(|m| m.keys()).collect();
    keys.into_iter()
        .filter(|k| {
            let vals: BTreeSet<Option<&String>> = maps.iter().map(|m| m.get(*k)).collect();
            vals.len() > 1
        })
        .cloned()
        .collect()
}

fn label(map: &BTreeMap<String, String>, keys: &BTreeSet<String>) -> String {
    keys.iter()
        .map(|k| format!("{k}={}", map.get(k).map_or("(unset)", String::as_str)))
        .collect::<Vec<_>>()
        .join(",")
}

/// A map from dotted configuration keys to their values as text.
type Flat = BTreeMap<String, String>;
/// A reward's kind and variant.
type RewardKey = (String, Option<String>);
/// The runs of each cell of each (reading, variant).
type Grouped = BTreeMap<(Reading, String), BTreeMap<(String, Column), Vec<usize>>>;

/// Groups the runs found into tables and cells (see the module documentation).
pub fn build(found: Found) -> Study {
    let Found {
        runs: all_runs,
        baselines,
        mut skipped,
        notes,
    } = found;
    let flats: Vec<BTreeMap<String, String>> =
        all_runs.iter().map(|r| flatten(&r.config)).collect();
    let context: Vec<BTreeMap<String, String>> = flats
        .iter()
        .map(|f| {
            f.iter()
                .filter(|(k, _)| {
                    !k.starts_with("reward.") && *k != "train.seed" && *k != "model.kind"
                })
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect()
        })
        .collect();
    let ctx_varying = varying(&context.iter().collect::<Vec<_>>());
    // Reward fields that differ within each (kind, variant).
    let reward_key = |f: &BTreeMap<String, String>| {
        (
            f.get("reward.kind").cloned().unwrap_or_default(),
            f.get("reward.variant").cloned(),
        )
    };
    let params: Vec<BTreeMap<String, String>> = flats
        .iter()
        .map(|f| {
            f.iter()
                .filter(|(k, _)| {
                    k.starts_with("reward.") && *k != "reward.kind" && *k != "reward.variant"
                })
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect()
        })
        .collect();
    let mut params_varying: BTreeMap<(String, Option<String>), BTreeSet<String>> = BTreeMap::new();
    {
        let mut by_kind: BTreeMap<RewardKey, Vec<&Flat>> = BTreeMap::new();
        for (f, p) in flats.iter().zip(&params) {
            by_kind.entry(reward_key(f)).or_default().push(p);
        }
        for (k, ps) in by_kind {
            params_varying.insert(k, varying(&ps));
        }
    }
    let mut runs: Vec<Run> = Vec::new();
    let mut tables: Grouped = BTreeMap::new();
    let mut seen: BTreeMap<(Reading, String, String, Column, Option<i64>), usize> = BTreeMap::new();
    for (i, run) in all_runs.into_iter().enumerate() {
        let f = &flats[i];
        let model = f.get("model.kind").cloned().unwrap_or_default();
        let (kind, variant) = reward_key(f);
        let (reward, readings) = reward_column(&kind, variant.as_deref());
        let pv = params_varying
            .get(&(kind.clone(), variant.clone()))
            .cloned()
            .unwrap_or_default();
        let column = Column {
            reward,
            params: label(&params[i], &pv),
        };
        let var = label(&context[i], &ctx_varying);
        let seed = run.seed();
        // A duplicate is a duplicate in every reading, so check the first.
        let key0 = (
            readings[0],
            var.clone(),
            model.clone(),
            column.clone(),
            seed,
        );
        if let Some(&first) = seen.get(&key0) {
            skipped.push(Skipped {
                path: run.dir.clone(),
                reason: format!(
                    "duplicate: same configuration and train.seed as {}",
                    runs[first].dir.display()
                ),
            });
            continue;
        }
        let idx = runs.len();
        for &reading in &readings {
            seen.insert(
                (reading, var.clone(), model.clone(), column.clone(), seed),
                idx,
            );
            tables
                .entry((reading, var.clone()))
                .or_default()
                .entry((model.clone(), column.clone()))
                .or_default()
                .push(idx);
        }
        runs.push(run);
    }
    // A reading whose only columns are shared with the other (r_bin, r_pot, other kinds) is
    // shown only when the other reading has no table of that variant.
    let shared = |c: &Column| reward_column_is_shared(&c.reward);
    let mut out = Vec::new();
    for ((reading, variant), cells) in &tables {
        let only_shared = cells.keys().all(|(_, c)| shared(c));
        if only_shared {
            let other = match reading {
                Reading::PaperText => Reading::ReferenceCode,
                Reading::ReferenceCode => Reading::PaperText,
            };
            let other_has_own = tables
                .get(&(other, variant.clone()))
                .is_some_and(|t| t.keys().any(|(_, c)| !shared(c)));
            if other_has_own || *reading == Reading::ReferenceCode {
                continue;
            }
        }
        let mut table = Table {
            reading: *reading,
            variant: variant.clone(),
            models: Vec::new(),
            columns: Vec::new(),
            cells: BTreeMap::new(),
        };
        for ((model, column), members) in cells {
            let mut members = members.clone();
            members.sort_by_key(|&i| (runs[i].seed(), i));
            let cell = make_cell(&runs, &members);
            if !table.models.contains(model) {
                table.models.push(model.clone());
            }
            if !table.columns.contains(column) {
                table.columns.push(column.clone());
            }
            table.cells.insert((model.clone(), column.clone()), cell);
        }
        table.models.sort_by_key(|m| model_rank(m));
        table.columns.sort();
        out.push(table);
    }
    Study {
        runs,
        tables: out,
        baselines,
        skipped,
        notes,
    }
}

/// Whether a column's reward belongs to both readings.
fn reward_column_is_shared(reward: &str) -> bool {
    !matches!(reward, "r_base" | "r_depth" | "r_area") && !reward.starts_with("reference-code:")
}

fn make_cell(runs: &[Run], members: &[usize]) -> Cell {
    let mut cell = Cell::default();
    for &i in members {
        let r = &runs[i];
        let s: &Summary = &r.test.summary;
        cell.runs.push(i);
        cell.seeds.push(r.seed().unwrap_or(0));
        cell.values.push(values_of(&s.all, &s.long));
        for (room, (a, l)) in &s.per_room {
            cell.rooms.entry(*room).or_default().push(values_of(a, l));
        }
        cell.selections.insert(r.test.selection.name().to_owned());
        let set = if r.test.set_hash.is_empty() {
            r.test.set_label.clone()
        } else {
            r.test.set_hash.clone()
        };
        if !set.is_empty() {
            cell.sets.insert(set);
        }
    }
    cell
}

#[cfg(test)]
pub(crate) mod tests {
    use std::path::PathBuf;

    use nav_env::metrics::PathMetric;

    use super::*;
    use crate::runs::{SelectionLabel, TestResult};

    /// A run of `model` under the `[reward]` fields `reward` (TOML), seed `seed`, SR `sr` (in
    /// [0, 1], SPL half of it, L≥5 numbers 0.8 of those), with `extra` TOML appended.
    pub(crate) fn run(model: &str, reward: &str, seed: i64, sr: f64, extra: &str) -> Run {
        let text = format!(
            "[model]\nkind = \"{model}\"\n[reward]\n{reward}\n[train]\nseed = {seed}\nepisodes = 100\n{extra}"
        );
        let config: toml::Table = text.parse().unwrap();
        let rates = |s: f64| Rates {
            episodes: 10,
            success: s,
            spl: s / 2.0,
        };
        let mut summary = Summary {
            metric: PathMetric::Actions,
            all: rates(sr),
            long: rates(0.8 * sr),
            per_room: BTreeMap::new(),
        };
        summary
            .per_room
            .insert(RoomType::Kitchen, (rates(sr), rates(0.8 * sr)));
        Run {
            dir: PathBuf::from(format!("runs/{model}-{reward}-{seed}{extra}")),
            config,
            test: TestResult {
                summary,
                selection: SelectionLabel::Last,
                selection_set: String::new(),
                file: None,
                trained_episodes: 100,
                set_label: "eps".into(),
                set_hash: "abcd".into(),
            },
            log: Vec::new(),
        }
    }

    fn found(runs: Vec<Run>) -> Found {
        Found {
            runs,
            ..Found::default()
        }
    }

    #[test]
    fn cells_are_configurations_without_the_seed() {
        let s = build(found(vec![
            run("gcn", "kind = \"binary\"", 1, 0.30, ""),
            run("gcn", "kind = \"binary\"", 2, 0.34, ""),
            run("gcn", "kind = \"depth\"", 1, 0.40, ""),
            run("gcn", "kind = \"depth\"\nk = 2.0", 2, 0.50, ""),
            run(
                "savn",
                "kind = \"reference-code\"\nvariant = \"dense-bbox\"",
                1,
                0.2,
                "",
            ),
            run("gcn", "kind = \"binary\"", 1, 0.99, ""),
        ]));
        assert_eq!(
            s.skipped.len(),
            1,
            "the second gcn/binary/seed 1 is a duplicate"
        );
        assert!(s.skipped[0].reason.contains("duplicate"));
        assert_eq!(s.tables.len(), 2);
        let text = &s.tables[0];
        assert_eq!(text.reading, Reading::PaperText);
        assert_eq!(text.variant, "");
        let labels: Vec<String> = text.columns.iter().map(Column::label).collect();
        assert_eq!(
            labels,
            [
                "r_bin",
                "r_depth [reward.k=(unset)]",
                "r_depth [reward.k=2.0]"
            ]
        );
        let bin = text.cell_of("gcn", "r_bin").unwrap();
        assert_eq!(bin.seeds, [1, 2]);
        let m = bin.stats(Metric::Sr, Bucket::All);
        assert!((m.mean - 32.0).abs() < 1e-9 && (m.std - 2.0).abs() < 1e-9);
        let code = &s.tables[1];
        assert_eq!(code.reading, Reading::ReferenceCode);
        assert_eq!(code.models, ["gcn", "savn"]);
        assert!(code.cell_of("savn", "r_area").is_some());
        assert!(
            code.cell_of("gcn", "r_bin").is_some(),
            "r_bin is in both readings"
        );
    }

    #[test]
    fn other_differing_fields_make_variants() {
        let s = build(found(vec![
            run("a3c", "kind = \"binary\"", 1, 0.3, "[a3c]\nlr = 0.001\n"),
            run("a3c", "kind = \"binary\"", 2, 0.3, "[a3c]\nlr = 0.001\n"),
            run("a3c", "kind = \"binary\"", 1, 0.3, "[a3c]\nlr = 0.0001\n"),
        ]));
        let titles: Vec<String> = s.tables.iter().map(Table::title).collect();
        assert_eq!(
            titles,
            ["paper-text, a3c.lr=0.0001", "paper-text, a3c.lr=0.001"]
        );
        assert_eq!(s.tables[1].common_seeds(), 2);
        assert_eq!(s.tables[1].slug(), "paper-text__a3c.lr=0.001");
    }

    #[test]
    fn readings_map_reward_kinds() {
        assert_eq!(reward_column("area", None).0, "r_area");
        assert_eq!(
            reward_column("reference-code", Some("dense-depth")),
            ("r_depth".to_owned(), vec![Reading::ReferenceCode])
        );
        assert_eq!(reward_column("binary", None).1.len(), 2);
        assert_eq!(reward_column("potential", None).0, "r_pot");
        assert_eq!(reward_column("geodesic", None).0, "geodesic");
        assert_eq!(value_index(Metric::Spl, Bucket::Long), 3);
    }
}
