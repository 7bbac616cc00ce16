//! The relation prior Pr(t | p): how likely a target type `t` is found with a parent type `p`,
//! per room type.
//!
//! Two sources:
//! - [`RelationPrior::from_train_scenes`] / [`RelationPrior::load_train_split`] derive it from
//!   the training scenes of a split with this rule: for each room type `r`, target type `t`
//!   and parent type `p`, Pr(t | p) is the number of instances of `t` in the training scenes
//!   of type `r` whose `parentReceptacles` include at least one object of type `p`, divided
//!   by the number of instances of `t` in those scenes. Types in
//!   [`DeriveOptions::exclude_parents`] (by default only `Floor`) are never parents. A row need
//!   not sum to 1: an object in a bowl on a counter has two parents.
//!
//!   A group target ([`scene_core::TargetGroup`], e.g. `Lamp` = `DeskLamp` or `FloorLamp`)
//!   follows the same rule over the instances of all its types taken together: Pr(Lamp | p)
//!   is the number of desk and floor lamps with a parent of type `p` divided by the number of
//!   desk and floor lamps (each instance counts once; an instance has one type).
//! - [`RelationPrior::load_json`] reads a `{room: {target: {parent: p}}}` table such as
//!   `c2p_prob_ithor_v3_objectgoalnav_abc023b.json`, keeping each row in the file's order
//!   (the reference breaks ties by that order). A target key may be a type or a group name
//!   (a row `Lamp` is the group's); parents are types.
//!
//! Lookups are dense: [`RelationPrior::probability`] is one indexed load.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use scene_core::{
    DataDir, NUM_OBJECT_TYPES, NUM_TARGETS, ObjectType, RoomType, Scene, Split, SplitPart, Target,
};
use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

use crate::{Error, Result};

const ROOMS: usize = RoomType::ALL.len();
const N: usize = NUM_OBJECT_TYPES;
/// Rows per room: one per target (the types, then the groups).
const NT: usize = NUM_TARGETS;
/// Length of a dense row: a power of two at least `N`, so `t & (ROW - 1)` needs no bounds
/// check.
pub(crate) const ROW: usize = 128;
const _: () = assert!(N <= ROW);

/// Options of deriving a prior from scenes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeriveOptions {
    /// Types that never count as parents. By default `Floor`: it holds every floor-standing
    /// object and is in view in nearly every frame, so a reward for seeing it carries no
    /// information about the target.
    pub exclude_parents: Vec<ObjectType>,
}

impl Default for DeriveOptions {
    fn default() -> Self {
        DeriveOptions {
            exclude_parents: vec![ObjectType::Floor],
        }
    }
}

/// What to do with a name of a prior table that is no AI2-THOR 5.0 type (or room key) and
/// has no alias.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum UnknownNames {
    /// Fail with [`Error::UnknownName`] (the default).
    #[default]
    Reject,
    /// Drop the entry (a room, a target row or one parent).
    Skip,
}

/// Options of reading a prior table.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JsonOptions {
    /// What to do with unknown names.
    pub unknown_names: UnknownNames,
    /// Renames applied before looking a name up, e.g. `TableTop = "DiningTable"` for tables
    /// written with older AI2-THOR names (the v1 top-3 table uses `TableTop` and
    /// `NightStand`, which AI2-THOR 5.0 does not have).
    pub aliases: BTreeMap<String, ObjectType>,
}

/// Pr(t | p) per room type, with each target's parents in a fixed order. A target is a type or
/// a group of types (see the module docs); parents are types.
///
/// ```
/// use reward_shaping::RelationPrior;
/// use scene_core::{ObjectType::*, RoomType::Kitchen};
/// let prior = RelationPrior::from_entries([
///     (Kitchen, Toaster, CounterTop, 0.9),
///     (Kitchen, Toaster, DiningTable, 0.1),
/// ])?;
/// assert_eq!(prior.parents(Kitchen, Toaster), &[(CounterTop, 0.9), (DiningTable, 0.1)]);
/// assert_eq!(prior.probability(Kitchen, Toaster, Fridge), 0.0);
/// # Ok::<(), reward_shaping::Error>(())
/// ```
#[derive(Clone, PartialEq)]
pub struct RelationPrior {
    /// Parents per `(room, target)`, index `room · NT + target` ([`Target::index`]).
    lists: Vec<Vec<(ObjectType, f32)>>,
    /// Pr per `(room, target, parent)`, index `(room · NT + target) · ROW + parent`.
    dense: Vec<f32>,
    /// Where the prior came from.
    description: String,
}

