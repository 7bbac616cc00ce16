//! `register_models!`: the kind enum, the table and the two run-time enums with their
//! dispatch, generated from the one list of models in `kinds.rs`.

/// Generates [`ModelKind`](super::ModelKind), [`MODELS`](super::MODELS),
/// [`AnyConfig`](super::AnyConfig) and [`AnyModel`](super::AnyModel) from one row per model:
/// the variant, its name (TOML, CLI, checkpoints), its one-line help, its configuration type
/// (a `ModelConfig`: presets, seed, init, checkpoint shell) and its model type (an
/// `ActorCritic`). Variants, table rows and serde names follow the rows' order and names.
macro_rules! register_models {
    ($(
        $variant:ident {
            name: $name:literal,
            help: $help:literal,
            config: $config:ident,
            model: $model:ident $(,)?
        }
    ),+ $(,)?) => {
        /// The models of the paper's lineage, in table order ([`MODELS`]).
        ///
        /// `Display`, `FromStr` and serde use the table's names.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        pub enum ModelKind {
            $(
                #[doc = $help]
                #[serde(rename = $name)]
                $variant,
            )+
        }

        /// Number of model kinds.
        const COUNT: usize = [$($name),+].len();

        impl ModelKind {
            /// Every kind, in table order.
            pub const ALL: [ModelKind; COUNT] = [$(ModelKind::$variant),+];

            /// Every kind's name, in table order (for clap's possible values).
            pub const NAMES: [&'static str; COUNT] = [$($name),+];
        }

        /// The table of models, one row per [`ModelKind`] in its order: name, one-line help,
        /// whether it reads the priors. [`ModelKind`]'s names, parsing, help and the
        /// unknown-name error read it.
        pub static MODELS: [ModelSpec; COUNT] = [$(
            ModelSpec {
                kind: ModelKind::$variant,
                name: $name,
                help: $help,
                needs_priors: <$config as ModelConfig>::NEEDS_PRIORS,
            }
        ),+];

        /// The configuration of any model (serialised with its kind in checkpoint sidecars).
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(tag = "kind", content = "config")]
        pub enum AnyConfig {
            $(
                #[doc = concat!("`", $name, "`: see [`", stringify!($config), "`].")]
                #[serde(rename = $name)]
                $variant($config),
            )+
        }

        impl AnyConfig {
            /// The configuration of a kind at a preset (seed 1, the reference's).
            pub fn preset(kind: ModelKind, preset: Preset) -> Self {
                match kind {
                    $(ModelKind::$variant => {
                        AnyConfig::$variant(<$config as ModelConfig>::for_preset(preset))
                    })+
                }
            }

            /// The model kind.
            pub fn kind(&self) -> ModelKind {
                match self {
                    $(AnyConfig::$variant(_) => ModelKind::$variant,)+
                }
            }

            /// The seed of the weight initialisation.
            pub fn seed(&self) -> u64 {
                match self {
                    $(AnyConfig::$variant(c) => ModelConfig::init_seed(c),)+
                }
            }

            /// The same configuration with another initialisation seed.
            pub fn with_seed(self, seed: u64) -> Self {
                match self {
                    $(AnyConfig::$variant(c) => AnyConfig::$variant(ModelConfig::reseed(c, seed)),)+
                }
            }

            /// Builds the model. The priors are read only by the graph models
            /// ([`ModelKind::needs_priors`]).
            ///
            /// # Errors
            /// [`Error::Config`] when a graph model's node count does not match the priors.
            pub fn init(&self, priors: &Priors, device: &Device) -> Result<AnyModel> {
                Ok(match self {
                    $(AnyConfig::$variant(c) => {
                        AnyModel::$variant(ModelConfig::build_model(c, priors, device)?)
                    })+
                })
            }

            /// Builds a model that needs no priors: A3C and SAVN as [`init`](Self::init); the
            /// graph models with zero adjacency and node vectors, to be overwritten from a
            /// checkpoint.
            pub fn init_without_priors(&self, device: &Device) -> AnyModel {
                match self {
                    $(AnyConfig::$variant(c) => {
                        AnyModel::$variant(ModelConfig::build_shell(c, device))
                    })+
                }
            }

            /// The inputs the model reads.
            pub fn layout(&self) -> InputLayout {
                match self {
                    $(AnyConfig::$variant(c) => ModelConfig::input_layout(c),)+
                }
            }

            /// The depth scale the encoder must use for this model (the visual models'
            /// configured value; the default for MJOLNIR-O, which reads no map).
            pub fn depth_scale(&self) -> f32 {
                match self {
                    $(AnyConfig::$variant(c) => ModelConfig::depth_scale(c),)+
                }
            }
        }

        /// Any of the models, chosen at run time.
        #[derive(Module, Debug)]
        pub enum AnyModel {
            $(
                #[doc = concat!("`", $name, "`: see [`", stringify!($model), "`].")]
                $variant($model),
            )+
        }

        impl AnyModel {
            /// The model's kind.
            pub fn kind(&self) -> ModelKind {
                match self {
                    $(AnyModel::$variant(_) => ModelKind::$variant,)+
                }
            }

            /// The configuration the model was built from.
            pub fn config(&self) -> AnyConfig {
                match self {
                    $(AnyModel::$variant(m) => {
                        AnyConfig::$variant(<$config as ModelConfig>::config_of(m).clone())
                    })+
                }
            }
        }

        impl ActorCritic for AnyModel {
            fn forward(&self, inputs: &Inputs, state: RecurrentState) -> PolicyOutput {
                match self {
                    $(AnyModel::$variant(m) => m.forward(inputs, state),)+
                }
            }

            fn info(&self) -> ModelInfo {
                match self {
                    $(AnyModel::$variant(m) => m.info(),)+
                }
            }

            fn unroll(&self, rollout: &Rollout, state: RecurrentState) -> Unrolled {
                match self {
                    $(AnyModel::$variant(m) => m.unroll(rollout, state),)+
                }
            }

            fn adapt(&self, state: &mut RecurrentState) -> Adaptation {
                match self {
                    $(AnyModel::$variant(m) => m.adapt(state),)+
                }
            }

            fn initial_state(&self, batch: usize) -> RecurrentState {
                match self {
                    $(AnyModel::$variant(m) => m.initial_state(batch),)+
                }
            }
        }
    };
}

pub(super) use register_models;
