//! Run checkpoints: the model (agents' burnpack + JSON sidecar), the optimiser state, the
//! trainer's counters and, for the `reference-code` reward, the workers' visited lists
//! ([`Carried`]), written atomically.
//!
//! ```text
//! RUN/checkpoints/ep-000020000/{model.bpk, model.json, optimizer.bpk, state.json[, carried.bin]}
//! RUN/checkpoints/latest.json      {"dir": "ep-000020000", ...}
//! ```
//!
//! A checkpoint folder is written under a temporary name and renamed when complete; then
//! `latest.json` is replaced atomically. A killed run therefore always leaves a complete
//! checkpoint behind, and `--resume` continues from it. The two most recent checkpoints are kept.
//! A model with NaN or infinite weights is never written.

use std::path::{Path, PathBuf};

use agents::AnyModel;
use agents::burn::optim::ModuleOptimizer;
use agents::burn::prelude::*;
use serde::{Deserialize, Serialize};

pub use crate::carried::Carried;
use crate::config::RunConfig;
use crate::io::write_atomic;
use crate::{Error, Result};

/// The trainer's counters, saved with each checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrainState {
    /// Episodes trained.
    pub episodes: u64,
    /// Environment steps.
    pub frames: u64,
    /// Gradient updates.
    pub updates: u64,
    /// How often the run was resumed.
    pub resumes: u64,
    /// Success rate of the last logging window.
    pub recent_success: f64,
}

/// Where the latest checkpoint is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Latest {
    /// Folder name inside `checkpoints/`.
    pub dir: String,
    /// Its counters.
    pub state: TrainState,
}

/// A checkpoint found on disk.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// The checkpoint folder.
    pub dir: PathBuf,
    /// Its counters.
    pub state: TrainState,
}

impl Found {
    /// The model path (without extension) for `agents::checkpoint`.
    pub fn model(&self) -> PathBuf {
        self.dir.join("model")
    }
}

/// Writes a checkpoint of `model` and `opt` (and nothing carried) into `run/checkpoints/` and
/// returns its folder,
/// `ep-NNNNNNNNN` (episodes trained), with a suffix `-001`, `-002`, … when a folder of that
/// name exists already (a resumed run that trained no further), so that the folder
/// `latest.json` names is never removed before the new one is in place.
///
/// # Errors
/// [`Error::Diverged`] when a weight is NaN or infinite (nothing is written, the previous
/// checkpoint stays the latest); [`Error::Io`] and [`Error::Checkpoint`].
pub fn save(
    run: &Path,
    model: &AnyModel,
    opt: &ModuleOptimizer,
    state: &TrainState,
) -> Result<PathBuf> {
    save_keeping(run, model, opt, state, &Carried::default(), 2)
}

