//! `objnav`: the command line of the objnav toolkit.
//!
//! ```text
//! objnav scenes [--split paper] [--json]          list the scenes
//! objnav scene show FloorPlan201 --png map.png    draw a room from above
//! objnav render FloorPlan1 --pose=-1,1,270,30     depth and instance PNGs of a pose
//! objnav prepare --resolution 128                 render and store every state
//! objnav train --model mjolnir-o --reward depth --out runs/x
//! objnav eval runs/x                               SR, SPL, L>=5 on the test episodes
//! objnav sweep sweeps/rewards.toml --jobs 2        a grid of runs, restartable
//! objnav plot runs/x-seed1 runs/x-seed2 --out fig  learning curves, PNG and SVG
//! objnav report runs/sweep --out report            Tables 1 and 2, claims, curves
//! ```
//!
//! Every command reads the iTHOR data shipped with objnav, or the folder `--data-dir` or
//! `OBJNAV_DATA_DIR` names (`data.rs`).

use std::io::Write as _;

/// mimalloc halves burn's update time against glibc's allocator (docs/BURN.md §3c).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use scene_core::{AgentState, NavConfig, Rotation, SceneId, Split};

use crate::data::Data;

mod cmd_episode;
mod cmd_episodes;
mod cmd_eval;
mod cmd_plot;
mod cmd_prepare;
mod cmd_render;
mod cmd_report;
mod cmd_sweep;
mod cmd_train;
mod data;
mod map;
mod progress;
mod values;

#[derive(Parser)]
#[command(
    name = "objnav",
    version,
    about = "Reward shaping for object-goal navigation, in Rust"
)]
struct Cli {
    /// A data folder of your own, laid out as the shipped data (ithor/objects, ithor/layouts,
    /// priors/); default: the iTHOR data shipped with objnav.
    #[arg(long, global = true, env = data::DATA_DIR_ENV)]
    data_dir: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the scenes with room type, split part, objects, reachable points and states.
    Scenes {
        /// The split whose parts to show.
        #[arg(long, default_value = "paper", value_parser = values::split())]
        split: Split,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Commands on one scene.
    Scene {
        #[command(subcommand)]
        command: SceneCommand,
    },
    /// Render what the agent sees at a pose: colour-mapped depth and instance PNGs.
    Render(cmd_render::Args),
    /// Render every state of the chosen scenes once and store the observations.
    Prepare(cmd_prepare::Args),
    /// Train a model with A3C.
    Train(cmd_train::Args),
    /// Evaluate trained runs: SR and SPL, all episodes and L >= 5, per room type.
    Eval(cmd_eval::Args),
    /// Train a grid of runs over configuration fields (restartable; --jobs, --shard, --slurm).
    Sweep(cmd_sweep::Args),
    /// Write a fixed, seeded episode file.
    Episodes(cmd_episodes::Args),
    /// Print a shell completion script (e.g. `objnav completions bash > /etc/bash_completion.d/objnav`).
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Draw one evaluated episode from above: path, target, paying parents, reward per step.
    Episode(cmd_episode::Args),
    /// Draw learning curves of training runs (PNG and SVG), seeds grouped as mean and band.
    Plot(cmd_plot::Args),
    /// Report a study: Tables 1 and 2 beside the paper's, per room, baselines, curves, claims.
    Report(cmd_report::Args),
}

#[derive(Subcommand)]
enum SceneCommand {
    /// Draw a scene from above: floor, reachable grid, object boxes by type, an agent pose.
    Show {
        /// Scene name, e.g. FloorPlan201.
        scene: SceneId,
        /// Where to write the PNG.
        #[arg(long)]
        png: PathBuf,
        /// Agent pose to draw: x,z,rotation,horizon (metres and degrees), e.g. 1.5,-2,90,0.
        #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
        pose: Option<AgentState>,
    },
}

/// Parses `x,z,rotation,horizon` (metres, degrees) into a grid state.
fn parse_pose(s: &str) -> Result<AgentState, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, z, r, h] = parts[..] else {
        return Err(format!("expected x,z,rotation,horizon, got `{s}`"));
    };
    let num = |v: &str, what: &str| -> Result<f32, String> {
        v.parse::<f32>()
            .ok()
            .filter(|f| f.is_finite())
            .ok_or_else(|| format!("{what} `{v}` is not a number"))
    };
    let step = NavConfig::default().grid_size;
    let (x, z) = (num(x, "x")?, num(z, "z")?);
    let snap = |v: f32, what: &str| -> Result<i32, String> {
        let g = (v / step).round();
        if (g * step - v).abs() > 0.01 {
            Err(format!("{what} = {v} is not on the {step} m grid"))
        } else {
            Ok(g as i32)
        }
    };
    let rotation =
        Rotation::from_degrees(num(r, "rotation")?.round() as i32).map_err(|e| e.to_string())?;
    Ok(AgentState {
        x: snap(x, "x")?,
        z: snap(z, "z")?,
        rotation,
        horizon: num(h, "horizon")?.round() as i32,
    })
}

