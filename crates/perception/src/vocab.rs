//! The MJOLNIR graph vocabulary: 101 iTHOR-v1 object types, mapped to AI2-THOR 5.0 types.
//!
//! The node list is read at run time from `DATA/priors/mjolnir_v1_objects.txt` (one name per
//! line, alphabetical; [`Vocabulary::load`]). Node `i` is line `i`, so node indices match the
//! rows of `mjolnir_v1_adjacency.json` and the GloVe table.
//!
//! # Mapping from AI2-THOR 5.0 types to nodes
//!
//! A 5.0 [`ObjectType`] whose name equals a node's name maps to that node (96 of the 101 nodes;
//! `Cart` has no iTHOR instance but keeps its node). Where AI2-THOR renamed or split a type
//! after iTHOR v1, the alias table below applies (only when the v1 name is in the file):
//!
//! | AI2-THOR 5.0 type | v1 node | why |
//! | --- | --- | --- |
//! | `DiningTable` | `TableTop` | v1 called every table top `TableTop`; 2.x renamed it `DiningTable` |
//! | `CoffeeTable` | `TableTop` | a low table; v1 had no separate coffee-table type |
//! | `SideTable` | `NightStand` | 2.x renamed `NightStand` to `SideTable` |
//! | `Bottle` | `Glassbottle` | the same glass bottle asset, renamed |
//! | `ToiletPaperHanger` | `ToiletPaperRoll` | the wall fixture holding the roll (v1 had no hanger type) |
//! | `HandTowelHolder` | `TowelHolder` | a towel holder of another size |
//! | `ShelvingUnit` | `Shelf` | the frame of the shelves, which v1 listed as `Shelf` |
//! | `BathtubBasin` | `Bathtub` | v1 had no separate basin for the bathtub |
//!
//! The node `Lamp` (a v1 type that 5.0 splits into `DeskLamp` and `FloorLamp`, which have
//! nodes of their own) gets no 5.0 type and is therefore never populated.
//! 5.0 types without a node (their pixels count as "other" in the feature map): `AluminumFoil`,
//! `ClothesDryer`, `Desktop`, `DogBed`, `Doorframe`, `Doorway`, `Dumbbell`, `Faucet`, `Floor`,
//! `GarbageBag`, `LaundryHamper`, `RoomDecor`, `ShowerCurtain`, `ShowerHead`, `Stool`,
//! `TVStand`, `TableTopDecor`, `VacuumCleaner`, `WashingMachine`.

use std::path::{Path, PathBuf};

use scene_core::{DataDir, NUM_OBJECT_TYPES, ObjectType, Target};

use crate::{Error, Result};

/// File name of the node list inside the priors folder.
pub const VOCABULARY_FILE: &str = "mjolnir_v1_objects.txt";

/// Number of nodes in MJOLNIR's v1 graph (the length of [`VOCABULARY_FILE`]).
pub const MJOLNIR_NODES: usize = 101;

/// 5.0 names that map to a v1 node of another name (see the module docs).
pub const ALIASES: &[(ObjectType, &str)] = &[
    (ObjectType::DiningTable, "TableTop"),
    (ObjectType::CoffeeTable, "TableTop"),
    (ObjectType::SideTable, "NightStand"),
    (ObjectType::Bottle, "Glassbottle"),
    (ObjectType::ToiletPaperHanger, "ToiletPaperRoll"),
    (ObjectType::HandTowelHolder, "TowelHolder"),
    (ObjectType::ShelvingUnit, "Shelf"),
    (ObjectType::BathtubBasin, "Bathtub"),
];

const NO_NODE: u16 = u16::MAX;

/// The graph nodes and the map from AI2-THOR 5.0 types to them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Vocabulary {
    names: Vec<String>,
    /// `by_type[t.index()]` = node of type `t`, or [`NO_NODE`].
    by_type: [u16; NUM_OBJECT_TYPES],
}

impl Vocabulary {
    /// Reads the node list from `data.priors()/mjolnir_v1_objects.txt`.
    ///
    /// # Errors
    /// As [`Vocabulary::from_file`].
    pub fn load(data: &DataDir) -> Result<Self> {
        Self::from_file(&data.priors().join(VOCABULARY_FILE))
    }

