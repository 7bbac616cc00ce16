//! Calibration against AI2-THOR's own visibility flags.
//!
//! Each real scene's objects carry AI2-THOR's `visible` flag and `distance` at the scene's
//! default start pose ([`scene_core::SceneObject::sim_visible`], `sim_distance`). The
//! distance is the Euclidean distance from the agent's position (its pivot, about 0.90 m above
//! the floor) to the object's `position`, so [`recover_start_position`] solves for that point
//! by Gauss–Newton least squares (residuals are below 1 mm on all 120 scenes). The heading and
//! horizon are not recorded; [`calibrate_scene`] tries candidates and keeps the one whose
//! visibility agrees best with the flags. [`Agreement`] counts the confusion matrix over
//! objects.

use nalgebra::{Matrix3, Point3, Vector3};
use scene_core::{Pose, Scene};

use crate::sensor::{ObservationBuf, Scratch, Sensor};
use crate::vocab::Vocabulary;
use crate::{PerceptionConfig, Result};

/// Confusion counts of our visibility against AI2-THOR's flags.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Agreement {
    /// Visible in both.
    pub true_positive: u32,
    /// Visible here, not in AI2-THOR.
    pub false_positive: u32,
    /// Visible in AI2-THOR, not here.
    pub false_negative: u32,
    /// Invisible in both.
    pub true_negative: u32,
}

impl Agreement {
    /// Precision `tp / (tp + fp)` (1 when nothing is predicted visible).
    pub fn precision(&self) -> f64 {
        let d = self.true_positive + self.false_positive;
        if d == 0 {
            1.0
        } else {
            f64::from(self.true_positive) / f64::from(d)
        }
    }

    /// Recall `tp / (tp + fn)` (1 when nothing is visible in AI2-THOR).
    pub fn recall(&self) -> f64 {
        let d = self.true_positive + self.false_negative;
        if d == 0 {
            1.0
        } else {
            f64::from(self.true_positive) / f64::from(d)
        }
    }

    /// F1, the harmonic mean of precision and recall.
    pub fn f1(&self) -> f64 {
        let (p, r) = (self.precision(), self.recall());
        if p + r == 0.0 {
            0.0
        } else {
            2.0 * p * r / (p + r)
        }
    }

    /// Objects that agree.
    pub fn agreeing(&self) -> u32 {
        self.true_positive + self.true_negative
    }

    /// All objects counted.
    pub fn total(&self) -> u32 {
        self.true_positive + self.false_positive + self.false_negative + self.true_negative
    }

    /// Adds another count.
    pub fn add(&mut self, o: &Agreement) {
        self.true_positive += o.true_positive;
        self.false_positive += o.false_positive;
        self.false_negative += o.false_negative;
        self.true_negative += o.true_negative;
    }
}

/// Solves for the agent position whose distances to the objects' `position`s best match
/// AI2-THOR's `distance` fields; returns it with the largest absolute residual (metres), or
/// `None` when fewer than 4 objects record a distance.
pub fn recover_start_position(scene: &Scene) -> Option<(Point3<f32>, f32)> {
    let pts: Vec<(Vector3<f64>, f64)> = scene
        .objects
        .iter()
        .filter_map(|o| {
            o.sim_distance
                .map(|d| (o.position.coords.cast::<f64>(), f64::from(d)))
        })
        .collect();
    if pts.len() < 4 {
        return None;
    }
    // Start at the centroid lifted to agent height.
    let mut x = pts.iter().fold(Vector3::zeros(), |a, (p, _)| a + p) / pts.len() as f64;
    x.y = 0.9;
    for _ in 0..100 {
        let mut jtj = Matrix3::<f64>::zeros();
        let mut jtr = Vector3::<f64>::zeros();
        for (p, d) in &pts {
            let v = x - p;
            let n = v.norm().max(1e-9);
            let j = v / n;
            jtj += j * j.transpose();
            jtr += j * (n - d);
        }
        let step = (jtj + Matrix3::identity() * 1e-12).lu().solve(&jtr)?;
        x -= step;
        if step.norm() < 1e-10 {
            break;
        }
    }
    let res = pts
        .iter()
        .map(|(p, d)| ((x - p).norm() - d).abs())
        .fold(0.0, f64::max);
    Some((Point3::from(x.cast::<f32>()), res as f32))
}

/// The best-agreeing start pose of one scene and its agreement.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneCalibration {
    /// Scene name.
    pub scene: String,
    /// The recovered agent position.
    pub position: Point3<f32>,
    /// Largest residual of the distance fit, metres.
    pub residual: f32,
    /// Chosen heading, degrees.
    pub yaw_deg: f32,
    /// Chosen horizon, degrees.
    pub horizon_deg: f32,
    /// Agreement at that pose.
    pub agreement: Agreement,
}

/// Per object with a recorded flag: `(object index, ours, AI2-THOR's)` at `pose`.
pub fn outcomes_at(sensor: &Sensor, scene: &Scene, pose: &Pose) -> Vec<(usize, bool, bool)> {
    let mut scratch = Scratch::default();
    let mut out = ObservationBuf::default();
    sensor.observe(pose, 0, &mut scratch, &mut out);
    scene
        .objects
        .iter()
        .enumerate()
        .filter_map(|(i, o)| {
            o.sim_visible
                .map(|sim| (i, out.visible.binary_search(&(i as u16)).is_ok(), sim))
        })
        .collect()
}

/// Compares our visibility at `pose` with the scene's recorded flags.
pub fn agreement_at(sensor: &Sensor, scene: &Scene, pose: &Pose) -> Agreement {
    let mut a = Agreement::default();
    for (_, ours, sim) in outcomes_at(sensor, scene, pose) {
        match (ours, sim) {
            (true, true) => a.true_positive += 1,
            (true, false) => a.false_positive += 1,
            (false, true) => a.false_negative += 1,
            (false, false) => a.true_negative += 1,
        }
    }
    a
}

/// Recovers the start position of `scene`, tries every `(yaw, horizon)` candidate and keeps
/// the one with the most agreeing objects (ties: the earlier candidate). `None` when the
/// scene records no distances.
///
/// # Errors
/// As [`Sensor::new`].
pub fn calibrate_scene(
    scene: &Scene,
    cfg: &PerceptionConfig,
    yaws: &[f32],
    horizons: &[f32],
) -> Result<Option<SceneCalibration>> {
    let Some((position, residual)) = recover_start_position(scene) else {
        return Ok(None);
    };
    let vocab = Vocabulary::from_names(["-"]).expect("a one-node vocabulary");
    let sensor = Sensor::new(scene, &vocab, cfg)?;
    let mut best: Option<SceneCalibration> = None;
    for &h in horizons {
        for &y in yaws {
            let pose = Pose {
                position,
                yaw_deg: y,
                horizon_deg: h,
                eye_offset: cfg.nav.eye_offset,
            };
            let a = agreement_at(&sensor, scene, &pose);
            if best
                .as_ref()
                .is_none_or(|b| a.agreeing() > b.agreement.agreeing())
            {
                best = Some(SceneCalibration {
                    scene: scene.name.clone(),
                    position,
                    residual,
                    yaw_deg: y,
                    horizon_deg: h,
                    agreement: a,
                });
            }
        }
    }
    Ok(best)
}
