//! The fixed inputs of the graph models: GloVe vectors, MJOLNIR's 101-node Visual-Genome
//! adjacency, and the substitute 83-node graph of the GCN ("scene priors") baseline.
//!
//! Files are read at run time from `DATA/priors/` (see that folder's README):
//! - `mjolnir_glove_thorv1_300.json`: 300-d GloVe of 106 iTHOR-v1 types (MJOLNIR's default,
//!   used here for every target embedding and for the MJOLNIR node features);
//! - `savn_gcn_glove_map300d_83.json`: GloVe of the 83 nodes of SAVN's GCN;
//! - `mjolnir_v1_adjacency.json`: binary 101×101 adjacency over the nodes of
//!   `mjolnir_v1_objects.txt` (the order of [`perception::vocab::Vocabulary`]).
//!
//! # Target names
//! Targets are AI2-THOR 5.0 [`ObjectType`](scene_core::ObjectType)s or groups of them
//! ([`Target`]). A type's GloVe vector is the one of its MJOLNIR node
//! ([`Vocabulary::node_of`], which maps renamed types such as `DiningTable` to the v1 node
//! `TableTop`), else the vector stored under its own name. A group stands for the v1 type of
//! its name (`Lamp`, which 5.0 split into `DeskLamp` and `FloorLamp`), so its vector is the one
//! of that v1 name.
//!
//! # The GCN's 83-node graph (a documented substitute)
//! SAVN's 83×83 adjacency (`data/gcn/adjmat.dat` in SAVN's S3 archive) is not public
//! (docs/PROTOCOL.md §4.2). [`GraphKind::Savn83`] keeps SAVN's 83 nodes (the keys of the 83-node GloVe
//! file, in ASCII order) and builds their adjacency from MJOLNIR's Visual-Genome graph: each
//! node takes a *proxy* among the 101 MJOLNIR nodes (itself where the name exists there, the
//! base object for the state variants in [`GCN_PROXIES`], none otherwise), and
//! `A83[i][j] = A101[proxy(i)][proxy(j)]`. Nodes without a proxy (`Container`,
//! `ContainerFull`, `Dirt`, `Omelette`, `Sandwich`, `SportsEquipment`, `VacuumCleaner`) have no
//! edges, like the 22 empty rows of MJOLNIR's graph; the adjacency is trainable, as in the
//! reference, so it can move away from that pattern. [`GraphKind::Mjolnir101`] is the variant
//! of the reward-shaping code (RS commit `eb35219`, `n = A.shape[0]`): the 101 MJOLNIR nodes
//! and their own adjacency.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use perception::vocab::Vocabulary;
use scene_core::{DataDir, Target};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Dimension of the GloVe vectors in the priors files.
pub const GLOVE_DIM: usize = 300;

/// File of MJOLNIR's 106-type GloVe table.
pub const GLOVE_V1_FILE: &str = "mjolnir_glove_thorv1_300.json";
/// File of the 83-node GloVe table of SAVN's GCN.
pub const GLOVE_GCN_FILE: &str = "savn_gcn_glove_map300d_83.json";
/// File of MJOLNIR's 101-node adjacency.
pub const ADJACENCY_FILE: &str = "mjolnir_v1_adjacency.json";

/// Proxies among the 101 MJOLNIR nodes for the 83-node GCN types that are states of another
/// object (sliced, dirty, filled, cooked) or its fixture; see the module docs.
pub const GCN_PROXIES: &[(&str, &str)] = &[
    ("AppleSlice", "Apple"),
    ("BowlDirty", "Bowl"),
    ("BowlFilled", "Bowl"),
    ("BreadSliced", "Bread"),
    ("EggFried", "Egg"),
    ("EggShell", "Egg"),
    ("LettuceSliced", "Lettuce"),
    ("MugFilled", "Mug"),
    ("PaintingHanger", "Painting"),
    ("PotatoSliced", "Potato"),
    ("TomatoSliced", "Tomato"),
];

/// Which object graph a graph model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GraphKind {
    /// SAVN's 83 GCN nodes with the substitute adjacency of the module docs.
    Savn83,
    /// MJOLNIR's 101 nodes and Visual-Genome adjacency.
    Mjolnir101,
}

