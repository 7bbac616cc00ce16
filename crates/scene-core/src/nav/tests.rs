//! Tests of the grid controller: headings, keys, the diagonal rules, horizons, settings and
//! grids.

use proptest::prelude::*;

use super::*;

fn square(n: i32) -> Grid {
    let pts = (0..n)
        .flat_map(|x| (0..n).map(move |z| GridPoint { x, z }))
        .collect();
    Grid::new(0.25, pts).unwrap()
}

fn st(x: i32, z: i32, r: u32, h: i32) -> AgentState {
    AgentState {
        x,
        z,
        rotation: Rotation::from_steps(r),
        horizon: h,
    }
}

#[test]
fn headings_follow_unity() {
    let expect = [
        (0, 1),
        (1, 1),
        (1, 0),
        (1, -1),
        (0, -1),
        (-1, -1),
        (-1, 0),
        (-1, 1),
    ];
    for (i, e) in expect.iter().enumerate() {
        assert_eq!(Rotation::from_steps(i as u32).step(), *e);
    }
    assert_eq!(Rotation::from_degrees(-45).unwrap().degrees(), 315);
    assert_eq!(Rotation::from_degrees(450).unwrap().degrees(), 90);
    assert!(Rotation::from_degrees(30).is_err());
}

#[test]
fn keys_match_the_reference_format() {
    assert_eq!(st(-6, 18, 4, 0).key(0.25), "-1.50|4.50|180|0");
    assert_eq!(st(0, 1, 1, 30).key(0.25), "0.00|0.25|45|30");
}

#[test]
fn diagonal_rules_past_a_blocked_corner() {
    // (0,0) → (1,1) with (1,0) blocked and (0,1) open, then with both blocked.
    let one = Grid::new(
        0.25,
        vec![
            GridPoint { x: 0, z: 0 },
            GridPoint { x: 1, z: 1 },
            GridPoint { x: 0, z: 1 },
        ],
    )
    .unwrap();
    let none = Grid::new(
        0.25,
        vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 1, z: 1 }],
    )
    .unwrap();
    let r = Rotation::from_steps(1);
    for (rule, one_ok, none_ok) in [
        (DiagonalRule::Free, true, true),
        (DiagonalRule::OneSide, true, false),
        (DiagonalRule::BothSides, false, false),
    ] {
        assert_eq!(one.move_target(0, 0, r, rule).is_some(), one_ok, "{rule:?}");
        assert_eq!(
            none.move_target(0, 0, r, rule).is_some(),
            none_ok,
            "{rule:?}"
        );
    }
}

#[test]
fn horizon_limits() {
    let g = square(2);
    let cfg = NavConfig::default();
    assert!(!step(&g, &cfg, &st(0, 0, 0, 0), Action::LookUp).success);
    assert!(!step(&g, &cfg, &st(0, 0, 0, 30), Action::LookDown).success);
    assert_eq!(
        step(&g, &cfg, &st(0, 0, 0, 0), Action::LookDown)
            .state
            .horizon,
        30
    );
    let cfg3 = NavConfig {
        horizons: vec![-30, 0, 30, 60],
        ..NavConfig::default()
    };
    assert_eq!(
        step(&g, &cfg3, &st(0, 0, 0, 0), Action::LookUp)
            .state
            .horizon,
        -30
    );
}

#[test]
fn config_validation() {
    assert!(NavConfig::default().validate().is_ok());
    for bad in [vec![], vec![30, 0], vec![0, 0]] {
        let c = NavConfig {
            horizons: bad,
            ..NavConfig::default()
        };
        assert!(c.validate().is_err());
    }
    let c = NavConfig {
        grid_size: 0.0,
        ..NavConfig::default()
    };
    assert!(c.validate().is_err());
    assert!(Grid::new(0.25, vec![]).is_err());
    assert!(
        Grid::new(
            0.25,
            vec![GridPoint { x: 1, z: 1 }, GridPoint { x: 1, z: 1 }]
        )
        .is_err()
    );
}

#[test]
fn far_apart_points_are_refused_instead_of_allocating() {
    let far = vec![
        GridPoint { x: i32::MIN, z: 0 },
        GridPoint { x: i32::MAX, z: 0 },
    ];
    let err = Grid::new(0.25, far).unwrap_err();
    assert!(err.to_string().contains("cells"), "{err}");
    let wide = vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 5000, z: 5000 }];
    assert!(Grid::new(0.25, wide).is_err());
    let ok = vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 4095, z: 4095 }];
    assert_eq!(Grid::new(0.25, ok).unwrap().len(), 2);
}