fn main() -> anyhow::Result<()> {
    match run(Cli::parse()) {
        // `objnav scenes | head`: the reader left, which is not an error of ours.
        Err(e) if is_broken_pipe(&e) => Ok(()),
        other => other,
    }
}

/// Whether `e` is, at its root, a write to a closed pipe.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let data = Data::new(cli.data_dir);
    match cli.command {
        Command::Scenes { split, json } => scenes(&data, split, json),
        Command::Render(args) => cmd_render::run(args, &data),
        Command::Prepare(args) => cmd_prepare::run(args, &data),
        Command::Train(args) => cmd_train::run(args, &data),
        Command::Eval(args) => cmd_eval::run(args, &data),
        Command::Sweep(args) => cmd_sweep::run(args, &data),
        Command::Episodes(args) => cmd_episodes::run(args, &data),
        Command::Completions { shell } => {
            use clap::CommandFactory as _;
            clap_complete::generate(shell, &mut Cli::command(), "objnav", &mut std::io::stdout());
            Ok(())
        }
        Command::Episode(args) => cmd_episode::run(args, &data),
        Command::Plot(args) => cmd_plot::run(args),
        Command::Report(args) => cmd_report::run(args, &data),
        Command::Scene {
            command: SceneCommand::Show { scene, png, pose },
        } => {
            let s = data
                .get()?
                .load_scene(scene)
                .with_context(|| format!("cannot load {scene}"))?;
            let cfg = NavConfig::default();
            if let Some(p) = &pose
                && !s.grid.contains(p.x, p.z)
            {
                anyhow::bail!(
                    "pose ({}, {}) is not a reachable point of {scene}",
                    p.x as f32 * cfg.grid_size,
                    p.z as f32 * cfg.grid_size
                );
            }
            map::write_map(&s, &cfg, pose.as_ref(), &png)?;
            writeln!(std::io::stdout().lock(), "wrote {}", png.display())?;
            Ok(())
        }
    }
}

fn scenes(data: &Data, split: Split, json: bool) -> anyhow::Result<()> {
    let data = data.get()?;
    let cfg = NavConfig::default();
    let summaries = SceneId::all()
        .map(|id| {
            data.load_scene(id)
                .map(|s| s.summary(split, &cfg))
                .with_context(|| format!("cannot load {id}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut out = std::io::stdout().lock();
    if json {
        serde_json::to_writer_pretty(&mut out, &summaries)?;
        writeln!(out)?;
        return Ok(());
    }
    writeln!(
        out,
        "{:<14} {:<12} {:<6} {:>7} {:>6} {:>7} {:>7}",
        "scene",
        "room",
        split.name(),
        "objects",
        "types",
        "points",
        "states"
    )?;
    for s in &summaries {
        writeln!(
            out,
            "{:<14} {:<12} {:<6} {:>7} {:>6} {:>7} {:>7}",
            s.name,
            s.room_type.name(),
            s.part.map_or("-", |p| p.name()),
            s.objects,
            s.object_types,
            s.reachable_points,
            s.states
        )?;
    }
    writeln!(out, "{} scenes", summaries.len())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_parse_and_snap() {
        let p = parse_pose("1.5,-2,90,30").unwrap();
        assert_eq!((p.x, p.z, p.rotation.degrees(), p.horizon), (6, -8, 90, 30));
        assert!(parse_pose("1.6,0,0,0").is_err());
        assert!(parse_pose("1,0,30,0").is_err());
        assert!(parse_pose("1,0,0").is_err());
        assert!(parse_pose("a,0,0,0").is_err());
    }
}