impl GraphKind {
    /// Number of nodes.
    pub const fn nodes(self) -> usize {
        match self {
            GraphKind::Savn83 => 83,
            GraphKind::Mjolnir101 => perception::vocab::MJOLNIR_NODES,
        }
    }
}

/// An object graph ready for a model: node names, node GloVe vectors and the normalised
/// adjacency.
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    /// Node names (iTHOR v1), in node order.
    pub names: Vec<String>,
    /// GloVe vectors `[n][300]`, row-major.
    pub glove: Vec<f32>,
    /// The binary adjacency `[n][n]` before normalisation.
    pub adjacency: Vec<f32>,
    /// `normalize_adj(A)` of the reference, `[n][n]` (see [`normalize_adj`]).
    pub normalized: Vec<f32>,
}

impl Graph {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the graph has no node (never for the built-in graphs).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// The reference's `normalize_adj`: `D^{-1/2} Aᵀ D^{-1/2}` with `D` the diagonal of the **row**
/// sums of `A` and `d^{-1/2} = 0` for empty rows, i.e. `Â[i][j] = d_i · A[j][i] · d_j`. No
/// self-loops are added. `a` is `[n][n]`, row-major.
pub fn normalize_adj(a: &[f32], n: usize) -> Vec<f32> {
    debug_assert_eq!(a.len(), n * n);
    let d: Vec<f32> = (0..n)
        .map(|i| {
            let r: f32 = a[i * n..(i + 1) * n].iter().sum();
            if r > 0.0 { 1.0 / r.sqrt() } else { 0.0 }
        })
        .collect();
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            out[i * n + j] = d[i] * a[j * n + i] * d[j];
        }
    }
    out
}

/// Cosine similarity of two vectors (0 when either is zero).
pub fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
    let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
    if na > 0.0 && nb > 0.0 {
        dot / (na * nb)
    } else {
        0.0
    }
}

#[derive(Deserialize)]
struct GloveFile {
    vectors: BTreeMap<String, Vec<f64>>,
}

#[derive(Deserialize)]
struct AdjacencyFile {
    objects: Vec<String>,
    nonzero_ij: Vec<[usize; 2]>,
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| Error::Json {
        path: path.to_owned(),
        source,
    })
}

fn read_glove(path: &Path) -> Result<BTreeMap<String, Vec<f32>>> {
    let file: GloveFile = read_json(path)?;
    file.vectors
        .into_iter()
        .map(|(k, v)| {
            if v.len() != GLOVE_DIM {
                return Err(Error::Priors {
                    path: path.to_owned(),
                    reason: format!("`{k}` has {} values, expected {GLOVE_DIM}", v.len()),
                });
            }
            Ok((k, v.into_iter().map(|x| x as f32).collect()))
        })
        .collect()
}

/// Everything the models and the encoder read from `DATA/priors/`.
#[derive(Debug, Clone)]
pub struct Priors {
    dir: PathBuf,
    vocab: Vocabulary,
    glove_v1: BTreeMap<String, Vec<f32>>,
    glove_gcn: BTreeMap<String, Vec<f32>>,
    adjacency_v1: Vec<f32>,
}

impl Priors {
    /// Reads the priors of a data directory.
    ///
    /// # Errors
    /// As [`Priors::from_dir`].
    pub fn load(data: &DataDir) -> Result<Self> {
        Self::from_dir(&data.priors())
    }

