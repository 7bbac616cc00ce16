//! Checkpoints: burnpack weights plus a JSON sidecar with the model kind, preset and full
//! configuration, so a checkpoint loads without flags.
//!
//! `save(model, "runs/x/model")` writes `runs/x/model.bpk` (the record of every parameter,
//! trainable or frozen, including the graph models' adjacency and node vectors) and
//! `runs/x/model.json`:
//! ```json
//! { "format": "objnav-agents-checkpoint", "version": 1, "kind": "gcn", "preset": "compact",
//!   "num_params": 123456, "config": { "kind": "gcn", "config": { ... } } }
//! ```

use std::path::{Path, PathBuf};

use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::kinds::{AnyConfig, AnyModel, ModelKind, Preset};
use crate::{Error, Result};

/// `format` of the sidecar.
pub const CHECKPOINT_FORMAT: &str = "objnav-agents-checkpoint";
/// `version` of the sidecar this crate writes and reads.
pub const CHECKPOINT_VERSION: u32 = 1;

/// The sidecar of a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    /// Always [`CHECKPOINT_FORMAT`].
    pub format: String,
    /// [`CHECKPOINT_VERSION`] when written.
    pub version: u32,
    /// The model kind (also inside `config`; here for people reading the file).
    pub kind: ModelKind,
    /// The preset the configuration equals, seed aside (`None` for custom sizes).
    pub preset: Option<Preset>,
    /// Number of parameters (trainable and frozen).
    pub num_params: usize,
    /// The full configuration.
    pub config: AnyConfig,
}

/// The weights file of a checkpoint path (`.bpk` added when the path has no extension).
pub fn weights_path(path: &Path) -> PathBuf {
    if path.extension().is_none() {
        path.with_extension("bpk")
    } else {
        path.to_owned()
    }
}

/// The sidecar of a checkpoint path (the weights file with the extension `.json`).
pub fn sidecar_path(path: &Path) -> PathBuf {
    weights_path(path).with_extension("json")
}

/// Writes the weights and the sidecar of `model`.
///
/// # Errors
/// [`Error::Io`] when a file cannot be written, [`Error::Save`] when burn cannot encode or
/// write the record.
pub fn save(model: &AnyModel, path: &Path) -> Result<CheckpointMeta> {
    let config = model.config();
    let meta = CheckpointMeta {
        format: CHECKPOINT_FORMAT.to_owned(),
        version: CHECKPOINT_VERSION,
        kind: model.kind(),
        preset: config.matching_preset(),
        num_params: model.num_params(),
        config,
    };
    let weights = weights_path(path);
    if let Some(dir) = weights.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.to_owned(),
            source,
        })?;
    }
    model.clone().save_file(&weights).map_err(|e| Error::Save {
        path: weights.clone(),
        reason: e.to_string(),
    })?;
    let side = sidecar_path(path);
    let json = serde_json::to_string_pretty(&meta).map_err(|source| Error::Json {
        path: side.clone(),
        source,
    })?;
    scene_core::temp::write_atomic(&side, json.as_bytes())
        .map_err(|source| Error::Io { path: side, source })?;
    Ok(meta)
}

/// Reads a checkpoint's sidecar.
///
/// # Errors
/// [`Error::Checkpoint`] when the sidecar is missing or of another format or version,
/// [`Error::Json`] when it does not parse.
pub fn read_meta(path: &Path) -> Result<CheckpointMeta> {
    let side = sidecar_path(path);
    let text = std::fs::read_to_string(&side).map_err(|e| Error::Checkpoint {
        path: side.clone(),
        reason: format!("cannot read the sidecar: {e}"),
    })?;
    parse_meta(&text, &side)
}

/// The largest size (width, count, channels) a checkpoint's configuration may hold: far above
/// the paper's sizes (LSTM 512, 300-d embeddings), far below what would exhaust memory when the
/// model is built from it.
pub const MAX_SIZE: u64 = 8192;

/// `Err` naming the first field of `v` (a configuration as JSON, at `at`) that is a size over
/// [`MAX_SIZE`]; seeds are not sizes.
fn check_sizes(v: &serde_json::Value, at: &str) -> std::result::Result<(), String> {
    match v {
        serde_json::Value::Object(map) => map
            .iter()
            .filter(|(k, _)| k.as_str() != "seed")
            .try_for_each(|(k, x)| check_sizes(x, &format!("{at}.{k}"))),
        serde_json::Value::Array(xs) => xs
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| check_sizes(x, &format!("{at}[{i}]"))),
        serde_json::Value::Number(n) if n.as_u64().is_some_and(|n| n > MAX_SIZE) => Err(format!(
            "{at} = {n}: a checkpoint's sizes are at most {MAX_SIZE}"
        )),
        _ => Ok(()),
    }
}

