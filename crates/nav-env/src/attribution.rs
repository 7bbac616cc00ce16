//! Which objects paid a step's partial reward: the attribution behind
//! [`TrajectoryStep::objects`](crate::metrics::TrajectoryStep::objects), computed only while
//! an environment records trajectories ([`NavEnv::record_trajectory`](crate::NavEnv::record_trajectory)).

use reward_shaping::{AnyMemory, AnyReward, Reward, RewardTerms, Sighting, StepContext};
use scene_core::Target;

/// The sightings without which the reward, from memory `before`, pays different partial terms
/// than `terms` (leave one out: exact for rewards that pay per object, empty when only several
/// together make a difference).
pub(crate) fn paying_sightings(
    reward: &AnyReward,
    before: &AnyMemory,
    ctx: &StepContext<'_>,
    terms: &RewardTerms,
) -> Vec<u16> {
    let mut rest: Vec<Sighting> = Vec::with_capacity(ctx.sightings.len());
    let mut paid = Vec::new();
    for (k, s) in ctx.sightings.iter().enumerate() {
        rest.clear();
        rest.extend(
            ctx.sightings
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, s)| *s),
        );
        let mut memory = before.clone();
        let alt = reward.step(
            &mut memory,
            &StepContext {
                sightings: &rest,
                ..*ctx
            },
        );
        if (alt.partial_target - terms.partial_target).abs() > 1e-7
            || (alt.partial_parents - terms.partial_parents).abs() > 1e-7
        {
            paid.push(u16::try_from(s.object).unwrap_or(u16::MAX));
        }
    }
    paid
}

/// The objects that may have paid this step's partial terms (see [`TrajectoryStep::objects`]),
/// and the update of the objects seen so far. Empty (and allocation-free) at steps that paid no
/// partial reward.
pub(crate) fn partial_candidates(
    sightings: &[Sighting],
    target: Target,
    terms: &RewardTerms,
    seen_visible: &mut Vec<u16>,
    seen_frame: &mut Vec<u16>,
) -> Vec<u16> {
    let (pays_target, pays_parents) = (terms.partial_target != 0.0, terms.partial_parents != 0.0);
    let id = |s: &Sighting| u16::try_from(s.object).unwrap_or(u16::MAX);
    let mut objects = Vec::new();
    if pays_target || pays_parents {
        let wanted = |s: &&Sighting| {
            if target.contains(s.object_type) {
                pays_target
            } else {
                pays_parents
            }
        };
        objects.extend(
            sightings
                .iter()
                .filter(wanted)
                .filter(|s| s.visible && !seen_visible.contains(&id(s)))
                .map(id),
        );
        if objects.is_empty() {
            objects.extend(
                sightings
                    .iter()
                    .filter(wanted)
                    .filter(|s| !seen_frame.contains(&id(s)))
                    .map(id),
            );
        }
        if objects.is_empty() {
            objects.extend(
                sightings
                    .iter()
                    .filter(wanted)
                    .filter(|s| s.visible)
                    .map(id),
            );
        }
    }
    for s in sightings {
        let o = id(s);
        if s.visible && !seen_visible.contains(&o) {
            seen_visible.push(o);
        }
        if !seen_frame.contains(&o) {
            seen_frame.push(o);
        }
    }
    objects
}

#[cfg(test)]
mod tests {
    use scene_core::ObjectType;

    use super::*;

    #[test]
    fn partial_reward_candidates_are_the_newly_seen_objects_of_the_paying_kind() {
        let sight = |object, object_type, visible| Sighting {
            object,
            object_type,
            visible,
            box_area: 0.1,
            mean_box_depth: 1.0,
        };
        let t = ObjectType::Toaster;
        let parents = RewardTerms {
            partial_parents: 0.3,
            ..RewardTerms::ZERO
        };
        let (mut vis, mut frame) = (Vec::new(), Vec::new());
        // Nothing paid: no candidates, but the sightings are remembered.
        let seen = [sight(1, ObjectType::Cabinet, true), sight(2, t, true)];
        assert!(
            partial_candidates(&seen, t.into(), &RewardTerms::ZERO, &mut vis, &mut frame)
                .is_empty()
        );
        let now = [
            sight(1, ObjectType::Cabinet, true),
            sight(3, ObjectType::CounterTop, true),
            sight(4, ObjectType::Sink, false),
            sight(2, t, true),
        ];
        assert_eq!(
            partial_candidates(&now, t.into(), &parents, &mut vis, &mut frame),
            vec![3]
        );
        // Nothing newly visible: the newly in-frame ones, else every visible one.
        let later = [
            sight(4, ObjectType::Sink, true),
            sight(5, ObjectType::Pan, false),
        ];
        let _ = partial_candidates(&later, t.into(), &RewardTerms::ZERO, &mut vis, &mut frame);
        let again = [
            sight(1, ObjectType::Cabinet, true),
            sight(6, ObjectType::Pot, false),
        ];
        assert_eq!(
            partial_candidates(&again, t.into(), &parents, &mut vis, &mut frame),
            vec![6]
        );
        let target = RewardTerms {
            partial_target: 1.0,
            ..RewardTerms::ZERO
        };
        assert_eq!(
            partial_candidates(&now, t.into(), &target, &mut vis, &mut frame),
            vec![2]
        );
    }
}
