//! [`AnyReward`] and [`AnyMemory`]: a reward of any configured kind, without generics.

use super::reward_kinds;
use crate::{
    AreaReward, Binary, DepthReward, GeodesicMemory, GeodesicReward, NoReward, ObjectMemory,
    ParentReward, PotentialMemory, PotentialReward, ReferenceMemory, ReferenceReward, Reward,
    RewardTerms, StepContext, VisitedStates,
};

/// A reward of any configured kind, for holding without generics.
#[derive(Debug, Clone)]
pub enum AnyReward {
    /// [`NoReward`].
    None(NoReward),
    /// [`Binary`].
    Binary(Binary),
    /// [`ParentReward`].
    Parent(ParentReward),
    /// [`DepthReward`].
    Depth(DepthReward),
    /// [`AreaReward`].
    Area(AreaReward),
    /// [`ReferenceReward`].
    Reference(ReferenceReward),
    /// [`GeodesicReward`].
    Geodesic(GeodesicReward),
    /// [`PotentialReward`].
    Potential(PotentialReward),
    /// A sum, term by term.
    Sum(Vec<AnyReward>),
    /// A scaled reward.
    Scaled {
        /// The factor.
        factor: f32,
        /// The scaled reward.
        inner: Box<AnyReward>,
    },
}

/// The memory of an [`AnyReward`]. [`Reward::reset`] (or [`Reward::new_memory`]) gives it the
/// right shape; a step with a memory of the wrong shape replaces it first (allocating once).
#[derive(Debug, Clone, Default)]
pub enum AnyMemory {
    /// For the memoryless rewards (and the not-yet-reset memory).
    #[default]
    Empty,
    /// For `parent`, `depth` and `area`.
    Objects(ObjectMemory),
    /// For `reference-code`.
    Reference(ReferenceMemory),
    /// For `geodesic`.
    Geodesic(GeodesicMemory),
    /// For `potential`.
    Potential(PotentialMemory),
    /// One memory per term of a sum.
    Sum(Vec<AnyMemory>),
}

impl AnyMemory {
    /// The visited lists this memory carries across episodes (one per `reference-code` term,
    /// depth first through sums; none for the other kinds): what a trainer saves with its
    /// checkpoints so that a resumed run's gate remembers them.
    pub fn visited_lists(&self) -> Vec<&VisitedStates> {
        match self {
            AnyMemory::Reference(r) => vec![r.visited()],
            AnyMemory::Sum(ms) => ms.iter().flat_map(AnyMemory::visited_lists).collect(),
            _ => Vec::new(),
        }
    }

    /// [`AnyMemory::visited_lists`], to restore saved lists into, in the same order.
    pub fn visited_lists_mut(&mut self) -> Vec<&mut VisitedStates> {
        match self {
            AnyMemory::Reference(r) => vec![r.visited_mut()],
            AnyMemory::Sum(ms) => ms
                .iter_mut()
                .flat_map(AnyMemory::visited_lists_mut)
                .collect(),
            _ => Vec::new(),
        }
    }
}

