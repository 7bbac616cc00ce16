//! The crate's error type.
//!
//! Everything fallible happens when a reward or a prior is built; [`crate::Reward::step`] is
//! infallible.

use std::path::PathBuf;

/// Errors of building rewards and relation priors.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is out of its range or contradicts another one.
    #[error("invalid reward configuration: `{field}` {reason}")]
    InvalidConfig {
        /// The offending field (dotted path, e.g. `terms[1].k`).
        field: String,
        /// What is wrong with it.
        reason: String,
    },

    /// A name in a prior table is not an AI2-THOR 5.0 object type or room key, and no alias
    /// maps it. The unknown name is the entry's `room`, `target` or `parent`, as `what` says.
    #[error(
        "{}: unknown {what} `{}` (room `{room}`{}{})",
        file.display(),
        unknown_name(what, room, target.as_deref(), parent.as_deref()),
        target.as_ref().map(|t| format!(", target `{t}`")).unwrap_or_default(),
        parent.as_ref().map(|p| format!(", parent `{p}`")).unwrap_or_default()
    )]
    UnknownName {
        /// The table's file (or the name given to an in-memory table).
        file: PathBuf,
        /// Which name is unknown: `room`, `target` or `parent`.
        what: &'static str,
        /// The room key of the entry.
        room: String,
        /// The target of the entry, unless the unknown name is the room.
        target: Option<String>,
        /// The parent of the entry, when the unknown name is the parent.
        parent: Option<String>,
    },

    /// A probability in a prior table is not a finite number in `[0, 1]`, or an entry is
    /// repeated.
    #[error("{}: room `{room}`, target `{target}`, parent `{parent}`: {reason}", file.display())]
    PriorValue {
        /// The table's file.
        file: PathBuf,
        /// Room key.
        room: String,
        /// Target name.
        target: String,
        /// Parent name.
        parent: String,
        /// What is wrong.
        reason: String,
    },

    /// A prior table is not valid JSON of the `{room: {target: {parent: p}}}` form.
    #[error("{}: not a prior table: {source}", file.display())]
    PriorFormat {
        /// The table's file.
        file: PathBuf,
        /// The JSON error (with line and column).
        #[source]
        source: serde_json::Error,
    },

    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },

    /// A scene handed to a train-only derivation is not a training scene of the split (or not
    /// an iTHOR scene at all).
    #[error(
        "scene `{scene}` is not a training scene of split `{split}`: deriving from it would leak evaluation scenes into the prior"
    )]
    NotTrainScene {
        /// The scene's name.
        scene: String,
        /// The split.
        split: scene_core::Split,
    },

    /// Loading scenes failed.
    #[error(transparent)]
    Scene(#[from] scene_core::Error),
}

/// The unknown name of an [`Error::UnknownName`].
fn unknown_name<'a>(
    what: &str,
    room: &'a str,
    target: Option<&'a str>,
    parent: Option<&'a str>,
) -> &'a str {
    match what {
        "parent" => parent.unwrap_or(room),
        "target" => target.unwrap_or(room),
        _ => room,
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::InvalidConfig`].
    pub(crate) fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidConfig {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// Prefixes the field of an [`Error::InvalidConfig`] with `prefix` (for nested configs).
    pub(crate) fn in_field(self, prefix: &str) -> Self {
        match self {
            Error::InvalidConfig { field, reason } => Error::InvalidConfig {
                field: format!("{prefix}.{field}"),
                reason,
            },
            other => other,
        }
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(field: &str, value: f32) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be finite, got {value}")))
    }
}

/// Checks that `value` is finite and at least zero.
pub(crate) fn non_negative(field: &str, value: f32) -> Result<()> {
    finite(field, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be >= 0, got {value}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_file_room_target_and_parent() {
        let e = Error::UnknownName {
            file: PathBuf::from("c2p.json"),
            what: "parent",
            room: "Kitchen".into(),
            target: Some("Bread".into()),
            parent: Some("TableTop".into()),
        };
        assert_eq!(
            e.to_string(),
            "c2p.json: unknown parent `TableTop` (room `Kitchen`, target `Bread`, parent `TableTop`)"
        );
        let e = Error::config("k", "must be >= 0, got -1");
        assert_eq!(
            e.in_field("terms[0]").to_string(),
            "invalid reward configuration: `terms[0].k` must be >= 0, got -1"
        );
    }

    #[test]
    fn range_checks() {
        assert!(finite("x", 1.0).is_ok());
        assert!(finite("x", f32::NAN).is_err());
        assert!(non_negative("x", 0.0).is_ok());
        assert!(non_negative("x", -0.1).is_err());
        assert!(non_negative("x", f32::INFINITY).is_err());
    }
}
