//! Target object types per room type (docs/PROTOCOL.md §1.2).

use std::fmt;
use std::str::FromStr;

use scene_core::ObjectType::{self, *};
use scene_core::{RoomType, Target, TargetGroup};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// A named list of targets per room type.
///
/// ```
/// use reward_shaping::TargetSet;
/// use scene_core::{ObjectType, RoomType, Target, TargetGroup};
/// assert_eq!(TargetSet::Paper.targets(RoomType::Kitchen)[0], Target::Type(ObjectType::Toaster));
/// assert_eq!(TargetSet::Paper.len(), 22);
/// // SAVN's bedroom `Lamp` is the group of AI2-THOR 5.0's DeskLamp and FloorLamp.
/// assert!(TargetSet::Savn.contains(RoomType::Bedroom, TargetGroup::Lamp));
/// assert!(TargetSet::Savn.contains(RoomType::Kitchen, ObjectType::CoffeeMachine));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetSet {
    /// The targets of the paper's code (MJOLNIR / RS `datasets/constants.py` at the paper's
    /// commits), in that file's order: 22 types (docs/PROTOCOL.md §1.2 counts 23, but the four lists
    /// hold 6 + 6 + 5 + 5).
    #[default]
    Paper,
    /// SAVN's targets (`datasets/constants.py`), in that file's order, mapped to AI2-THOR 5.0:
    /// v1's `CoffeeMaker` is the type `CoffeeMachine` (a rename), v1's `Lamp` is the group
    /// [`TargetGroup::Lamp`] (5.0 split it into `DeskLamp` and `FloorLamp`). 21 entries:
    /// 7 + 6 + 4 + 4, with GarbageCan, Box and Bowl in two rooms.
    Savn,
}

/// A single-type target, for the lists below.
const fn ty(t: ObjectType) -> Target {
    Target::Type(t)
}

const PAPER_KITCHEN: &[Target] = &[
    ty(Toaster),
    ty(Spatula),
    ty(Bread),
    ty(Mug),
    ty(CoffeeMachine),
    ty(Apple),
];
const PAPER_LIVING: &[Target] = &[
    ty(Painting),
    ty(Laptop),
    ty(Television),
    ty(RemoteControl),
    ty(Vase),
    ty(ArmChair),
];
const PAPER_BEDROOM: &[Target] = &[ty(Blinds), ty(DeskLamp), ty(Pillow), ty(AlarmClock), ty(CD)];
const PAPER_BATHROOM: &[Target] = &[
    ty(Mirror),
    ty(ToiletPaper),
    ty(SoapBar),
    ty(Towel),
    ty(SprayBottle),
];

const SAVN_KITCHEN: &[Target] = &[
    ty(Toaster),
    ty(Microwave),
    ty(Fridge),
    ty(CoffeeMachine),
    ty(GarbageCan),
    ty(Box),
    ty(Bowl),
];
const SAVN_LIVING: &[Target] = &[
    ty(Pillow),
    ty(Laptop),
    ty(Television),
    ty(GarbageCan),
    ty(Box),
    ty(Bowl),
];
const SAVN_BEDROOM: &[Target] = &[
    ty(HousePlant),
    Target::Group(TargetGroup::Lamp),
    ty(Book),
    ty(AlarmClock),
];
const SAVN_BATHROOM: &[Target] = &[ty(Sink), ty(ToiletPaper), ty(SoapBottle), ty(LightSwitch)];

impl TargetSet {
    /// Every named set.
    pub const ALL: [TargetSet; 2] = [TargetSet::Paper, TargetSet::Savn];