    /// Reads the priors from a `priors/` folder.
    ///
    /// # Errors
    /// [`Error::Io`] / [`Error::Json`] for unreadable files, [`Error::Priors`] when the node
    /// list of the adjacency differs from `mjolnir_v1_objects.txt`, an index is out of range,
    /// a vector is not 300-d, or a node has no GloVe vector.
    pub fn from_dir(dir: &Path) -> Result<Self> {
        let vocab = Vocabulary::from_file(&dir.join(perception::vocab::VOCABULARY_FILE))?;
        let glove_v1 = read_glove(&dir.join(GLOVE_V1_FILE))?;
        let glove_gcn = read_glove(&dir.join(GLOVE_GCN_FILE))?;
        let adj_path = dir.join(ADJACENCY_FILE);
        let adj: AdjacencyFile = read_json(&adj_path)?;
        let bad = |reason: String| Error::Priors {
            path: adj_path.clone(),
            reason,
        };
        if adj.objects != vocab.names() {
            return Err(bad(format!(
                "its object list differs from {}",
                perception::vocab::VOCABULARY_FILE
            )));
        }
        let n = vocab.len();
        let mut adjacency_v1 = vec![0.0; n * n];
        for [i, j] in adj.nonzero_ij {
            if i >= n || j >= n {
                return Err(bad(format!("entry ({i}, {j}) is outside {n}×{n}")));
            }
            adjacency_v1[i * n + j] = 1.0;
        }
        if let Some(missing) = vocab.names().iter().find(|m| !glove_v1.contains_key(*m)) {
            return Err(Error::Priors {
                path: dir.join(GLOVE_V1_FILE),
                reason: format!("node `{missing}` has no vector"),
            });
        }
        if glove_gcn.len() != GraphKind::Savn83.nodes() {
            return Err(Error::Priors {
                path: dir.join(GLOVE_GCN_FILE),
                reason: format!("{} vectors, expected 83", glove_gcn.len()),
            });
        }
        Ok(Priors {
            dir: dir.to_owned(),
            vocab,
            glove_v1,
            glove_gcn,
            adjacency_v1,
        })
    }

    /// The folder the priors were read from.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The MJOLNIR node vocabulary (with its 5.0 → v1 mapping).
    pub fn vocab(&self) -> &Vocabulary {
        &self.vocab
    }

    /// MJOLNIR's GloVe vector of a v1 type name.
    pub fn glove_v1(&self, name: &str) -> Option<&[f32]> {
        self.glove_v1.get(name).map(Vec::as_slice)
    }

    /// The GloVe vector of a target: a type's MJOLNIR node's vector, else the one under its
    /// own name; a group's, the one under its (v1) name (see the module docs).
    ///
    /// # Errors
    /// [`Error::UnknownTarget`] when none exists.
    pub fn target_glove(&self, target: impl Into<Target>) -> Result<&[f32]> {
        let target = target.into();
        self.vocab
            .glove_keys(target)
            .find_map(|k| self.glove_v1(k))
            .ok_or(Error::UnknownTarget(target))
    }

