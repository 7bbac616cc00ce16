//! The asset database: unrotated sizes of AI2-THOR assets, for oriented boxes of turned
//! furniture.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Vector3;
use serde_json::Value;

use super::json::{Ctx, invalid, parse_json, read_text};
use crate::Result;

/// Unrotated sizes of AI2-THOR assets (`assets/asset-database.json`), by `assetId`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AssetDb {
    sizes: HashMap<String, Vector3<f32>>,
}

impl AssetDb {
    /// Parses the ProcTHOR asset database (`{objectType: [{assetId, boundingBox}, ...]}`).
    ///
    /// # Errors
    /// [`crate::Error::Io`] or [`crate::Error::Json`] when the file cannot be read or parsed,
    /// and [`crate::Error::InvalidField`] for an entry without a usable box.
    pub fn load(path: &Path) -> Result<Self> {
        let text = read_text(path)?;
        let v: Value = parse_json(&text, path)?;
        let mut sizes = HashMap::new();
        let Value::Object(types) = v else {
            return Err(invalid(
                path,
                "(top level)",
                "",
                "expected an object of types",
            ));
        };
        for (ty, list) in types {
            let Value::Array(list) = list else {
                return Err(invalid(path, &ty, "", "expected a list of assets"));
            };
            for (i, a) in list.iter().enumerate() {
                let ctx = Ctx {
                    path,
                    object: format!("{ty}[{i}]"),
                };
                let id = ctx.string(a, "assetId")?;
                let b = ctx.get(a, "boundingBox")?;
                let size = ctx.vec3(b, "boundingBox")?;
                sizes.insert(id.to_owned(), size);
            }
        }
        Ok(AssetDb { sizes })
    }

    /// The unrotated size of an asset.
    pub fn size(&self, asset_id: &str) -> Option<Vector3<f32>> {
        self.sizes.get(asset_id).copied()
    }

    /// Number of assets.
    pub fn len(&self) -> usize {
        self.sizes.len()
    }

    /// Whether the database is empty.
    pub fn is_empty(&self) -> bool {
        self.sizes.is_empty()
    }
}