/// [`save`] with what the workers' environments carry (written when there is any), keeping
/// the `keep` newest checkpoints (the new one included; 0 keeps all).
///
/// # Errors
/// As [`save`].
pub fn save_keeping(
    run: &Path,
    model: &AnyModel,
    opt: &ModuleOptimizer,
    state: &TrainState,
    carried: &Carried,
    keep: usize,
) -> Result<PathBuf> {
    if !agents::all_finite(model) {
        return Err(Error::Diverged(format!(
            "the model has NaN or infinite weights after {} episodes; no checkpoint was written",
            state.episodes
        )));
    }
    let root = run.join("checkpoints");
    let base = format!("ep-{:09}", state.episodes);
    let mut name = base.clone();
    for k in 1.. {
        if !root.join(&name).exists() {
            break;
        }
        name = format!("{base}-{k:03}");
    }
    let tmp = root.join(format!(".{name}.tmp"));
    let dir = root.join(&name);
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(Error::io(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(Error::io(&tmp))?;
    agents::checkpoint::save(model, &tmp.join("model"))?;
    let opt_path = tmp.join("optimizer.bpk");
    opt.save(&opt_path)
        .map_err(|e| Error::Checkpoint(format!("{}: {e}", opt_path.display())))?;
    let state_json = serde_json::to_string_pretty(state).expect("state serialises");
    if !carried.is_empty() {
        carried.write(&tmp)?;
    }
    write_atomic(&tmp.join("state.json"), state_json.as_bytes())?;
    std::fs::rename(&tmp, &dir).map_err(Error::io(&dir))?;
    let latest = Latest {
        dir: name.clone(),
        state: *state,
    };
    write_atomic(
        &root.join("latest.json"),
        serde_json::to_string_pretty(&latest)
            .expect("serialises")
            .as_bytes(),
    )?;
    // Keep the `keep` most recent checkpoints; drop what killed saves left half-written.
    let entries: Vec<PathBuf> = std::fs::read_dir(&root)
        .map_err(Error::io(&root))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    let file_name = |p: &PathBuf| {
        p.file_name()
            .and_then(|n| n.to_str())
            .map(str::to_owned)
            .unwrap_or_default()
    };
    for p in &entries {
        let n = file_name(p);
        if n.starts_with(".ep-") && n.ends_with(".tmp") {
            std::fs::remove_dir_all(p).map_err(Error::io(p))?;
        }
    }
    let mut old: Vec<PathBuf> = entries
        .into_iter()
        .filter(|p| {
            let n = file_name(p);
            is_checkpoint_name(&n) && n != name
        })
        .collect();
    // Names sort by episodes (zero-padded), then by suffix.
    old.sort();
    if keep == 0 {
        return Ok(dir);
    }
    // `old` holds the checkpoints before the new one.
    let older = keep - 1;
    if old.len() > older {
        for p in &old[..old.len() - older] {
            std::fs::remove_dir_all(p).map_err(Error::io(p))?;
        }
    }
    Ok(dir)
}

/// The latest checkpoint of run `run`, if any: the folder `latest.json` names, or, when
/// that file is missing, unreadable, names anything but a folder of its own `checkpoints/`
/// (an absolute path, `..`, a hidden temporary folder) or a folder that is not a complete
/// checkpoint, the newest complete `ep-*` folder. A checkpoint folder is complete when its
/// `state.json` reads (a folder gets its name only once every file is written); the counters
/// come from that `state.json`, never from `latest.json`.
///
/// # Errors
/// [`Error::Io`] when `checkpoints/` cannot be listed.
pub fn latest(run: &Path) -> Result<Option<Found>> {
    let root = run.join("checkpoints");
    let named = std::fs::read_to_string(root.join("latest.json"))
        .ok()
        .and_then(|text| serde_json::from_str::<Latest>(&text).ok())
        .filter(|l| is_checkpoint_name(&l.dir))
        .and_then(|l| complete(&root.join(&l.dir)));
    if named.is_some() {
        return Ok(named);
    }
    newest_complete(&root)
}

/// Whether `name` is the name of a checkpoint folder: `ep-` and a child name (no separator,
/// no `..`), never a hidden temporary folder.
fn is_checkpoint_name(name: &str) -> bool {
    name.starts_with("ep-") && !name.contains(['/', '\\']) && name != "." && name != ".."
}

/// The checkpoint in `dir` with the counters of its `state.json`, if that file reads.
fn complete(dir: &Path) -> Option<Found> {
    let text = std::fs::read_to_string(dir.join("state.json")).ok()?;
    let state: TrainState = serde_json::from_str(&text).ok()?;
    Some(Found {
        dir: dir.to_owned(),
        state,
    })
}

/// The complete `ep-*` folder with the most episodes (then the last name) in `root`.
fn newest_complete(root: &Path) -> Result<Option<Found>> {
    let entries = match std::fs::read_dir(root) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(root)(e)),
    };
    let mut best: Option<Found> = None;
    for e in entries.filter_map(std::result::Result::ok) {
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        if !is_checkpoint_name(name) || !e.path().is_dir() {
            continue;
        }
        if let Some(f) = complete(&e.path()) {
            let newer = best
                .as_ref()
                .is_none_or(|b| (f.state.episodes, &f.dir) > (b.state.episodes, &b.dir));
            if newer {
                best = Some(f);
            }
        }
    }
    Ok(best)
}

