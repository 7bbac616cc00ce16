use super::*;
use crate::partial::test_util::see;
use crate::{Sighting, StateKey};
use approx::assert_relative_eq;
use proptest::prelude::*;
use scene_core::Action::{self, *};
use scene_core::ObjectType::*;
use scene_core::RoomType::{self, *};

/// Toaster: CounterTop 0.9, DiningTable 0.1; ToiletPaper: Toilet 0.35, Cabinet 0.11;
/// Spatula: Sink 0.03, CounterTop 0.87, SinkBasin 0.5 (made up, to test the dict order).
fn prior() -> Arc<RelationPrior> {
    Arc::new(
        RelationPrior::from_entries([
            (Kitchen, Toaster, CounterTop, 0.9),
            (Kitchen, Toaster, DiningTable, 0.1),
            (Bathroom, ToiletPaper, Toilet, 0.35),
            (Bathroom, ToiletPaper, Cabinet, 0.11),
            (Kitchen, Spatula, Sink, 0.03),
            (Kitchen, Spatula, CounterTop, 0.87),
            (Kitchen, Spatula, SinkBasin, 0.5),
        ])
        .unwrap(),
    )
}

fn reward(cfg: ReferenceConfig) -> ReferenceReward {
    ReferenceReward::new(cfg, prior()).unwrap()
}

fn dense(variant: ReferenceVariant) -> ReferenceReward {
    reward(ReferenceConfig {
        variant,
        ..ReferenceConfig::default()
    })
}

fn at(x: i32) -> StateKey {
    StateKey {
        x,
        z: 0,
        rotation: 0,
        horizon: 0,
    }
}

/// A scripted step: action, state, sightings, target, room.
struct Script<'a> {
    r: &'a ReferenceReward,
    m: ReferenceMemory,
    target: Target,
    room: RoomType,
    scene: u32,
}

impl<'a> Script<'a> {
    fn new(r: &'a ReferenceReward, target: impl Into<Target>, room: RoomType) -> Self {
        Script {
            r,
            m: r.new_memory(),
            target: target.into(),
            room,
            scene: 1,
        }
    }

    fn step(&mut self, action: Action, x: i32, seen: &[Sighting], success: bool) -> RewardTerms {
        let ctx = StepContext::new(action, self.target, self.room, seen)
            .with_state(at(x))
            .with_scene(self.scene)
            .with_success(success);
        self.r.step(&mut self.m, &ctx)
    }

    fn total(&mut self, action: Action, x: i32, seen: &[Sighting]) -> f32 {
        self.step(action, x, seen, false).total()
    }
}

#[test]
fn substring_matching_on_type_names() {
    let r = reward(ReferenceConfig::default());
    assert!(r.name_matches(Toilet, ToiletPaper));
    assert!(r.name_matches(Toilet, ToiletPaperHanger));
    assert!(r.name_matches(Sink, SinkBasin));
    assert!(r.name_matches(Desk, DeskLamp));
    assert!(r.name_matches(Bathtub, BathtubBasin));
    assert!(r.name_matches(Towel, HandTowel) && r.name_matches(Towel, TowelHolder));
    assert!(!r.name_matches(ToiletPaper, Toilet));
    assert!(r.name_matches(Apple, Apple));
}

