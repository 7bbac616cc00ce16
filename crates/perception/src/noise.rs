//! Seeded noise models for robustness studies: depth noise and detector noise. All off by
//! default ([`NoiseConfig::default`]).
//!
//! - **Depth**: each pixel's depth is multiplied by `1 + σ·n`, `n ~ N(0, 1)` (clamped at 0);
//!   a pixel is *missing* with probability `depth_missing` (depth 0, excluded from every mean).
//! - **Detector**: each real detection is dropped with probability `miss_rate`; each box edge
//!   moves by `box_jitter · (box side) · n` pixels (clamped to the frame, at least one pixel
//!   wide); with probability `false_positive_rate` per frame a spurious detection of a random
//!   object not in frame is added, with a random box (`spurious = true`, never visible).
//!
//! Noise changes what the agent *perceives* (depths, detections, the feature map and the
//! object context). It never changes [`crate::Observation::visible`], which is the
//! ground truth that success is judged by.
//!
//! Every frame draws from its own generator, [`frame_rng`]`(seed, stream)` (ChaCha8), so a
//! prepared scene is the same whatever the thread count.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Noise settings; all rates zero means no noise (and no random draws).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Seed of every frame's generator.
    pub seed: u64,
    /// Standard deviation of the multiplicative depth noise.
    pub depth_sigma: f32,
    /// Probability that a depth pixel is missing.
    pub depth_missing: f32,
    /// Probability that a detection is dropped.
    pub miss_rate: f32,
    /// Standard deviation of each box edge's shift, as a fraction of the box side.
    pub box_jitter: f32,
    /// Probability per frame of one spurious detection.
    pub false_positive_rate: f32,
}

impl NoiseConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::Config`] when a probability is outside `[0, 1]` or a deviation is negative or
    /// not finite.
    pub fn validate(&self) -> Result<()> {
        for (name, p) in [
            ("depth_missing", self.depth_missing),
            ("miss_rate", self.miss_rate),
            ("false_positive_rate", self.false_positive_rate),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(Error::Config(format!(
                    "noise.{name} must lie in [0, 1], got {p}"
                )));
            }
        }
        for (name, s) in [
            ("depth_sigma", self.depth_sigma),
            ("box_jitter", self.box_jitter),
        ] {
            if !(s.is_finite() && s >= 0.0) {
                return Err(Error::Config(format!(
                    "noise.{name} must be finite and non-negative, got {s}"
                )));
            }
        }
        Ok(())
    }

    /// Whether depth noise is on.
    pub fn depth_on(&self) -> bool {
        self.depth_sigma > 0.0 || self.depth_missing > 0.0
    }

    /// Whether detector noise is on.
    pub fn detector_on(&self) -> bool {
        self.miss_rate > 0.0 || self.box_jitter > 0.0 || self.false_positive_rate > 0.0
    }

    /// Whether any noise is on.
    pub fn is_on(&self) -> bool {
        self.depth_on() || self.detector_on()
    }
}

/// The generator of one frame: ChaCha8 seeded from `seed` and a per-frame `stream` (for
/// example a state id).
pub fn frame_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut s = [0u8; 32];
    s[..8].copy_from_slice(&seed.to_le_bytes());
    s[8..16].copy_from_slice(&stream.to_le_bytes());
    s[16..24].copy_from_slice(b"objnavPN");
    ChaCha8Rng::from_seed(s)
}

/// A standard normal draw (Box–Muller).
pub fn standard_normal(rng: &mut impl Rng) -> f32 {
    let u1: f32 = rng.random::<f32>().max(f32::MIN_POSITIVE);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Applies depth noise to `depth` in place; missing pixels become 0.
pub fn apply_depth_noise(cfg: &NoiseConfig, depth: &mut [f32], rng: &mut impl Rng) {
    if !cfg.depth_on() {
        return;
    }
    for d in depth {
        if cfg.depth_missing > 0.0 && rng.random::<f32>() < cfg.depth_missing {
            *d = 0.0;
        } else if cfg.depth_sigma > 0.0 {
            *d = (*d * (1.0 + cfg.depth_sigma * standard_normal(rng))).max(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_by_default_and_validated() {
        let c = NoiseConfig::default();
        assert!(!c.is_on());
        c.validate().unwrap();
        let bad = NoiseConfig {
            miss_rate: 1.5,
            ..c.clone()
        };
        assert!(bad.validate().is_err());
        let bad = NoiseConfig {
            depth_sigma: -0.1,
            ..c
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn depth_noise_is_seeded_and_has_the_configured_spread() {
        let cfg = NoiseConfig {
            depth_sigma: 0.1,
            depth_missing: 0.2,
            ..NoiseConfig::default()
        };
        let mut a = vec![2.0f32; 20_000];
        let mut b = a.clone();
        apply_depth_noise(&cfg, &mut a, &mut frame_rng(7, 1));
        apply_depth_noise(&cfg, &mut b, &mut frame_rng(7, 1));
        assert_eq!(a, b, "same seed and stream, same noise");
        let missing = a.iter().filter(|d| **d == 0.0).count() as f32 / a.len() as f32;
        assert!((missing - 0.2).abs() < 0.02, "{missing}");
        let kept: Vec<f32> = a.iter().copied().filter(|d| *d > 0.0).collect();
        let mean = kept.iter().sum::<f32>() / kept.len() as f32;
        let var = kept.iter().map(|d| (d - mean).powi(2)).sum::<f32>() / kept.len() as f32;
        assert!((mean - 2.0).abs() < 0.01, "{mean}");
        assert!((var.sqrt() - 0.2).abs() < 0.01, "{}", var.sqrt());
        let mut c = vec![2.0f32; 100];
        apply_depth_noise(&cfg, &mut c, &mut frame_rng(7, 2));
        assert_ne!(c, a[..100], "another stream, other noise");
    }
}