/// A checkpoint, loaded.
pub struct Loaded {
    /// The model.
    pub model: AnyModel,
    /// The optimiser, with its state.
    pub opt: ModuleOptimizer,
    /// The counters.
    pub state: TrainState,
    /// What the workers' environments carried (nothing for a checkpoint without
    /// `carried.bin`).
    pub carried: Carried,
}

/// Loads a checkpoint's model (onto `device`), optimiser, counters and what the workers
/// carried.
///
/// # Errors
/// [`Error::Checkpoint`] when the model does not match the run's configuration, or a file is
/// missing or broken.
pub fn load(found: &Found, device: &Device, cfg: &RunConfig) -> Result<Loaded> {
    let (model, meta) = agents::checkpoint::load_kind(&found.model(), cfg.model.kind, device)?;
    if meta.config != cfg.model_config() {
        return Err(Error::Checkpoint(format!(
            "{}: the model's configuration differs from the run's",
            found.dir.display()
        )));
    }
    let opt_path = found.dir.join("optimizer.bpk");
    let opt = crate::train::adam_for(cfg)
        .load(&opt_path)
        .map_err(|e| Error::Checkpoint(format!("{}: {e}", opt_path.display())))?;
    Ok(Loaded {
        model,
        opt,
        state: found.state,
        carried: Carried::read(&found.dir)?,
    })
}

#[cfg(test)]
mod tests {
    use agents::burn::optim::GradientsParams;
    use agents::{ActorCritic, AnyConfig, Inputs, ModelKind, Preset};

    use super::*;

