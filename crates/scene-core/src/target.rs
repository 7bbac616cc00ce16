//! Navigation targets: one AI2-THOR 5.0 object type, or a named group of types that stands
//! for one target of an older target list.
//!
//! AI2-THOR 5.0 split some iTHOR v1 types: v1's `Lamp` is 5.0's `DeskLamp` and `FloorLamp`.
//! A target list written for v1 (SAVN's) keeps its `Lamp` as the group [`TargetGroup::Lamp`]:
//! an episode looking for it succeeds when an instance of any of its types is visible.

use std::fmt;
use std::str::FromStr;

use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::object_type::{NUM_OBJECT_TYPES, ObjectType};

/// A named group of AI2-THOR 5.0 types that stands for one target (a v1 type that 5.0 split).
///
/// ```
/// use scene_core::{ObjectType, TargetGroup};
/// assert_eq!(TargetGroup::Lamp.types(), &[ObjectType::DeskLamp, ObjectType::FloorLamp]);
/// assert_eq!(TargetGroup::from_name("Lamp"), Some(TargetGroup::Lamp));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TargetGroup {
    /// iTHOR v1's `Lamp`: AI2-THOR 5.0's `DeskLamp` and `FloorLamp`.
    Lamp,
}

/// Number of target groups ([`TargetGroup::ALL`]`.len()`).
pub const NUM_TARGET_GROUPS: usize = TargetGroup::ALL.len();

/// Number of targets: every object type, then every group ([`Target::index`] is below it).
pub const NUM_TARGETS: usize = NUM_OBJECT_TYPES + NUM_TARGET_GROUPS;

impl TargetGroup {
    /// Every group, in index order.
    pub const ALL: &'static [TargetGroup] = &[TargetGroup::Lamp];

    /// The group's name: the v1 type name it stands for, never a 5.0 type name.
    pub const fn name(self) -> &'static str {
        match self {
            TargetGroup::Lamp => "Lamp",
        }
    }

    /// The 5.0 types of the group, in [`ObjectType`] order.
    pub const fn types(self) -> &'static [ObjectType] {
        match self {
            TargetGroup::Lamp => &[ObjectType::DeskLamp, ObjectType::FloorLamp],
        }
    }

    /// Looks a group up by its exact name (case-sensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|g| g.name() == name)
    }
}

/// What an episode looks for: one object type, or a group of types standing for one target.
///
/// Its name is the type's AI2-THOR name or the group's name, and serde writes it as that
/// string, so episode files with single types read `"target": "Toaster"` as before.
///
/// ```
/// use scene_core::{ObjectType, Target, TargetGroup};
/// let lamp: Target = "Lamp".parse().unwrap();
/// assert_eq!(lamp, Target::Group(TargetGroup::Lamp));
/// assert!(lamp.contains(ObjectType::FloorLamp) && !lamp.contains(ObjectType::Floor));
/// let toaster = Target::from(ObjectType::Toaster);
/// assert_eq!(toaster.types(), &[ObjectType::Toaster]);
/// assert_eq!(toaster.to_string(), "Toaster");
/// assert_eq!(Target::from_index(lamp.index()), Some(lamp));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    /// One AI2-THOR 5.0 object type.
    Type(ObjectType),
    /// A named group of types.
    Group(TargetGroup),
}

impl Target {
    /// The target's name: the type's AI2-THOR name, or the group's name.
    pub const fn name(self) -> &'static str {
        match self {
            Target::Type(t) => t.name(),
            Target::Group(g) => g.name(),
        }
    }

    /// The object types the target stands for (one for a type, its members for a group).
    pub fn types(self) -> &'static [ObjectType] {
        match self {
            Target::Type(t) => std::slice::from_ref(&ObjectType::ALL[t.index()]),
            Target::Group(g) => g.types(),
        }
    }

    /// Whether an object of type `t` is an instance of the target.
    #[inline]
    pub fn contains(self, t: ObjectType) -> bool {
        match self {
            Target::Type(x) => x == t,
            Target::Group(g) => g.types().contains(&t),
        }
    }

    /// The single type of the target, or `None` for a group.
    pub const fn single(self) -> Option<ObjectType> {
        match self {
            Target::Type(t) => Some(t),
            Target::Group(_) => None,
        }
    }

    /// The group of the target, or `None` for a single type.
    pub const fn group(self) -> Option<TargetGroup> {
        match self {
            Target::Type(_) => None,
            Target::Group(g) => Some(g),
        }
    }

    /// Dense index in `0..NUM_TARGETS`: a type's [`ObjectType::index`], then the groups.
    #[inline]
    pub const fn index(self) -> usize {
        match self {
            Target::Type(t) => t as usize,
            Target::Group(g) => NUM_OBJECT_TYPES + g as usize,
        }
    }

    /// The target with the given dense index.
    pub fn from_index(index: usize) -> Option<Self> {
        match index.checked_sub(NUM_OBJECT_TYPES) {
            None => ObjectType::from_index(index).map(Target::Type),
            Some(g) => TargetGroup::ALL.get(g).copied().map(Target::Group),
        }
    }

    /// Every target in index order: the types, then the groups.
    pub fn all() -> impl Iterator<Item = Target> {
        ObjectType::ALL
            .iter()
            .copied()
            .map(Target::Type)
            .chain(TargetGroup::ALL.iter().copied().map(Target::Group))
    }

    /// Looks a target up by name: an AI2-THOR type name or a group name (case-sensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        ObjectType::from_name(name)
            .map(Target::Type)
            .or_else(|| TargetGroup::from_name(name).map(Target::Group))
    }
}

