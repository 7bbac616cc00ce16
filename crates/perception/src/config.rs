//! Settings of the camera, the visibility rule, the room shell and the noise models.

use scene_core::NavConfig;
use serde::{Deserialize, Serialize};

use crate::noise::NoiseConfig;
use crate::{Error, Result};

/// Which distance decides whether an object in frame is near enough to be visible
/// (see [`crate::visibility`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VisibilityRule {
    /// The horizontal distance from the agent's vertical axis to the object's box, wherever
    /// the object is seen (AI2-THOR's capsule overlap with the object's collider). The default:
    /// it agrees best with AI2-THOR's flags.
    #[default]
    ObjectExtent,
    /// The smallest horizontal distance from the agent's vertical axis to a surface point of
    /// the object seen in the frame.
    SeenPoint,
}

/// Everything that changes what a state shows; part of every prepared scene's fingerprint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Width and height of the square frame in pixels (300 as AI2-THOR and the reference data;
    /// 128 or 64 for speed).
    pub resolution: u32,
    /// Field of view in degrees, vertical and horizontal alike (the frame is square; AI2-THOR's
    /// default is 90°).
    pub fov_deg: f32,
    /// AI2-THOR's `visibilityDistance` (metres): an object in frame is visible when it comes
    /// within this horizontal distance of the agent's vertical axis, measured to its box
    /// (the default [`VisibilityRule::ObjectExtent`]) or to a surface point of it seen in the
    /// frame ([`VisibilityRule::SeenPoint`]).
    pub visibility_distance: f32,
    /// Which distance the visibility rule compares with `visibility_distance`.
    pub visibility_rule: VisibilityRule,
    /// The ceiling is at least this high above the floor (metres); see [`crate::BoxScene`].
    pub min_ceiling: f32,
    /// The grid, horizons and camera height of the agent (its states are what gets prepared).
    pub nav: NavConfig,
    /// Depth and detector noise, off by default.
    pub noise: NoiseConfig,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        PerceptionConfig {
            resolution: 300,
            fov_deg: 90.0,
            visibility_distance: 1.5,
            visibility_rule: VisibilityRule::default(),
            min_ceiling: 2.5,
            nav: NavConfig::default(),
            noise: NoiseConfig::default(),
        }
    }
}

impl PerceptionConfig {
    /// The default settings at another resolution.
    pub fn with_resolution(resolution: u32) -> Self {
        PerceptionConfig {
            resolution,
            ..Self::default()
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::Config`] for a resolution outside `7..=4096` (the 7×7 feature grid needs at
    /// least one pixel per cell), a field of view outside `(0, 170)`, a negative or non-finite
    /// distance, invalid noise settings; [`Error::SceneCore`] for an invalid [`NavConfig`].
    pub fn validate(&self) -> Result<()> {
        if !(7..=4096).contains(&self.resolution) {
            return Err(Error::Config(format!(
                "resolution must lie in 7..=4096, got {}",
                self.resolution
            )));
        }
        if !(self.fov_deg > 0.0 && self.fov_deg < 170.0) {
            return Err(Error::Config(format!(
                "fov_deg must lie in (0, 170), got {}",
                self.fov_deg
            )));
        }
        if !(self.visibility_distance.is_finite() && self.visibility_distance >= 0.0) {
            return Err(Error::Config(format!(
                "visibility_distance must be finite and non-negative, got {}",
                self.visibility_distance
            )));
        }
        if !(self.min_ceiling.is_finite() && self.min_ceiling > 0.0) {
            return Err(Error::Config(format!(
                "min_ceiling must be positive, got {}",
                self.min_ceiling
            )));
        }
        self.noise.validate()?;
        self.nav.validate()?;
        Ok(())
    }

    /// A stable 64-bit fingerprint of the settings (FNV-1a of their JSON form).
    ///
    /// # Panics
    /// Never: the settings are plain numbers and enums, which always serialise.
    pub fn fingerprint(&self) -> u64 {
        let json = serde_json::to_string(self).expect("the config serialises");
        let mut h = crate::hash::Fnv::new();
        h.write(json.as_bytes());
        h.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_values_do_not() {
        let c = PerceptionConfig::default();
        c.validate().unwrap();
        assert_eq!(c.resolution, 300);
        for bad in [
            PerceptionConfig::with_resolution(3),
            PerceptionConfig {
                fov_deg: 0.0,
                ..c.clone()
            },
            PerceptionConfig {
                visibility_distance: f32::NAN,
                ..c.clone()
            },
            PerceptionConfig {
                min_ceiling: -1.0,
                ..c.clone()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn fingerprints_differ_by_setting() {
        let a = PerceptionConfig::default();
        let b = PerceptionConfig::with_resolution(128);
        assert_ne!(a.fingerprint(), b.fingerprint());
        assert_eq!(a.fingerprint(), a.clone().fingerprint());
    }
}
