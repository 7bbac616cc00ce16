//! The paper's own numbers: Madhavan, Pal, Christensen (2022), "Role of reward shaping in
//! object-goal navigation", arXiv 2207.08021, Table 1 (success rate, %) and Table 2 (SPL, %),
//! mean (standard deviation) over 5 seeds. Copied by hand from the paper; the paper labels the
//! `L ≥ 1` area column `r_bbox` and the `L ≥ 5` one `r_area`, the same reward.

use crate::study::{Bucket, Metric};

/// The four models of the paper's tables, by their `model.kind` names, in the paper's row order.
pub const MODELS: [&str; 4] = ["gcn", "savn", "mjolnir-o", "mjolnir-r"];

/// The four rewards of the paper's tables, in the paper's column order.
pub const REWARDS: [&str; 4] = ["r_bin", "r_base", "r_depth", "r_area"];

/// One number of the paper's tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperCell {
    /// The table's metric: Table 1 is [`Metric::Sr`], Table 2 [`Metric::Spl`].
    pub metric: Metric,
    /// The model (`model.kind` name).
    pub model: &'static str,
    /// The reward column ([`REWARDS`]).
    pub reward: &'static str,
    /// `L ≥ 1` or `L ≥ 5`.
    pub bucket: Bucket,
    /// Mean over seeds, in %.
    pub mean: f64,
    /// Standard deviation over seeds, in %.
    pub std: f64,
}

/// Seeds per cell in the paper.
pub const SEEDS: usize = 5;

/// One table row: (mean, std) for r_bin, r_base, r_depth, r_area at `L ≥ 1`, then at `L ≥ 5`.
type Row = (&'static str, [(f64, f64); 8]);

/// Table 1, success rate (%).
const TABLE1: [Row; 4] = [
    (
        "gcn",
        [
            (33.1, 0.8),
            (33.3, 1.4),
            (31.7, 0.7),
            (35.3, 0.5),
            (25.0, 1.4),
            (23.5, 1.6),
            (26.9, 1.1),
            (24.6, 0.8),
        ],
    ),
    (
        "savn",
        [
            (34.7, 0.5),
            (40.7, 1.4),
            (32.2, 0.9),
            (39.6, 0.8),
            (25.8, 0.8),
            (30.0, 1.4),
            (26.8, 1.3),
            (31.7, 1.5),
        ],
    ),
    (
        "mjolnir-o",
        [
            (58.8, 1.0),
            (64.1, 0.7),
            (66.4, 0.3),
            (66.3, 1.0),
            (40.6, 0.6),
            (46.6, 1.6),
            (50.5, 0.7),
            (51.5, 1.3),
        ],
    ),
    (
        "mjolnir-r",
        [
            (65.5, 0.6),
            (68.0, 0.9),
            (77.1, 0.7),
            (69.7, 0.9),
            (52.3, 0.8),
            (52.3, 0.5),
            (69.2, 0.8),
            (57.3, 1.3),
        ],
    ),
];

/// Table 2, SPL (%).
const TABLE2: [Row; 4] = [
    (
        "gcn",
        [
            (10.0, 0.4),
            (10.8, 0.5),
            (5.5, 0.2),
            (8.2, 0.1),
            (10.3, 0.7),
            (11.2, 0.7),
            (7.3, 0.3),
            (8.7, 0.3),
        ],
    ),
    (
        "savn",
        [
            (11.0, 0.2),
            (11.1, 0.3),
            (6.6, 0.3),
            (10.5, 0.2),
            (11.7, 0.1),
            (12.4, 0.5),
            (10.5, 0.3),
            (12.8, 0.6),
        ],
    ),
    (
        "mjolnir-o",
        [
            (18.5, 0.3),
            (20.7, 0.2),
            (11.6, 0.1),
            (15.8, 0.4),
            (17.8, 0.3),
            (20.0, 0.6),
            (13.7, 0.3),
            (17.3, 0.5),
        ],
    ),
    (
        "mjolnir-r",
        [
            (24.4, 0.3),
            (26.5, 0.2),
            (15.0, 0.3),
            (16.8, 0.2),
            (26.2, 0.4),
            (27.2, 0.3),
            (20.3, 0.4),
            (19.3, 0.4),
        ],
    ),
];

/// Every number of Tables 1 and 2: 2 metrics × 4 models × 4 rewards × 2 buckets = 64 cells.
pub fn cells() -> Vec<PaperCell> {
    let mut out = Vec::with_capacity(64);
    for (metric, table) in [(Metric::Sr, &TABLE1), (Metric::Spl, &TABLE2)] {
        for (model, row) in table {
            for (i, &(mean, std)) in row.iter().enumerate() {
                out.push(PaperCell {
                    metric,
                    model,
                    reward: REWARDS[i % 4],
                    bucket: if i < 4 { Bucket::All } else { Bucket::Long },
                    mean,
                    std,
                });
            }
        }
    }
    out
}

/// The paper's (mean, std) in % for a cell, if the paper has it.
pub fn lookup(metric: Metric, model: &str, reward: &str, bucket: Bucket) -> Option<(f64, f64)> {
    let table = match metric {
        Metric::Sr => &TABLE1,
        Metric::Spl => &TABLE2,
    };
    let (_, row) = table.iter().find(|(m, _)| *m == model)?;
    let col = REWARDS.iter().position(|r| *r == reward)?;
    let i = col + if bucket == Bucket::Long { 4 } else { 0 };
    Some(row[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixty_four_numbers_and_spot_values() {
        let all = cells();
        assert_eq!(all.len(), 64);
        assert_eq!(
            lookup(Metric::Sr, "mjolnir-r", "r_depth", Bucket::Long),
            Some((69.2, 0.8))
        );
        assert_eq!(
            lookup(Metric::Spl, "gcn", "r_base", Bucket::All),
            Some((10.8, 0.5))
        );
        assert_eq!(
            lookup(Metric::Sr, "savn", "r_area", Bucket::All),
            Some((39.6, 0.8))
        );
        assert_eq!(lookup(Metric::Sr, "a3c", "r_bin", Bucket::All), None);
        assert_eq!(lookup(Metric::Sr, "gcn", "r_pot", Bucket::All), None);
        assert!(
            all.iter()
                .all(|c| c.mean > 0.0 && c.mean < 100.0 && c.std < 2.0)
        );
    }
}