    /// Reads a node list: one type name per line (blank lines and surrounding spaces ignored).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, [`Error::Vocabulary`] when it is empty,
    /// repeats a name or has more than 65,534 names.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_names(text.lines().map(str::trim).filter(|l| !l.is_empty())).map_err(|reason| {
            Error::Vocabulary {
                path: path.to_owned(),
                reason,
            }
        })
    }

    /// A vocabulary from node names in node order.
    ///
    /// # Errors
    /// A message when the list is empty, repeats a name or is too long.
    pub fn from_names<'a>(names: impl IntoIterator<Item = &'a str>) -> Result<Self, String> {
        let names: Vec<String> = names.into_iter().map(str::to_owned).collect();
        if names.is_empty() {
            return Err("the vocabulary is empty".into());
        }
        if names.len() >= usize::from(NO_NODE) {
            return Err(format!("{} names is too many", names.len()));
        }
        let mut seen = std::collections::HashSet::new();
        for n in &names {
            if !seen.insert(n.as_str()) {
                return Err(format!("`{n}` appears twice"));
            }
        }
        let mut by_type = [NO_NODE; NUM_OBJECT_TYPES];
        let node_index = |name: &str| names.iter().position(|n| n == name);
        for t in ObjectType::ALL {
            if let Some(i) = node_index(t.name()) {
                by_type[t.index()] = i as u16;
            }
        }
        for (t, v1) in ALIASES {
            if by_type[t.index()] == NO_NODE
                && let Some(i) = node_index(v1)
            {
                by_type[t.index()] = i as u16;
            }
        }
        Ok(Vocabulary { names, by_type })
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Always false: a vocabulary has at least one node.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The v1 name of a node.
    ///
    /// # Panics
    /// When `node >= self.len()`.
    pub fn name(&self, node: usize) -> &str {
        &self.names[node]
    }

    /// All node names in node order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The node of an AI2-THOR 5.0 type, if it has one.
    #[inline]
    pub fn node_of(&self, t: ObjectType) -> Option<usize> {
        let n = self.by_type[t.index()];
        (n != NO_NODE).then_some(usize::from(n))
    }

    /// The names under which a GloVe table keyed by v1 names (MJOLNIR's) holds `target`'s
    /// vector, best first: a type's node name (which maps renamed types such as `DiningTable`
    /// to `TableTop`), then the target's own name (a type without a node, or a group such as
    /// `Lamp`, which stands for its v1 type).
    pub fn glove_keys(&self, target: impl Into<Target>) -> impl Iterator<Item = &str> + '_ {
        let target = target.into();
        let node = match target {
            Target::Type(t) => self.node_of(t).map(|n| self.name(n)),
            Target::Group(_) => None,
        };
        let own = Some(target.name()).filter(|n| Some(*n) != node);
        node.into_iter().chain(own)
    }

    /// The node whose v1 name is `name`.
    pub fn node_named(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The 5.0 types that map to `node` (empty for `Lamp`).
    pub fn types_of(&self, node: usize) -> Vec<ObjectType> {
        ObjectType::ALL
            .iter()
            .copied()
            .filter(|t| self.node_of(*t) == Some(node))
            .collect()
    }

    /// A 64-bit fingerprint of the node list (FNV-1a over the names), stored in prepared scenes
    /// so a file made with another vocabulary is rejected.
    pub fn fingerprint(&self) -> u64 {
        let mut h = crate::hash::Fnv::new();
        for n in &self.names {
            h.write(n.as_bytes());
            h.write(&[0]);
        }
        h.finish()
    }

    /// The path this crate reads the vocabulary from, for messages.
    pub fn default_path(data: &DataDir) -> PathBuf {
        data.priors().join(VOCABULARY_FILE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn real() -> Vocabulary {
        Vocabulary::load(
            &DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("a data folder"),
        )
        .unwrap()
    }

    #[test]
    fn the_real_file_has_101_nodes_and_maps_the_renamed_types() {
        let v = real();
        assert_eq!(v.len(), MJOLNIR_NODES);
        assert_eq!(v.name(0), "AlarmClock");
        assert_eq!(v.node_of(ObjectType::Apple), v.node_named("Apple"));
        assert_eq!(v.node_of(ObjectType::DiningTable), v.node_named("TableTop"));
        assert_eq!(v.node_of(ObjectType::CoffeeTable), v.node_named("TableTop"));
        assert_eq!(v.node_of(ObjectType::SideTable), v.node_named("NightStand"));
        assert_eq!(v.node_of(ObjectType::Bottle), v.node_named("Glassbottle"));
        assert_eq!(v.node_of(ObjectType::Floor), None);
        assert_eq!(v.node_of(ObjectType::Faucet), None);
        assert!(v.types_of(v.node_named("Lamp").unwrap()).is_empty());
        assert!(v.node_of(ObjectType::Cart).is_some());
        assert!(v.node_of(ObjectType::ShowerDoor).is_some());
    }

    #[test]
    fn glove_keys_try_the_node_then_the_targets_own_name() {
        let v = real();
        let keys = |t: Target| v.glove_keys(t).collect::<Vec<_>>();
        assert_eq!(
            keys(ObjectType::DiningTable.into()),
            ["TableTop", "DiningTable"]
        );
        assert_eq!(keys(ObjectType::Apple.into()), ["Apple"]);
        assert_eq!(keys(ObjectType::Floor.into()), ["Floor"]);
        assert_eq!(keys(Target::Group(scene_core::TargetGroup::Lamp)), ["Lamp"]);
    }

    #[test]
    fn every_node_but_lamp_has_a_type() {
        let v = real();
        let empty: Vec<&str> = (0..v.len())
            .filter(|n| v.types_of(*n).is_empty())
            .map(|n| v.name(n))
            .collect();
        assert_eq!(empty, ["Lamp"]);
    }

    #[test]
    fn malformed_lists_are_rejected() {
        assert!(Vocabulary::from_names([]).is_err());
        assert!(Vocabulary::from_names(["Apple", "Apple"]).is_err());
        let v = Vocabulary::from_names(["Zebra", "Apple"]).unwrap();
        assert_eq!(v.node_of(ObjectType::Apple), Some(1));
        assert_eq!(v.node_of(ObjectType::Bowl), None);
        assert_ne!(v.fingerprint(), real().fingerprint());
    }

    #[test]
    fn a_missing_file_is_an_io_error() {
        let e = Vocabulary::from_file(Path::new("/nonexistent/objects.txt")).unwrap_err();
        assert!(matches!(e, Error::Io { .. }));
    }
}