impl fmt::Debug for RelationPrior {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RelationPrior")
            .field("description", &self.description)
            .field("entries", &self.lists.iter().map(Vec::len).sum::<usize>())
            .finish()
    }
}

impl Default for RelationPrior {
    fn default() -> Self {
        Self::empty()
    }
}

#[inline(always)]
fn row_index(room: RoomType, target: Target) -> usize {
    room as usize * NT + target.index()
}

impl RelationPrior {
    /// The prior with no parents at all.
    pub fn empty() -> Self {
        RelationPrior {
            lists: vec![Vec::new(); ROOMS * NT],
            dense: vec![0.0; ROOMS * NT * ROW],
            description: "empty".to_owned(),
        }
    }

    /// A prior from `(room, target, parent, Pr)` entries; each row keeps the entries' order.
    ///
    /// # Errors
    /// [`Error::PriorValue`] for a probability that is not a finite number in `[0, 1]`, or a
    /// repeated `(room, target, parent)`.
    pub fn from_entries<T: Into<Target>>(
        entries: impl IntoIterator<Item = (RoomType, T, ObjectType, f32)>,
    ) -> Result<Self> {
        let mut prior = Self::empty();
        let file = PathBuf::from("<entries>");
        for (room, target, parent, p) in entries {
            prior.push(&file, room, target.into(), parent, p)?;
        }
        prior.description = "in-memory entries".to_owned();
        Ok(prior)
    }