    /// A checkpoint round trip keeps the parameter ids, so the optimiser's per-parameter state
    /// (keyed by id) still applies after `--resume`.
    #[test]
    fn round_trip_keeps_parameter_ids_and_optimizer_state() {
        let dev = Device::flex().autodiff();
        let cfg = RunConfig::default();
        let model = AnyConfig::preset(ModelKind::A3c, Preset::Compact).init_without_priors(&dev);
        // One optimiser step so that Adam has state.
        let inputs = Inputs::zeros(model.info().layout, 1);
        let out = model.forward(&inputs, model.initial_state(1));
        let loss = out.value.sum() + out.logits.sum();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        let mut opt = crate::train::adam_for(&cfg);
        let model = opt.step(1e-3, model, grads);
        let dir = tempfile::tempdir().unwrap();
        let state = TrainState {
            episodes: 7,
            ..TrainState::default()
        };
        let mut cfg = cfg;
        cfg.model.kind = ModelKind::A3c;
        cfg.train.seed = 1;
        let saved = save(dir.path(), &model, &opt, &state).unwrap();
        let found = latest(dir.path()).unwrap().unwrap();
        assert_eq!(found.dir, saved);
        assert_eq!(found.state.episodes, 7);
        let Loaded {
            model: loaded,
            opt: opt2,
            state: st,
            carried,
        } = load(&found, &dev, &cfg).unwrap();
        assert_eq!(st, state);
        assert!(carried.is_empty() && !saved.join(crate::carried::FILE).exists());
        let ids = |m: &AnyModel| {
            agents::parameters(m)
                .into_iter()
                .map(|p| p.id)
                .collect::<Vec<_>>()
        };
        assert_eq!(
            ids(&loaded),
            ids(&model),
            "parameter ids survive the round trip"
        );
        // The loaded optimiser continues where the saved one stopped: the same gradients
        // give the same next parameters (a fresh Adam would not, because of its bias
        // correction and moments).
        let step = |m: AnyModel, o: &mut ModuleOptimizer| {
            let out = m.forward(&inputs, m.initial_state(1));
            let loss = out.value.sum() + out.logits.sum();
            let grads = GradientsParams::from_grads(loss.backward(), &m);
            o.step(1e-3, m, grads)
        };
        let mut opt = opt;
        let mut opt2 = opt2;
        let a = step(model.clone(), &mut opt);
        let b = step(loaded.clone(), &mut opt2);
        let mut fresh = crate::train::adam_for(&cfg);
        let c = step(loaded.clone(), &mut fresh);
        let flat = |m: &AnyModel| -> Vec<f32> {
            let out = m.forward(&Inputs::zeros(m.info().layout, 1), m.initial_state(1));
            agents::to_vec(out.logits)
        };
        let (fa, fb, fc) = (flat(&a), flat(&b), flat(&c));
        for (x, y) in fa.iter().zip(&fb) {
            approx::assert_relative_eq!(x, y, epsilon = 1e-6);
        }
        assert!(
            fa.iter().zip(&fc).any(|(x, y)| (x - y).abs() > 1e-7),
            "a fresh optimiser differs"
        );
        // A second save keeps only the newest two checkpoints' worth (the current and one older).
        for e in [8, 9, 10] {
            save(dir.path(), &b, &opt2, &TrainState { episodes: e, ..st }).unwrap();
        }
        let count = || {
            std::fs::read_dir(dir.path().join("checkpoints"))
                .unwrap()
                .filter(|e| e.as_ref().unwrap().path().is_dir())
                .count()
        };
        assert_eq!(count(), 2);
        // Keeping 3, then every one.
        let save_at = |episodes, carried: &Carried, keep| {
            let state = TrainState { episodes, ..st };
            save_keeping(dir.path(), &b, &opt2, &state, carried, keep).unwrap()
        };
        let none = Carried::default();
        for e in [11, 12] {
            save_at(e, &none, 3);
        }
        assert_eq!(count(), 3);
        for e in [13, 14, 15] {
            save_at(e, &none, 0);
        }
        assert_eq!(count(), 6);
        // What the workers carried is saved with the checkpoint and loaded back.
        let carried = Carried::new(vec![vec![vec![vec![reward_shaping::StateKey {
            x: 3,
            z: -2,
            rotation: 5,
            horizon: 30,
        }]]]]);
        let last = save_at(16, &carried, 1);
        assert_eq!(count(), 1);
        assert!(last.join(crate::carried::FILE).is_file());
        let found = latest(dir.path()).unwrap().unwrap();
        assert_eq!(load(&found, &dev, &cfg).unwrap().carried, carried);
    }

