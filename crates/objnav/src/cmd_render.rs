//! `objnav render SCENE --pose x,z,rotation,horizon --out DIR`: writes what the agent sees at a
//! pose as a colour-mapped depth PNG and an instance PNG, and lists the objects in frame.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use perception::vocab::Vocabulary;
use perception::{ObservationBuf, PerceptionConfig, Scratch, Sensor, png};
use scene_core::{Pose, SceneId};

use crate::data::Data;

/// Arguments of `objnav render`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The scene, e.g. FloorPlan1.
    scene: String,
    /// Agent pose `x,z,rotation,horizon` (metres, degrees; positive horizon looks down).
    /// Default: the scene's first reachable point, rotation 0, horizon 0.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    pose: Option<[f32; 4]>,
    /// Output folder (created if missing).
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// Frame width and height in pixels.
    #[arg(long, default_value_t = 300)]
    resolution: u32,
    /// Field of view in degrees.
    #[arg(long, default_value_t = 90.0)]
    fov: f32,
    /// Depth (metres) shown darkest in the depth PNG.
    #[arg(long, default_value_t = 6.0)]
    max_depth: f32,
}

fn parse_pose(s: &str) -> Result<[f32; 4], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f32>()
                .map_err(|e| format!("`{p}`: {e}"))
                .and_then(|x| {
                    if x.is_finite() {
                        Ok(x)
                    } else {
                        Err(format!("`{p}` is not a finite number"))
                    }
                })
        })
        .collect::<Result<_, _>>()?;
    let pose = <[f32; 4]>::try_from(v)
        .map_err(|v| format!("expected x,z,rotation,horizon, got {} numbers", v.len()))?;
    if !(-90.0..=90.0).contains(&pose[3]) {
        return Err(format!("horizon {} is outside [-90, 90] degrees", pose[3]));
    }
    Ok(pose)
}

/// Runs `objnav render`.
pub(crate) fn run(args: Args, data: &Data) -> anyhow::Result<()> {
    let data = data.get()?;
    let id: SceneId = args
        .scene
        .parse()
        .with_context(|| format!("`{}` is not an iTHOR scene name", args.scene))?;
    let scene = data
        .load_scene(id)
        .with_context(|| format!("loading {}", args.scene))?;
    let vocab = Vocabulary::load(data).context("loading the MJOLNIR vocabulary")?;
    let cfg = PerceptionConfig {
        resolution: args.resolution,
        fov_deg: args.fov,
        ..PerceptionConfig::default()
    };
    cfg.validate().context("invalid rendering settings")?;
    let sensor = Sensor::new(&scene, &vocab, &cfg).context("preparing the scene for rendering")?;
    let [x, z, rotation, horizon] = args.pose.unwrap_or_else(|| {
        let p = scene.grid.points()[0];
        let step = scene.grid.step();
        [p.x as f32 * step, p.z as f32 * step, 0.0, 0.0]
    });
    if !scene.floor_box().contains_xz(x, z, 0.0) {
        let (lo, hi) = (scene.floor_box().min(), scene.floor_box().max());
        anyhow::bail!(
            "pose ({x}, {z}) is outside the floor of {} (x {:.2}..{:.2}, z {:.2}..{:.2})",
            scene.name,
            lo.x,
            hi.x,
            lo.z,
            hi.z
        );
    }
    let pose = Pose {
        position: nalgebra::Point3::new(x, cfg.nav.agent_y, z),
        yaw_deg: rotation,
        horizon_deg: horizon,
        eye_offset: cfg.nav.eye_offset,
    };
    let mut scratch = Scratch::default();
    let mut obs = ObservationBuf::default();
    sensor.observe(&pose, 0, &mut scratch, &mut obs);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let stem = format!("{}_{x}_{z}_{rotation}_{horizon}", scene.name);
    let depth_path = args.out.join(format!("{stem}_depth.png"));
    let inst_path = args.out.join(format!("{stem}_instance.png"));
    png::write_depth_png(&scratch.frame, args.max_depth, &depth_path)?;
    png::write_instance_png(&scratch.frame, &inst_path)?;
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "wrote {} and {}",
        depth_path.display(),
        inst_path.display()
    )?;
    writeln!(
        out,
        "{:<40} {:>7} {:>20} {:>9} {:>9} {:>8} visible",
        "object", "pixels", "box", "box depth", "obj depth", "distance"
    )?;
    for d in &obs.detections {
        let [x1, y1, x2, y2] = d.bbox;
        writeln!(
            out,
            "{:<40} {:>7} {:>20} {:>9.2} {:>9.2} {:>8.2} {}",
            scene.objects[usize::from(d.object)].id,
            d.pixels,
            format!("[{x1},{y1},{x2},{y2}]"),
            d.box_depth,
            d.object_depth,
            d.distance,
            if d.visible { "yes" } else { "no" }
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_pose;

    #[test]
    fn poses_must_be_four_finite_numbers_with_a_sane_horizon() {
        let p = parse_pose("1,-2,90,30").unwrap();
        for (a, b) in p.iter().zip([1.0f32, -2.0, 90.0, 30.0]) {
            assert!((a - b).abs() < 1e-6);
        }
        assert!(parse_pose("nan,0,0,0").is_err());
        assert!(parse_pose("0,inf,0,0").is_err());
        assert!(parse_pose("0,0,0,200").is_err());
        assert!(parse_pose("0,0,0").is_err());
    }
}
