//! Statistics over seeds: Welch's t-test and a seeded percentile bootstrap of a contrast of
//! group means.
//!
//! A *group* is one cell's runs, each run a row of numbers (e.g. SR and SPL at `L ≥ 1` and
//! `L ≥ 5`); a [`Contrast`] is a weighted sum of column means of groups, such as
//! `mean(A, SR) − mean(B, SR)` or a difference of two such gains. The bootstrap resamples the
//! runs of every group independently, the same draw for all columns of a group (a run's
//! numbers stay together).

use rand::{RngExt as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Resamples of the bootstrap.
pub const RESAMPLES: usize = 10_000;

/// The seed of every bootstrap (each test draws from its own generator with this seed, so a
/// verdict does not depend on which other tests ran).
pub const SEED: u64 = 2207_08021;

/// The result of Welch's unequal-variance t-test of `mean(a) − mean(b)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Welch {
    /// The t statistic.
    pub t: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// Two-sided p-value.
    pub p: f64,
}

/// Sample mean and unbiased sample variance; `None` for fewer than 2 values.
fn mean_var(xs: &[f64]) -> Option<(f64, f64)> {
    if xs.len() < 2 {
        return None;
    }
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    Some((m, v))
}

/// Welch's t-test of `mean(a) − mean(b)`; `None` when a sample has fewer than 2 values or both
/// have no spread (the statistic is undefined).
pub fn welch(a: &[f64], b: &[f64]) -> Option<Welch> {
    let (ma, va) = mean_var(a)?;
    let (mb, vb) = mean_var(b)?;
    let (qa, qb) = (va / a.len() as f64, vb / b.len() as f64);
    let se2 = qa + qb;
    if se2 <= 0.0 || !se2.is_finite() {
        return None;
    }
    let t = (ma - mb) / se2.sqrt();
    let df = se2 * se2 / (qa * qa / (a.len() as f64 - 1.0) + qb * qb / (b.len() as f64 - 1.0));
    Some(Welch {
        t,
        df,
        p: two_sided_p(t, df),
    })
}

/// Two-sided p-value of Student's t with `df` degrees of freedom:
/// `I_{df/(df+t²)}(df/2, 1/2)`.
pub fn two_sided_p(t: f64, df: f64) -> f64 {
    if !t.is_finite() {
        return 0.0;
    }
    incomplete_beta(df / 2.0, 0.5, df / (df + t * t)).clamp(0.0, 1.0)
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; about 15 digits).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularized incomplete beta function `I_x(a, b)` (continued fraction, Lentz).
fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_fraction(b, a, 1.0 - x) / b
    }
}

fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..300 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        let num = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));
        for (k, num) in [
            num,
            -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0)),
        ]
        .into_iter()
        .enumerate()
        {
            d = 1.0 + num * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + num / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if k == 1 && (delta - 1.0).abs() < 1e-15 {
                return h;
            }
        }
    }
    h
}

/// One term of a [`Contrast`]: `weight · mean(groups[group][..][column])`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term {
    /// Index of the group.
    pub group: usize,
    /// Column of the group's rows.
    pub column: usize,
    /// The weight.
    pub weight: f64,
}

/// A weighted sum of group column means.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Contrast {
    /// The terms.
    pub terms: Vec<Term>,
}

impl Contrast {
    /// `mean(a, column) − mean(b, column)`.
    pub fn difference(a: usize, b: usize, column: usize) -> Contrast {
        Contrast::default()
            .plus(a, column, 1.0)
            .plus(b, column, -1.0)
    }

    /// This contrast with one more term.
    pub fn plus(mut self, group: usize, column: usize, weight: f64) -> Contrast {
        self.terms.push(Term {
            group,
            column,
            weight,
        });
        self
    }

    /// This contrast plus `weight` times `other`.
    pub fn add(mut self, other: &Contrast, weight: f64) -> Contrast {
        self.terms.extend(other.terms.iter().map(|t| Term {
            weight: t.weight * weight,
            ..*t
        }));
        self
    }

    /// The contrast's value on the groups as observed; `None` when a group it uses is empty
    /// or missing, or a row lacks the column.
    pub fn observed(&self, groups: &[Vec<Vec<f64>>]) -> Option<f64> {
        let mut sum = 0.0;
        for t in &self.terms {
            let rows = groups.get(t.group).filter(|g| !g.is_empty())?;
            let mut m = 0.0;
            for r in rows {
                m += r.get(t.column)?;
            }
            sum += t.weight * m / rows.len() as f64;
        }
        Some(sum)
    }
}

/// A bootstrap confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The statistic on the data as observed.
    pub observed: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Confidence level (0.95).
    pub level: f64,
    /// Resamples drawn.
    pub resamples: usize,
}