#[test]
fn sparse_gate_replace_seen_list_and_success() {
    let r = reward(ReferenceConfig::default());
    let mut s = Script::new(&r, Toaster, Kitchen);
    let counter = [
        see(3, CounterTop, true, 0.3, 1.0),
        see(4, DiningTable, true, 0.2, 2.0),
    ];
    // New state: −0.01 whatever is visible.
    assert_relative_eq!(s.total(MoveAhead, 0, &counter), -0.01);
    // Revisit (a failed move): the partial reward replaces the penalty, one parent per step.
    assert_relative_eq!(s.total(MoveAhead, 0, &counter), 0.9);
    assert_relative_eq!(s.total(RotateLeft, 0, &counter), 0.1);
    // Nothing left unseen: the partial reward is the step penalty.
    assert_relative_eq!(s.total(RotateLeft, 0, &counter), -0.01);
    let t = s.step(RotateLeft, 0, &counter, false);
    assert_relative_eq!(t.step_penalty, -0.01);
    assert_relative_eq!(t.partial(), 0.0);
    // A new episode keeps both the visited list and the seen list.
    r.reset(&mut s.m);
    assert_relative_eq!(s.total(RotateLeft, 0, &counter), -0.01);
    assert!(s.m.is_seen(3) && s.m.visited().contains(at(0)));
    // A successful Done: 5 + max Pr over visible parents with the seen list cleared.
    let t = s.step(Done, 1, &counter, true);
    assert_relative_eq!(t.success, 5.0);
    assert_relative_eq!(t.partial_parents, 0.9);
    assert_relative_eq!(t.total(), 5.9);
    // The Done cleared the seen list and added its state to the visited list.
    assert!(!s.m.is_seen(3));
    assert_relative_eq!(s.total(LookDown, 1, &counter), 0.9);
    // Success with no parent in view: 5 − 0.01.
    let t = s.step(Done, 1, &[see(9, Toaster, true, 0.1, 1.0)], true);
    assert_relative_eq!(t.total(), 4.99);
    // An unsuccessful Done pays the penalty and also clears the seen list.
    assert_relative_eq!(s.total(MoveAhead, 1, &counter), 0.9);
    assert_relative_eq!(s.total(Done, 1, &counter), -0.01);
    assert_relative_eq!(s.total(MoveAhead, 1, &counter), 0.9);
}

#[test]
fn no_state_means_a_closed_gate_and_open_gate_means_every_step() {
    let r = reward(ReferenceConfig::default());
    let mut m = r.new_memory();
    let counter = [see(3, CounterTop, true, 0.3, 1.0)];
    let ctx = StepContext::new(MoveAhead, Toaster, Kitchen, &counter);
    assert_relative_eq!(r.step(&mut m, &ctx).total(), -0.01);
    assert_relative_eq!(r.step(&mut m, &ctx).total(), -0.01);
    let open = reward(ReferenceConfig {
        gate: Gate::Open,
        ..ReferenceConfig::default()
    });
    let mut m = open.new_memory();
    assert_relative_eq!(open.step(&mut m, &ctx).total(), 0.9);
    assert_relative_eq!(open.step(&mut m, &ctx).total(), -0.01);
    // Out-of-range object indices are ignored rather than grow the tables.
    let huge = [see(u32::MAX, CounterTop, true, 0.3, 1.0)];
    let ctx = StepContext::new(MoveAhead, Toaster, Kitchen, &huge);
    assert_relative_eq!(open.step(&mut m, &ctx).total(), -0.01);
}

#[test]
fn sparse_ties_and_substring_quirks() {
    // ToiletPaper's parents: Toilet matches ToiletPaper instances themselves.
    let r = reward(ReferenceConfig {
        gate: Gate::Open,
        ..ReferenceConfig::default()
    });
    let mut s = Script::new(&r, ToiletPaper, Bathroom);
    let seen = [
        see(5, ToiletPaper, true, 0.01, 1.0),
        see(6, Cabinet, true, 0.2, 1.0),
    ];
    assert_relative_eq!(s.total(MoveAhead, 0, &seen), 0.35);
    assert!(s.m.is_seen(5));
    assert_relative_eq!(s.total(MoveAhead, 0, &seen), 0.11);
    // Spatula: a SinkBasin matches Sink (0.03, first) and SinkBasin (0.5, last): the sparse
    // reward keeps the last value; ties go to the earlier dictionary entry.
    let mut s = Script::new(&r, Spatula, Kitchen);
    let seen = [
        see(7, SinkBasin, true, 0.1, 1.0),
        see(2, CounterTop, false, 0.3, 1.0),
    ];
    assert_relative_eq!(s.total(MoveAhead, 0, &seen), 0.5);
    let twins = [
        see(8, SinkBasin, true, 0.1, 1.0),
        see(9, SinkBasin, true, 0.1, 1.0),
    ];
    s.total(MoveAhead, 0, &twins);
    assert!(s.m.is_seen(8) && !s.m.is_seen(9));
}

