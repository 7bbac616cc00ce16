use super::*;
use crate::partial::test_util::*;
use crate::{
    DepthReward, Error, GeodesicMemory, Payout, ReferenceVariant, Reward, StepContext, UnknownNames,
};
use approx::assert_relative_eq;
use proptest::prelude::*;
use scene_core::ObjectType::{CounterTop, DiningTable, Toaster};
use scene_core::{Action, DataDir, RoomType, Split};

fn from_toml(text: &str) -> Result<RewardConfig, toml::de::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        reward: RewardConfig,
    }
    toml::from_str::<File>(text).map(|f| f.reward)
}

#[test]
fn toml_configs_with_defaults() {
    let c = from_toml("[reward]\nkind = \"depth\"\npayout = \"increment\"\nk = 0.2\n").unwrap();
    assert_eq!(
        c,
        RewardConfig::Depth(DepthConfig {
            payout: Payout::Increment,
            k: 0.2,
            ..DepthConfig::default()
        })
    );
    assert_eq!(from_toml("[reward]\n").unwrap(), RewardConfig::default());
    // Integers are accepted where floats are expected.
    let c = from_toml("[reward]\nkind = \"binary\"\nsuccess = 10\n").unwrap();
    assert_eq!(
        c,
        RewardConfig::Binary(BinaryConfig {
            success: 10.0,
            ..BinaryConfig::default()
        })
    );
    let c = from_toml(
        "[reward]\nkind = \"reference-code\"\nvariant = \"dense-bbox\"\nsuccess_bonus = \"branch\"\n",
    )
    .unwrap();
    let RewardConfig::ReferenceCode(r) = c else {
        panic!("{c:?}")
    };
    assert_eq!(r.variant, ReferenceVariant::DenseBbox);
    let c = from_toml(
        "[reward]\nkind = \"sum\"\n[[reward.terms]]\nkind = \"depth\"\n[[reward.terms]]\nkind = \"geodesic\"\nstep_penalty = 0\nsuccess = 0\n",
    )
    .unwrap();
    assert!(c.needs_prior() && c.needs_privileged());
    let RewardConfig::Sum(s) = &c else {
        panic!("{c:?}")
    };
    assert_eq!(s.terms.len(), 2);
    assert_eq!(
        from_toml("[reward]\nkind = \"none\"\n").unwrap(),
        RewardConfig::None
    );
}

#[test]
fn toml_errors_name_the_problem() {
    let e = from_toml("[reward]\nkind = \"depth\"\npayot = \"new-best\"\n").unwrap_err();
    assert!(e.to_string().contains("unknown field `payot`"), "{e}");
    let e = from_toml("[reward]\nkind = \"dpeth\"\n").unwrap_err();
    assert!(e.to_string().contains("unknown reward kind `dpeth`"), "{e}");
    let e = from_toml("[reward]\nkind = \"none\"\nk = 1\n").unwrap_err();
    assert!(e.to_string().contains("no field `k`"), "{e}");
    let e = from_toml("[reward]\nkind = 3\n").unwrap_err();
    assert!(e.to_string().contains("must be a string"), "{e}");
    let e = from_toml("[reward]\nkind = \"area\"\npayout = \"sometimes\"\n").unwrap_err();
    assert!(e.to_string().contains("sometimes"), "{e}");
}

#[test]
fn every_kind_round_trips_through_toml_and_json() {
    let all = [
        RewardConfig::None,
        RewardConfig::default(),
        RewardConfig::Parent(ParentConfig {
            max_distance: Some(1.0),
            ..ParentConfig::default()
        }),
        RewardConfig::Parent(ParentConfig::default()),
        RewardConfig::Depth(DepthConfig::default()),
        RewardConfig::Area(AreaConfig::default()),
        RewardConfig::Area(AreaConfig {
            success: 0.0,
            r_t: Some(5.0),
            ..AreaConfig::default()
        }),
        RewardConfig::ReferenceCode(ReferenceConfig::default()),
        RewardConfig::Geodesic(GeodesicConfig::default()),
        RewardConfig::Potential(PotentialConfig::default()),
        RewardConfig::Sum(SumConfig {
            terms: vec![RewardConfig::default(), RewardConfig::None],
        }),
        RewardConfig::Scaled(ScaledConfig::default()),
    ];
    for c in all {
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(
            serde_json::from_str::<RewardConfig>(&json).unwrap(),
            c,
            "{json}"
        );
        #[derive(Serialize, Deserialize)]
        struct File {
            reward: RewardConfig,
        }
        let text = toml::to_string(&File { reward: c.clone() }).unwrap();
        assert_eq!(toml::from_str::<File>(&text).unwrap().reward, c, "{text}");
        assert!(c.validate().is_ok());
        assert_eq!(c.build(&kitchen_prior()).unwrap().kind(), c.kind());
    }
}

