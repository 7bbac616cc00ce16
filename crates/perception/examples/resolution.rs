//! What preparing scenes at 64 or 128 px instead of 300 px changes in the observations the
//! models see: visibility flags (success), the 7×7 semantic map, the object context and the
//! detections (rewards), and how long each resolution takes to prepare.
//!
//! `cargo run --release -p perception --example resolution`
//!
//! `SCENES=1,15,201,...` picks the FloorPlan numbers (default: 4 per room type); every state
//! of every scene is compared.
#![expect(clippy::print_stdout, reason = "a report on the terminal")]

use std::collections::BTreeSet;
use std::time::Instant;

use perception::vocab::Vocabulary;
use perception::{CELLS, Observation, PerceptionConfig, PreparedScene};
use scene_core::{DataDir, ObjectType, SceneId, StateId};

/// The default sample: 4 scenes per room type, spread over each type's 30.
const DEFAULT_SCENES: &str = "1,8,15,23,201,208,215,223,301,308,315,323,401,408,415,423";
/// The resolution everything is compared against (AI2-THOR's and the reference data's).
const REFERENCE: u32 = 300;
/// The cheaper resolutions.
const CHEAP: [u32; 2] = [64, 128];
/// Upper edges of the box-area bins, as a fraction of the frame (the last bin is open).
const BINS: [f32; 3] = [0.001, 0.01, 0.1];
const BIN_NAMES: [&str; 4] = ["< 0.1 %", "0.1–1 %", "1–10 %", "≥ 10 %"];

fn bin(area: f32) -> usize {
    BINS.iter().position(|e| area < *e).unwrap_or(BINS.len())
}

/// Differences of one cheap resolution from the reference, summed over the sample.
#[derive(Debug, Default)]
struct Diff {
    // (a) visibility
    obj_pairs: u64,
    obj_diff: u64,
    obj_vis_ref: u64,
    obj_lost: u64,
    obj_gained: u64,
    type_pairs: u64,
    type_diff: u64,
    type_vis_ref: u64,
    type_lost: u64,
    type_gained: u64,
    goal_sets: u64,
    goal_sets_diff: u64,
    goal_states_ref: u64,
    goal_states_symdiff: u64,
    goal_sets_emptied: u64,
    dist_pairs: u64,
    dist_diff: u64,
    dist_abs: u64,
    dist_unreachable: u64,
    type_lost_by: std::collections::BTreeMap<ObjectType, u64>,
    // (b) the 7×7 map
    map_entries: u64,
    map_abs: f64,
    map_nonzero_entries: u64,
    map_nonzero_abs: f64,
    map_occupancy_diff: u64,
    cells: u64,
    cell_tv: f64,
    cell_argmax_diff: u64,
    cell_depth_abs: f64,
    cell_depth_rel: f64,
    context_nodes: u64,
    context_flag_diff: u64,
    context_abs: f64,
    context_both: u64,
    // (c) detections, per bin of the reference's box area
    det_ref: [u64; 4],
    det_missed: [u64; 4],
    det_extra: [u64; 4],
    area_rel: [Vec<f32>; 4],
    depth_rel: [Vec<f32>; 4],
    // (d) time
    states: u64,
    seconds: f64,
    first_scene: Option<(String, usize, f64)>,
}