    /// A model whose weights went NaN is refused, and the checkpoint before it stays the
    /// latest; a second save at the same episode count (a resume that trained nothing) gets
    /// a suffixed folder rather than replacing the one `latest.json` names; folders left by
    /// killed saves are swept.
    #[test]
    fn saves_refuse_nan_weights_and_never_replace_the_latest_in_place() {
        let dev = Device::flex().autodiff();
        let cfg = RunConfig::default();
        let model = AnyConfig::preset(ModelKind::A3c, Preset::Compact).init_without_priors(&dev);
        let opt = crate::train::adam_for(&cfg);
        let dir = tempfile::tempdir().unwrap();
        let state = TrainState {
            episodes: 5,
            ..TrainState::default()
        };
        assert!(agents::all_finite(&model));
        let first = save(dir.path(), &model, &opt, &state).unwrap();
        let stale = dir.path().join("checkpoints/.ep-000000003.tmp");
        std::fs::create_dir_all(&stale).unwrap();
        let second = save(dir.path(), &model, &opt, &state).unwrap();
        assert_ne!(first, second);
        assert!(second.ends_with("ep-000000005-001"), "{}", second.display());
        assert!(first.is_dir(), "the older checkpoint is kept");
        assert!(!stale.exists(), "a half-written folder is removed");
        assert_eq!(latest(dir.path()).unwrap().unwrap().dir, second);

        // One Adam step with NaN gradients makes every weight NaN.
        let inputs = Inputs::zeros(model.info().layout, 1);
        let out = model.forward(&inputs, model.initial_state(1));
        let loss = (out.value.sum() + out.logits.sum()) * f32::NAN;
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        let mut opt = opt;
        let broken = opt.step(1e-3, model, grads);
        assert!(!agents::all_finite(&broken));
        let later = TrainState {
            episodes: 9,
            ..state
        };
        let err = save(dir.path(), &broken, &opt, &later).unwrap_err();
        assert!(matches!(err, Error::Diverged(_)), "{err}");
        assert_eq!(latest(dir.path()).unwrap().unwrap().dir, second);
        assert!(!dir.path().join("checkpoints/ep-000000009").exists());

        // A checkpoint whose weights are NaN (written around the check, as corruption would)
        // is refused when loaded, with the file named.
        let bad = dir.path().join("checkpoints/ep-000000009");
        std::fs::create_dir_all(&bad).unwrap();
        agents::checkpoint::save(&broken, &bad.join("model")).unwrap();
        let found = Found {
            dir: bad.clone(),
            state: later,
        };
        let mut a3c = cfg.clone();
        a3c.model.kind = ModelKind::A3c;
        let Err(err) = load(&found, &dev, &a3c) else {
            panic!("a NaN checkpoint loaded");
        };
        let err = err.to_string();
        assert!(err.contains("NaN") && err.contains("ep-000000009"), "{err}");
    }

    #[test]
    fn a_lost_or_broken_latest_pointer_falls_back_to_the_newest_complete_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("checkpoints");
        let put = |name: &str, episodes: u64| {
            std::fs::create_dir_all(root.join(name)).unwrap();
            let state = TrainState {
                episodes,
                ..TrainState::default()
            };
            std::fs::write(
                root.join(name).join("state.json"),
                serde_json::to_string(&state).unwrap(),
            )
            .unwrap();
        };
        assert_eq!(latest(dir.path()).unwrap(), None, "no checkpoints/ at all");
        put("ep-000000010", 10);
        put("ep-000000020", 20);
        // A half-written save and a folder whose state.json is cut short are not candidates.
        put(".ep-000000030.tmp", 30);
        std::fs::create_dir_all(root.join("ep-000000040")).unwrap();
        std::fs::write(root.join("ep-000000040/state.json"), "{\"episodes\": 4").unwrap();
        let newest = |d: &Path| latest(d).unwrap().unwrap();
        assert_eq!(newest(dir.path()).state.episodes, 20, "latest.json missing");
        let pointer = |dir_name: &str, episodes: u64| {
            let l = serde_json::json!({"dir": dir_name, "state": TrainState { episodes, ..TrainState::default() }});
            std::fs::write(root.join("latest.json"), l.to_string()).unwrap();
        };
        pointer("ep-000000010", 10);
        assert_eq!(
            newest(dir.path()).state.episodes,
            10,
            "a valid pointer is followed"
        );
        // Its counters come from the checkpoint, not from the pointer.
        pointer("ep-000000010", 999_999);
        assert_eq!(newest(dir.path()).state.episodes, 10);
        // Pointers out of the folder, to missing or broken folders, or unreadable: the scan.
        let other = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(other.path().join("ep-000000099")).unwrap();
        for bad in [
            other.path().join("ep-000000099").display().to_string(),
            "../../elsewhere/ep-000000099".to_owned(),
            "ep-000000001".to_owned(),
            "ep-000000040".to_owned(),
            ".ep-000000030.tmp".to_owned(),
        ] {
            pointer(&bad, 99);
            let f = newest(dir.path());
            assert_eq!(f.state.episodes, 20, "{bad}");
            assert!(f.dir.starts_with(&root), "{bad}");
        }
        std::fs::write(root.join("latest.json"), "{").unwrap();
        assert_eq!(newest(dir.path()).state.episodes, 20);
    }
}