#[test]
fn validation_errors_name_nested_fields() {
    let c = RewardConfig::Sum(SumConfig {
        terms: vec![
            RewardConfig::default(),
            RewardConfig::Depth(DepthConfig {
                k: -1.0,
                ..DepthConfig::default()
            }),
        ],
    });
    let e = c.validate().unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid reward configuration: `terms[1].k` must be >= 0, got -1"
    );
    assert!(RewardConfig::Sum(SumConfig::default()).validate().is_err());
    let c = RewardConfig::Scaled(ScaledConfig {
        factor: f32::INFINITY,
        ..ScaledConfig::default()
    });
    assert!(c.validate().is_err());
}

#[test]
fn any_reward_matches_the_typed_rewards() {
    let prior = kitchen_prior();
    let frame = [
        see(0, Toaster, false, 0.04, 2.0),
        see(1, CounterTop, true, 0.3, 1.0),
    ];
    let ctx = toaster_step(&frame);
    let typed = DepthReward::new(DepthConfig::default(), prior.clone()).unwrap();
    let any = RewardConfig::Depth(DepthConfig::default())
        .build(&prior)
        .unwrap();
    let (mut tm, mut am) = (typed.new_memory(), AnyMemory::default());
    for _ in 0..3 {
        let (a, b) = (typed.step(&mut tm, &ctx), any.step(&mut am, &ctx));
        assert_relative_eq!(a.total(), b.total());
    }
    // A sum of a scaled depth and a base-less binary, stepped with a wrong-shaped memory.
    let sum = RewardConfig::Sum(SumConfig {
        terms: vec![
            RewardConfig::Scaled(ScaledConfig {
                factor: 2.0,
                reward: Box::new(RewardConfig::Depth(DepthConfig::default())),
            }),
            RewardConfig::Binary(BinaryConfig::default()),
        ],
    })
    .build(&prior)
    .unwrap();
    let mut m = AnyMemory::Geodesic(GeodesicMemory::default());
    let t = sum.step(&mut m, &ctx);
    let depth_first = 0.5 * 0.7 + 0.45 * 0.85;
    assert_relative_eq!(t.partial(), 2.0 * depth_first, epsilon = 1e-6);
    assert_relative_eq!(t.step_penalty, -0.03, epsilon = 1e-7);
    assert_relative_eq!(sum.step(&mut m, &ctx).partial(), 0.0);
    sum.reset(&mut m);
    assert_relative_eq!(
        sum.step(&mut m, &ctx).partial(),
        2.0 * depth_first,
        epsilon = 1e-6
    );
    let done =
        StepContext::new(Action::Done, Toaster, RoomType::Kitchen, &frame).with_success(true);
    assert_relative_eq!(sum.step(&mut m, &done).total(), 15.0);
}

