//! The error type of scene-core.

use std::path::PathBuf;

/// Everything that can go wrong while loading or configuring a scene.
///
/// Errors about files name the file, and where it applies the object (AI2-THOR `objectId`, or
/// its position in the list when it has none) and the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file is not valid JSON (for example truncated).
    #[error("{}: invalid JSON at line {line}, column {column}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// A required field of an object is missing (or `null`).
    #[error("{}: object {object}: missing field `{field}`", path.display())]
    MissingField {
        /// The file.
        path: PathBuf,
        /// The object's `objectId`, or `#index` in the file.
        object: String,
        /// Dotted path of the field, e.g. `axisAlignedBoundingBox.center.x`.
        field: String,
    },
    /// A field has the wrong JSON type or an impossible value.
    #[error("{}: object {object}: field `{field}`: {reason}", path.display())]
    InvalidField {
        /// The file.
        path: PathBuf,
        /// The object's `objectId`, or `#index` in the file.
        object: String,
        /// Dotted path of the field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A number is NaN or infinite (Python's `json` writes `NaN` and `Infinity`).
    #[error("{}: object {object}: field `{field}` is not a finite number", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The object's `objectId`.
        object: String,
        /// Dotted path of the field.
        field: String,
    },
    /// `objectType` is not an AI2-THOR type this crate knows.
    #[error("{}: object {object}: unknown objectType `{name}`", path.display())]
    UnknownObjectType {
        /// The file.
        path: PathBuf,
        /// The object's `objectId`.
        object: String,
        /// The unknown name.
        name: String,
    },
    /// An `.npy` file is malformed (bad magic, header or length).
    #[error("{}: invalid .npy file: {reason}", path.display())]
    Npy {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An `.npy` file holds a dtype other than little-endian float64 or float32.
    #[error("{}: .npy dtype `{dtype}` is not supported (expected '<f8' or '<f4')", path.display())]
    NpyDtype {
        /// The file.
        path: PathBuf,
        /// The dtype string of the header.
        dtype: String,
    },
    /// An `.npy` array does not have the expected shape.
    #[error("{}: .npy shape {shape:?} is not (K, 2) with K >= 1", path.display())]
    NpyShape {
        /// The file.
        path: PathBuf,
        /// The shape of the header.
        shape: Vec<usize>,
    },
    /// A layout point is not finite or not on the grid.
    #[error("{}: point {index} ({x}, {z}): {reason}", path.display())]
    BadPoint {
        /// The file.
        path: PathBuf,
        /// Row of the point.
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its z coordinate.
        z: f64,
        /// What is wrong.
        reason: String,
    },
    /// A scene has no `Floor` object, or several.
    #[error("{}: expected exactly one Floor object, found {found}", path.display())]
    Floor {
        /// The file.
        path: PathBuf,
        /// How many were found.
        found: usize,
    },
    /// A name (scene, split, room type, ...) could not be parsed.
    #[error("invalid {what} `{name}` (expected {expected})")]
    InvalidName {
        /// What kind of name.
        what: &'static str,
        /// The name given.
        name: String,
        /// What would have been accepted.
        expected: &'static str,
    },
    /// A folder holds no iTHOR data.
    #[error(
        "{}: no iTHOR data here (a data folder holds ithor/objects/FloorPlan{{N}}.json and \
         ithor/layouts/FloorPlan{{N}}-layout.npy, laid out as objnav's shipped data)",
        path.display()
    )]
    NoData {
        /// The folder.
        path: PathBuf,
    },
    /// A configuration value is invalid.
    #[error("invalid configuration: {0}")]
    Config(String),
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