#[test]
fn dense_bbox_by_hand() {
    let r = dense(ReferenceVariant::DenseBbox);
    let mut s = Script::new(&r, Toaster, Kitchen);
    s.total(MoveAhead, 0, &[]);
    // The toaster's first sighting pays 0, replacing the penalty.
    let t = s.step(RotateLeft, 0, &[see(1, Toaster, false, 0.04, 3.0)], false);
    assert_relative_eq!(t.total(), 0.0);
    assert_relative_eq!(t.step_penalty, 0.0);
    // Larger: 5 · (1 − √(0.04/0.16)) = 2.5.
    assert_relative_eq!(
        s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.16, 2.0)]),
        2.5
    );
    // Smaller: the parents. Counter tops 3 (not visible) and 4 (visible) share the first
    // box of their type (0.09): both qualify, both take A0 = 0.09, the first (3) wins with
    // k = 0 since it is not visible.
    let frame = [
        see(1, Toaster, false, 0.1, 2.0),
        see(3, CounterTop, false, 0.09, 3.0),
        see(4, CounterTop, true, 0.25, 1.0),
    ];
    assert_relative_eq!(s.total(RotateLeft, 0, &frame), 0.0);
    // The counter tops grow to 0.36: k = 1 − √(0.25) = 0.5; counter top 3 is not visible,
    // so it pays 10 · 0.9 · 0.5.
    let frame = [
        see(1, Toaster, false, 0.1, 2.0),
        see(3, CounterTop, false, 0.36, 3.0),
        see(4, CounterTop, true, 0.5, 1.0),
    ];
    assert_relative_eq!(s.total(RotateLeft, 0, &frame), 4.5, epsilon = 1e-5);
    // Now only counter top 4 is in frame, visible, larger: 10 · Pr, and it joins the list.
    let frame = [see(4, CounterTop, true, 0.49, 1.0)];
    assert_relative_eq!(s.total(RotateLeft, 0, &frame), 9.0, epsilon = 1e-5);
    assert!(s.m.is_seen(4));
    // Success (merged bonus): 5 + sparse.
    let t = s.step(Done, 0, &frame, true);
    assert_relative_eq!(t.total(), 5.9, epsilon = 1e-5);
    // The Done cleared the tables: the toaster's first sighting again pays 0.
    assert_relative_eq!(
        s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.16, 2.0)]),
        0.0
    );
}

#[test]
fn dense_bbox_branch_bonus_and_legacy_tenth() {
    let r = reward(ReferenceConfig {
        variant: ReferenceVariant::DenseBbox,
        success_bonus: SuccessBonus::Branch,
        legacy_tenth: true,
        ..ReferenceConfig::default()
    });
    let mut s = Script::new(&r, Toaster, Kitchen);
    s.total(MoveAhead, 0, &[]);
    assert_relative_eq!(
        s.total(RotateLeft, 0, &[see(1, Toaster, true, 0.04, 3.0)]),
        0.0
    );
    // Legacy factor: 0.5 · (1 − √(0.04/0.16)).
    assert_relative_eq!(
        s.total(RotateLeft, 0, &[see(1, Toaster, true, 0.16, 2.0)]),
        0.25
    );
    // Branch bonus: the largest area is cleared but A0 kept: 5 + 0.5 · (1 − √(0.04/0.09)).
    let t = s.step(Done, 0, &[see(1, Toaster, true, 0.09, 2.0)], true);
    assert_relative_eq!(t.partial_target, 0.5 / 3.0, epsilon = 1e-6);
    assert_relative_eq!(t.total(), 5.0 + 0.5 / 3.0, epsilon = 1e-6);
    // The quirk of the branch bonus: A0 is kept while the largest area is cleared, so a
    // box smaller than at first sight pays less than 5: 5 + 0.5 · (1 − √(0.04/0.01)).
    s.total(MoveAhead, 0, &[see(1, Toaster, true, 0.04, 3.0)]);
    s.total(MoveAhead, 0, &[see(1, Toaster, true, 0.09, 3.0)]);
    let t = s.step(Done, 0, &[see(1, Toaster, true, 0.01, 3.0)], true);
    assert_relative_eq!(t.total(), 4.5, epsilon = 1e-6);
    // Legacy parents pay Pr (not 10·Pr) when visible.
    s.total(MoveAhead, 1, &[]);
    let t = s.step(MoveAhead, 1, &[see(4, CounterTop, true, 0.2, 1.0)], false);
    assert_relative_eq!(t.total(), 0.9);
}