#[test]
fn prior_configs() {
    let data =
        DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("a data folder");
    let json = PriorConfig {
        source: PriorSource::Json,
        path: Some("priors/c2p_prob_ithor_v3_objectgoalnav_abc023b.json".into()),
        ..PriorConfig::default()
    };
    let prior = json.load(&data, Split::Paper).unwrap();
    assert_relative_eq!(
        prior.probability(RoomType::Kitchen, Toaster, CounterTop),
        0.9
    );
    let text =
        "source = \"json\"\npath = \"priors/x.json\"\naliases = { TableTop = \"DiningTable\" }\n";
    let c: PriorConfig = toml::from_str(text).unwrap();
    assert_eq!(c.aliases.get("TableTop"), Some(&DiningTable));
    assert!(matches!(c.load(&data, Split::Paper), Err(Error::Io { .. })));
    for bad in [
        PriorConfig {
            source: PriorSource::Json,
            ..PriorConfig::default()
        },
        PriorConfig {
            path: Some("x.json".into()),
            ..PriorConfig::default()
        },
        PriorConfig {
            source: PriorSource::Json,
            path: Some("x.json".into()),
            exclude_parents: Some(vec![]),
            ..PriorConfig::default()
        },
        PriorConfig {
            unknown_names: UnknownNames::Skip,
            ..PriorConfig::default()
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
    assert!(toml::from_str::<PriorConfig>("sorce = \"json\"").is_err());
    assert!(PriorConfig::default().validate().is_ok());
}

#[test]
fn a_sum_of_depth_and_area_pays_one_base_and_both_partials() {
    // The documented way to add two partial rewards: zero the base of one and keep its R_t.
    let text = "[reward]\nkind = \"sum\"\n[[reward.terms]]\nkind = \"depth\"\n\
                [[reward.terms]]\nkind = \"area\"\nstep_penalty = 0\nsuccess = 0\nr_t = 5\n";
    let sum = from_toml(text).unwrap().build(&kitchen_prior()).unwrap();
    let mut m = sum.new_memory();
    let first = [see(0, Toaster, false, 0.04, 2.0)];
    let t = sum.step(&mut m, &toaster_step(&first));
    assert_relative_eq!(t.step_penalty, -0.01);
    assert_relative_eq!(t.partial_target, 0.35, epsilon = 1e-6);
    // The box grows to 0.16: depth pays 0.5 · 0.85 at 1 m, area 0.5 · (1 − √(1/4)).
    let nearer = [see(0, Toaster, false, 0.16, 1.0)];
    let t = sum.step(&mut m, &toaster_step(&nearer));
    assert_relative_eq!(t.partial_target, 0.425 + 0.25, epsilon = 1e-6);
    let done =
        StepContext::new(Action::Done, Toaster, RoomType::Kitchen, &nearer).with_success(true);
    assert_relative_eq!(sum.step(&mut m, &done).total(), 5.0);
}

/// Every kind's default configuration (and a sum), under random actions and success flags.
fn every_kind() -> Vec<RewardConfig> {
    vec![
        RewardConfig::default(),
        RewardConfig::Parent(ParentConfig::default()),
        RewardConfig::Depth(DepthConfig::default()),
        RewardConfig::Area(AreaConfig::default()),
        RewardConfig::ReferenceCode(ReferenceConfig::default()),
        RewardConfig::ReferenceCode(ReferenceConfig {
            variant: ReferenceVariant::DenseDepth,
            ..ReferenceConfig::default()
        }),
        RewardConfig::Geodesic(GeodesicConfig::default()),
        RewardConfig::Potential(PotentialConfig::default()),
        RewardConfig::Sum(SumConfig {
            terms: vec![
                RewardConfig::Depth(DepthConfig::default()),
                RewardConfig::Area(AreaConfig {
                    step_penalty: 0.0,
                    success: 0.0,
                    r_t: Some(5.0),
                    ..AreaConfig::default()
                }),
            ],
        }),
    ]
}

proptest! {
    #[test]
    fn sums_and_scales_add_up(episode in arb_episode(), factor in -2.0f32..2.0) {
        let prior = kitchen_prior();
        let area_cfg = AreaConfig { step_penalty: 0.0, success: 0.0, r_t: Some(5.0), ..AreaConfig::default() };
        let depth = RewardConfig::Depth(DepthConfig::default()).build(&prior).unwrap();
        let area = RewardConfig::Area(area_cfg).build(&prior).unwrap();
        let both = RewardConfig::Sum(SumConfig { terms: vec![
            RewardConfig::Depth(DepthConfig::default()),
            RewardConfig::Scaled(ScaledConfig { factor, reward: Box::new(RewardConfig::Area(area_cfg)) }),
        ]}).build(&prior).unwrap();
        let (mut md, mut ma, mut mb) = (depth.new_memory(), area.new_memory(), both.new_memory());
        for frame in &episode {
            let ctx = toaster_step(frame);
            let a = area.step(&mut ma, &ctx);
            // The base-less area term pays partials only.
            prop_assert!(a.step_penalty.abs() < 1e-9 && a.success.abs() < 1e-9);
            let want = depth.step(&mut md, &ctx).total() + factor * a.total();
            let got = both.step(&mut mb, &ctx).total();
            prop_assert!((want - got).abs() < 1e-5);
        }
    }

    /// For every kind: each term is finite, and the success term is paid exactly on a
    /// successful Done (5) and is 0 on every other step.
    #[test]
    fn every_kind_pays_success_only_on_a_successful_done(
        steps in proptest::collection::vec((0usize..6, any::<bool>(), arb_frame(), 0.0f32..5.0), 1..40),
    ) {
        for cfg in every_kind() {
            let r = cfg.build(&kitchen_prior()).unwrap();
            let mut m = r.new_memory();
            for (i, (a, success, frame, d)) in steps.iter().enumerate() {
                let action = Action::ALL[*a];
                let success = *success && action == Action::Done;
                let ctx = toaster_step(frame)
                    .with_success(success)
                    .with_privileged(*d, 0.25)
                    .with_state(scene_core::AgentState {
                        x: i as i32 % 3,
                        z: 0,
                        rotation: scene_core::Rotation::from_steps(0),
                        horizon: 0,
                    });
                let mut ctx = ctx;
                ctx.action = action;
                ctx.terminal = action == Action::Done;
                let t = r.step(&mut m, &ctx);
                for v in [t.step_penalty, t.success, t.partial_target, t.partial_parents, t.shaping] {
                    prop_assert!(v.is_finite(), "{}: {:?}", cfg.kind(), t);
                }
                if success {
                    prop_assert!((t.success - 5.0).abs() < 1e-6, "{}: {:?}", cfg.kind(), t);
                } else {
                    prop_assert!(t.success.abs() < 1e-9, "{}: {:?}", cfg.kind(), t);
                }
                if action == Action::Done {
                    r.reset(&mut m);
                }
            }
        }
    }
}

/// The recipe's last step: every kind of the table parses from a minimal section, validates,
/// builds an `AnyReward` of its own kind (with an empty and with a small prior), steps,
/// serializes back under its name, and is listed wherever names are listed.
#[test]
fn every_table_kind_parses_validates_builds_and_is_listed() {
    let kinds = reward_kinds();
    assert_eq!(kinds.len(), kind_names().len());
    assert_eq!(kind_names(), REWARD_KINDS.as_slice());
    let unknown = from_toml("[reward]\nkind = \"no-such-kind\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        unknown.contains(&format!("(expected one of {})", kind_names().join(", "))),
        "{unknown}"
    );
    let listed: Vec<&str> = unknown
        .split("expected one of ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .map(|s| s.split(", ").collect())
        .unwrap_or_default();
    assert_eq!(listed, kind_names());
    let frame = [
        see(0, Toaster, true, 0.04, 1.0),
        see(1, CounterTop, true, 0.3, 1.0),
    ];
    for (i, k) in kinds.iter().enumerate() {
        let name = k.name;
        // Names are kebab-case, unique, documented and listed.
        assert!(
            !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
                && !name.starts_with('-')
                && !name.ends_with('-'),
            "`{name}` is not kebab-case"
        );
        assert!(!k.help.is_empty() && !k.help.contains('\n'), "{name}");
        assert_eq!(kind_names()[i], name);
        assert_eq!(kinds.iter().filter(|o| o.name == name).count(), 1, "{name}");
        assert!(listed.contains(&name), "{name}: {unknown}");
        assert!(std::ptr::eq(reward_kind(name).unwrap(), k), "{name}");

        // `kind = "<name>"` alone reads as the kind's defaults.
        let bare = from_toml(&format!("[reward]\nkind = \"{name}\"\n")).unwrap();
        assert_eq!(bare, k.default_config(), "{name}");
        assert_eq!(bare.kind(), name);
        assert!(std::ptr::eq(bare.info(), k), "{name}");
        if k.example.is_empty() {
            bare.validate()
                .unwrap_or_else(|e| panic!("{name} defaults: {e}"));
        }

        // The minimal valid section validates and builds, with any prior.
        let c = from_toml(&format!("[reward]\nkind = \"{name}\"\n{}\n", k.example))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        c.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        for prior in [Arc::new(RelationPrior::empty()), kitchen_prior()] {
            let r = c.build(&prior).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(r.kind(), name);
            let mut m = r.new_memory();
            let t = r.step(&mut m, &toaster_step(&frame));
            assert!(t.total().is_finite(), "{name}: {t:?}");
        }
        // `needs_prior` and `needs_privileged` answer for every kind.
        let _ = (c.needs_prior(), c.needs_privileged());

        // It serializes under its name, and back.
        let json = serde_json::to_value(&c).unwrap();
        assert_eq!(json["kind"], name, "{json}");
        assert_eq!(serde_json::from_value::<RewardConfig>(json).unwrap(), c);
        // An unknown field names the kind.
        let e = from_toml(&format!("[reward]\nkind = \"{name}\"\nno_such_field = 1\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no_such_field"), "{name}: {e}");
    }
}

#[test]
fn visited_lists_are_the_reference_terms_in_order() {
    let prior = kitchen_prior();
    let reference = || RewardConfig::ReferenceCode(ReferenceConfig::default());
    let sum = RewardConfig::Sum(SumConfig {
        terms: vec![
            reference(),
            RewardConfig::Depth(DepthConfig::default()),
            RewardConfig::Scaled(ScaledConfig {
                factor: 2.0,
                reward: Box::new(reference()),
            }),
        ],
    })
    .build(&prior)
    .unwrap();
    let mut m = sum.new_memory();
    assert_eq!(m.visited_lists().len(), 2);
    let frame = [see(1, CounterTop, true, 0.3, 1.0)];
    let at = |x| crate::StateKey {
        x,
        z: 0,
        rotation: 0,
        horizon: 0,
    };
    sum.step(&mut m, &toaster_step(&frame).with_state(at(4)));
    // A state restored into the second list only.
    assert!(m.visited_lists_mut()[1].insert(at(9)));
    let lists: Vec<Vec<crate::StateKey>> = m
        .visited_lists()
        .iter()
        .map(|v| v.keys_from(0).collect())
        .collect();
    assert_eq!(lists, vec![vec![at(4)], vec![at(4), at(9)]]);
    // The other kinds carry none.
    let depth = RewardConfig::Depth(DepthConfig::default())
        .build(&prior)
        .unwrap();
    assert!(depth.new_memory().visited_lists().is_empty());
    assert!(AnyMemory::default().visited_lists_mut().is_empty());
}
