//! The value of one step, broken into named parts for logging.

use std::ops::{Add, AddAssign, Mul};

use serde::{Deserialize, Serialize};

/// The reward of one step as named terms; [`RewardTerms::total`] is what the agent gets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RewardTerms {
    /// The per-step penalty (−0.01 by default; 0 on a successful Done and wherever a partial
    /// reward replaces it).
    pub step_penalty: f32,
    /// The success reward of a successful Done.
    pub success: f32,
    /// Partial reward for the target object.
    pub partial_target: f32,
    /// Partial reward for parent objects.
    pub partial_parents: f32,
    /// Shaping terms that belong to no object (geodesic progress, potential differences).
    pub shaping: f32,
}

impl RewardTerms {
    /// All terms zero.
    pub const ZERO: RewardTerms = RewardTerms {
        step_penalty: 0.0,
        success: 0.0,
        partial_target: 0.0,
        partial_parents: 0.0,
        shaping: 0.0,
    };

    /// The sum of the terms.
    #[inline]
    pub fn total(&self) -> f32 {
        self.step_penalty + self.success + self.partial_target + self.partial_parents + self.shaping
    }

    /// The two partial terms together.
    #[inline]
    pub fn partial(&self) -> f32 {
        self.partial_target + self.partial_parents
    }

    /// Every term multiplied by `factor`.
    #[inline]
    #[must_use]
    pub fn scaled(self, factor: f32) -> Self {
        RewardTerms {
            step_penalty: self.step_penalty * factor,
            success: self.success * factor,
            partial_target: self.partial_target * factor,
            partial_parents: self.partial_parents * factor,
            shaping: self.shaping * factor,
        }
    }
}

impl Add for RewardTerms {
    type Output = RewardTerms;
    #[inline]
    fn add(self, o: RewardTerms) -> RewardTerms {
        RewardTerms {
            step_penalty: self.step_penalty + o.step_penalty,
            success: self.success + o.success,
            partial_target: self.partial_target + o.partial_target,
            partial_parents: self.partial_parents + o.partial_parents,
            shaping: self.shaping + o.shaping,
        }
    }
}

impl AddAssign for RewardTerms {
    #[inline]
    fn add_assign(&mut self, o: RewardTerms) {
        *self = *self + o;
    }
}

impl Mul<f32> for RewardTerms {
    type Output = RewardTerms;
    #[inline]
    fn mul(self, factor: f32) -> RewardTerms {
        self.scaled(factor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn totals_and_arithmetic() {
        let a = RewardTerms {
            step_penalty: -0.01,
            success: 5.0,
            partial_target: 0.25,
            partial_parents: 0.5,
            shaping: -0.1,
        };
        assert_relative_eq!(a.total(), 5.64);
        assert_relative_eq!(a.partial(), 0.75);
        let b = a + a * 0.5;
        assert_relative_eq!(b.total(), 1.5 * 5.64, epsilon = 1e-6);
        assert_relative_eq!(b.success, 7.5);
        let mut c = RewardTerms::ZERO;
        c += a;
        assert_relative_eq!(c.partial_parents, 0.5);
        assert_relative_eq!(RewardTerms::default().total(), 0.0);
    }
}