#[test]
fn dense_depth_by_hand() {
    let r = dense(ReferenceVariant::DenseDepth);
    let mut s = Script::new(&r, Toaster, Kitchen);
    s.total(MoveAhead, 0, &[]);
    // Target at 3 m: 5 · (1 − 0.15 · 2) = 3.5; at 0.5 m: 5 · 1.075 = 5.375 (above 5).
    assert_relative_eq!(
        s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.01, 3.0)]),
        3.5
    );
    assert_relative_eq!(
        s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.01, 4.0)]),
        -0.01
    );
    assert_relative_eq!(
        s.total(RotateLeft, 0, &[see(1, Toaster, false, 0.01, 0.5)]),
        5.375
    );
    // Target out of frame: parents. Counter top at 3 m: 10 · 0.9 · 0.7.
    let far = [see(4, CounterTop, false, 0.2, 3.0)];
    assert_relative_eq!(s.total(RotateLeft, 0, &far), 6.3, epsilon = 1e-5);
    assert_relative_eq!(s.total(RotateLeft, 0, &far), -0.01);
    // Within 1 m (visible or not): the full 10 · Pr, and it joins the seen list.
    let near = [see(4, CounterTop, false, 0.2, 0.8)];
    assert_relative_eq!(s.total(RotateLeft, 0, &near), 9.0, epsilon = 1e-5);
    assert!(s.m.is_seen(4));
    assert_relative_eq!(s.total(RotateLeft, 0, &near), -0.01);
    // Branch bonus with depth: 5 + 5 · f(d_target).
    let branch = reward(ReferenceConfig {
        variant: ReferenceVariant::DenseDepth,
        success_bonus: SuccessBonus::Branch,
        ..ReferenceConfig::default()
    });
    let mut s = Script::new(&branch, Toaster, Kitchen);
    s.total(MoveAhead, 0, &[see(1, Toaster, true, 0.01, 1.0)]);
    let t = s.step(Done, 0, &[see(1, Toaster, true, 0.01, 1.0)], true);
    assert_relative_eq!(t.total(), 10.0);
}

#[test]
fn dense_depth_of_a_group_target_is_its_first_instance_of_any_type() {
    let r = dense(ReferenceVariant::DenseDepth);
    let mut s = Script::new(&r, scene_core::TargetGroup::Lamp, Bedroom);
    s.total(MoveAhead, 0, &[]);
    // The first box of the target's list (object order): the desk lamp at 4 m, 5 · 0.55.
    let lamps = [
        see(2, DeskLamp, false, 0.01, 4.0),
        see(3, FloorLamp, false, 0.01, 3.0),
    ];
    assert_relative_eq!(s.total(RotateLeft, 0, &lamps), 2.75, epsilon = 1e-5);
    // A floor lamp alone at 2 m is nearer: 5 · 0.85.
    let floor_lamp = [see(3, FloorLamp, false, 0.01, 2.0)];
    assert_relative_eq!(s.total(RotateLeft, 0, &floor_lamp), 4.25, epsilon = 1e-5);
    // No member in frame: nothing (the group has no parents in this prior).
    assert_relative_eq!(
        s.total(RotateLeft, 0, &[see(4, Floor, true, 0.5, 1.0)]),
        -0.01
    );
}