    fn push(
        &mut self,
        file: &Path,
        room: RoomType,
        target: Target,
        parent: ObjectType,
        p: f32,
    ) -> Result<()> {
        let err = |reason: String| Error::PriorValue {
            file: file.to_owned(),
            room: room.prior_key().to_owned(),
            target: target.name().to_owned(),
            parent: parent.name().to_owned(),
            reason,
        };
        if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
            return Err(err(format!(
                "probability {p} is not a finite number in [0, 1]"
            )));
        }
        let row = row_index(room, target);
        if self.lists[row].iter().any(|(q, _)| *q == parent) {
            return Err(err("repeated entry (after aliases)".to_owned()));
        }
        self.lists[row].push((parent, p));
        self.dense[row * ROW + parent as usize] = p;
        Ok(())
    }

    /// The parents of `target` in `room` with Pr(target | parent), in the prior's order (file
    /// order for tables, decreasing probability for derived priors).
    #[inline]
    pub fn parents(&self, room: RoomType, target: impl Into<Target>) -> &[(ObjectType, f32)] {
        &self.lists[row_index(room, target.into())]
    }

    /// Pr(target | parent) in `room`; 0 when `parent` is not a parent of `target`.
    #[inline]
    pub fn probability(
        &self,
        room: RoomType,
        target: impl Into<Target>,
        parent: ObjectType,
    ) -> f32 {
        self.dense[row_index(room, target.into()) * ROW + parent as usize]
    }

    /// Pr(target | p) in `room` for every type `p`, indexed by [`ObjectType::index`] (and
    /// zero-padded to [`ROW`] entries).
    #[inline(always)]
    pub(crate) fn row(&self, room: RoomType, target: Target) -> &[f32; ROW] {
        let r = row_index(room, target) * ROW;
        self.dense[r..r + ROW]
            .try_into()
            .expect("the dense table holds whole rows")
    }

    /// The largest Pr(target | p) of `target` in `room` (0 without parents).
    pub fn max_probability(&self, room: RoomType, target: impl Into<Target>) -> f32 {
        self.parents(room, target)
            .iter()
            .map(|(_, p)| *p)
            .fold(0.0, f32::max)
    }

    /// Every non-empty row: `(room, target, parents)`.
    pub fn rows(&self) -> impl Iterator<Item = (RoomType, Target, &[(ObjectType, f32)])> {
        RoomType::ALL.into_iter().flat_map(move |room| {
            Target::all().filter_map(move |t| {
                let p = self.parents(room, t);
                (!p.is_empty()).then_some((room, t, p))
            })
        })
    }

    /// Where the prior came from, for logs.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Derives the prior from `scenes`, whatever their split (see the module docs for the
    /// rule). Prefer [`RelationPrior::from_train_scenes`], which refuses evaluation scenes.
    pub fn from_scenes<'a>(
        scenes: impl IntoIterator<Item = &'a Scene>,
        opts: &DeriveOptions,
    ) -> Self {
        let mut totals = vec![0u32; ROOMS * NT];
        let mut with = vec![0u32; ROOMS * NT * N];
        // The rows an instance of each type counts in: its type's, and each group's that holds
        // the type.
        let rows_of: Vec<Vec<Target>> = ObjectType::ALL
            .iter()
            .map(|t| Target::all().filter(|x| x.contains(*t)).collect())
            .collect();
        let mut excluded = [false; N];
        for t in &opts.exclude_parents {
            excluded[t.index()] = true;
        }
        let mut count = 0usize;
        for scene in scenes {
            count += 1;
            for obj in &scene.objects {
                // Each parent type counts once per instance, however many of its objects hold
                // the instance.
                let mut types = [false; N];
                for &pi in &obj.parents {
                    if let Some(p) = scene.objects.get(pi) {
                        types[p.object_type.index()] = true;
                    }
                }
                for target in &rows_of[obj.object_type.index()] {
                    let row = row_index(scene.room_type, *target);
                    totals[row] += 1;
                    for (p, has) in types.iter().enumerate() {
                        if *has && !excluded[p] {
                            with[row * N + p] += 1;
                        }
                    }
                }
            }
        }
        let mut prior = Self::empty();
        for row in 0..ROOMS * NT {
            if totals[row] == 0 {
                continue;
            }
            let mut parents: Vec<(ObjectType, f32)> = (0..N)
                .filter(|p| with[row * N + p] > 0)
                .map(|p| {
                    (
                        ObjectType::ALL[p],
                        with[row * N + p] as f32 / totals[row] as f32,
                    )
                })
                .collect();
            parents.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            for (p, v) in &parents {
                prior.dense[row * ROW + p.index()] = *v;
            }
            prior.lists[row] = parents;
        }
        let excluded: Vec<&str> = opts.exclude_parents.iter().map(|t| t.name()).collect();
        prior.description = format!(
            "derived from {count} scenes (parent types excluded: [{}])",
            excluded.join(", ")
        );
        prior
    }

    /// Derives the prior from `scenes`, all of which must be training scenes of `split`.
    ///
    /// # Errors
    /// [`Error::NotTrainScene`] for a scene that is not an iTHOR training scene of `split`
    /// (evaluation scenes would leak into the reward).
    pub fn from_train_scenes<'a>(
        scenes: impl IntoIterator<Item = &'a Scene>,
        split: Split,
        opts: &DeriveOptions,
    ) -> Result<Self> {
        let scenes: Vec<&Scene> = scenes.into_iter().collect();
        for s in &scenes {
            let train = s.id.is_some_and(|id| split.part_of(id) == SplitPart::Train);
            if !train {
                return Err(Error::NotTrainScene {
                    scene: s.name.clone(),
                    split,
                });
            }
        }
        let mut prior = Self::from_scenes(scenes, opts);
        prior.description = format!("{} of split {split}", prior.description);
        Ok(prior)
    }

    /// Loads the training scenes of `split` from `data` and derives the prior from them.
    ///
    /// # Errors
    /// Any scene loading error.
    pub fn load_train_split(data: &DataDir, split: Split, opts: &DeriveOptions) -> Result<Self> {
        let scenes = split
            .scenes(SplitPart::Train, None)
            .into_iter()
            .map(|id| data.load_scene(id))
            .collect::<Result<Vec<_>, _>>()?;
        Self::from_train_scenes(&scenes, split, opts)
    }

    /// Reads a `{room: {target: {parent: p}}}` table from `path`.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, otherwise as
    /// [`RelationPrior::from_json_str`].
    pub fn load_json(path: &Path, opts: &JsonOptions) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_json_str(&text, path, opts)
    }

    /// Parses a `{room: {target: {parent: p}}}` table; `file` names it in errors.
    ///
    /// Room keys are MJOLNIR's (`Kitchen`, `Living_Room`, `Bedroom`, `Bathroom`) or ours
    /// (`living-room`, or `living_room` as earlier files have it); a top-level `source` string is
    /// allowed and ignored.
    ///
    /// # Errors
    /// - [`Error::PriorFormat`] when the text is not such a table;
    /// - [`Error::UnknownName`] for a room, target or parent name that is no type (unless
    ///   skipped or aliased by `opts`);
    /// - [`Error::PriorValue`] for a probability outside `[0, 1]` or a repeated entry.
    pub fn from_json_str(text: &str, file: &Path, opts: &JsonOptions) -> Result<Self> {
        let table: Table = serde_json::from_str(text).map_err(|source| Error::PriorFormat {
            file: file.to_owned(),
            source,
        })?;
        let resolve = |name: &str| {
            opts.aliases
                .get(name)
                .copied()
                .or_else(|| ObjectType::from_name(name))
        };
        // A target may also be a group (`Lamp`); an alias names a type and wins.
        let resolve_target = |name: &str| {
            resolve(name)
                .map(Target::Type)
                .or_else(|| Target::from_name(name))
        };
        let unknown =
            |what, room: &str, target: Option<&str>, parent: Option<&str>| Error::UnknownName {
                file: file.to_owned(),
                what,
                room: room.to_owned(),
                target: target.map(str::to_owned),
                parent: parent.map(str::to_owned),
            };
        let skip = opts.unknown_names == UnknownNames::Skip;
        let mut prior = Self::empty();
        for (room_name, targets) in &table.rooms {
            let Ok(room) = room_name.parse::<RoomType>() else {
                if skip {
                    continue;
                }
                return Err(unknown("room", room_name, None, None));
            };
            let mut seen_targets = Vec::new();
            for (target_name, parents) in &targets.0 {
                let Some(target) = resolve_target(target_name) else {
                    if skip {
                        continue;
                    }
                    return Err(unknown("target", room_name, Some(target_name), None));
                };
                if seen_targets.contains(&target) {
                    return Err(Error::PriorValue {
                        file: file.to_owned(),
                        room: room_name.clone(),
                        target: target_name.clone(),
                        parent: String::new(),
                        reason: "repeated target row (after aliases)".to_owned(),
                    });
                }
                seen_targets.push(target);
                for (parent_name, p) in &parents.0 {
                    let Some(parent) = resolve(parent_name) else {
                        if skip {
                            continue;
                        }
                        return Err(unknown(
                            "parent",
                            room_name,
                            Some(target_name),
                            Some(parent_name),
                        ));
                    };
                    prior.push(file, room, target, parent, *p as f32)?;
                }
            }
        }
        prior.description = match &table.source {
            Some(s) => format!("{} ({s})", file.display()),
            None => file.display().to_string(),
        };
        Ok(prior)
    }
}

