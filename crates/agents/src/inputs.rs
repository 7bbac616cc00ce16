//! Model inputs on the host: one step of a batch of lockstep environments ([`Inputs`]), a
//! rollout of such steps with episode starts ([`Rollout`]), and the encoder from perception's
//! observations ([`Encoder`]).
//!
//! # Layouts (row = one environment at one step)
//! - `visual`: `[rows][49][C]`, **cell-major** (the transpose of perception's channel-major
//!   `[C][7][7]`), so a 1×1 convolution is one matrix product over `rows·49` cells. Channels
//!   are perception's: `N` node fractions, "other", then mean depth times
//!   [`Encoder::depth_scale`].
//! - `target`: `[rows][300]`, the target's GloVe vector.
//! - `objstate`: `[rows][N][5]`, MJOLNIR's per-node context (has-box, centre x, centre y,
//!   union area) plus the cosine similarity of the node's GloVe vector to the target's.
//! - `dropout`: the two dropout masks of the visual branch, `[rows][49][W1]` then
//!   `[rows][49][W2]`, with values 0 or `1/(1−p)`; empty means no dropout (evaluation).
//!   They are drawn by the caller ([`Inputs::sample_dropout`]) so the acting pass and the
//!   batched re-forward of the update see the same masks.

use std::sync::{Arc, OnceLock};

use perception::{CELLS, CONTEXT_COLS, Observation};
use rand::{Rng, RngExt};
use scene_core::{NUM_TARGETS, Target};

use crate::Result;
use crate::priors::{GLOVE_DIM, Priors, cosine};

/// Columns of MJOLNIR's node state: perception's four context columns and the cosine column.
pub const OBJSTATE_COLS: usize = CONTEXT_COLS + 1;

/// Which inputs a model reads and their sizes (zero = not read).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct InputLayout {
    /// Channels `C` of the visual map (0 when the model reads none).
    pub visual_channels: usize,
    /// Dimension of the target embedding (0 when none).
    pub target_dim: usize,
    /// Graph nodes of the object state (0 when none).
    pub nodes: usize,
    /// Widths of the two dropout masks per cell, and the drop probability (`None` when the
    /// model has no dropout).
    pub dropout: Option<DropoutLayout>,
}

/// The dropout masks of a visual branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropoutLayout {
    /// Channels of the first mask (after `conv1`).
    pub first: usize,
    /// Channels of the second mask (after the pointwise convolution).
    pub second: usize,
    /// Drop probability.
    pub p: f64,
}

impl Eq for DropoutLayout {}

impl InputLayout {
    /// Floats per row of the dropout buffer.
    pub fn dropout_len(&self) -> usize {
        self.dropout.map_or(0, |d| CELLS * (d.first + d.second))
    }
}

/// One step of inputs for a batch of `rows` environments (or several steps stacked, `t`-major,
/// as in [`Rollout`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    /// The layout the buffers follow.
    pub layout: InputLayout,
    /// Number of rows.
    pub rows: usize,
    /// `[rows][49][C]` (empty when `layout.visual_channels == 0`).
    pub visual: Vec<f32>,
    /// `[rows][target_dim]`.
    pub target: Vec<f32>,
    /// `[rows][nodes][5]`.
    pub objstate: Vec<f32>,
    /// Dropout masks (see the module docs), empty for none.
    pub dropout: Vec<f32>,
}

impl Inputs {
    /// Zeroed inputs for `rows` rows without dropout.
    pub fn zeros(layout: InputLayout, rows: usize) -> Self {
        Inputs {
            layout,
            rows,
            visual: vec![0.0; rows * CELLS * layout.visual_channels],
            target: vec![0.0; rows * layout.target_dim],
            objstate: vec![0.0; rows * layout.nodes * OBJSTATE_COLS],
            dropout: Vec::new(),
        }
    }

    /// Whether dropout masks are present.
    pub fn has_dropout(&self) -> bool {
        !self.dropout.is_empty()
    }

