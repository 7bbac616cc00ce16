//! The table of reward kinds: for every `kind` of [`RewardConfig`], its name as written in
//! TOML and on the command line, a one-line help text, and how its section is read,
//! defaulted, validated and built. Parsing, validation, [`RewardConfig::needs_prior`], the
//! kind names of [`RewardConfig::kind`] and [`AnyReward::kind`] and the list of names in
//! error messages all read [`reward_kinds`]; no name is written anywhere else.
//!
//! Adding a kind: its [`Section`] impl below and one entry in [`KINDS`] (plus its variants
//! of [`RewardConfig`] and [`AnyReward`]; the compiler points at the matches that need an
//! arm). `tests::every_table_kind_parses_validates_builds_and_is_listed` proves it.

use std::sync::Arc;

use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use super::{AnyReward, RewardConfig, ScaledConfig, SumConfig};
use crate::error::finite;
use crate::{
    AreaConfig, AreaReward, Binary, BinaryConfig, DepthConfig, DepthReward, Error, GeodesicConfig,
    GeodesicReward, NoReward, ParentConfig, ParentReward, PotentialConfig, PotentialReward,
    ReferenceConfig, ReferenceReward, RelationPrior, Result,
};

/// One reward kind: the `kind = "…"` of a `[reward]` section.
///
/// Names are kebab-case (`reference-code`), as are the values of the sections' enum fields
/// (`new-best`); field names are snake_case (`step_penalty`).
#[derive(Debug, Clone, Copy)]
pub struct RewardKindInfo {
    /// The name, as written in TOML (`kind = "depth"`) and on the command line.
    pub name: &'static str,
    /// A one-line description, for `--help`.
    pub help: &'static str,
    /// TOML lines that, after `kind = "<name>"`, make a minimal valid section: empty when
    /// the defaults are valid (every kind but `sum`, which needs a term).
    pub example: &'static str,
    parse: fn(&str, Map<String, Value>) -> std::result::Result<RewardConfig, String>,
    default: fn() -> RewardConfig,
    is: fn(&RewardConfig) -> bool,
    built: fn(&AnyReward) -> bool,
    build: fn(&RewardConfig, &Arc<RelationPrior>) -> Result<AnyReward>,
    needs_prior: fn(&RewardConfig) -> bool,
    needs_privileged: fn(&RewardConfig) -> bool,
}

impl RewardKindInfo {
    /// The entry of the kind whose section is `C`.
    const fn of<C: Section>(name: &'static str, help: &'static str) -> Self {
        RewardKindInfo {
            name,
            help,
            example: "",
            parse: parse_as::<C>,
            default: default_as::<C>,
            is: is_a::<C>,
            built: C::built,
            build: build_as::<C>,
            needs_prior: needs_prior_as::<C>,
            needs_privileged: needs_privileged_as::<C>,
        }
    }

    /// With a minimal valid section (see [`RewardKindInfo::example`]).
    const fn with_example(self, example: &'static str) -> Self {
        RewardKindInfo { example, ..self }
    }

    /// The configuration of this kind with every field at its default (which for `sum`
    /// does not validate: it has no term).
    pub fn default_config(&self) -> RewardConfig {
        (self.default)()
    }

    /// Reads this kind's section: the fields of a `[reward]` table other than `kind`.
    ///
    /// # Errors
    /// A message naming the kind and the field, e.g. for an unknown field.
    pub fn parse(&self, fields: Map<String, Value>) -> std::result::Result<RewardConfig, String> {
        (self.parse)(self.name, fields)
    }

    pub(super) fn is(&self, c: &RewardConfig) -> bool {
        (self.is)(c)
    }

    pub(super) fn built(&self, r: &AnyReward) -> bool {
        (self.built)(r)
    }

    pub(super) fn build(&self, c: &RewardConfig, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        (self.build)(c, prior)
    }

    pub(super) fn needs_prior(&self, c: &RewardConfig) -> bool {
        (self.needs_prior)(c)
    }

    pub(super) fn needs_privileged(&self, c: &RewardConfig) -> bool {
        (self.needs_privileged)(c)
    }
}