impl From<ObjectType> for Target {
    fn from(t: ObjectType) -> Self {
        Target::Type(t)
    }
}

impl From<TargetGroup> for Target {
    fn from(g: TargetGroup) -> Self {
        Target::Group(g)
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for TargetGroup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The error of parsing a name that is neither an object type nor a target group.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown target `{0}` (neither an AI2-THOR object type nor a target group: Lamp)")]
pub struct UnknownTarget(pub String);

impl FromStr for Target {
    type Err = UnknownTarget;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| UnknownTarget(s.to_owned()))
    }
}

impl Serialize for Target {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Target {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Name;
        impl Visitor<'_> for Name {
            type Value = Target;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an AI2-THOR object type name or a target group name")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Target, E> {
                v.parse().map_err(E::custom)
            }
        }
        d.deserialize_str(Name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_indices_are_dense() {
        let all: Vec<Target> = Target::all().collect();
        assert_eq!(all.len(), NUM_TARGETS);
        assert_eq!(NUM_TARGETS, 124);
        for (i, t) in all.iter().enumerate() {
            assert_eq!(t.index(), i);
            assert_eq!(Target::from_index(i), Some(*t));
            assert_eq!(t.name().parse::<Target>(), Ok(*t));
            assert_eq!(t.to_string(), t.name());
        }
        assert_eq!(Target::from_index(NUM_TARGETS), None);
        // Group names are no 5.0 type names, so a name means one target.
        for g in TargetGroup::ALL {
            assert!(ObjectType::from_name(g.name()).is_none(), "{g}");
        }
    }

    #[test]
    fn membership() {
        let lamp = Target::Group(TargetGroup::Lamp);
        assert_eq!(lamp.types(), &[ObjectType::DeskLamp, ObjectType::FloorLamp]);
        assert!(lamp.contains(ObjectType::DeskLamp) && lamp.contains(ObjectType::FloorLamp));
        assert!(!lamp.contains(ObjectType::Floor));
        assert_eq!(
            (lamp.single(), lamp.group()),
            (None, Some(TargetGroup::Lamp))
        );
        for t in ObjectType::ALL {
            let target = Target::from(*t);
            assert_eq!(target.types(), &[*t]);
            assert_eq!(target.single(), Some(*t));
            assert!(target.contains(*t));
            assert!(
                ObjectType::ALL
                    .iter()
                    .filter(|o| target.contains(**o))
                    .count()
                    == 1
            );
        }
        assert!(!Target::from(ObjectType::DeskLamp).contains(ObjectType::FloorLamp));
    }

    #[test]
    fn serde_and_parse_use_the_name() {
        let json = serde_json::to_string(&Target::from(ObjectType::TVStand)).unwrap();
        // The same string as the object type's own serde form: episode files do not change.
        assert_eq!(json, serde_json::to_string(&ObjectType::TVStand).unwrap());
        assert_eq!(json, "\"TVStand\"");
        assert_eq!(
            serde_json::from_str::<Target>(&json).unwrap(),
            Target::Type(ObjectType::TVStand)
        );
        let lamp = Target::Group(TargetGroup::Lamp);
        assert_eq!(serde_json::to_string(&lamp).unwrap(), "\"Lamp\"");
        assert_eq!(serde_json::from_str::<Target>("\"Lamp\"").unwrap(), lamp);
        let e = serde_json::from_str::<Target>("\"CoffeeMaker\"").unwrap_err();
        assert!(
            e.to_string().contains("unknown target `CoffeeMaker`"),
            "{e}"
        );
        assert!(serde_json::from_str::<Target>("3").is_err());
        assert_eq!(
            "lamp".parse::<Target>(),
            Err(UnknownTarget("lamp".into())),
            "names are case-sensitive"
        );
    }
}
