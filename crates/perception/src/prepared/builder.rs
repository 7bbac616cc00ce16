//! Accumulating observed states into a [`PreparedScene`]'s flat arrays (when building and
//! when reading a file).

use scene_core::{ObjectType, Scene, StateGraph};

use super::{Fingerprints, PreparedScene};
use crate::PerceptionConfig;
use crate::observation::{CELLS, CONTEXT_COLS, Detection};
use crate::sensor::ObservationBuf;

/// Accumulates per-state observations into flat arrays.
pub(super) struct Builder {
    scene: String,
    nodes: usize,
    config: PerceptionConfig,
    graph: StateGraph,
    object_types: Vec<ObjectType>,
    object_ids: Vec<String>,
    semantic: Vec<u8>,
    cell_depth: Vec<f32>,
    context: Vec<f32>,
    det_start: Vec<u32>,
    detections: Vec<Detection>,
    vis_start: Vec<u32>,
    visible: Vec<u16>,
}

impl Builder {
    pub(super) fn new(
        scene: &Scene,
        nodes: usize,
        cfg: &PerceptionConfig,
        graph: StateGraph,
    ) -> Self {
        Self::with_parts(
            scene.name.clone(),
            nodes,
            cfg.clone(),
            graph,
            scene.objects.iter().map(|o| o.object_type).collect(),
            scene.objects.iter().map(|o| o.id.clone()).collect(),
        )
    }

    pub(super) fn with_parts(
        scene: String,
        nodes: usize,
        config: PerceptionConfig,
        graph: StateGraph,
        object_types: Vec<ObjectType>,
        object_ids: Vec<String>,
    ) -> Self {
        let n = graph.len();
        Builder {
            scene,
            nodes,
            config,
            object_types,
            object_ids,
            semantic: Vec::with_capacity(n * (nodes + 1) * CELLS),
            cell_depth: Vec::with_capacity(n * CELLS),
            context: Vec::with_capacity(n * nodes * CONTEXT_COLS),
            det_start: vec![0],
            detections: Vec::new(),
            vis_start: vec![0],
            visible: Vec::new(),
            graph,
        }
    }

    /// Number of vocabulary nodes.
    pub(super) fn nodes(&self) -> usize {
        self.nodes
    }

    /// The objects' types (indices as in [`Scene::objects`]).
    pub(super) fn object_types(&self) -> &[ObjectType] {
        &self.object_types
    }

    pub(super) fn push(&mut self, o: &ObservationBuf) {
        self.semantic.extend_from_slice(&o.semantic);
        self.cell_depth.extend_from_slice(&o.cell_depth);
        self.context.extend_from_slice(&o.context);
        self.detections.extend_from_slice(&o.detections);
        self.det_start.push(self.detections.len() as u32);
        self.visible.extend_from_slice(&o.visible);
        self.vis_start.push(self.visible.len() as u32);
    }

    pub(super) fn finish(self, fingerprints: Fingerprints) -> PreparedScene {
        let n_obj = self.object_types.len();
        let mut count = vec![0u32; n_obj + 1];
        for v in &self.visible {
            count[usize::from(*v) + 1] += 1;
        }
        for i in 0..n_obj {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut obj_states = vec![0u32; self.visible.len()];
        for s in 0..self.vis_start.len() - 1 {
            for v in &self.visible[self.vis_start[s] as usize..self.vis_start[s + 1] as usize] {
                let f = &mut fill[usize::from(*v)];
                obj_states[*f as usize] = s as u32;
                *f += 1;
            }
        }
        PreparedScene {
            scene: self.scene,
            config: self.config,
            nodes: self.nodes,
            graph: self.graph,
            object_types: self.object_types,
            object_ids: self.object_ids,
            semantic: self.semantic,
            cell_depth: self.cell_depth,
            context: self.context,
            det_start: self.det_start,
            detections: self.detections,
            vis_start: self.vis_start,
            visible: self.visible,
            obj_start: count,
            obj_states,
            fingerprints,
        }
    }
}