    /// Draws fresh dropout masks for every row (training mode). Does nothing for a layout
    /// without dropout.
    pub fn sample_dropout(&mut self, rng: &mut impl Rng) {
        let Some(d) = self.layout.dropout else {
            return;
        };
        let n = self.rows * self.layout.dropout_len();
        self.dropout.clear();
        self.dropout.resize(n, 0.0);
        let keep = 1.0 - d.p;
        let scale = if keep > 0.0 { (1.0 / keep) as f32 } else { 0.0 };
        // 16-bit uniform draws, four from each 64-bit draw (the last one possibly partly
        // unused): a drop probability resolved to 1/65536 (0.25 is exact).
        let threshold = (d.p * 65536.0).round() as u32;
        for chunk in self.dropout.chunks_mut(4) {
            let bits: u64 = rng.random();
            for (k, m) in chunk.iter_mut().enumerate() {
                let u = ((bits >> (16 * k)) & 0xffff) as u32;
                *m = if u < threshold { 0.0 } else { scale };
            }
        }
    }

    /// Removes the dropout masks (evaluation mode).
    pub fn clear_dropout(&mut self) {
        self.dropout.clear();
    }

    /// Stacks steps (`t`-major): row `t·B + b` is row `b` of `steps[t]`.
    ///
    /// # Panics
    /// When the steps have different layouts or row counts, or only some have dropout.
    pub fn stack(steps: &[Inputs]) -> Inputs {
        let first = steps.first().expect("at least one step");
        let mut out = Inputs {
            layout: first.layout,
            rows: 0,
            visual: Vec::with_capacity(first.visual.len() * steps.len()),
            target: Vec::with_capacity(first.target.len() * steps.len()),
            objstate: Vec::with_capacity(first.objstate.len() * steps.len()),
            dropout: Vec::with_capacity(first.dropout.len() * steps.len()),
        };
        for s in steps {
            out.append(s);
        }
        out
    }

    /// Appends the rows of `other` (same layout).
    ///
    /// # Panics
    /// When the layouts differ, or only one of the two has dropout masks.
    pub fn append(&mut self, other: &Inputs) {
        assert_eq!(self.layout, other.layout, "inputs of different layouts");
        assert!(
            self.rows == 0 || self.has_dropout() == other.has_dropout(),
            "steps with and without dropout cannot be stacked"
        );
        self.rows += other.rows;
        self.visual.extend_from_slice(&other.visual);
        self.target.extend_from_slice(&other.target);
        self.objstate.extend_from_slice(&other.objstate);
        self.dropout.extend_from_slice(&other.dropout);
    }

    /// The given rows, in the given order.
    ///
    /// # Panics
    /// When a row is out of range.
    pub fn select_rows(&self, rows: &[usize]) -> Inputs {
        let l = &self.layout;
        let pick = |v: &[f32], per_row: usize| -> Vec<f32> {
            if v.is_empty() {
                return Vec::new();
            }
            rows.iter()
                .flat_map(|r| v[r * per_row..(r + 1) * per_row].iter().copied())
                .collect()
        };
        assert!(rows.iter().all(|r| *r < self.rows), "row out of range");
        Inputs {
            layout: *l,
            rows: rows.len(),
            visual: pick(&self.visual, CELLS * l.visual_channels),
            target: pick(&self.target, l.target_dim),
            objstate: pick(&self.objstate, l.nodes * OBJSTATE_COLS),
            dropout: pick(&self.dropout, l.dropout_len()),
        }
    }

    /// Checks the buffer lengths against the layout.
    ///
    /// # Panics
    /// When a buffer has the wrong length (a bug in the caller).
    pub fn check(&self) {
        let l = &self.layout;
        assert_eq!(
            self.visual.len(),
            self.rows * CELLS * l.visual_channels,
            "visual"
        );
        assert_eq!(self.target.len(), self.rows * l.target_dim, "target");
        assert_eq!(
            self.objstate.len(),
            self.rows * l.nodes * OBJSTATE_COLS,
            "objstate"
        );
        assert!(
            self.dropout.is_empty() || self.dropout.len() == self.rows * l.dropout_len(),
            "dropout"
        );
    }
}

