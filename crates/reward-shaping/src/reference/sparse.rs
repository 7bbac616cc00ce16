//! `sparse`: MJOLNIR's parent reward, as the reference code pays it.

use super::{Candidate, Outcome, ReferenceMemory, ReferenceReward};
use crate::StepContext;
use crate::partial::MAX_OBJECT_INDEX;
use crate::prior::ROW;

impl ReferenceReward {
    /// `get_partial_reward`: MJOLNIR's sparse parent reward.
    pub(super) fn sparse(
        &self,
        mem: &mut ReferenceMemory,
        ctx: &StepContext<'_>,
        fresh: bool,
    ) -> Outcome {
        let Some(row) = self.match_row(ctx) else {
            return Outcome::Nothing;
        };
        let mut best: Option<Candidate> = None;
        for (pos, s) in ctx.sightings.iter().enumerate() {
            let m = row[s.object_type as usize & (ROW - 1)];
            if !s.visible || m.first == u8::MAX || s.object >= MAX_OBJECT_INDEX {
                continue;
            }
            if !fresh && mem.slot(s.object).seen {
                continue;
            }
            // The dict keeps the last matching parent's value at the first one's position.
            let c = Candidate {
                value: m.last_pr,
                key: (m.first, pos),
                object: s.object,
                visible: true,
                measure: 0.0,
            };
            if c.beats(&best) {
                best = Some(c);
            }
        }
        match best {
            None => Outcome::Nothing,
            Some(c) => {
                mem.slot_mut(c.object).seen = true;
                Outcome::Parent(c.value)
            }
        }
    }
}
