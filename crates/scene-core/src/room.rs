//! Room types, scene names and the named train/val/test splits.
//!
//! iTHOR numbers its 120 rooms `FloorPlan1`–`30` (kitchens), `201`–`230` (living rooms),
//! `301`–`330` (bedrooms) and `401`–`430` (bathrooms). A scene's *index within its room type*
//! (1–30) decides its split part.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The four iTHOR room types, in the reference code's order.
///
/// Names are kebab-case like every other value of objnav (`living-room`, as `mjolnir-o`);
/// `living_room`, the name of earlier files, is still read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RoomType {
    /// FloorPlan1–30.
    Kitchen,
    /// FloorPlan201–230.
    #[serde(alias = "living_room")]
    LivingRoom,
    /// FloorPlan301–330.
    Bedroom,
    /// FloorPlan401–430.
    Bathroom,
}

impl RoomType {
    /// All room types in the reference order (kitchen, living room, bedroom, bathroom).
    pub const ALL: [RoomType; 4] = [
        RoomType::Kitchen,
        RoomType::LivingRoom,
        RoomType::Bedroom,
        RoomType::Bathroom,
    ];

    /// Dense index in `0..4`, in the order of [`RoomType::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The FloorPlan number offset of the room type (0, 200, 300, 400).
    pub const fn offset(self) -> u32 {
        match self {
            RoomType::Kitchen => 0,
            RoomType::LivingRoom => 200,
            RoomType::Bedroom => 300,
            RoomType::Bathroom => 400,
        }
    }

    /// The name, as used in files and on the command line (`living-room`).
    pub const fn name(self) -> &'static str {
        match self {
            RoomType::Kitchen => "kitchen",
            RoomType::LivingRoom => "living-room",
            RoomType::Bedroom => "bedroom",
            RoomType::Bathroom => "bathroom",
        }
    }

    /// The key of this room type in MJOLNIR's parent tables (`Kitchen`, `Living_Room`, ...).
    pub const fn prior_key(self) -> &'static str {
        match self {
            RoomType::Kitchen => "Kitchen",
            RoomType::LivingRoom => "Living_Room",
            RoomType::Bedroom => "Bedroom",
            RoomType::Bathroom => "Bathroom",
        }
    }
}

impl fmt::Display for RoomType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for RoomType {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        RoomType::ALL
            .into_iter()
            .find(|r| {
                r.name() == s
                    || r.prior_key() == s
                    || (s == "living_room" && *r == RoomType::LivingRoom)
            })
            .ok_or_else(|| Error::InvalidName {
                what: "room type",
                name: s.to_owned(),
                expected: "kitchen, living-room, bedroom or bathroom",
            })
    }
}

/// An iTHOR scene, identified by its FloorPlan number (`FloorPlan201` is `SceneId(201)`).
///
/// ```
/// use scene_core::{RoomType, SceneId};
/// let id: SceneId = "FloorPlan227".parse().unwrap();
/// assert_eq!(id.room_type(), RoomType::LivingRoom);
/// assert_eq!(id.index_in_room(), 27);
/// assert_eq!(id.to_string(), "FloorPlan227");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct SceneId(u32);

impl SceneId {
    /// The scene with this FloorPlan number.
    ///
    /// # Errors
    /// [`Error::InvalidName`] unless `number` is in 1–30, 201–230, 301–330 or 401–430.
    pub fn new(number: u32) -> Result<Self> {
        let in_range = matches!(number, 1..=30 | 201..=230 | 301..=330 | 401..=430);
        if in_range {
            Ok(SceneId(number))
        } else {
            Err(Error::InvalidName {
                what: "scene",
                name: format!("FloorPlan{number}"),
                expected: "FloorPlan1-30, 201-230, 301-330 or 401-430",
            })
        }
    }

    /// The scene of `room` with the given index (1–30) within its room type.
    ///
    /// # Errors
    /// [`Error::InvalidName`] unless `index` is in 1–30.
    pub fn from_room(room: RoomType, index: u32) -> Result<Self> {
        if (1..=30).contains(&index) {
            Ok(SceneId(room.offset() + index))
        } else {
            Err(Error::InvalidName {
                what: "scene index",
                name: index.to_string(),
                expected: "1-30",
            })
        }
    }