    /// The set's name (`paper`, `savn`).
    pub const fn name(self) -> &'static str {
        match self {
            TargetSet::Paper => "paper",
            TargetSet::Savn => "savn",
        }
    }

    /// The targets of `room`, in the source's order.
    pub const fn targets(self, room: RoomType) -> &'static [Target] {
        match (self, room) {
            (TargetSet::Paper, RoomType::Kitchen) => PAPER_KITCHEN,
            (TargetSet::Paper, RoomType::LivingRoom) => PAPER_LIVING,
            (TargetSet::Paper, RoomType::Bedroom) => PAPER_BEDROOM,
            (TargetSet::Paper, RoomType::Bathroom) => PAPER_BATHROOM,
            (TargetSet::Savn, RoomType::Kitchen) => SAVN_KITCHEN,
            (TargetSet::Savn, RoomType::LivingRoom) => SAVN_LIVING,
            (TargetSet::Savn, RoomType::Bedroom) => SAVN_BEDROOM,
            (TargetSet::Savn, RoomType::Bathroom) => SAVN_BATHROOM,
        }
    }

    /// Whether `t` is a target of `room` (a type is not a target because a group of the
    /// room holds it: `DeskLamp` is no SAVN target, `Lamp` is).
    pub fn contains(self, room: RoomType, t: impl Into<Target>) -> bool {
        self.targets(room).contains(&t.into())
    }

    /// Number of (room, target) pairs.
    pub fn len(self) -> usize {
        RoomType::ALL.iter().map(|r| self.targets(*r).len()).sum()
    }

    /// Whether the set is empty (never, for the named sets).
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }
}

impl fmt::Display for TargetSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TargetSet {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        TargetSet::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                Error::config(
                    "targets",
                    format!("unknown target set `{s}` (paper or savn)"),
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_targets_are_the_22_of_the_code() {
        // docs/PROTOCOL.md §1.2 says 23, but the lists of MJOLNIR's and RS's constants.py hold
        // 6 + 6 + 5 + 5 = 22 names.
        assert_eq!(TargetSet::Paper.len(), 22);
        let counts: Vec<usize> = RoomType::ALL
            .iter()
            .map(|r| TargetSet::Paper.targets(*r).len())
            .collect();
        assert_eq!(counts, [6, 6, 5, 5]);
        assert!(TargetSet::Paper.contains(RoomType::Bathroom, SprayBottle));
        assert!(!TargetSet::Paper.contains(RoomType::Kitchen, SprayBottle));
        assert!(!TargetSet::Paper.is_empty());
    }

    /// SAVN's `datasets/constants.py` lists, as written there (iTHOR v1 names).
    const SAVN_SOURCE: [(RoomType, &[&str]); 4] = [
        (
            RoomType::Kitchen,
            &[
                "Toaster",
                "Microwave",
                "Fridge",
                "CoffeeMaker",
                "GarbageCan",
                "Box",
                "Bowl",
            ],
        ),
        (
            RoomType::LivingRoom,
            &[
                "Pillow",
                "Laptop",
                "Television",
                "GarbageCan",
                "Box",
                "Bowl",
            ],
        ),
        (
            RoomType::Bedroom,
            &["HousePlant", "Lamp", "Book", "AlarmClock"],
        ),
        (
            RoomType::Bathroom,
            &["Sink", "ToiletPaper", "SoapBottle", "LightSwitch"],
        ),
    ];

    #[test]
    fn savn_targets_are_the_source_lists_with_no_name_unmatched() {
        assert_eq!(TargetSet::Savn.len(), 7 + 6 + 4 + 4);
        for (room, names) in SAVN_SOURCE {
            let targets = TargetSet::Savn.targets(room);
            assert_eq!(targets.len(), names.len(), "{room}");
            for (name, target) in names.iter().zip(targets) {
                // The one rename of 5.0; every other name is a type or a group of that name.
                let name = if *name == "CoffeeMaker" {
                    "CoffeeMachine"
                } else {
                    name
                };
                let parsed: Target = name.parse().unwrap_or_else(|e| panic!("{room}: {e}"));
                assert_eq!(parsed, *target, "{room}");
            }
        }
        let lamp = Target::Group(TargetGroup::Lamp);
        assert!(TargetSet::Savn.contains(RoomType::Bedroom, lamp));
        assert!(!TargetSet::Savn.contains(RoomType::Bedroom, DeskLamp));
        assert!(TargetSet::Savn.contains(RoomType::Kitchen, CoffeeMachine));
        // The paper's targets are single types.
        for room in RoomType::ALL {
            assert!(
                TargetSet::Paper
                    .targets(room)
                    .iter()
                    .all(|t| t.single().is_some())
            );
        }
    }

    #[test]
    fn names_round_trip() {
        for t in TargetSet::ALL {
            assert_eq!(t.name().parse::<TargetSet>().unwrap(), t);
        }
        assert!("mjolnir".parse::<TargetSet>().is_err());
        assert_eq!(serde_json::to_string(&TargetSet::Savn).unwrap(), "\"savn\"");
    }
}