#[test]
fn dense_depth_keeps_the_last_matching_parents_value() {
    let r = reward(ReferenceConfig {
        variant: ReferenceVariant::DenseDepth,
        gate: Gate::Open,
        ..ReferenceConfig::default()
    });
    let mut s = Script::new(&r, Spatula, Kitchen);
    // SinkBasin matches Sink (0.03) then SinkBasin (0.5): the depth loop keeps 0.5.
    assert_relative_eq!(
        s.total(MoveAhead, 0, &[see(7, SinkBasin, true, 0.1, 1.0)]),
        5.0
    );
    let bbox = reward(ReferenceConfig {
        variant: ReferenceVariant::DenseBbox,
        gate: Gate::Open,
        ..ReferenceConfig::default()
    });
    let mut s = Script::new(&bbox, Spatula, Kitchen);
    // The bbox loop keeps the first (0.03) because it updates the largest area in between.
    assert_relative_eq!(
        s.total(MoveAhead, 0, &[see(7, SinkBasin, true, 0.1, 1.0)]),
        0.3,
        epsilon = 1e-6
    );
}

#[test]
fn an_episode_of_new_states_does_not_grow_the_visited_list() {
    // `step` must not allocate: after a reset, an episode of up to EPISODE_HEADROOM new
    // states fits in the visited list as it is, however many episodes came before.
    let r = reward(ReferenceConfig::default());
    let mut m = r.new_memory();
    let frame = [see(3, CounterTop, true, 0.3, 1.0)];
    for episode in 0..6i32 {
        r.reset(&mut m);
        let capacity = m.visited().capacity();
        let order = m.visited().order_capacity();
        for i in 0..EPISODE_HEADROOM as i32 {
            let ctx = StepContext::new(MoveAhead, Toaster, Kitchen, &frame).with_state(StateKey {
                x: i,
                z: episode,
                rotation: 0,
                horizon: 0,
            });
            r.step(&mut m, &ctx);
        }
        assert_eq!(m.visited().capacity(), capacity, "episode {episode}");
        assert_eq!(m.visited().order_capacity(), order, "episode {episode}");
        assert_eq!(m.visited().len(), (episode as usize + 1) * EPISODE_HEADROOM);
    }
}

#[test]
fn dense_depth_ignores_unknown_depths() {
    // A box whose depth is unknown (perception's 0) is not the nearest possible box: it
    // counts as not in frame, so the parents get their turn and the target's minimum stays.
    let r = reward(ReferenceConfig {
        variant: ReferenceVariant::DenseDepth,
        gate: Gate::Open,
        ..ReferenceConfig::default()
    });
    let mut s = Script::new(&r, Toaster, Kitchen);
    let frame = [
        see(1, Toaster, false, 0.01, 0.0),
        see(4, CounterTop, false, 0.2, 3.0),
    ];
    assert_relative_eq!(s.total(MoveAhead, 0, &frame), 6.3, epsilon = 1e-5);
    assert_relative_eq!(
        s.total(MoveAhead, 0, &[see(1, Toaster, false, 0.01, 3.0)]),
        3.5
    );
}

#[test]
fn tables_persist_within_a_scene_but_not_across_scenes() {
    let r = reward(ReferenceConfig {
        gate: Gate::Open,
        ..ReferenceConfig::default()
    });
    let mut s = Script::new(&r, Toaster, Kitchen);
    let counter = [see(3, CounterTop, true, 0.3, 1.0)];
    assert_relative_eq!(s.total(MoveAhead, 0, &counter), 0.9);
    r.reset(&mut s.m);
    assert_relative_eq!(s.total(MoveAhead, 0, &counter), -0.01, epsilon = 1e-6);
    r.reset(&mut s.m);
    s.scene = 2;
    assert_relative_eq!(s.total(MoveAhead, 0, &counter), 0.9);
}

