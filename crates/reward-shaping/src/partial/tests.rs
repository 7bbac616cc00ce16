use super::test_util::*;
use super::*;
use approx::assert_relative_eq;
use scene_core::ObjectType::*;

fn spec(closeness: Measure, payout: Payout, aggregate: Aggregate) -> PartialSpec {
    PartialSpec::new(
        0.5,
        closeness,
        payout,
        aggregate,
        SightingRule::InFrame,
        None,
        weight_table(&kitchen_prior(), true, true),
    )
}

#[test]
fn closeness_factors() {
    let d = Measure::Depth { m: -0.15, c: 1.0 };
    assert_relative_eq!(d.factor(0.0, 0.0), 1.0);
    assert_relative_eq!(d.factor(2.0, 0.0), 0.7);
    assert_relative_eq!(d.factor(10.0, 0.0), 0.0);
    assert_relative_eq!(Measure::Area.factor(0.09, 0.04), 1.0 / 3.0, epsilon = 1e-6);
    assert_relative_eq!(Measure::Area.factor(0.01, 0.04), 0.0);
    assert_relative_eq!(Measure::Constant.factor(5.0, 1.0), 1.0);
}

#[test]
fn memory_clears_in_place_and_grows() {
    let mut m = ObjectMemory::with_capacity(4);
    assert_relative_eq!(m.first_area(2, 0.3), 0.3);
    assert_relative_eq!(m.first_area(2, 0.9), 0.3, epsilon = 0.0);
    assert!(m.has_seen(2) && !m.has_seen(3));
    m.clear();
    assert!(!m.has_seen(2));
    assert_relative_eq!(m.first_area(2, 0.9), 0.9);
    m.first_area(1000, 0.5);
    assert!(m.capacity() > 1000 && m.has_seen(1000));
    m.epoch = u32::MAX;
    m.first_area(3, 0.5);
    m.clear();
    assert!(!m.has_seen(3) && m.epoch == 1);
}

#[test]
fn max_aggregation_pays_one_object_and_defers_the_rest() {
    let s = spec(Measure::Constant, Payout::FirstSight, Aggregate::Max);
    let mut m = ObjectMemory::default();
    let seen = [
        see(1, DiningTable, true, 0.2, 1.0),
        see(2, CounterTop, true, 0.2, 1.0),
    ];
    let ctx = toaster_step(&seen);
    let (t, p) = s.step(&mut m, &ctx);
    assert_relative_eq!(t, 0.0);
    assert_relative_eq!(p, 0.45);
    let (_, p) = s.step(&mut m, &ctx);
    assert_relative_eq!(p, 0.05);
    let (_, p) = s.step(&mut m, &ctx);
    assert_relative_eq!(p, 0.0);
}

#[test]
fn unusable_measurements_and_done_pay_nothing() {
    let s = spec(Measure::Area, Payout::EveryStep, Aggregate::Sum);
    let mut m = ObjectMemory::default();
    let seen = [
        see(1, Toaster, true, 0.0, 1.0),
        see(2, CounterTop, true, f32::NAN, 1.0),
    ];
    let (t, p) = s.step(&mut m, &toaster_step(&seen));
    assert_relative_eq!(t + p.abs(), 0.0);
    assert!(!m.has_seen(1) && !m.has_seen(2));
    let seen = [see(1, Toaster, true, 0.1, 1.0)];
    let mut done = toaster_step(&seen);
    done.action = scene_core::Action::Done;
    let (t, p) = s.step(&mut m, &done);
    assert_relative_eq!(t.abs() + p.abs(), 0.0);
    assert!(!m.has_seen(1));
}

#[test]
fn out_of_range_object_indices_are_ignored() {
    let s = spec(Measure::Constant, Payout::EveryStep, Aggregate::Sum);
    let mut m = ObjectMemory::default();
    let seen = [
        see(u32::MAX, Toaster, true, 0.1, 1.0),
        see(3, Toaster, true, 0.1, 1.0),
    ];
    let (t, _) = s.step(&mut m, &toaster_step(&seen));
    assert_relative_eq!(t, 0.5);
    assert_eq!(m.capacity(), DEFAULT_OBJECT_CAPACITY);
}

#[test]
fn replace_drops_the_penalty_only_when_something_is_paid() {
    let base = RewardTerms {
        step_penalty: -0.01,
        ..RewardTerms::ZERO
    };
    let t = combine(base, (0.0, 0.2), PenaltyMode::Replace);
    assert_relative_eq!(t.total(), 0.2);
    let t = combine(base, (0.0, 0.0), PenaltyMode::Replace);
    assert_relative_eq!(t.total(), -0.01);
    let t = combine(base, (0.1, 0.2), PenaltyMode::Add);
    assert_relative_eq!(t.total(), 0.29);
}