fn compare(d: &mut Diff, r: &PreparedScene, p: &PreparedScene, types: &BTreeSet<ObjectType>) {
    let (res_r, res_p) = (r.resolution(), p.resolution());
    assert_eq!(r.len(), p.len(), "the same states at every resolution");
    let objects = r.object_count() as u16;
    for s in 0..r.len() {
        let id = StateId(s as u32);
        let (a, b) = (r.observation(id), p.observation(id));
        // (a) visibility of every object, and of every type present in the scene
        for o in 0..objects {
            let (va, vb) = (a.is_visible(o), b.is_visible(o));
            d.obj_pairs += 1;
            d.obj_vis_ref += u64::from(va);
            d.obj_diff += u64::from(va != vb);
            d.obj_lost += u64::from(va && !vb);
            d.obj_gained += u64::from(!va && vb);
        }
        for t in types {
            let (va, vb) = (r.type_visible(id, *t), p.type_visible(id, *t));
            d.type_pairs += 1;
            d.type_vis_ref += u64::from(va);
            d.type_diff += u64::from(va != vb);
            d.type_lost += u64::from(va && !vb);
            if va && !vb {
                *d.type_lost_by.entry(*t).or_default() += 1;
            }
            d.type_gained += u64::from(!va && vb);
        }
        compare_map(d, &a, &b);
        // (c) detections
        for da in a.detections {
            let area_a = da.box_area_fraction(res_r, res_r);
            let k = bin(area_a);
            d.det_ref[k] += 1;
            match b.detection(da.object) {
                None => d.det_missed[k] += 1,
                Some(db) => {
                    let area_b = db.box_area_fraction(res_p, res_p);
                    d.area_rel[k].push((area_b - area_a).abs() / area_a);
                    if da.box_depth > 0.0 {
                        d.depth_rel[k].push((db.box_depth - da.box_depth).abs() / da.box_depth);
                    }
                }
            }
        }
        for db in b.detections {
            if a.detection(db.object).is_none() {
                d.det_extra[bin(db.box_area_fraction(res_p, res_p))] += 1;
            }
        }
    }
    // goal sets (what success and the shortest paths use)
    for t in types {
        let (ga, gb) = (r.goal_states(*t), p.goal_states(*t));
        if ga.is_empty() {
            continue;
        }
        let (da, db) = (
            r.graph().distances_to(ga.iter().copied()),
            p.graph().distances_to(gb.iter().copied()),
        );
        for (x, y) in da.as_slice().iter().zip(db.as_slice()) {
            if *x == scene_core::Distances::UNREACHABLE {
                continue;
            }
            d.dist_pairs += 1;
            d.dist_diff += u64::from(x != y);
            if *y == scene_core::Distances::UNREACHABLE {
                d.dist_unreachable += 1;
            } else {
                d.dist_abs += u64::from(x.abs_diff(*y));
            }
        }
        let (sa, sb): (BTreeSet<_>, BTreeSet<_>) =
            (ga.into_iter().collect(), gb.into_iter().collect());
        d.goal_sets += 1;
        d.goal_states_ref += sa.len() as u64;
        let sym = sa.symmetric_difference(&sb).count() as u64;
        d.goal_states_symdiff += sym;
        d.goal_sets_diff += u64::from(sym > 0);
        d.goal_sets_emptied += u64::from(sb.is_empty());
    }
}

fn compare_map(d: &mut Diff, a: &Observation<'_>, b: &Observation<'_>) {
    let channels = a.semantic.len() / CELLS;
    for cell in 0..CELLS {
        let mut tv = 0u32;
        let (mut best_a, mut best_b) = ((0u8, 0usize), (0u8, 0usize));
        for c in 0..channels {
            let i = c * CELLS + cell;
            let (x, y) = (a.semantic[i], b.semantic[i]);
            let diff = u32::from(x.abs_diff(y));
            tv += diff;
            d.map_entries += 1;
            d.map_abs += f64::from(diff) / 255.0;
            if x > 0 || y > 0 {
                d.map_nonzero_entries += 1;
                d.map_nonzero_abs += f64::from(diff) / 255.0;
                d.map_occupancy_diff += u64::from((x > 0) != (y > 0));
            }
            if x > best_a.0 {
                best_a = (x, c);
            }
            if y > best_b.0 {
                best_b = (y, c);
            }
        }
        d.cells += 1;
        d.cell_tv += f64::from(tv) / 255.0 / 2.0;
        d.cell_argmax_diff += u64::from(best_a.1 != best_b.1);
        let (za, zb) = (f64::from(a.cell_depth[cell]), f64::from(b.cell_depth[cell]));
        d.cell_depth_abs += (zb - za).abs();
        if za > 0.0 {
            d.cell_depth_rel += (zb - za).abs() / za;
        }
    }
    for (ca, cb) in a.context.chunks(4).zip(b.context.chunks(4)) {
        d.context_nodes += 1;
        d.context_flag_diff += u64::from((ca[0] > 0.0) != (cb[0] > 0.0));
        if ca[0] > 0.0 && cb[0] > 0.0 {
            d.context_both += 1;
            d.context_abs += ca[1..]
                .iter()
                .zip(&cb[1..])
                .map(|(x, y)| f64::from((x - y).abs()))
                .sum::<f64>()
                / 3.0;
        }
    }
}

fn pct(n: u64, of: u64) -> f64 {
    if of == 0 {
        0.0
    } else {
        100.0 * n as f64 / of as f64
    }
}

