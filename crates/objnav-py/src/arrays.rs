//! The NumPy arrays `VecCore` writes into: the Python side's dicts of observation and
//! per-step arrays, extracted and checked against their sizes, their mutable slices, and the
//! Rust-owned equivalents `VecCore::time_native` steps into.

use numpy::{PyReadwriteArray1, PyReadwriteArray2, PyReadwriteArray3, PyReadwriteArray4};
use perception::CELLS;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::vector::TERM_NAMES;
use crate::world::GLOVE_DIM;

/// The observation arrays, one row per environment (Python's `obs` dict; the same layout for
/// the final observations of the episodes that ended).
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub(crate) struct ObsArrays<'py> {
    semantic: PyReadwriteArray4<'py, u8>,
    depth: PyReadwriteArray3<'py, f32>,
    context: PyReadwriteArray3<'py, f32>,
    target: PyReadwriteArray2<'py, f32>,
    target_id: PyReadwriteArray1<'py, i64>,
    depth_frame: Option<PyReadwriteArray3<'py, f32>>,
    instance_frame: Option<PyReadwriteArray3<'py, u16>>,
}

/// The per-step arrays (rewards, flags, the current and the finished episodes' information).
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub(crate) struct OutArrays<'py> {
    reward: PyReadwriteArray1<'py, f32>,
    terminated: PyReadwriteArray1<'py, bool>,
    truncated: PyReadwriteArray1<'py, bool>,
    active: PyReadwriteArray1<'py, bool>,
    starts: PyReadwriteArray1<'py, bool>,
    episode_id: PyReadwriteArray1<'py, i64>,
    optimal_length: PyReadwriteArray1<'py, i64>,
    steps: PyReadwriteArray1<'py, i64>,
    terms: PyReadwriteArray2<'py, f32>,
    final_episode_id: PyReadwriteArray1<'py, i64>,
    final_success: PyReadwriteArray1<'py, bool>,
    final_length: PyReadwriteArray1<'py, i64>,
    final_optimal_length: PyReadwriteArray1<'py, i64>,
    final_spl: PyReadwriteArray1<'py, f32>,
    final_return: PyReadwriteArray1<'py, f32>,
    final_optimal_metres: PyReadwriteArray1<'py, f32>,
    final_travelled_metres: PyReadwriteArray1<'py, f32>,
}

/// Mutable slices of [`ObsArrays`], checked against the sizes.
pub(crate) struct Obs<'a> {
    pub(crate) semantic: &'a mut [u8],
    pub(crate) depth: &'a mut [f32],
    pub(crate) context: &'a mut [f32],
    pub(crate) target: &'a mut [f32],
    pub(crate) target_id: &'a mut [i64],
    pub(crate) depth_frame: Option<&'a mut [f32]>,
    pub(crate) instance_frame: Option<&'a mut [u16]>,
}

pub(crate) struct Out<'a> {
    pub(crate) reward: &'a mut [f32],
    pub(crate) terminated: &'a mut [bool],
    pub(crate) truncated: &'a mut [bool],
    pub(crate) active: &'a mut [bool],
    pub(crate) starts: &'a mut [bool],
    pub(crate) episode_id: &'a mut [i64],
    pub(crate) optimal_length: &'a mut [i64],
    pub(crate) steps: &'a mut [i64],
    pub(crate) terms: &'a mut [f32],
    pub(crate) final_episode_id: &'a mut [i64],
    pub(crate) final_success: &'a mut [bool],
    pub(crate) final_length: &'a mut [i64],
    pub(crate) final_optimal_length: &'a mut [i64],
    pub(crate) final_spl: &'a mut [f32],
    pub(crate) final_return: &'a mut [f32],
    pub(crate) final_optimal_metres: &'a mut [f32],
    pub(crate) final_travelled_metres: &'a mut [f32],
}

pub(crate) fn slice<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    a: &'a mut numpy::PyReadwriteArray<'_, T, D>,
    name: &str,
    len: usize,
) -> PyResult<&'a mut [T]> {
    let s = a
        .as_slice_mut()
        .map_err(|_| PyValueError::new_err(format!("array `{name}` is not C-contiguous")))?;
    if s.len() != len {
        return Err(PyValueError::new_err(format!(
            "array `{name}` has {} values, expected {len}",
            s.len()
        )));
    }
    Ok(s)
}

/// The sizes of one row of each observation array.
#[derive(Clone, Copy)]
pub(crate) struct Sizes {
    pub(crate) b: usize,
    pub(crate) semantic: usize,
    pub(crate) context: usize,
    pub(crate) frame: usize,
}

