//! Reading JSON with errors that name the file, object and field, and with Python's bare
//! `NaN`/`Infinity` reported as non-finite fields.

use std::borrow::Cow;
use std::path::Path;

use nalgebra::Vector3;
use serde_json::Value;

use crate::{Error, Result};

/// The marker a non-finite JSON number is rewritten to before parsing.
const NONFINITE: &str = "<objnav: non-finite number>";
pub(super) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

pub(super) fn parse_json(text: &str, path: &Path) -> Result<Value> {
    let text = sanitize_nonfinite(text);
    serde_json::from_str(&text).map_err(|e| Error::Json {
        path: path.to_owned(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })
}

/// Rewrites the bare `NaN`, `Infinity` and `-Infinity` tokens that Python's `json` writes
/// (outside strings) into a marker string, so they parse and are reported as
/// [`Error::NonFinite`] with their field instead of as a syntax error.
fn sanitize_nonfinite(text: &str) -> Cow<'_, str> {
    if !text.contains("NaN") && !text.contains("Infinity") {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 64);
    let bytes = text.as_bytes();
    let (mut i, mut in_string, mut escaped) = (0, false, false);
    let mut last = 0;
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
            i += 1;
            continue;
        }
        if b == b'"' {
            in_string = true;
            i += 1;
            continue;
        }
        // Bytes, not `&text[i..]`: outside a string, `i` may sit inside a multi-byte
        // character of malformed JSON (found by fuzzing), and the tokens are ASCII.
        let rest = &bytes[i..];
        let token = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| rest.starts_with(t.as_bytes()));
        if let Some(t) = token {
            out.push_str(&text[last..i]);
            out.push('"');
            out.push_str(NONFINITE);
            out.push('"');
            i += t.len();
            last = i;
        } else {
            i += 1;
        }
    }
    out.push_str(&text[last..]);
    Cow::Owned(out)
}

pub(super) fn invalid(path: &Path, object: &str, field: &str, reason: &str) -> Error {
    Error::InvalidField {
        path: path.to_owned(),
        object: object.to_owned(),
        field: field.to_owned(),
        reason: reason.to_owned(),
    }
}

/// Field accessors that name the file and object in their errors.
pub(super) struct Ctx<'a> {
    pub(super) path: &'a Path,
    pub(super) object: String,
}

impl Ctx<'_> {
    pub(super) fn missing(&self, field: &str) -> Error {
        Error::MissingField {
            path: self.path.to_owned(),
            object: self.object.clone(),
            field: field.to_owned(),
        }
    }

    pub(super) fn get<'v>(&self, o: &'v Value, field: &str) -> Result<&'v Value> {
        match o.get(field) {
            None | Some(Value::Null) => Err(self.missing(field)),
            Some(v) => Ok(v),
        }
    }

    pub(super) fn field<'v>(&self, o: &'v Value, parent: &str, field: &str) -> Result<&'v Value> {
        match o.get(field) {
            None | Some(Value::Null) => Err(self.missing(&format!("{parent}.{field}"))),
            Some(v) => Ok(v),
        }
    }

    pub(super) fn string<'v>(&self, o: &'v Value, field: &str) -> Result<&'v str> {
        self.get(o, field)?
            .as_str()
            .ok_or_else(|| invalid(self.path, &self.object, field, "expected a string"))
    }

    pub(super) fn boolean(&self, o: &Value, field: &str) -> Result<bool> {
        self.get(o, field)?
            .as_bool()
            .ok_or_else(|| invalid(self.path, &self.object, field, "expected true or false"))
    }

    pub(super) fn number(&self, v: &Value, field: &str) -> Result<f32> {
        match v {
            Value::Number(n) => {
                let x = n.as_f64().unwrap_or(f64::NAN) as f32;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err(Error::NonFinite {
                        path: self.path.to_owned(),
                        object: self.object.clone(),
                        field: field.to_owned(),
                    })
                }
            }
            Value::String(s) if s == NONFINITE => Err(Error::NonFinite {
                path: self.path.to_owned(),
                object: self.object.clone(),
                field: field.to_owned(),
            }),
            Value::Null => Err(self.missing(field)),
            _ => Err(invalid(self.path, &self.object, field, "expected a number")),
        }
    }

    pub(super) fn vec3(&self, v: &Value, field: &str) -> Result<Vector3<f32>> {
        if !v.is_object() {
            return Err(invalid(
                self.path,
                &self.object,
                field,
                "expected {x, y, z}",
            ));
        }
        let c = |k: &str| -> Result<f32> {
            let f = format!("{field}.{k}");
            match v.get(k) {
                None => Err(self.missing(&f)),
                Some(x) => self.number(x, &f),
            }
        };
        Ok(Vector3::new(c("x")?, c("y")?, c("z")?))
    }
}