/// `T` steps of `B` lockstep environments for the batched re-forward of an update.
///
/// `starts[t·B + b]` says that row `b`'s episode starts at step `t`: its recurrent state is
/// zeroed before that step (the state passed to the unroll is the one the acting pass started
/// the rollout with, before any reset of step 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// Environments per step.
    pub batch: usize,
    /// The stacked inputs (`T·B` rows, `t`-major).
    pub inputs: Inputs,
    /// Episode-start flags, `t`-major.
    pub starts: Vec<bool>,
}

impl Rollout {
    /// An empty rollout.
    pub fn new(layout: InputLayout, batch: usize) -> Self {
        Rollout {
            batch,
            inputs: Inputs::zeros(layout, 0),
            starts: Vec::new(),
        }
    }

    /// Appends one step (`step.rows == batch`) with its episode starts.
    ///
    /// # Panics
    /// When the step has another row count or layout.
    pub fn push(&mut self, step: &Inputs, starts: &[bool]) {
        assert_eq!(step.rows, self.batch, "a step has one row per environment");
        assert_eq!(starts.len(), self.batch, "one start flag per environment");
        self.inputs.append(step);
        self.starts.extend_from_slice(starts);
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.inputs.rows.checked_div(self.batch).unwrap_or(0)
    }

    /// Whether no step was pushed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Forgets the steps (keeping the buffers' capacity).
    pub fn clear(&mut self) {
        self.inputs.rows = 0;
        self.inputs.visual.clear();
        self.inputs.target.clear();
        self.inputs.objstate.clear();
        self.inputs.dropout.clear();
        self.starts.clear();
    }

    /// The inputs of step `t` (a copy).
    pub fn step(&self, t: usize) -> Inputs {
        let b = self.batch;
        let i = &self.inputs;
        let l = &i.layout;
        let slice = |v: &[f32], per_row: usize| v[t * b * per_row..(t + 1) * b * per_row].to_vec();
        Inputs {
            layout: *l,
            rows: b,
            visual: slice(&i.visual, CELLS * l.visual_channels),
            target: slice(&i.target, l.target_dim),
            objstate: slice(&i.objstate, l.nodes * OBJSTATE_COLS),
            dropout: if i.dropout.is_empty() {
                Vec::new()
            } else {
                slice(&i.dropout, l.dropout_len())
            },
        }
    }

    /// The start flags of step `t`.
    pub fn starts_at(&self, t: usize) -> &[bool] {
        &self.starts[t * self.batch..(t + 1) * self.batch]
    }
}

/// What the encoder knows about one target: its GloVe vector and the cosine column of
/// MJOLNIR's node state. Cheap to clone.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetCode {
    /// The target.
    pub target: Target,
    glove: Arc<[f32]>,
    cosine: Arc<[f32]>,
}

impl TargetCode {
    /// The target's GloVe vector.
    pub fn glove(&self) -> &[f32] {
        &self.glove
    }

    /// Cosine similarity of every MJOLNIR node's GloVe vector to the target's; for a group
    /// target, 1 at the nodes of its member types too (see [`Encoder::target`]).
    pub fn cosine(&self) -> &[f32] {
        &self.cosine
    }
}

/// Writes perception's observations into [`Inputs`] rows.
///
/// It owns the priors the encoding needs (GloVe vectors of targets and nodes) and caches
/// [`TargetCode`]s. Construction is fallible; writing a row is not.
#[derive(Debug, Clone)]
pub struct Encoder {
    node_glove: Vec<f32>,
    nodes: usize,
    depth_scale: f32,
    priors: Arc<Priors>,
    /// Each target's code, computed on first use (indexed by [`Target::index`];
    /// shared by clones, so all workers of a run fill one cache). A code costs 101 cosines
    /// over 300 dimensions, about 0.15 ms: once per episode it was 11 % of a compact update.
    codes: Arc<[OnceLock<TargetCode>]>,
}

impl Encoder {
    /// Default factor applied to perception's depth channel (metres): 0.2 brings the usual
    /// 0–12 m to 0–2.4, the range of the fractions' neighbours.
    pub const DEFAULT_DEPTH_SCALE: f32 = 0.2;