impl ObsArrays<'_> {
    pub(crate) fn views(&mut self, z: Sizes) -> PyResult<Obs<'_>> {
        let depth_frame = match self.depth_frame.as_mut() {
            Some(a) if z.frame > 0 => Some(slice(a, "depth_frame", z.b * z.frame)?),
            _ => None,
        };
        let instance_frame = match self.instance_frame.as_mut() {
            Some(a) if z.frame > 0 => Some(slice(a, "instance_frame", z.b * z.frame)?),
            _ => None,
        };
        Ok(Obs {
            semantic: slice(&mut self.semantic, "semantic", z.b * z.semantic)?,
            depth: slice(&mut self.depth, "depth", z.b * CELLS)?,
            context: slice(&mut self.context, "context", z.b * z.context)?,
            target: slice(&mut self.target, "target", z.b * GLOVE_DIM)?,
            target_id: slice(&mut self.target_id, "target_id", z.b)?,
            depth_frame,
            instance_frame,
        })
    }
}

impl OutArrays<'_> {
    pub(crate) fn views(&mut self, b: usize) -> PyResult<Out<'_>> {
        Ok(Out {
            reward: slice(&mut self.reward, "reward", b)?,
            terminated: slice(&mut self.terminated, "terminated", b)?,
            truncated: slice(&mut self.truncated, "truncated", b)?,
            active: slice(&mut self.active, "active", b)?,
            starts: slice(&mut self.starts, "starts", b)?,
            episode_id: slice(&mut self.episode_id, "episode_id", b)?,
            optimal_length: slice(&mut self.optimal_length, "optimal_length", b)?,
            steps: slice(&mut self.steps, "steps", b)?,
            terms: slice(&mut self.terms, "terms", b * TERM_NAMES.len())?,
            final_episode_id: slice(&mut self.final_episode_id, "final_episode_id", b)?,
            final_success: slice(&mut self.final_success, "final_success", b)?,
            final_length: slice(&mut self.final_length, "final_length", b)?,
            final_optimal_length: slice(&mut self.final_optimal_length, "final_optimal_length", b)?,
            final_spl: slice(&mut self.final_spl, "final_spl", b)?,
            final_return: slice(&mut self.final_return, "final_return", b)?,
            final_optimal_metres: slice(&mut self.final_optimal_metres, "final_optimal_metres", b)?,
            final_travelled_metres: slice(
                &mut self.final_travelled_metres,
                "final_travelled_metres",
                b,
            )?,
        })
    }
}

/// Observation buffers owned by Rust (for `VecCore::time_native`).
pub(crate) struct NativeBufs {
    semantic: Vec<u8>,
    depth: Vec<f32>,
    context: Vec<f32>,
    target: Vec<f32>,
    target_id: Vec<i64>,
    depth_frame: Vec<f32>,
    instance_frame: Vec<u16>,
}

impl NativeBufs {
    pub(crate) fn new(z: Sizes) -> Self {
        NativeBufs {
            semantic: vec![0; z.b * z.semantic],
            depth: vec![0.0; z.b * CELLS],
            context: vec![0.0; z.b * z.context],
            target: vec![0.0; z.b * GLOVE_DIM],
            target_id: vec![0; z.b],
            depth_frame: vec![0.0; z.b * z.frame],
            instance_frame: vec![0; z.b * z.frame],
        }
    }

    pub(crate) fn views(&mut self) -> Obs<'_> {
        let frames = !self.depth_frame.is_empty();
        Obs {
            semantic: &mut self.semantic,
            depth: &mut self.depth,
            context: &mut self.context,
            target: &mut self.target,
            target_id: &mut self.target_id,
            depth_frame: frames.then_some(self.depth_frame.as_mut_slice()),
            instance_frame: frames.then_some(self.instance_frame.as_mut_slice()),
        }
    }
}

/// Per-step arrays owned by Rust (for `VecCore::time_native`).
#[derive(Default)]
pub(crate) struct NativeOut {
    floats: [Vec<f32>; 5],
    flags: [Vec<bool>; 5],
    ints: [Vec<i64>; 6],
    terms: Vec<f32>,
}

impl NativeOut {
    pub(crate) fn new(b: usize) -> Self {
        NativeOut {
            floats: std::array::from_fn(|_| vec![0.0; b]),
            flags: std::array::from_fn(|_| vec![false; b]),
            ints: std::array::from_fn(|_| vec![0; b]),
            terms: vec![0.0; b * TERM_NAMES.len()],
        }
    }

    pub(crate) fn views(&mut self) -> Out<'_> {
        let [
            reward,
            final_spl,
            final_return,
            final_optimal_metres,
            final_travelled_metres,
        ] = &mut self.floats;
        let [terminated, truncated, active, starts, final_success] = &mut self.flags;
        let [
            episode_id,
            optimal_length,
            steps,
            final_episode_id,
            final_length,
            final_optimal_length,
        ] = &mut self.ints;
        Out {
            reward,
            terminated,
            truncated,
            active,
            starts,
            episode_id,
            optimal_length,
            steps,
            terms: &mut self.terms,
            final_episode_id,
            final_success,
            final_length,
            final_optimal_length,
            final_spl,
            final_return,
            final_optimal_metres,
            final_travelled_metres,
        }
    }
}