/// Every reward kind, in the order of `--help` and of error messages.
const KINDS: [RewardKindInfo; 10] = [
    RewardKindInfo::of::<NoFields>("none", "pays nothing"),
    RewardKindInfo::of::<BinaryConfig>(
        "binary",
        "r_bin: `success` on a successful Done, `step_penalty` on every other step (default)",
    ),
    RewardKindInfo::of::<ParentConfig>(
        "parent",
        "r_base: R_t·Pr(t|p)·k once per visible parent instance of the target (MJOLNIR)",
    ),
    RewardKindInfo::of::<DepthConfig>(
        "depth",
        "r_depth: R_t·Pr(t|p)·k·clamp(m·d + c, 0, 1) for the target and its parents",
    ),
    RewardKindInfo::of::<AreaConfig>(
        "area",
        "r_area: R_t·Pr(t|p)·k·(1 − sqrt(A1/A2)) for the target and its parents",
    ),
    RewardKindInfo::of::<ReferenceConfig>(
        "reference-code",
        "the reference code's rewards, quirks included (`variant`: sparse, dense-bbox, dense-depth)",
    ),
    RewardKindInfo::of::<GeodesicConfig>(
        "geodesic",
        "scale·(d_prev − d): shaping by the geodesic distance to the goal (privileged)",
    ),
    RewardKindInfo::of::<PotentialConfig>(
        "potential",
        "γ·Φ(s′) − Φ(s): potential-based shaping on the depth or area closeness",
    ),
    RewardKindInfo::of::<SumConfig>("sum", "the rewards of `terms`, added term by term")
        .with_example("terms = [{ kind = \"binary\" }]"),
    RewardKindInfo::of::<ScaledConfig>("scaled", "`reward` with every term multiplied by `factor`"),
];

/// The table, for `&'static` access.
static TABLE: [RewardKindInfo; KINDS.len()] = KINDS;

/// Every reward kind, in table order (the order of `--help` and of error messages).
pub fn reward_kinds() -> &'static [RewardKindInfo] {
    &TABLE
}

/// The kind named `name`, if any.
pub fn reward_kind(name: &str) -> Option<&'static RewardKindInfo> {
    TABLE.iter().find(|k| k.name == name)
}

/// The names of [`reward_kinds`], in table order (e.g. clap's possible values of `--reward`).
pub fn kind_names() -> &'static [&'static str] {
    &REWARD_KINDS
}

/// The names of `kind`, in table order (the same as [`kind_names`]).
pub const REWARD_KINDS: [&str; KINDS.len()] = {
    let mut names = [""; KINDS.len()];
    let mut i = 0;
    while i < KINDS.len() {
        names[i] = KINDS[i].name;
        i += 1;
    }
    names
};

/// What the table needs of a kind's section type.
pub(super) trait Section: DeserializeOwned + Default + 'static {
    /// This kind's [`RewardConfig`].
    fn wrap(self) -> RewardConfig;
    /// The section of `c` if `c` is of this kind.
    fn of(c: &RewardConfig) -> Option<&Self>;
    /// Whether `r` was built from this kind.
    fn built(r: &AnyReward) -> bool;
    /// Validates the section and builds its reward.
    fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward>;
    /// Whether the reward reads Pr(t | p).
    fn needs_prior(&self) -> bool;
    /// Whether the reward reads [`crate::Privileged`] knowledge.
    fn needs_privileged(&self) -> bool {
        false
    }
    /// Reads the section (unknown fields are errors).
    fn parse(kind: &str, fields: Map<String, Value>) -> std::result::Result<Self, String> {
        serde_json::from_value(Value::Object(fields))
            .map_err(|e| format!("reward kind `{kind}`: {e}"))
    }
}

fn parse_as<C: Section>(
    kind: &str,
    fields: Map<String, Value>,
) -> std::result::Result<RewardConfig, String> {
    C::parse(kind, fields).map(C::wrap)
}

fn default_as<C: Section>() -> RewardConfig {
    C::default().wrap()
}

fn is_a<C: Section>(c: &RewardConfig) -> bool {
    C::of(c).is_some()
}

/// The section of `c`, which the table found to be of kind `C`.
fn section<C: Section>(c: &RewardConfig) -> &C {
    C::of(c).expect("the table entry of a configuration is that of its kind")
}

fn build_as<C: Section>(c: &RewardConfig, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
    section::<C>(c).build(prior)
}

fn needs_prior_as<C: Section>(c: &RewardConfig) -> bool {
    section::<C>(c).needs_prior()
}