    /// An encoder over the priors, with the default depth scale.
    pub fn new(priors: Arc<Priors>) -> Self {
        let vocab = priors.vocab();
        let nodes = vocab.len();
        let node_glove = vocab
            .names()
            .iter()
            .flat_map(|n| {
                priors
                    .glove_v1(n)
                    .expect("Priors::from_dir checks that every node has a vector")
                    .iter()
                    .copied()
            })
            .collect();
        Encoder {
            node_glove,
            nodes,
            depth_scale: Self::DEFAULT_DEPTH_SCALE,
            priors,
            codes: (0..NUM_TARGETS).map(|_| OnceLock::new()).collect(),
        }
    }

    /// An encoder over the priors with the depth scale a model was configured with.
    pub fn for_config(priors: Arc<Priors>, config: &crate::AnyConfig) -> Self {
        Self::new(priors).with_depth_scale(config.depth_scale())
    }

    /// Sets the depth scale (the models' configs store the value they were trained with;
    /// see [`crate::VisualConfig::depth_scale`]).
    pub fn with_depth_scale(mut self, scale: f32) -> Self {
        self.depth_scale = scale;
        self
    }

    /// The factor applied to the depth channel.
    pub fn depth_scale(&self) -> f32 {
        self.depth_scale
    }

    /// Number of MJOLNIR nodes.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// The priors.
    pub fn priors(&self) -> &Priors {
        &self.priors
    }

    /// Encodes a target (once per episode): its GloVe vector ([`Priors::target_glove`]) and
    /// the cosine column of the object state.
    ///
    /// A group target (`Lamp`) has the vector of its v1 name, so its own MJOLNIR node (`Lamp`)
    /// gets cosine 1; but perception shows lamps on the nodes of the member types (`DeskLamp`,
    /// `FloorLamp`), the `Lamp` node staying empty. Those member nodes therefore get cosine 1
    /// too: as for a single type, the nodes where the target appears carry the target's mark.
    ///
    /// # Errors
    /// [`Error::UnknownTarget`](crate::Error::UnknownTarget) when the priors hold no GloVe
    /// vector for it.
    pub fn target(&self, target: impl Into<Target>) -> Result<TargetCode> {
        let target = target.into();
        if let Some(code) = self.codes.get(target.index()).and_then(OnceLock::get) {
            return Ok(code.clone());
        }
        let code = self.compute_target(target)?;
        if let Some(slot) = self.codes.get(target.index()) {
            // Another thread may have filled it meanwhile, with the same value.
            let _ = slot.set(code.clone());
        }
        Ok(code)
    }

    fn compute_target(&self, target: Target) -> Result<TargetCode> {
        let glove = self.priors.target_glove(target)?;
        let mut cosine: Vec<f32> = self
            .node_glove
            .chunks_exact(GLOVE_DIM)
            .map(|n| cosine(n, glove))
            .collect();
        if let Target::Group(g) = target {
            for t in g.types() {
                if let Some(node) = self.priors.vocab().node_of(*t) {
                    cosine[node] = 1.0;
                }
            }
        }
        Ok(TargetCode {
            target,
            glove: glove.into(),
            cosine: cosine.into(),
        })
    }