fn variant() -> impl Strategy<Value = ReferenceConfig> {
    (0..3usize, any::<bool>(), any::<bool>(), any::<bool>()).prop_map(
        |(v, branch, open, legacy)| ReferenceConfig {
            variant: [
                ReferenceVariant::Sparse,
                ReferenceVariant::DenseBbox,
                ReferenceVariant::DenseDepth,
            ][v],
            success_bonus: if branch {
                SuccessBonus::Branch
            } else {
                SuccessBonus::Merged
            },
            gate: if open {
                Gate::Open
            } else {
                Gate::VisitedStates
            },
            legacy_tenth: legacy,
            ..ReferenceConfig::default()
        },
    )
}

proptest! {
    #[test]
    fn reference_is_finite_bounded_and_gated(
        cfg in variant(),
        steps in proptest::collection::vec((0usize..6, 0i32..4, crate::partial::test_util::arb_frame(), any::<bool>()), 1..40),
    ) {
        let r = reward(cfg);
        let mut m = r.new_memory();
        let mut visited = std::collections::BTreeSet::new();
        for (a, x, frame, success) in &steps {
            let action = Action::ALL[*a];
            let success = *success && action == Done;
            let ctx = StepContext::new(action, Toaster, Kitchen, frame)
                .with_state(at(*x))
                .with_success(success);
            let t = r.step(&mut m, &ctx);
            let new_state = visited.insert(*x);
            prop_assert!(t.total().is_finite());
            // Bounded: 5 · 1.15 for the target, 10 · 0.9 for a parent, plus the success.
            prop_assert!(t.partial_target <= 5.75 + 1e-5 && t.partial_parents <= 9.0 + 1e-5);
            // Negative values only come from the branch bonus, where A can be below A0.
            if !(success && cfg.success_bonus == SuccessBonus::Branch) {
                prop_assert!(t.partial_target >= 0.0 && t.partial_parents >= 0.0);
            }
            prop_assert!(t.partial_target.abs() < 1e-7 || t.partial_parents.abs() < 1e-7);
            if success {
                prop_assert!((t.success - 5.0).abs() < 1e-6);
            } else {
                prop_assert!(t.success.abs() < 1e-7);
                if action == Done || (new_state && cfg.gate == Gate::VisitedStates) {
                    // Closed gate: exactly the step penalty.
                    prop_assert!((t.total() + 0.01).abs() < 1e-6);
                }
            }
        }
        // Reset forgets nothing of the visited list.
        r.reset(&mut m);
        if cfg.gate == Gate::VisitedStates {
            prop_assert_eq!(m.visited().len(), visited.len());
        }
    }

    /// `sparse` pays each parent instance at most once between two Dones (MJOLNIR's
    /// `seen_list`), whatever the gate and however long the episode, resets included.
    #[test]
    fn sparse_pays_each_parent_instance_at_most_once_between_dones(
        open in any::<bool>(),
        steps in proptest::collection::vec((0usize..5, 0i32..3, crate::partial::test_util::arb_frame(), any::<bool>()), 1..60),
    ) {
        let r = reward(ReferenceConfig {
            gate: if open { Gate::Open } else { Gate::VisitedStates },
            ..ReferenceConfig::default()
        });
        let mut m = r.new_memory();
        let mut payments = 0usize;
        let mut eligible = std::collections::BTreeSet::new();
        for (a, x, frame, reset) in &steps {
            if *reset {
                r.reset(&mut m);
            }
            for s in frame {
                if s.visible && matches!(s.object_type, CounterTop | DiningTable) {
                    eligible.insert(s.object);
                }
            }
            let ctx = StepContext::new(Action::ALL[*a], Toaster, Kitchen, frame).with_state(at(*x));
            let t = r.step(&mut m, &ctx);
            if t.partial_parents > 0.0 {
                payments += 1;
                // The instance paid is in the seen list from now on.
                let paid: Vec<u32> = frame.iter().map(|s| s.object).filter(|o| m.is_seen(*o)).collect();
                prop_assert!(!paid.is_empty());
            }
            prop_assert!(payments <= eligible.len(), "{} payments for {} instances", payments, eligible.len());
        }
    }
}