/// The percentile bootstrap interval at `level` of `contrast` over `groups`, from `resamples`
/// resamples drawn with a ChaCha8 generator seeded with `seed`; `None` when the contrast cannot
/// be computed on the data ([`Contrast::observed`]).
pub fn bootstrap(
    groups: &[Vec<Vec<f64>>],
    contrast: &Contrast,
    level: f64,
    resamples: usize,
    seed: u64,
) -> Option<Interval> {
    let observed = contrast.observed(groups)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut used: Vec<usize> = contrast.terms.iter().map(|t| t.group).collect();
    used.sort_unstable();
    used.dedup();
    let mut draws = Vec::with_capacity(resamples.max(1));
    let mut resampled: Vec<Vec<Vec<f64>>> = vec![Vec::new(); groups.len()];
    for _ in 0..resamples.max(1) {
        for &g in &used {
            let rows = &groups[g];
            let out = &mut resampled[g];
            out.clear();
            for _ in 0..rows.len() {
                out.push(rows[rng.random_range(0..rows.len())].clone());
            }
        }
        draws.push(contrast.observed(&resampled)?);
    }
    draws.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let k = (p * (draws.len() - 1) as f64).round() as usize;
        draws[k.min(draws.len() - 1)]
    };
    let tail = (1.0 - level) / 2.0;
    Some(Interval {
        observed,
        lo: q(tail),
        hi: q(1.0 - tail),
        level,
        resamples: draws.len(),
    })
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// By hand: a = [1,2,3,4] (mean 2.5, var 5/3), b = [2,4,6,8,10] (mean 6, var 10);
    /// se² = 5/12 + 2 = 29/12, t = −3.5/√(29/12) = −2.25148, df = (29/12)² /
    /// ((5/12)²/3 + 2²/4) = 5.84028/1.05787 = 5.5209.
    #[test]
    fn welch_matches_a_hand_computation() {
        let w = welch(&[1.0, 2.0, 3.0, 4.0], &[2.0, 4.0, 6.0, 8.0, 10.0]).unwrap();
        assert!(close(w.t, -2.251_48, 1e-4), "{w:?}");
        assert!(close(w.df, 5.5209, 1e-3), "{w:?}");
        // Two-sided p of t = 2.25148 on 5.52 df lies between the table values for 5 df (0.0742)
        // and 6 df (0.0652).
        assert!(w.p > 0.065 && w.p < 0.075, "{w:?}");
        assert!(welch(&[1.0], &[2.0, 3.0]).is_none());
        assert!(welch(&[1.0, 1.0], &[2.0, 2.0]).is_none());
    }

    /// Textbook values of Student's t: t = 2.228 on 10 df is the two-sided 5 % point, t = 2.0
    /// on 10 df gives p = 0.0734, and t = 1.96 on a huge df is the normal's 5 % point.
    #[test]
    fn student_p_values_match_tables() {
        assert!(close(two_sided_p(2.228, 10.0), 0.05, 2e-4));
        assert!(close(two_sided_p(2.0, 10.0), 0.0734, 2e-4));
        assert!(close(two_sided_p(1.96, 1e7), 0.05, 2e-4));
        assert!(close(two_sided_p(0.0, 3.0), 1.0, 1e-12));
        assert!(close(two_sided_p(12.706, 1.0), 0.05, 2e-4));
    }

    fn rows(xs: &[f64]) -> Vec<Vec<f64>> {
        xs.iter().map(|&x| vec![x]).collect()
    }

    #[test]
    fn bootstrap_is_deterministic_and_covers_the_true_difference() {
        // Two groups drawn around 10 and 7 (true difference 3).
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut draw =
            |mu: f64| -> Vec<f64> { (0..40).map(|_| mu + rng.random_range(-2.0..2.0)).collect() };
        let groups = vec![rows(&draw(10.0)), rows(&draw(7.0))];
        let c = Contrast::difference(0, 1, 0);
        let a = bootstrap(&groups, &c, 0.95, 2000, 1).unwrap();
        let b = bootstrap(&groups, &c, 0.95, 2000, 1).unwrap();
        assert_eq!(a, b, "same seed, same interval");
        assert!(a.lo < 3.0 && 3.0 < a.hi, "{a:?}");
        assert!(a.lo > 0.0, "excludes 0: {a:?}");
        let other = bootstrap(&groups, &c, 0.95, 2000, 2).unwrap();
        assert_ne!(a, other, "another seed, another draw");
        assert!(bootstrap(&[rows(&[1.0]), Vec::new()], &c, 0.95, 10, 1).is_none());
    }

    #[test]
    fn contrasts_combine_columns_of_one_resample() {
        let groups = vec![
            vec![vec![1.0, 10.0], vec![3.0, 30.0]],
            vec![vec![0.0, 0.0], vec![0.0, 4.0]],
        ];
        // (A1 − B1) − (A0 − B0) = (20 − 2) − (2 − 0) = 16.
        let c = Contrast::difference(0, 1, 1).add(&Contrast::difference(0, 1, 0), -1.0);
        assert!(close(c.observed(&groups).unwrap(), 16.0, 1e-12));
        assert!(Contrast::difference(0, 1, 2).observed(&groups).is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn the_interval_holds_the_observed_difference(
            a in prop::collection::vec(0.0f64..100.0, 2..6),
            b in prop::collection::vec(0.0f64..100.0, 2..6),
        ) {
            let c = Contrast::difference(0, 1, 0);
            let i = bootstrap(&[rows(&a), rows(&b)], &c, 0.95, 500, 3).unwrap();
            prop_assert!(i.lo <= i.observed + 1e-9 && i.observed <= i.hi + 1e-9, "{:?}", i);
        }

        #[test]
        fn welch_is_antisymmetric(
            a in prop::collection::vec(0.0f64..100.0, 2..8),
            b in prop::collection::vec(0.0f64..100.0, 2..8),
        ) {
            if let (Some(x), Some(y)) = (welch(&a, &b), welch(&b, &a)) {
                prop_assert!(close(x.t, -y.t, 1e-9));
                prop_assert!(close(x.df, y.df, 1e-9));
                prop_assert!(close(x.p, y.p, 1e-9));
                prop_assert!((0.0..=1.0).contains(&x.p));
            }
        }
    }
}
