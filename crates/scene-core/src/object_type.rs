//! AI2-THOR object types.
//!
//! The 123 types of AI2-THOR 5.0 that appear in the iTHOR scene data (118 types) or in the
//! ProcTHOR asset database shipped with it (5 more: `Cart`, `ClothesDryer`, `Doorframe`,
//! `Doorway`, `WashingMachine`), with AI2-THOR's exact names. The discriminant order is
//! alphabetical (ASCII) and stable: [`ObjectType::index`] is a dense index usable for lookup
//! tables and one-hot channels.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

macro_rules! object_types {
    ($($name:ident,)*) => {
        /// An AI2-THOR object type (`objectType` in the simulator's metadata).
        ///
        /// ```
        /// use scene_core::ObjectType;
        /// let t: ObjectType = "CoffeeMachine".parse().unwrap();
        /// assert_eq!(t.name(), "CoffeeMachine");
        /// assert_eq!(ObjectType::from_index(t.index()), Some(t));
        /// ```
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[allow(missing_docs, reason = "each variant is the AI2-THOR type of the same name")]
        pub enum ObjectType {
            $($name,)*
        }

        impl ObjectType {
            /// Every type, in index order.
            pub const ALL: &'static [ObjectType] = &[$(ObjectType::$name,)*];

            /// AI2-THOR's name of the type.
            pub const fn name(self) -> &'static str {
                match self {
                    $(ObjectType::$name => stringify!($name),)*
                }
            }

            /// Looks a type up by its exact AI2-THOR name (case-sensitive).
            pub fn from_name(name: &str) -> Option<Self> {
                match name {
                    $(stringify!($name) => Some(ObjectType::$name),)*
                    _ => None,
                }
            }
        }
    };
}

object_types! {
    AlarmClock,
    AluminumFoil,
    Apple,
    ArmChair,
    BaseballBat,
    BasketBall,
    Bathtub,
    BathtubBasin,
    Bed,
    Blinds,
    Book,
    Boots,
    Bottle,
    Bowl,
    Box,
    Bread,
    ButterKnife,
    CD,
    Cabinet,
    Candle,
    Cart,
    CellPhone,
    Chair,
    Cloth,
    ClothesDryer,
    CoffeeMachine,
    CoffeeTable,
    CounterTop,
    CreditCard,
    Cup,
    Curtains,
    Desk,
    DeskLamp,
    Desktop,
    DiningTable,
    DishSponge,
    DogBed,
    Doorframe,
    Doorway,
    Drawer,
    Dresser,
    Dumbbell,
    Egg,
    Faucet,
    Floor,
    FloorLamp,
    Footstool,
    Fork,
    Fridge,
    GarbageBag,
    GarbageCan,
    HandTowel,
    HandTowelHolder,
    HousePlant,
    Kettle,
    KeyChain,
    Knife,
    Ladle,
    Laptop,
    LaundryHamper,
    Lettuce,
    LightSwitch,
    Microwave,
    Mirror,
    Mug,
    Newspaper,
    Ottoman,
    Painting,
    Pan,
    PaperTowelRoll,
    Pen,
    Pencil,
    PepperShaker,
    Pillow,
    Plate,
    Plunger,
    Poster,
    Pot,
    Potato,
    RemoteControl,
    RoomDecor,
    Safe,
    SaltShaker,
    ScrubBrush,
    Shelf,
    ShelvingUnit,
    ShowerCurtain,
    ShowerDoor,
    ShowerGlass,
    ShowerHead,
    SideTable,
    Sink,
    SinkBasin,
    SoapBar,
    SoapBottle,
    Sofa,
    Spatula,
    Spoon,
    SprayBottle,
    Statue,
    Stool,
    StoveBurner,
    StoveKnob,
    TVStand,
    TableTopDecor,
    TeddyBear,
    Television,
    TennisRacket,
    TissueBox,
    Toaster,
    Toilet,
    ToiletPaper,
    ToiletPaperHanger,
    Tomato,
    Towel,
    TowelHolder,
    VacuumCleaner,
    Vase,
    WashingMachine,
    Watch,
    WateringCan,
    Window,
    WineBottle,
}

/// Number of object types ([`ObjectType::ALL`]`.len()`).
pub const NUM_OBJECT_TYPES: usize = ObjectType::ALL.len();

impl ObjectType {
    /// Dense index of the type, in `0..NUM_OBJECT_TYPES`.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The type with the given dense index.
    pub fn from_index(index: usize) -> Option<Self> {
        Self::ALL.get(index).copied()
    }
}

impl fmt::Display for ObjectType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The error of parsing an unknown object type name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown AI2-THOR object type `{0}`")]
pub struct UnknownObjectType(pub String);

impl FromStr for ObjectType {
    type Err = UnknownObjectType;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| UnknownObjectType(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_indices_are_dense() {
        assert_eq!(NUM_OBJECT_TYPES, 123);
        for (i, t) in ObjectType::ALL.iter().enumerate() {
            assert_eq!(t.index(), i);
            assert_eq!(ObjectType::from_name(t.name()), Some(*t));
            assert_eq!(t.to_string(), t.name());
        }
    }

    #[test]
    fn names_are_sorted_and_unique() {
        let names: Vec<&str> = ObjectType::ALL.iter().map(|t| t.name()).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(names, sorted);
    }

    #[test]
    fn unknown_names_are_errors() {
        assert_eq!(
            "CoffeeMaker".parse::<ObjectType>(),
            Err(UnknownObjectType("CoffeeMaker".into()))
        );
        assert!(
            "apple".parse::<ObjectType>().is_err(),
            "names are case-sensitive"
        );
        assert_eq!(ObjectType::from_index(NUM_OBJECT_TYPES), None);
    }

    #[test]
    fn serde_uses_the_ai2thor_name() {
        let json = serde_json::to_string(&ObjectType::TVStand).unwrap();
        assert_eq!(json, "\"TVStand\"");
        let back: ObjectType = serde_json::from_str(&json).unwrap();
        assert_eq!(back, ObjectType::TVStand);
    }
}
