//! Target object types per room type (docs/PROTOCOL.md §1.2).

use std::fmt;
use std::str::FromStr;

use scene_core::ObjectType::{self, *};
use scene_core::RoomType;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// A named list of target object types per room type.
///
/// ```
/// use reward_shaping::TargetSet;
/// use scene_core::{ObjectType, RoomType};
/// assert_eq!(TargetSet::Paper.targets(RoomType::Kitchen)[0], ObjectType::Toaster);
/// assert_eq!(TargetSet::Paper.len(), 22);
/// assert_eq!(TargetSet::Savn.unmatched(RoomType::Kitchen), &["CoffeeMaker"]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetSet {
    /// The targets of the paper's code (MJOLNIR / RS `datasets/constants.py` at the paper's
    /// commits), in that file's order: 22 types (docs/PROTOCOL.md §1.2 counts 23, but the four lists
    /// hold 6 + 6 + 5 + 5).
    #[default]
    Paper,
    /// SAVN's targets (`datasets/constants.py`) as far as they are AI2-THOR 5.0 types:
    /// `CoffeeMaker` (the type is `CoffeeMachine`) and `Lamp` (5.0 has `DeskLamp` and
    /// `FloorLamp`) match no object and are left out, see [`TargetSet::unmatched`].
    Savn,
}

const PAPER_KITCHEN: &[ObjectType] = &[Toaster, Spatula, Bread, Mug, CoffeeMachine, Apple];
const PAPER_LIVING: &[ObjectType] = &[Painting, Laptop, Television, RemoteControl, Vase, ArmChair];
const PAPER_BEDROOM: &[ObjectType] = &[Blinds, DeskLamp, Pillow, AlarmClock, CD];
const PAPER_BATHROOM: &[ObjectType] = &[Mirror, ToiletPaper, SoapBar, Towel, SprayBottle];

const SAVN_KITCHEN: &[ObjectType] = &[Toaster, Microwave, Fridge, GarbageCan, Box, Bowl];
const SAVN_LIVING: &[ObjectType] = &[Pillow, Laptop, Television, GarbageCan, Box, Bowl];
const SAVN_BEDROOM: &[ObjectType] = &[HousePlant, Book, AlarmClock];
const SAVN_BATHROOM: &[ObjectType] = &[Sink, ToiletPaper, SoapBottle, LightSwitch];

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

    /// The target types of `room`, in the source's order.
    pub const fn targets(self, room: RoomType) -> &'static [ObjectType] {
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

    /// Names of the source's list for `room` that are no AI2-THOR 5.0 type, so never match an
    /// object (and are not in [`TargetSet::targets`]).
    pub const fn unmatched(self, room: RoomType) -> &'static [&'static str] {
        match (self, room) {
            (TargetSet::Savn, RoomType::Kitchen) => &["CoffeeMaker"],
            (TargetSet::Savn, RoomType::Bedroom) => &["Lamp"],
            _ => &[],
        }
    }

    /// Whether `t` is a target of `room`.
    pub fn contains(self, room: RoomType, t: ObjectType) -> bool {
        self.targets(room).contains(&t)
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

    #[test]
    fn savn_targets_leave_out_names_that_are_no_type() {
        assert_eq!(TargetSet::Savn.len(), 19);
        for room in RoomType::ALL {
            for name in TargetSet::Savn.unmatched(room) {
                assert!(ObjectType::from_name(name).is_none(), "{name}");
            }
            assert!(TargetSet::Paper.unmatched(room).is_empty());
        }
        // SAVN's lists hold 7 + 6 + 4 + 4 entries (GarbageCan, Box and Bowl in two rooms).
        let per_room: usize = RoomType::ALL
            .iter()
            .map(|r| TargetSet::Savn.targets(*r).len() + TargetSet::Savn.unmatched(*r).len())
            .sum();
        assert_eq!(per_room, 7 + 6 + 4 + 4);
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