    /// All 120 iTHOR scenes, by room type then index.
    pub fn all() -> impl Iterator<Item = SceneId> {
        RoomType::ALL
            .into_iter()
            .flat_map(|r| (1..=30).map(move |i| SceneId(r.offset() + i)))
    }

    /// The FloorPlan number.
    pub const fn number(self) -> u32 {
        self.0
    }

    /// The room type, from the number's range.
    pub const fn room_type(self) -> RoomType {
        match self.0 {
            0..=199 => RoomType::Kitchen,
            200..=299 => RoomType::LivingRoom,
            300..=399 => RoomType::Bedroom,
            _ => RoomType::Bathroom,
        }
    }

    /// Index within the room type, 1–30.
    pub const fn index_in_room(self) -> u32 {
        self.0 - self.room_type().offset()
    }
}

impl fmt::Display for SceneId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "FloorPlan{}", self.0)
    }
}

impl FromStr for SceneId {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let digits = s.strip_prefix("FloorPlan").unwrap_or(s);
        let digits = digits.strip_suffix("_physics").unwrap_or(digits);
        let number = digits.parse::<u32>().map_err(|_| Error::InvalidName {
            what: "scene",
            name: s.to_owned(),
            expected: "FloorPlanN (for example FloorPlan201)",
        })?;
        SceneId::new(number)
    }
}

impl TryFrom<String> for SceneId {
    type Error = Error;
    fn try_from(s: String) -> Result<Self> {
        s.parse()
    }
}

impl From<SceneId> for String {
    fn from(id: SceneId) -> String {
        id.to_string()
    }
}

/// Part of a split a scene belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SplitPart {
    /// Training scenes.
    Train,
    /// Validation scenes.
    Val,
    /// Test scenes.
    Test,
}

impl SplitPart {
    /// Lower-case name.
    pub const fn name(self) -> &'static str {
        match self {
            SplitPart::Train => "train",
            SplitPart::Val => "val",
            SplitPart::Test => "test",
        }
    }
}

impl fmt::Display for SplitPart {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SplitPart {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "train" => Ok(SplitPart::Train),
            "val" => Ok(SplitPart::Val),
            "test" => Ok(SplitPart::Test),
            _ => Err(Error::InvalidName {
                what: "split part",
                name: s.to_owned(),
                expected: "train, val or test",
            }),
        }
    }
}

/// A named scene split. Every split trains on indices 1–20 of each room type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// 1–20 train, 21–30 test, no validation: the split the paper's code (MJOLNIR, RS)
    /// evaluates on (docs/PROTOCOL.md §1.1).
    #[default]
    Paper,
    /// SAVN's: 1–20 train, odd 21–29 validation, even 22–30 test.
    Savn,
    /// The modern iTHOR split: 1–20 train, 21–25 validation, 26–30 test.
    Ithor,
}

impl Split {
    /// All named splits.
    pub const ALL: [Split; 3] = [Split::Paper, Split::Savn, Split::Ithor];

