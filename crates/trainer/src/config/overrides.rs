//! Dotted overrides of configuration fields (`objnav train --set`, a sweep's axes).

use super::*;

/// One dotted override of a configuration field, `key=value` (`objnav train --set`, the axes
/// of a sweep): `a3c.lr=4e-3`, `model.kind=gcn`, `scenes.train=["FloorPlan1","FloorPlan2"]`.
///
/// The value is read as a TOML value; one that is not (a bare word such as `gcn`) is a
/// string. Setting `reward.kind` replaces the whole `[reward]` table by that kind's defaults,
/// so [`RunConfig::apply`] applies every `….kind` override before the others.
///
/// ```
/// use trainer::config::{Override, RunConfig};
/// let sets: Vec<Override> = ["reward.k=0.2", "reward.kind=depth", "a3c.lr=4e-3"]
///     .iter()
///     .map(|s| s.parse())
///     .collect::<Result<_, _>>()?;
/// let cfg = RunConfig::default().apply(&sets)?;
/// assert_eq!(cfg.a3c.lr, 4e-3);
/// assert!(cfg.to_toml().contains("kind = \"depth\""));
/// assert!(cfg.to_toml().contains("k = 0.2"));
/// // An unknown field is an error that names it and lists the section's fields.
/// let e = RunConfig::default().apply(&["a3c.lrr=1".parse()?]).unwrap_err();
/// assert!(e.to_string().contains("a3c.lrr") && e.to_string().contains("lr"));
/// # Ok::<(), trainer::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The dotted field name.
    pub key: String,
    /// The new value.
    pub value: toml::Value,
}

impl Override {
    /// An override of `key` with `value`.
    pub fn new(key: impl Into<String>, value: toml::Value) -> Override {
        Override {
            key: key.into(),
            value,
        }
    }

    /// The value as it would be written after `=` (strings without quotes), for run names.
    pub fn value_text(&self) -> String {
        match &self.value {
            toml::Value::String(s) => s.clone(),
            v => v.to_string(),
        }
    }

    pub(super) fn sets_kind(&self) -> bool {
        self.key == "kind" || self.key.ends_with(".kind")
    }
}

impl std::str::FromStr for Override {
    type Err = Error;

    fn from_str(s: &str) -> Result<Override> {
        let (key, value) = s.split_once('=').ok_or_else(|| {
            Error::Config(format!(
                "--set {s}: expected KEY=VALUE, such as a3c.lr=4e-3"
            ))
        })?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(Error::Config(format!(
                "--set {s}: `{key}` is not a dotted field name (such as a3c.lr)"
            )));
        }
        Ok(Override::new(key, parse_value(value.trim())))
    }
}

impl std::fmt::Display for Override {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

/// The fields of a table, for error messages.
pub(super) fn field_list(t: &toml::Table) -> String {
    t.keys().map(String::as_str).collect::<Vec<_>>().join(", ")
}

/// A TOML value, or the text as a string when it is none.
fn parse_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_owned()))
}