    /// Writes row `row` of `inputs` from one observation and its episode's target. Buffers
    /// the layout does not use are left alone.
    ///
    /// # Panics
    /// When `row >= inputs.rows`, or the observation was made with another vocabulary size
    /// than the layout's.
    pub fn write(
        &self,
        inputs: &mut Inputs,
        row: usize,
        obs: &Observation<'_>,
        target: &TargetCode,
    ) {
        let l = inputs.layout;
        assert!(row < inputs.rows, "row {row} of {}", inputs.rows);
        if l.visual_channels > 0 {
            let c = l.visual_channels;
            let fractions = obs.semantic.len() / CELLS;
            assert_eq!(
                fractions + 1,
                c,
                "the visual layout has {c} channels; the observation has {fractions} fractions + depth"
            );
            let out = &mut inputs.visual[row * CELLS * c..(row + 1) * CELLS * c];
            const SCALE: f32 = 1.0 / 255.0;
            // Cell-major writes (sequential), channel-major reads (a 5 KB map, in cache).
            for (p, (cell, d)) in out.chunks_exact_mut(c).zip(obs.cell_depth).enumerate() {
                let (fracs, depth) = cell.split_at_mut(fractions);
                for (o, s) in fracs
                    .iter_mut()
                    .zip(obs.semantic[p..].iter().step_by(CELLS))
                {
                    *o = f32::from(*s) * SCALE;
                }
                depth[0] = d * self.depth_scale;
            }
        }
        if l.target_dim > 0 {
            assert_eq!(l.target_dim, GLOVE_DIM, "targets are GloVe vectors");
            inputs.target[row * GLOVE_DIM..(row + 1) * GLOVE_DIM].copy_from_slice(target.glove());
        }
        if l.nodes > 0 {
            assert_eq!(obs.nodes(), l.nodes, "object context of another vocabulary");
            assert_eq!(l.nodes, self.nodes, "encoder of another vocabulary");
            let n = l.nodes;
            let out = &mut inputs.objstate[row * n * OBJSTATE_COLS..(row + 1) * n * OBJSTATE_COLS];
            for (node, ctx) in obs.context.chunks_exact(CONTEXT_COLS).enumerate() {
                let o = &mut out[node * OBJSTATE_COLS..(node + 1) * OBJSTATE_COLS];
                o[..CONTEXT_COLS].copy_from_slice(ctx);
                o[CONTEXT_COLS] = target.cosine[node];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use scene_core::{ObjectType, TargetGroup};

    fn layout() -> InputLayout {
        InputLayout {
            visual_channels: 103,
            target_dim: 300,
            nodes: 101,
            dropout: Some(DropoutLayout {
                first: 4,
                second: 3,
                p: 0.25,
            }),
        }
    }

    /// The priors shipped with objnav.
    fn shipped_priors() -> Arc<Priors> {
        Arc::new(
            Priors::load(
                &scene_core::DataDir::new(ithor_data::shipped().expect("the shipped data"))
                    .expect("a data folder"),
            )
            .expect("the shipped priors"),
        )
    }

    #[test]
    fn dropout_masks_have_the_configured_rate_and_scale() {
        let mut i = Inputs::zeros(layout(), 50);
        i.sample_dropout(&mut ChaCha8Rng::seed_from_u64(5));
        i.check();
        let kept = i.dropout.iter().filter(|m| **m > 0.0).count() as f64 / i.dropout.len() as f64;
        assert!((kept - 0.75).abs() < 0.02, "kept {kept}");
        assert!(
            i.dropout
                .iter()
                .all(|m| *m == 0.0 || (*m - 4.0 / 3.0).abs() < 1e-6)
        );
    }

    #[test]
    fn rollouts_stack_steps_t_major_and_give_them_back() {
        let mut r = Rollout::new(layout(), 2);
        let mut steps = Vec::new();
        for t in 0..3 {
            let mut s = Inputs::zeros(layout(), 2);
            s.target[0] = t as f32;
            s.sample_dropout(&mut ChaCha8Rng::seed_from_u64(t));
            r.push(&s, &[t == 0, false]);
            steps.push(s);
        }
        assert_eq!(r.len(), 3);
        assert_eq!(r.step(2), steps[2]);
        assert_eq!(r.starts_at(0), [true, false]);
        assert_eq!(Inputs::stack(&steps), r.inputs);
        r.clear();
        assert!(r.is_empty());
    }

    #[test]
    fn cached_target_codes_equal_fresh_ones_and_clones_share_them() {
        let priors = shipped_priors();
        let enc = Encoder::new(priors);
        let twin = enc.clone();
        for t in [ObjectType::Toaster, ObjectType::Laptop, ObjectType::Toaster] {
            let first = enc.target(t).expect("a target");
            let fresh = enc.compute_target(t.into()).expect("a target");
            assert_eq!(first.glove(), fresh.glove());
            assert_eq!(first.cosine(), fresh.cosine());
            // The clone reads the code its original cached: the very same allocation.
            let shared = twin.target(t).expect("a target");
            assert!(Arc::ptr_eq(&first.cosine, &shared.cosine));
        }
        // A type without a vector is still an error, every time.
        let unknown = ObjectType::ALL
            .iter()
            .copied()
            .find(|t| enc.priors().target_glove(*t).is_err());
        if let Some(t) = unknown {
            assert!(enc.target(t).is_err() && enc.target(t).is_err());
        }
    }

    #[test]
    fn a_lamp_target_is_glove_lamp_and_marks_the_nodes_lamps_show_on() {
        let priors = shipped_priors();
        let enc = Encoder::new(priors.clone());
        let lamp = enc.target(TargetGroup::Lamp).unwrap();
        assert_eq!(lamp.target, Target::Group(TargetGroup::Lamp));
        assert_eq!(lamp.glove(), priors.glove_v1("Lamp").unwrap());
        let vocab = priors.vocab();
        let node = |name: &str| vocab.node_named(name).unwrap();
        // The v1 node `Lamp` (empty in 5.0 scenes) and the member types' nodes are the target's.
        for name in ["Lamp", "DeskLamp", "FloorLamp"] {
            approx::assert_relative_eq!(lamp.cosine()[node(name)], 1.0, max_relative = 1e-5);
        }
        // Elsewhere the cosine of GloVe("Lamp") to the node's vector.
        let bed = node("Bed");
        let want = cosine(
            &enc.node_glove[bed * GLOVE_DIM..(bed + 1) * GLOVE_DIM],
            lamp.glove(),
        );
        approx::assert_relative_eq!(lamp.cosine()[bed], want);
        assert!(want < 0.99);
        // A single type keeps its own vector and marks no other node.
        let desk = enc.target(ObjectType::DeskLamp).unwrap();
        assert_eq!(desk.glove(), priors.glove_v1("DeskLamp").unwrap());
        assert!(desk.cosine()[node("FloorLamp")] < 0.99);
        // The row's target input is GloVe("Lamp").
        let n = enc.nodes();
        let (semantic, depth, context) = (
            vec![0u8; (n + 1) * CELLS],
            vec![0.0f32; CELLS],
            vec![0.0f32; n * CONTEXT_COLS],
        );
        let obs = Observation {
            semantic: &semantic,
            cell_depth: &depth,
            context: &context,
            detections: &[],
            visible: &[],
        };
        let mut i = Inputs::zeros(layout(), 1);
        enc.write(&mut i, 0, &obs, &lamp);
        assert_eq!(&i.target[..GLOVE_DIM], priors.glove_v1("Lamp").unwrap());
    }

    #[test]
    fn the_encoder_transposes_the_map_and_appends_the_cosine_column() {
        let priors = shipped_priors();
        let enc = Encoder::new(priors.clone());
        let n = enc.nodes();
        let mut semantic = vec![0u8; (n + 1) * CELLS];
        semantic[5 * CELLS + 10] = 255; // node 5, cell 10
        let depth = vec![2.0f32; CELLS];
        let mut context = vec![0.0f32; n * CONTEXT_COLS];
        context[3 * CONTEXT_COLS] = 1.0;
        context[3 * CONTEXT_COLS + 3] = 0.5;
        let obs = Observation {
            semantic: &semantic,
            cell_depth: &depth,
            context: &context,
            detections: &[],
            visible: &[],
        };
        let target = enc.target(ObjectType::Toaster).unwrap();
        let mut i = Inputs::zeros(layout(), 2);
        enc.write(&mut i, 1, &obs, &target);
        let c = 103;
        let row = &i.visual[CELLS * c..];
        approx::assert_relative_eq!(row[10 * c + 5], 1.0);
        approx::assert_relative_eq!(row[3 * c + 102], 2.0 * Encoder::DEFAULT_DEPTH_SCALE);
        approx::assert_abs_diff_eq!(row[10 * c + 4], 0.0);
        assert_eq!(&i.target[300..], priors.glove_v1("Toaster").unwrap());
        let os = &i.objstate[n * OBJSTATE_COLS..];
        approx::assert_relative_eq!(os[3 * OBJSTATE_COLS], 1.0);
        approx::assert_relative_eq!(os[3 * OBJSTATE_COLS + 3], 0.5);
        let toaster = priors.vocab().node_of(ObjectType::Toaster).unwrap();
        approx::assert_relative_eq!(os[toaster * OBJSTATE_COLS + 4], 1.0, max_relative = 1e-5);
        assert!(
            i.visual[..CELLS * c].iter().all(|v| *v == 0.0),
            "row 0 untouched"
        );
    }
}