    /// Lower-case name (`paper`, `savn`, `ithor`).
    pub const fn name(self) -> &'static str {
        match self {
            Split::Paper => "paper",
            Split::Savn => "savn",
            Split::Ithor => "ithor",
        }
    }

    /// The part of this split that `scene` belongs to.
    pub const fn part_of(self, scene: SceneId) -> SplitPart {
        let i = scene.index_in_room();
        if i <= 20 {
            return SplitPart::Train;
        }
        match self {
            Split::Paper => SplitPart::Test,
            Split::Savn => {
                if i % 2 == 1 {
                    SplitPart::Val
                } else {
                    SplitPart::Test
                }
            }
            Split::Ithor => {
                if i <= 25 {
                    SplitPart::Val
                } else {
                    SplitPart::Test
                }
            }
        }
    }

    /// The scenes of `part`, optionally restricted to one room type, in [`SceneId::all`] order.
    pub fn scenes(self, part: SplitPart, room: Option<RoomType>) -> Vec<SceneId> {
        SceneId::all()
            .filter(|s| self.part_of(*s) == part && room.is_none_or(|r| s.room_type() == r))
            .collect()
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Split {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Split::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| Error::InvalidName {
                what: "split",
                name: s.to_owned(),
                expected: "paper, savn or ithor",
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn room_types_from_numbers() {
        assert_eq!(SceneId::new(1).unwrap().room_type(), RoomType::Kitchen);
        assert_eq!(SceneId::new(30).unwrap().room_type(), RoomType::Kitchen);
        assert_eq!(SceneId::new(201).unwrap().room_type(), RoomType::LivingRoom);
        assert_eq!(SceneId::new(330).unwrap().room_type(), RoomType::Bedroom);
        assert_eq!(SceneId::new(415).unwrap().room_type(), RoomType::Bathroom);
        for bad in [0, 31, 200, 231, 431, 1000] {
            assert!(SceneId::new(bad).is_err(), "{bad} is not an iTHOR scene");
        }
        assert_eq!(SceneId::all().count(), 120);
    }

    #[test]
    fn parsing_scene_names() {
        assert_eq!("FloorPlan28".parse::<SceneId>().unwrap().number(), 28);
        assert_eq!(
            "FloorPlan28_physics".parse::<SceneId>().unwrap().number(),
            28
        );
        assert_eq!("305".parse::<SceneId>().unwrap().number(), 305);
        assert!("FloorPlanX".parse::<SceneId>().is_err());
        assert!("FloorPlan99".parse::<SceneId>().is_err());
        let json = serde_json::to_string(&SceneId::new(402).unwrap()).unwrap();
        assert_eq!(json, "\"FloorPlan402\"");
        assert!(serde_json::from_str::<SceneId>("\"FloorPlan0\"").is_err());
    }

    #[test]
    fn split_sizes_per_room_type() {
        for room in RoomType::ALL {
            for split in Split::ALL {
                assert_eq!(split.scenes(SplitPart::Train, Some(room)).len(), 20);
            }
            assert_eq!(Split::Paper.scenes(SplitPart::Test, Some(room)).len(), 10);
            assert_eq!(Split::Paper.scenes(SplitPart::Val, Some(room)).len(), 0);
            assert_eq!(Split::Savn.scenes(SplitPart::Val, Some(room)).len(), 5);
            assert_eq!(Split::Savn.scenes(SplitPart::Test, Some(room)).len(), 5);
            assert_eq!(Split::Ithor.scenes(SplitPart::Val, Some(room)).len(), 5);
            assert_eq!(Split::Ithor.scenes(SplitPart::Test, Some(room)).len(), 5);
        }
    }

    #[test]
    fn split_membership_examples() {
        let s = |n| SceneId::new(n).unwrap();
        assert_eq!(Split::Savn.part_of(s(221)), SplitPart::Val);
        assert_eq!(Split::Savn.part_of(s(222)), SplitPart::Test);
        assert_eq!(Split::Ithor.part_of(s(325)), SplitPart::Val);
        assert_eq!(Split::Ithor.part_of(s(326)), SplitPart::Test);
        assert_eq!(Split::Paper.part_of(s(421)), SplitPart::Test);
        assert_eq!(Split::Paper.part_of(s(420)), SplitPart::Train);
    }

    #[test]
    fn names_parse_back() {
        for r in RoomType::ALL {
            assert_eq!(r.name().parse::<RoomType>().unwrap(), r);
            assert_eq!(r.prior_key().parse::<RoomType>().unwrap(), r);
        }
        for s in Split::ALL {
            assert_eq!(s.name().parse::<Split>().unwrap(), s);
        }
        assert!("garage".parse::<RoomType>().is_err());
    }
}

#[cfg(test)]
mod naming_tests {
    use super::*;

    /// Room types are written kebab-case, as every other value, and the earlier snake_case
    /// name is still read (files written before the change load).
    #[test]
    fn room_types_are_kebab_case_and_read_the_old_name() {
        assert_eq!(RoomType::LivingRoom.to_string(), "living-room");
        for name in ["living-room", "living_room", "Living_Room"] {
            assert_eq!(
                name.parse::<RoomType>().unwrap(),
                RoomType::LivingRoom,
                "{name}"
            );
        }
        assert_eq!(
            serde_json::to_string(&RoomType::LivingRoom).unwrap(),
            "\"living-room\""
        );
        for json in ["\"living-room\"", "\"living_room\""] {
            let r: RoomType = serde_json::from_str(json).unwrap();
            assert_eq!(r, RoomType::LivingRoom);
        }
        let err = "hall".parse::<RoomType>().unwrap_err().to_string();
        assert!(err.contains("living-room"), "{err}");
    }
}