fn needs_privileged_as<C: Section>(c: &RewardConfig) -> bool {
    section::<C>(c).needs_privileged()
}

/// The section of `none`, which has no fields.
#[derive(Debug, Default, serde::Deserialize)]
pub(super) struct NoFields;

impl Section for NoFields {
    fn wrap(self) -> RewardConfig {
        RewardConfig::None
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        matches!(c, RewardConfig::None).then_some(&NoFields)
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::None(_))
    }
    fn build(&self, _: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(AnyReward::None(NoReward))
    }
    fn needs_prior(&self) -> bool {
        false
    }
    fn parse(kind: &str, fields: Map<String, Value>) -> std::result::Result<Self, String> {
        match fields.keys().next() {
            Some(field) => Err(format!("reward kind `{kind}` has no field `{field}`")),
            None => Ok(NoFields),
        }
    }
}

impl Section for BinaryConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::Binary(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::Binary(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Binary(_))
    }
    fn build(&self, _: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(AnyReward::Binary(Binary::new(*self)?))
    }
    fn needs_prior(&self) -> bool {
        false
    }
}

impl Section for ParentConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::Parent(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::Parent(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Parent(_))
    }
    fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(AnyReward::Parent(ParentReward::new(*self, prior.clone())?))
    }
    fn needs_prior(&self) -> bool {
        true
    }
}

impl Section for DepthConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::Depth(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::Depth(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Depth(_))
    }
    fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(AnyReward::Depth(DepthReward::new(*self, prior.clone())?))
    }
    fn needs_prior(&self) -> bool {
        true
    }
}

impl Section for AreaConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::Area(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::Area(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Area(_))
    }
    fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(AnyReward::Area(AreaReward::new(*self, prior.clone())?))
    }
    fn needs_prior(&self) -> bool {
        true
    }
}

impl Section for ReferenceConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::ReferenceCode(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::ReferenceCode(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Reference(_))
    }
    fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(AnyReward::Reference(ReferenceReward::new(
            *self,
            prior.clone(),
        )?))
    }
    fn needs_prior(&self) -> bool {
        true
    }
}

impl Section for GeodesicConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::Geodesic(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::Geodesic(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Geodesic(_))
    }
    fn build(&self, _: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(AnyReward::Geodesic(GeodesicReward::new(*self)?))
    }
    fn needs_prior(&self) -> bool {
        false
    }
    fn needs_privileged(&self) -> bool {
        true
    }
}

impl Section for PotentialConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::Potential(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::Potential(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Potential(_))
    }
    fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        Ok(AnyReward::Potential(PotentialReward::new(
            *self,
            prior.clone(),
        )?))
    }
    fn needs_prior(&self) -> bool {
        self.parents
    }
}

impl Section for SumConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::Sum(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::Sum(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Sum(_))
    }
    fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        if self.terms.is_empty() {
            return Err(Error::config("terms", "must hold at least one reward"));
        }
        let terms = self
            .terms
            .iter()
            .enumerate()
            .map(|(i, t)| {
                t.build(prior)
                    .map_err(|e| e.in_field(&format!("terms[{i}]")))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(AnyReward::Sum(terms))
    }
    fn needs_prior(&self) -> bool {
        self.terms.iter().any(RewardConfig::needs_prior)
    }
    fn needs_privileged(&self) -> bool {
        self.terms.iter().any(RewardConfig::needs_privileged)
    }
}

impl Section for ScaledConfig {
    fn wrap(self) -> RewardConfig {
        RewardConfig::Scaled(self)
    }
    fn of(c: &RewardConfig) -> Option<&Self> {
        match c {
            RewardConfig::Scaled(c) => Some(c),
            _ => None,
        }
    }
    fn built(r: &AnyReward) -> bool {
        matches!(r, AnyReward::Scaled { .. })
    }
    fn build(&self, prior: &Arc<RelationPrior>) -> Result<AnyReward> {
        finite("factor", self.factor)?;
        let inner = self.reward.build(prior).map_err(|e| e.in_field("reward"))?;
        Ok(AnyReward::Scaled {
            factor: self.factor,
            inner: Box::new(inner),
        })
    }
    fn needs_prior(&self) -> bool {
        self.reward.needs_prior()
    }
    fn needs_privileged(&self) -> bool {
        self.reward.needs_privileged()
    }
}