/// Parses the text of a sidecar (`side` names it in errors): format and version, then the
/// metadata, whose configuration's sizes must lie within [`MAX_SIZE`] before any model is
/// built from it.
///
/// # Errors
/// As [`read_meta`].
pub fn parse_meta(text: &str, side: &Path) -> Result<CheckpointMeta> {
    let side = side.to_owned();
    let value: serde_json::Value = serde_json::from_str(text).map_err(|source| Error::Json {
        path: side.clone(),
        source,
    })?;
    let format = value.get("format").and_then(|f| f.as_str()).unwrap_or("");
    let version = value.get("version").and_then(serde_json::Value::as_u64);
    if format != CHECKPOINT_FORMAT || version != Some(u64::from(CHECKPOINT_VERSION)) {
        return Err(Error::Checkpoint {
            path: side,
            reason: format!(
                "sidecar format `{format}` version {version:?}, expected `{CHECKPOINT_FORMAT}` version {CHECKPOINT_VERSION}"
            ),
        });
    }
    if let Some(config) = value.get("config") {
        check_sizes(config, "config").map_err(|reason| Error::Checkpoint {
            path: side.clone(),
            reason,
        })?;
    }
    serde_json::from_value(value).map_err(|source| Error::Json { path: side, source })
}

/// Loads a checkpoint onto `device` (plain or autodiff), building the model from its sidecar.
///
/// # Errors
/// As [`read_meta`]; [`Error::Checkpoint`] when the weights are missing, do not match the
/// sidecar's configuration (names or shapes) or are not all finite.
pub fn load(path: &Path, device: &Device) -> Result<(AnyModel, CheckpointMeta)> {
    let meta = read_meta(path)?;
    let shell = meta.config.init_without_priors(device);
    let weights = weights_path(path);
    if !weights.exists() {
        return Err(Error::Checkpoint {
            path: weights,
            reason: "the weights file is missing".into(),
        });
    }
    let model = shell
        .try_load_file(&weights)
        .map_err(|e| Error::Checkpoint {
            path: weights.clone(),
            reason: e.to_string(),
        })?;
    if model.num_params() != meta.num_params {
        return Err(Error::Checkpoint {
            path: weights,
            reason: format!(
                "{} parameters loaded, the sidecar says {}",
                model.num_params(),
                meta.num_params
            ),
        });
    }
    if !crate::all_finite(&model) {
        return Err(Error::Checkpoint {
            path: weights,
            reason: "holds NaN or infinite weights (objnav never writes such a checkpoint, so \
                     the file is corrupt)"
                .into(),
        });
    }
    Ok((model, meta))
}

/// Loads a checkpoint that must hold a model of kind `expected`.
///
/// # Errors
/// [`Error::KindMismatch`] when it holds another kind; otherwise as [`load`].
pub fn load_kind(
    path: &Path,
    expected: ModelKind,
    device: &Device,
) -> Result<(AnyModel, CheckpointMeta)> {
    let meta = read_meta(path)?;
    if meta.kind != expected || meta.config.kind() != expected {
        return Err(Error::KindMismatch {
            path: sidecar_path(path),
            expected,
            found: meta.config.kind(),
        });
    }
    load(path, device)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sidecar(hidden: u64, seed: u64) -> String {
        format!(
            r#"{{"format": "{CHECKPOINT_FORMAT}", "version": {CHECKPOINT_VERSION},
            "kind": "mjolnir-o", "preset": null, "num_params": 1,
            "config": {{"kind": "mjolnir-o", "config": {{"graph": {{"nodes": 101, "hidden": 32,
            "features": 5, "output": 64}}, "action_width": 10, "hidden": {hidden}, "seed": {seed}}}}}}}"#
        )
    }

    /// A sidecar's sizes are bounded before a model is built from it (a size of 10⁹ would
    /// abort on allocation); a seed may be any number.
    #[test]
    fn sidecar_sizes_are_bounded_and_named() {
        let side = Path::new("ep-1/model.json");
        let meta = parse_meta(&sidecar(64, u64::MAX), side).unwrap();
        assert_eq!(meta.kind, ModelKind::MjolnirO);
        parse_meta(&sidecar(MAX_SIZE, 1), side).unwrap();
        let e = parse_meta(&sidecar(1_000_000_000, 1), side)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("config.config.hidden = 1000000000") && e.contains("ep-1/model.json"),
            "{e}"
        );
        let e = parse_meta("{\"format\": 1", side).unwrap_err().to_string();
        assert!(e.contains("model.json"), "{e}");
    }
}
