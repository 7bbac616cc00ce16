//! Prints the agreement of our visibility with AI2-THOR's flags over all 120 scenes.
//!
//! `cargo run -p perception --release --example calibrate -- [fov] [resolution] [vis_dist] [eye_offset]`
#![expect(clippy::print_stdout, reason = "a report on the terminal")]

use perception::PerceptionConfig;
use perception::calibrate::{Agreement, calibrate_scene};
use rayon::prelude::*;
use scene_core::{DataDir, SceneId};

/// The settings of the command line: `[fov] [resolution] [vis_dist] [eye_offset]`, and
/// `SEEN_POINT` for the seen-point rule.
fn config_from_args() -> Result<PerceptionConfig, Box<dyn std::error::Error>> {
    let args: Vec<f32> = std::env::args()
        .skip(1)
        .map(|a| a.parse::<f32>())
        .collect::<Result<_, _>>()?;
    let mut cfg = PerceptionConfig::default();
    if let Some(f) = args.first() {
        cfg.fov_deg = *f;
    }
    if let Some(r) = args.get(1) {
        cfg.resolution = *r as u32;
    }
    if let Some(v) = args.get(2) {
        cfg.visibility_distance = *v;
    }
    if let Some(e) = args.get(3) {
        cfg.nav.eye_offset = *e;
    }
    if std::env::var_os("SEEN_POINT").is_some() {
        cfg.visibility_rule = perception::VisibilityRule::SeenPoint;
    }
    Ok(cfg)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cfg = config_from_args()?;
    let data = DataDir::new(ithor_data::shipped()?)?;
    let yaw_step: f32 = std::env::var("YAW_STEP").map_or(Ok(45.0), |v| v.parse())?;
    let yaws: Vec<f32> = (0..(360.0 / yaw_step) as u32)
        .map(|i| i as f32 * yaw_step)
        .collect();
    let horizons: Vec<f32> = std::env::var("HORIZONS")
        .unwrap_or_else(|_| "0,30".into())
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let scenes: Vec<_> = SceneId::all().collect();
    let vocab = perception::vocab::Vocabulary::from_names(["-"])?;
    let errors = std::sync::Mutex::new(std::collections::BTreeMap::<String, (u32, u32)>::new());
    let results: Vec<_> = scenes
        .par_iter()
        .map(|id| {
            let scene = data.load_scene(*id).expect("scene loads");
            let r = calibrate_scene(&scene, &cfg, &yaws, &horizons)
                .expect("valid config")
                .expect("distances recorded");
            let sensor = perception::Sensor::new(&scene, &vocab, &cfg).expect("sensor");
            let pose = scene_core::Pose {
                position: r.position,
                yaw_deg: r.yaw_deg,
                horizon_deg: r.horizon_deg,
                eye_offset: cfg.nav.eye_offset,
            };
            for (i, ours, sim) in perception::calibrate::outcomes_at(&sensor, &scene, &pose) {
                if ours != sim {
                    let mut e = errors.lock().expect("lock");
                    let c = e
                        .entry(scene.objects[i].object_type.to_string())
                        .or_default();
                    if ours { c.0 += 1 } else { c.1 += 1 }
                }
            }
            r
        })
        .collect();
    let mut by_type: Vec<_> = errors.into_inner()?.into_iter().collect();
    by_type.sort_by_key(|(_, (a, b))| std::cmp::Reverse(a + b));
    println!("errors by type (false positive, false negative): {by_type:?}");
    let mut total = Agreement::default();
    let mut hist = std::collections::BTreeMap::new();
    for r in &results {
        total.add(&r.agreement);
        *hist
            .entry((r.yaw_deg as i32, r.horizon_deg as i32))
            .or_insert(0) += 1;
        if std::env::var_os("VERBOSE").is_some() {
            println!(
                "{} pos ({:.2},{:.3},{:.2}) res {:.1e} yaw {} hor {} tp {} fp {} fn {}",
                r.scene,
                r.position.x,
                r.position.y,
                r.position.z,
                r.residual,
                r.yaw_deg,
                r.horizon_deg,
                r.agreement.true_positive,
                r.agreement.false_positive,
                r.agreement.false_negative
            );
        }
    }
    println!("{cfg:?}");
    println!(
        "tp {} fp {} fn {} tn {} precision {:.3} recall {:.3} f1 {:.3}",
        total.true_positive,
        total.false_positive,
        total.false_negative,
        total.true_negative,
        total.precision(),
        total.recall(),
        total.f1()
    );
    println!("chosen (yaw, horizon): {hist:?}");
    Ok(())
}