    /// The object graph of a kind.
    pub fn graph(&self, kind: GraphKind) -> Graph {
        let n101 = self.vocab.len();
        let (names, adjacency): (Vec<String>, Vec<f32>) = match kind {
            GraphKind::Mjolnir101 => (self.vocab.names().to_vec(), self.adjacency_v1.clone()),
            GraphKind::Savn83 => {
                let names: Vec<String> = self.glove_gcn.keys().cloned().collect();
                let proxy: Vec<Option<usize>> = names
                    .iter()
                    .map(|name| {
                        let base = GCN_PROXIES
                            .iter()
                            .find(|(v, _)| v == name)
                            .map_or(name.as_str(), |(_, b)| *b);
                        self.vocab.node_named(base)
                    })
                    .collect();
                let n = names.len();
                let mut a = vec![0.0; n * n];
                for i in 0..n {
                    for j in 0..n {
                        if let (Some(pi), Some(pj)) = (proxy[i], proxy[j]) {
                            a[i * n + j] = self.adjacency_v1[pi * n101 + pj];
                        }
                    }
                }
                (names, a)
            }
        };
        let glove = names
            .iter()
            .flat_map(|name| {
                let v = match kind {
                    GraphKind::Savn83 => &self.glove_gcn[name],
                    GraphKind::Mjolnir101 => &self.glove_v1[name],
                };
                v.iter().copied()
            })
            .collect();
        let n = names.len();
        let normalized = normalize_adj(&adjacency, n);
        Graph {
            names,
            glove,
            adjacency,
            normalized,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scene_core::ObjectType;

    fn priors() -> Priors {
        Priors::load(
            &DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("a data folder"),
        )
        .expect("the shipped priors")
    }

    #[test]
    fn normalize_adj_matches_a_hand_computed_case() {
        // A = [[1, 1], [0, 1]]: row sums 2 and 1, d = [1/√2, 1].
        let a = [1.0, 1.0, 0.0, 1.0];
        let out = normalize_adj(&a, 2);
        let s = std::f32::consts::FRAC_1_SQRT_2;
        // Â[i][j] = d_i A[j][i] d_j.
        let want = [s * 1.0 * s, s * 0.0 * 1.0, 1.0 * 1.0 * s, 1.0];
        for (o, w) in out.iter().zip(want) {
            approx::assert_abs_diff_eq!(*o, w, epsilon = 1e-6);
        }
        // Empty rows give zero rows and columns.
        let z = normalize_adj(&[0.0, 1.0, 0.0, 0.0], 2);
        approx::assert_abs_diff_eq!(z.iter().map(|x| x.abs()).sum::<f32>(), 0.0);
    }

    #[test]
    fn the_real_priors_load_with_the_documented_counts() {
        let p = priors();
        let g = p.graph(GraphKind::Mjolnir101);
        assert_eq!(g.len(), 101);
        approx::assert_abs_diff_eq!(g.adjacency.iter().sum::<f32>(), 614.0);
        let empty_rows = (0..101)
            .filter(|i| {
                g.adjacency[i * 101..(i + 1) * 101]
                    .iter()
                    .all(|x| *x == 0.0)
            })
            .count();
        assert_eq!(empty_rows, 22);
        assert_eq!(g.glove.len(), 101 * GLOVE_DIM);
        let s = p.graph(GraphKind::Savn83);
        assert_eq!(s.len(), 83);
        assert_eq!(s.glove.len(), 83 * GLOVE_DIM);
        // AppleSlice inherits Apple's edges.
        let i = s.names.iter().position(|n| n == "AppleSlice").unwrap();
        let j = s.names.iter().position(|n| n == "Apple").unwrap();
        assert_eq!(
            s.adjacency[i * 83..(i + 1) * 83],
            s.adjacency[j * 83..(j + 1) * 83]
        );
        let v = s.names.iter().position(|n| n == "VacuumCleaner").unwrap();
        assert!(
            s.adjacency[v * 83..(v + 1) * 83]
                .iter()
                .all(|x| x.abs() < 1e-9)
        );
    }

    #[test]
    fn every_target_of_the_reference_tasks_has_a_vector() {
        let p = priors();
        // MJOLNIR / RS (docs/PROTOCOL.md §1.2) and SAVN's targets (SAVN's `Lamp` is the group of
        // `DeskLamp` and `FloorLamp`, with the vector of the v1 name `Lamp`).
        let names = [
            "Toaster",
            "Spatula",
            "Bread",
            "Mug",
            "CoffeeMachine",
            "Apple",
            "Painting",
            "Laptop",
            "Television",
            "RemoteControl",
            "Vase",
            "ArmChair",
            "Blinds",
            "DeskLamp",
            "Pillow",
            "AlarmClock",
            "CD",
            "Mirror",
            "ToiletPaper",
            "SoapBar",
            "Towel",
            "SprayBottle",
            "HousePlant",
            "Bowl",
            "Box",
            "Fridge",
            "GarbageCan",
            "Microwave",
            "Book",
            "Sink",
            "SoapBottle",
            "FloorLamp",
            "Lamp",
        ];
        for n in names {
            let t: Target = n.parse().unwrap();
            assert!(p.target_glove(t).is_ok(), "{n}");
        }
    }

    #[test]
    fn targets_resolve_through_their_node() {
        let p = priors();
        assert_eq!(
            p.target_glove(ObjectType::DiningTable).unwrap(),
            p.glove_v1("TableTop").unwrap()
        );
        assert_eq!(
            p.target_glove(ObjectType::Toaster).unwrap(),
            p.glove_v1("Toaster").unwrap()
        );
        // LaundryHamper has no node but a vector under its own name.
        assert!(p.target_glove(ObjectType::LaundryHamper).is_ok());
        assert!(matches!(
            p.target_glove(ObjectType::Doorway),
            Err(Error::UnknownTarget(Target::Type(ObjectType::Doorway)))
        ));
        // A group has the vector of its v1 name.
        let lamp = Target::Group(scene_core::TargetGroup::Lamp);
        assert_eq!(p.target_glove(lamp).unwrap(), p.glove_v1("Lamp").unwrap());
        assert_ne!(
            p.target_glove(lamp).unwrap(),
            p.target_glove(ObjectType::DeskLamp).unwrap()
        );
    }
}