/// A JSON object read into a list, keeping the file's key order.
struct Ordered<V>(Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Ordered<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V2<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for V2<V> {
            type Value = Ordered<V>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::with_capacity(map.size_hint().unwrap_or(0));
                while let Some((k, v)) = map.next_entry::<String, V>()? {
                    out.push((k, v));
                }
                Ok(Ordered(out))
            }
        }
        d.deserialize_map(V2(std::marker::PhantomData))
    }
}

/// The top level of a prior table: rooms, and an optional `source` string.
struct Table {
    source: Option<String>,
    rooms: Vec<(String, Ordered<Ordered<f64>>)>,
}

impl<'de> Deserialize<'de> for Table {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct TableVisitor;
        impl<'de> Visitor<'de> for TableVisitor {
            type Value = Table;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object {room: {target: {parent: probability}}}")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Table, A::Error> {
                let mut table = Table {
                    source: None,
                    rooms: Vec::new(),
                };
                while let Some(key) = map.next_key::<String>()? {
                    if key == "source" {
                        table.source = Some(map.next_value()?);
                    } else {
                        let v = map.next_value()?;
                        table.rooms.push((key, v));
                    }
                }
                Ok(table)
            }
        }
        d.deserialize_map(TableVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use scene_core::ObjectType::*;
    use scene_core::RoomType::*;

    const V3: &str = "c2p_prob_ithor_v3_objectgoalnav_abc023b.json";

    fn data() -> DataDir {
        DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("a data folder")
    }

    #[test]
    fn reads_the_v3_table_in_file_order() {
        let path = data().priors().join(V3);
        let prior = RelationPrior::load_json(&path, &JsonOptions::default()).unwrap();
        assert_eq!(
            prior.parents(Kitchen, Toaster),
            &[(CounterTop, 0.9), (DiningTable, 0.1)]
        );
        // File order, not sorted: Spatula's row starts with CounterTop then Sink.
        let spatula: Vec<ObjectType> = prior
            .parents(Kitchen, Spatula)
            .iter()
            .map(|p| p.0)
            .collect();
        assert_eq!(spatula, [CounterTop, Sink, StoveBurner, Pot, Drawer]);
        assert_relative_eq!(prior.probability(Bathroom, ToiletPaper, Toilet), 0.35);
        assert_relative_eq!(prior.probability(Bathroom, ToiletPaper, Fridge), 0.0);
        assert_relative_eq!(prior.max_probability(Bathroom, Towel), 0.97);
        // Blinds has no row in the v3 table.
        assert!(prior.parents(Bedroom, Blinds).is_empty());
        for (_, _, parents) in prior.rows() {
            let sum: f32 = parents.iter().map(|p| p.1).sum();
            assert!(
                (0.9..=1.1).contains(&sum),
                "rows of this table sum to about 1"
            );
        }
        assert!(prior.description().ends_with(V3));
    }

    #[test]
    fn unknown_names_are_typed_errors_or_skipped_or_aliased() {
        let text =
            r#"{"source": "test", "Kitchen": {"Bread": {"CounterTop": 0.5, "TableTop": 0.5}}}"#;
        let file = Path::new("v1.json");
        let err = RelationPrior::from_json_str(text, file, &JsonOptions::default()).unwrap_err();
        match &err {
            Error::UnknownName {
                file,
                what,
                room,
                target,
                parent,
            } => {
                assert_eq!(file, Path::new("v1.json"));
                assert_eq!((*what, room.as_str()), ("parent", "Kitchen"));
                assert_eq!(target.as_deref(), Some("Bread"));
                assert_eq!(parent.as_deref(), Some("TableTop"));
            }
            other => panic!("unexpected {other:?}"),
        }
        let skip = JsonOptions {
            unknown_names: UnknownNames::Skip,
            ..JsonOptions::default()
        };
        let p = RelationPrior::from_json_str(text, file, &skip).unwrap();
        assert_eq!(p.parents(Kitchen, Bread), &[(CounterTop, 0.5)]);
        assert_eq!(p.description(), "v1.json (test)");
        let alias = JsonOptions {
            aliases: [("TableTop".to_owned(), DiningTable)].into(),
            ..JsonOptions::default()
        };
        let p = RelationPrior::from_json_str(text, file, &alias).unwrap();
        assert_eq!(
            p.parents(Kitchen, Bread),
            &[(CounterTop, 0.5), (DiningTable, 0.5)]
        );

        let bad_room = r#"{"Garage": {"Bread": {"CounterTop": 0.5}}}"#;
        let e = RelationPrior::from_json_str(bad_room, file, &JsonOptions::default()).unwrap_err();
        assert!(matches!(e, Error::UnknownName { what: "room", .. }), "{e}");
        let bad_target = r#"{"Bedroom": {"Lantern": {"Desk": 0.5}}}"#;
        let e =
            RelationPrior::from_json_str(bad_target, file, &JsonOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "v1.json: unknown target `Lantern` (room `Bedroom`, target `Lantern`)"
        );
        // A group is a target, never a parent.
        let bad_parent = r#"{"Bedroom": {"Book": {"Lamp": 0.5}}}"#;
        let e =
            RelationPrior::from_json_str(bad_parent, file, &JsonOptions::default()).unwrap_err();
        assert!(
            matches!(e, Error::UnknownName { what: "parent", .. }),
            "{e}"
        );
    }

    #[test]
    fn a_table_may_hold_a_group_row() {
        let lamp = Target::Group(scene_core::TargetGroup::Lamp);
        let text =
            r#"{"Bedroom": {"Lamp": {"Desk": 0.6, "SideTable": 0.3}, "DeskLamp": {"Desk": 0.9}}}"#;
        let p = RelationPrior::from_json_str(text, Path::new("t.json"), &JsonOptions::default())
            .unwrap();
        assert_eq!(p.parents(Bedroom, lamp), &[(Desk, 0.6), (SideTable, 0.3)]);
        assert_relative_eq!(p.probability(Bedroom, lamp, SideTable), 0.3);
        // The group's row and its members' rows are separate.
        assert_eq!(p.parents(Bedroom, DeskLamp), &[(Desk, 0.9)]);
        assert!(p.parents(Bedroom, FloorLamp).is_empty());
        let rows: Vec<Target> = p.rows().map(|r| r.1).collect();
        assert_eq!(rows, [Target::Type(DeskLamp), lamp]);
    }

    #[test]
    fn a_group_row_counts_the_instances_of_all_its_types() {
        // Two desk lamps (on a desk; on a side table) and a floor lamp (on the floor only): of
        // the three lamps, one has a desk and one a side table as parent.
        let mut scene = data()
            .load_scene("FloorPlan301".parse().unwrap())
            .expect("FloorPlan301 loads");
        let template = scene.objects[0].clone();
        let mk = |t: ObjectType, parents: Vec<usize>| {
            let mut o = template.clone();
            o.object_type = t;
            o.parents = parents;
            o
        };
        scene.objects = vec![
            mk(Floor, vec![]),
            mk(Desk, vec![0]),
            mk(SideTable, vec![0]),
            mk(DeskLamp, vec![1]),
            mk(DeskLamp, vec![2]),
            mk(FloorLamp, vec![0]),
        ];
        let prior = RelationPrior::from_scenes([&scene], &DeriveOptions::default());
        let lamp = Target::Group(scene_core::TargetGroup::Lamp);
        assert_relative_eq!(prior.probability(Bedroom, lamp, Desk), 1.0 / 3.0);
        assert_relative_eq!(prior.probability(Bedroom, lamp, SideTable), 1.0 / 3.0);
        assert_relative_eq!(prior.probability(Bedroom, DeskLamp, Desk), 0.5);
        assert!(
            prior.parents(Bedroom, FloorLamp).is_empty(),
            "the floor is excluded"
        );
        // Ties break by type order: Desk before SideTable.
        assert_eq!(prior.parents(Bedroom, lamp)[0].0, Desk);
    }

    #[test]
    fn bad_values_and_formats_are_rejected() {
        let file = Path::new("t.json");
        let o = JsonOptions::default();
        for text in [
            r#"{"Kitchen": {"Bread": {"CounterTop": 1.5}}}"#,
            r#"{"Kitchen": {"Bread": {"CounterTop": -0.1}}}"#,
            r#"{"Kitchen": {"Bread": {"CounterTop": 0.5, "CounterTop": 0.2}}}"#,
            r#"{"Kitchen": {"Bread": {"CounterTop": 0.5}, "Bread": {"Sink": 0.2}}}"#,
        ] {
            let e = RelationPrior::from_json_str(text, file, &o).unwrap_err();
            assert!(matches!(e, Error::PriorValue { .. }), "{text}: {e}");
        }
        for text in ["[1, 2]", r#"{"Kitchen": {"Bread": ["CounterTop"]}}"#, "{"] {
            let e = RelationPrior::from_json_str(text, file, &o).unwrap_err();
            assert!(matches!(e, Error::PriorFormat { .. }), "{text}: {e}");
        }
        let e = RelationPrior::load_json(Path::new("/nonexistent/c2p.json"), &o).unwrap_err();
        assert!(matches!(e, Error::Io { .. }));
        assert!(RelationPrior::from_entries([(Kitchen, Bread, Sink, f32::NAN)]).is_err());
    }

    #[test]
    fn derivation_counts_instances_with_a_parent_of_each_type() {
        // A hand-made kitchen: three apples, two on the counter (one of them in a bowl on
        // the counter), one in the fridge; everything also rests on the floor.
        let mut scene = data()
            .load_scene("FloorPlan1".parse().unwrap())
            .expect("FloorPlan1 loads");
        let template = scene.objects[0].clone();
        let mk = |t: ObjectType, parents: Vec<usize>| {
            let mut o = template.clone();
            o.object_type = t;
            o.parents = parents;
            o
        };
        scene.objects = vec![
            mk(Floor, vec![]),
            mk(CounterTop, vec![0]),
            mk(Fridge, vec![0]),
            mk(Bowl, vec![1]),
            mk(Apple, vec![1]),
            mk(Apple, vec![3, 1]),
            mk(Apple, vec![2]),
        ];
        let prior = RelationPrior::from_scenes([&scene], &DeriveOptions::default());
        let apple = prior.parents(Kitchen, Apple);
        assert_eq!(apple.len(), 3);
        assert_eq!(apple[0].0, CounterTop);
        assert_relative_eq!(apple[0].1, 2.0 / 3.0);
        // Ties (1/3 each) break by type order: Bowl before Fridge.
        assert_eq!((apple[1].0, apple[2].0), (Bowl, Fridge));
        assert_relative_eq!(prior.probability(Kitchen, Apple, Fridge), 1.0 / 3.0);
        assert_relative_eq!(prior.probability(Kitchen, CounterTop, Floor), 0.0);
        let with_floor = RelationPrior::from_scenes(
            [&scene],
            &DeriveOptions {
                exclude_parents: vec![],
            },
        );
        assert_relative_eq!(with_floor.probability(Kitchen, CounterTop, Floor), 1.0);
        assert!(prior.parents(LivingRoom, Apple).is_empty());
    }

    #[test]
    fn the_real_train_split_gives_a_prior_without_test_scenes() {
        let data = data();
        let opts = DeriveOptions::default();
        let train: Vec<Scene> = Split::Paper
            .scenes(SplitPart::Train, None)
            .into_iter()
            .map(|id| data.load_scene(id).unwrap())
            .collect();
        assert_eq!(train.len(), 80);
        let prior = RelationPrior::from_train_scenes(&train, Split::Paper, &opts).unwrap();
        let mut rows = 0;
        for (room, target, parents) in prior.rows() {
            rows += 1;
            for (p, v) in parents {
                assert!(
                    (0.0..=1.0).contains(v) && *v > 0.0,
                    "{room} {target} {p} {v}"
                );
                assert_ne!(*p, Floor);
            }
            let sorted = parents.windows(2).all(|w| w[0].1 >= w[1].1);
            assert!(sorted, "derived rows are sorted by probability");
        }
        assert!(rows > 100, "{rows} non-empty rows");
        // Toasters stand on counter tops in most training kitchens.
        assert!(prior.probability(Kitchen, Toaster, CounterTop) > 0.5);
        assert!(
            prior
                .parents(Bedroom, Pillow)
                .iter()
                .any(|(p, _)| *p == Bed)
        );

        // The same derivation with test scenes added differs, and the train-only entry point
        // refuses them.
        let test_scene = data.load_scene("FloorPlan25".parse().unwrap()).unwrap();
        let mut leaky: Vec<&Scene> = train.iter().collect();
        leaky.push(&test_scene);
        let leaked = RelationPrior::from_scenes(leaky.iter().copied(), &opts);
        assert!(
            leaked.dense != prior.dense,
            "FloorPlan25 changes the kitchen rows"
        );
        let err = RelationPrior::from_train_scenes(leaky.iter().copied(), Split::Paper, &opts)
            .unwrap_err();
        assert!(matches!(err, Error::NotTrainScene { ref scene, .. } if scene == "FloorPlan25"));
        let untagged = RelationPrior::from_scenes(train.iter(), &opts);
        assert!(untagged.lists == prior.lists && untagged.dense == prior.dense);
        let loaded = RelationPrior::load_train_split(&data, Split::Paper, &opts).unwrap();
        assert!(loaded == prior);
    }
}