impl AnyReward {
    /// The `kind` name of the reward (see [`reward_kinds`]).
    pub fn kind(&self) -> &'static str {
        reward_kinds()
            .iter()
            .find(|k| k.built(self))
            .expect("every reward kind is in the table")
            .name
    }

    /// [`Reward::step`] for sums, scaled rewards and memories of the wrong shape; kept out of
    /// line so the common, flat case stays small enough to inline.
    #[inline(never)]
    fn step_nested(&self, memory: &mut AnyMemory, ctx: &StepContext<'_>) -> RewardTerms {
        match (self, &mut *memory) {
            (AnyReward::Sum(rs), AnyMemory::Sum(ms)) if rs.len() == ms.len() => rs
                .iter()
                .zip(ms.iter_mut())
                .fold(RewardTerms::ZERO, |acc, (r, m)| acc + r.step(m, ctx)),
            // A wrong-shaped memory is replaced by the inner reward's own fallback.
            (AnyReward::Scaled { factor, inner }, m) => inner.step(m, ctx).scaled(*factor),
            _ => {
                *memory = self.new_memory();
                self.step(memory, ctx)
            }
        }
    }

    /// A default memory of the right shape.
    fn blank(&self) -> AnyMemory {
        match self {
            AnyReward::None(_) | AnyReward::Binary(_) => AnyMemory::Empty,
            AnyReward::Parent(_) | AnyReward::Depth(_) | AnyReward::Area(_) => {
                AnyMemory::Objects(ObjectMemory::default())
            }
            AnyReward::Reference(_) => AnyMemory::Reference(ReferenceMemory::default()),
            AnyReward::Geodesic(_) => AnyMemory::Geodesic(GeodesicMemory::default()),
            AnyReward::Potential(_) => AnyMemory::Potential(PotentialMemory::default()),
            AnyReward::Sum(rs) => AnyMemory::Sum(rs.iter().map(AnyReward::blank).collect()),
            AnyReward::Scaled { inner, .. } => inner.blank(),
        }
    }

    /// Whether `m` has the right shape.
    fn fits(&self, m: &AnyMemory) -> bool {
        match (self, m) {
            (AnyReward::None(_) | AnyReward::Binary(_), _) => true,
            (
                AnyReward::Parent(_) | AnyReward::Depth(_) | AnyReward::Area(_),
                AnyMemory::Objects(_),
            )
            | (AnyReward::Reference(_), AnyMemory::Reference(_))
            | (AnyReward::Geodesic(_), AnyMemory::Geodesic(_))
            | (AnyReward::Potential(_), AnyMemory::Potential(_)) => true,
            (AnyReward::Sum(rs), AnyMemory::Sum(ms)) => {
                rs.len() == ms.len() && rs.iter().zip(ms).all(|(r, m)| r.fits(m))
            }
            (AnyReward::Scaled { inner, .. }, m) => inner.fits(m),
            _ => false,
        }
    }
}

impl Reward for AnyReward {
    type Memory = AnyMemory;

    #[inline]
    fn step(&self, memory: &mut AnyMemory, ctx: &StepContext<'_>) -> RewardTerms {
        match (self, &mut *memory) {
            (AnyReward::None(r), _) => r.step(&mut (), ctx),
            (AnyReward::Binary(r), _) => r.step(&mut (), ctx),
            (AnyReward::Parent(r), AnyMemory::Objects(m)) => r.step(m, ctx),
            (AnyReward::Depth(r), AnyMemory::Objects(m)) => r.step(m, ctx),
            (AnyReward::Area(r), AnyMemory::Objects(m)) => r.step(m, ctx),
            (AnyReward::Reference(r), AnyMemory::Reference(m)) => r.step(m, ctx),
            (AnyReward::Geodesic(r), AnyMemory::Geodesic(m)) => r.step(m, ctx),
            (AnyReward::Potential(r), AnyMemory::Potential(m)) => r.step(m, ctx),
            _ => self.step_nested(memory, ctx),
        }
    }

    fn reset(&self, memory: &mut AnyMemory) {
        if !self.fits(memory) {
            *memory = self.blank();
        }
        match (self, memory) {
            (AnyReward::Parent(r), AnyMemory::Objects(m)) => r.reset(m),
            (AnyReward::Depth(r), AnyMemory::Objects(m)) => r.reset(m),
            (AnyReward::Area(r), AnyMemory::Objects(m)) => r.reset(m),
            (AnyReward::Reference(r), AnyMemory::Reference(m)) => r.reset(m),
            (AnyReward::Geodesic(r), AnyMemory::Geodesic(m)) => r.reset(m),
            (AnyReward::Potential(r), AnyMemory::Potential(m)) => r.reset(m),
            (AnyReward::Sum(rs), AnyMemory::Sum(ms)) => {
                for (r, m) in rs.iter().zip(ms.iter_mut()) {
                    r.reset(m);
                }
            }
            (AnyReward::Scaled { inner, .. }, m) => inner.reset(m),
            _ => {}
        }
    }
}
