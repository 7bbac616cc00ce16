//! The model table walked row by row: every registered kind shows up everywhere a kind is
//! named or built (parsing, `Display`, serde, the unknown-name error, both presets, a
//! forward pass, a checkpoint). The last step of "how to add a model" (`docs/ARCHITECTURE.md`):
//! a new row in `kinds.rs` passes this test without editing it.

mod common;

use agents::{
    ActorCritic, AnyConfig, Error, MODELS, ModelKind, NUM_ACTIONS, Preset, Priors, checkpoint,
    to_vec,
};
use burn::prelude::*;
use common::{param_values, random_inputs};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The names the unknown-name error lists, in its order.
fn listed_names() -> Vec<String> {
    let message = "no-such-model"
        .parse::<ModelKind>()
        .expect_err("not a model name");
    assert!(matches!(message, Error::UnknownKind(_)));
    let message = message.to_string();
    let list = message
        .split_once("(expected ")
        .and_then(|(_, rest)| rest.strip_suffix(')'))
        .unwrap_or_else(|| panic!("a name list in {message:?}"));
    let (head, last) = list.rsplit_once(" or ").unwrap_or(("", list));
    head.split(", ")
        .filter(|n| !n.is_empty())
        .chain([last])
        .map(str::to_owned)
        .collect()
}

#[test]
fn every_registered_model_shows_up_everywhere() {
    let priors = Priors::load(
        &scene_core::DataDir::new(ithor_data::shipped().expect("the shipped data"))
            .expect("a data folder"),
    )
    .expect("the shipped priors");
    let dev = Device::flex();
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    assert_eq!(MODELS.len(), ModelKind::ALL.len());
    assert_eq!(listed_names(), ModelKind::NAMES);
    for (i, spec) in MODELS.iter().enumerate() {
        let kind = spec.kind;
        let name = spec.name;
        // Names: table order, parsing, Display, help, serde.
        assert_eq!(ModelKind::ALL[i], kind, "{name}: table order");
        assert_eq!(ModelKind::NAMES[i], name);
        assert_eq!(kind.spec(), spec);
        assert_eq!(name.parse::<ModelKind>().unwrap(), kind, "{name} parses");
        assert_eq!(kind.to_string(), name, "{name}: Display");
        assert_eq!(kind.to_string().parse::<ModelKind>().unwrap(), kind);
        assert_eq!(kind.help(), spec.help);
        assert!(
            !spec.help.is_empty() && !spec.help.contains('\n'),
            "{name}: one line of help"
        );
        assert_eq!(serde_json::to_string(&kind).unwrap(), format!("\"{name}\""));
        let back: ModelKind = serde_json::from_str(&format!("\"{name}\"")).unwrap();
        assert_eq!(back, kind);

        // Both presets build (the paper one only constructed, to keep the test short).
        for preset in Preset::ALL {
            let c = AnyConfig::preset(kind, preset);
            assert_eq!(c.kind(), kind, "{name} {preset}");
            assert_eq!(c.matching_preset(), Some(preset), "{name} {preset}");
        }
        let paper = AnyConfig::preset(kind, Preset::Paper)
            .init(&priors, &dev)
            .unwrap_or_else(|e| panic!("{name} paper: {e}"));
        assert_eq!(paper.kind(), kind);
        assert_eq!(paper.info().hidden, 512, "{name} paper");
        let config = AnyConfig::preset(kind, Preset::Compact);
        let model = config.init(&priors, &dev).unwrap();
        assert_eq!(model.kind(), kind);
        assert_eq!(model.config(), config);
        assert_eq!(model.info().layout, config.layout());
        if !spec.needs_priors {
            // What the table says: the priors change nothing.
            let shell = config.init_without_priors(&dev);
            assert_eq!(param_values(&shell), param_values(&model), "{name}");
        }

        // A batch of 2 forwards to finite logits over the 6 actions.
        let inputs = random_inputs(model.info().layout, 2, &mut rng, false);
        let out = model.forward(&inputs, model.initial_state(2));
        assert_eq!(out.logits.dims(), [2, NUM_ACTIONS], "{name}");
        assert_eq!(out.value.dims(), [2, 1], "{name}");
        let logits = to_vec(out.logits);
        assert!(logits.iter().all(|x| x.is_finite()), "{name}: {logits:?}");

        // A checkpoint saves and loads as this kind, with the same outputs.
        let path = dir.path().join(name).join("model");
        let meta = checkpoint::save(&model, &path).unwrap();
        assert_eq!(meta.kind, kind);
        let side = std::fs::read_to_string(checkpoint::sidecar_path(&path)).unwrap();
        assert!(
            side.contains(&format!("\"kind\": \"{name}\"")),
            "{name}: {side}"
        );
        let (back, _) = checkpoint::load_kind(&path, kind, &dev).unwrap();
        assert_eq!(back.kind(), kind);
        let again = to_vec(back.forward(&inputs, back.initial_state(2)).logits);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&again), bits(&logits), "{name}: loaded outputs");
    }
}