#[test]
fn grids_deserialize_only_when_consistent() {
    let g = Grid::new(
        0.25,
        vec![GridPoint { x: 2, z: -1 }, GridPoint { x: 0, z: 3 }],
    )
    .unwrap();
    let json = serde_json::to_value(&g).unwrap();
    let back: Grid = serde_json::from_value(json.clone()).unwrap();
    assert_eq!(back, g);
    assert_eq!(back.index_of(0, 3), Some(1));
    // A tampered lookup table, a repeated point, or a bad step are errors, not panics later.
    let mut cells = json.clone();
    cells["cells"][0] = serde_json::json!(7);
    assert!(serde_json::from_value::<Grid>(cells).is_err());
    let mut width = json.clone();
    width["width"] = serde_json::json!(1000);
    assert!(serde_json::from_value::<Grid>(width).is_err());
    let mut twice = json.clone();
    twice["points"][1] = twice["points"][0].clone();
    assert!(serde_json::from_value::<Grid>(twice).is_err());
    let mut step = json;
    step["step"] = serde_json::json!(-1.0);
    assert!(serde_json::from_value::<Grid>(step).is_err());
}

fn arb_action() -> impl Strategy<Value = Action> {
    (0usize..NUM_ACTIONS).prop_map(|i| Action::from_index(i).unwrap())
}

proptest! {
    #[test]
    fn rotations_compose_back_to_identity(x in 0i32..4, z in 0i32..4, r in 0u32..8, n in 1usize..9) {
        let g = square(4);
        let cfg = NavConfig::default();
        let s0 = st(x, z, r, 0);
        let mut s = s0;
        for _ in 0..n { s = step(&g, &cfg, &s, Action::RotateLeft).state; }
        for _ in 0..n { s = step(&g, &cfg, &s, Action::RotateRight).state; }
        prop_assert_eq!(s, s0);
        for _ in 0..8 { s = step(&g, &cfg, &s, Action::RotateRight).state; }
        prop_assert_eq!(s, s0);
    }

    #[test]
    fn look_up_undoes_look_down(r in 0u32..8) {
        let g = square(2);
        let cfg = NavConfig::default();
        let s0 = st(0, 0, r, 0);
        let down = step(&g, &cfg, &s0, Action::LookDown);
        prop_assert!(down.success);
        prop_assert_eq!(step(&g, &cfg, &down.state, Action::LookUp).state, s0);
    }

    /// With any configured horizon set: LookUp∘LookDown and LookDown∘LookUp are the
    /// identity wherever the first action succeeds, and each fails exactly at its end of
    /// the list.
    #[test]
    fn look_actions_invert_each_other_for_any_horizon_set(
        set in proptest::collection::btree_set(-6i32..=6, 1..6),
        pick in any::<prop::sample::Index>(),
        r in 0u32..8,
    ) {
        let horizons: Vec<i32> = set.into_iter().map(|h| h * 15).collect();
        let cfg = NavConfig { horizons: horizons.clone(), ..NavConfig::default() };
        cfg.validate().unwrap();
        let g = square(2);
        let i = pick.index(horizons.len());
        let s0 = st(1, 0, r, horizons[i]);
        let down = step(&g, &cfg, &s0, Action::LookDown);
        prop_assert_eq!(down.success, i + 1 < horizons.len());
        if down.success {
            prop_assert_eq!(down.state.horizon, horizons[i + 1]);
            prop_assert_eq!(step(&g, &cfg, &down.state, Action::LookUp).state, s0);
        } else {
            prop_assert_eq!(down.state, s0);
        }
        let up = step(&g, &cfg, &s0, Action::LookUp);
        prop_assert_eq!(up.success, i > 0);
        if up.success {
            prop_assert_eq!(up.state.horizon, horizons[i - 1]);
            prop_assert_eq!(step(&g, &cfg, &up.state, Action::LookDown).state, s0);
        } else {
            prop_assert_eq!(up.state, s0);
        }
        // A horizon outside the set can neither look up nor down.
        let odd = st(1, 0, r, 7);
        prop_assert!(!step(&g, &cfg, &odd, Action::LookUp).success);
        prop_assert!(!step(&g, &cfg, &odd, Action::LookDown).success);
    }

    #[test]
    fn failed_actions_leave_the_state(
        cells in proptest::collection::btree_set((0i32..5, 0i32..5), 1..25),
        pick in any::<prop::sample::Index>(),
        r in 0u32..8, h in prop::sample::select(vec![0, 30]), a in arb_action(),
    ) {
        let pts: Vec<GridPoint> = cells.iter().map(|(x, z)| GridPoint { x: *x, z: *z }).collect();
        let p = pts[pick.index(pts.len())];
        let g = Grid::new(0.25, pts).unwrap();
        let cfg = NavConfig::default();
        let s = st(p.x, p.z, r, h);
        let t = step(&g, &cfg, &s, a);
        if !t.success { prop_assert_eq!(t.state, s); }
        // Whatever happens, the agent stays on reachable cells and allowed horizons.
        prop_assert!(g.contains(t.state.x, t.state.z));
        prop_assert!(cfg.horizon_index(t.state.horizon).is_some());
        // A successful move changes exactly the position, by one heading step.
        if a == Action::MoveAhead && t.success {
            let (dx, dz) = s.rotation.step();
            prop_assert_eq!((t.state.x, t.state.z), (s.x + dx, s.z + dz));
        }
    }
}