/// Mean and median.
fn stats(v: &mut [f32]) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let mean = v.iter().map(|x| f64::from(*x)).sum::<f64>() / v.len() as f64;
    v.sort_by(f32::total_cmp);
    (mean, f64::from(v[v.len() / 2]))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenes: Vec<SceneId> = std::env::var("SCENES")
        .unwrap_or_else(|_| DEFAULT_SCENES.into())
        .split(',')
        .map(|n| n.trim().parse::<SceneId>())
        .collect::<Result<_, _>>()?;
    let data = DataDir::new(ithor_data::shipped()?)?;
    let vocab = Vocabulary::load(&data)?;
    let mut diffs: Vec<Diff> = CHEAP.iter().map(|_| Diff::default()).collect();
    let mut ref_time = (0u64, 0.0f64, None::<(String, usize, f64)>);
    let threads = rayon::current_num_threads();
    for id in &scenes {
        let scene = data.load_scene(*id)?;
        let types: BTreeSet<ObjectType> = scene.objects.iter().map(|o| o.object_type).collect();
        let t = Instant::now();
        let reference = PreparedScene::build(
            &scene,
            &vocab,
            &PerceptionConfig::with_resolution(REFERENCE),
        )?;
        let secs = t.elapsed().as_secs_f64();
        ref_time.0 += reference.len() as u64;
        ref_time.1 += secs;
        ref_time
            .2
            .get_or_insert((scene.name.clone(), reference.len(), secs));
        let mut line = format!(
            "{} ({} states): {REFERENCE} px {secs:.1} s",
            scene.name,
            reference.len()
        );
        for (res, d) in CHEAP.iter().zip(&mut diffs) {
            let t = Instant::now();
            let cheap =
                PreparedScene::build(&scene, &vocab, &PerceptionConfig::with_resolution(*res))?;
            let secs = t.elapsed().as_secs_f64();
            d.states += cheap.len() as u64;
            d.seconds += secs;
            d.first_scene
                .get_or_insert((scene.name.clone(), cheap.len(), secs));
            line += &format!(", {res} px {secs:.1} s");
            compare(d, &reference, &cheap, &types);
        }
        println!("{line}");
    }

    println!(
        "\nscenes: {} ({} states), rayon threads: {threads}",
        scenes.len(),
        ref_time.0
    );
    println!("\n| measure | 64 vs 300 px | 128 vs 300 px |\n| --- | --- | --- |");
    let row = |name: &str, f: &dyn Fn(&Diff) -> String| {
        println!("| {name} | {} | {} |", f(&diffs[0]), f(&diffs[1]));
    };
    row("(a) (state, object) pairs whose `visible` differs", &|d| {
        format!(
            "{:.3} % ({} of {})",
            pct(d.obj_diff, d.obj_pairs),
            d.obj_diff,
            d.obj_pairs
        )
    });
    row(
        "(a) … visible at 300 px, not at this one / the converse",
        &|d| {
            format!(
                "{:.2} % of {} / {}",
                pct(d.obj_lost, d.obj_vis_ref),
                d.obj_vis_ref,
                d.obj_gained
            )
        },
    );
    row(
        "(a) (state, type) pairs whose `type_visible` differs (types in the scene)",
        &|d| {
            format!(
                "{:.3} % ({} of {})",
                pct(d.type_diff, d.type_pairs),
                d.type_diff,
                d.type_pairs
            )
        },
    );
    row(
        "(a) … type visible at 300 px, not at this one / the converse",
        &|d| {
            format!(
                "{:.2} % of {} / {}",
                pct(d.type_lost, d.type_vis_ref),
                d.type_vis_ref,
                d.type_gained
            )
        },
    );
    row(
        "(a) goal sets (scene, type) that differ; states added or removed / goal states",
        &|d| {
            format!(
                "{} of {}; {:.2} %",
                d.goal_sets_diff,
                d.goal_sets,
                pct(d.goal_states_symdiff, d.goal_states_ref)
            )
        },
    );
    row(
        "(a) goal sets emptied (type no longer reachable as a goal)",
        &|d| format!("{}", d.goal_sets_emptied),
    );
    row(
        "(a) (state, type) shortest distances to the goal set that differ; mean abs. change (actions); made unreachable",
        &|d| {
            format!(
                "{:.2} %; {:.4}; {}",
                pct(d.dist_diff, d.dist_pairs),
                d.dist_abs as f64 / d.dist_pairs.max(1) as f64,
                d.dist_unreachable
            )
        },
    );
    row(
        "(b) mean abs. difference per cell and channel (fractions, 102 channels)",
        &|d| format!("{:.5}", d.map_abs / d.map_entries as f64),
    );
    row("(b) … over entries non-zero at either resolution", &|d| {
        format!("{:.4}", d.map_nonzero_abs / d.map_nonzero_entries as f64)
    });
    row(
        "(b) per cell: half the L1 distance of the channel fractions",
        &|d| format!("{:.4}", d.cell_tv / d.cells as f64),
    );
    row("(b) cells whose argmax channel differs", &|d| {
        format!("{:.2} %", pct(d.cell_argmax_diff, d.cells))
    });
    row(
        "(b) non-zero (cell, channel) entries whose occupancy > 0 differs",
        &|d| format!("{:.2} %", pct(d.map_occupancy_diff, d.map_nonzero_entries)),
    );
    row(
        "(b) cell depth: mean abs. difference (m) / mean relative",
        &|d| {
            format!(
                "{:.4} m / {:.3} %",
                d.cell_depth_abs / d.cells as f64,
                100.0 * d.cell_depth_rel / d.cells as f64
            )
        },
    );
    row(
        "(b) context: (state, node) has-box flags that differ",
        &|d| format!("{:.3} %", pct(d.context_flag_diff, d.context_nodes)),
    );
    row(
        "(b) context: mean abs. difference of x, y, area where both have a box",
        &|d| format!("{:.4}", d.context_abs / d.context_both.max(1) as f64),
    );
    for (k, name) in BIN_NAMES.iter().enumerate() {
        row(
            &format!("(c) detected at 300 px with box area {name}: missed at this one"),
            &|d| {
                format!(
                    "{:.2} % ({} of {})",
                    pct(d.det_missed[k], d.det_ref[k]),
                    d.det_missed[k],
                    d.det_ref[k]
                )
            },
        );
    }
    row(
        "(c) detected at this one, not at 300 px (by its own box area, bins as above)",
        &|d| format!("{:?}", d.det_extra),
    );
    for (k, name) in BIN_NAMES.iter().enumerate() {
        row(
            &format!(
                "(c) box area fraction, {}: relative error mean / median",
                name
            ),
            &|d| {
                let (m, med) = stats(&mut d.area_rel[k].clone());
                format!("{:.1} % / {:.1} %", 100.0 * m, 100.0 * med)
            },
        );
    }
    for (k, name) in BIN_NAMES.iter().enumerate() {
        row(
            &format!("(c) mean box depth, {}: relative error mean / median", name),
            &|d| {
                let (m, med) = stats(&mut d.depth_rel[k].clone());
                format!("{:.2} % / {:.2} %", 100.0 * m, 100.0 * med)
            },
        );
    }
    for (res, d) in CHEAP.iter().zip(&diffs) {
        let mut by: Vec<_> = d.type_lost_by.iter().collect();
        by.sort_by_key(|(_, n)| std::cmp::Reverse(**n));
        let top: Vec<String> = by
            .iter()
            .take(10)
            .map(|(t, n)| format!("{t} {n}"))
            .collect();
        println!(
            "\n(a) {res} px: types most often visible at {REFERENCE} px only (state count): {}",
            top.join(", ")
        );
    }
    let (n, s, first) = &ref_time;
    let first = first.clone().unwrap_or_default();
    println!(
        "\n(d) {REFERENCE} px: {} {} states in {:.1} s ({:.0} states/s); sample {n} states in {s:.1} s ({:.0} states/s)",
        first.0,
        first.1,
        first.2,
        first.1 as f64 / first.2,
        *n as f64 / s
    );
    for (res, d) in CHEAP.iter().zip(&diffs) {
        let first = d.first_scene.clone().unwrap_or_default();
        println!(
            "(d) {res} px: {} {} states in {:.2} s ({:.0} states/s); sample {} states in {:.1} s ({:.0} states/s, {:.1}× faster than {REFERENCE} px)",
            first.0,
            first.1,
            first.2,
            first.1 as f64 / first.2,
            d.states,
            d.seconds,
            d.states as f64 / d.seconds,
            s / d.seconds
        );
    }
    Ok(())
}
