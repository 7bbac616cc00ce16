//! Prints the archive's size and what decoding, materializing and re-checking it cost here.
//!
//! `cargo run --release -p ithor-data --example measure`

use std::io::Write as _;
use std::time::{Duration, Instant};

fn best<T>(runs: usize, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut best = Duration::MAX;
    let mut last = None;
    for _ in 0..runs {
        let t = Instant::now();
        let out = f();
        best = best.min(t.elapsed());
        last = Some(out);
    }
    (best, last.expect("runs > 0"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut out = std::io::stdout().lock();
    let packed = ithor_data::archive().len();
    let (decode, all) = best(5, ithor_data::read_all);
    let all = all?;
    let raw: usize = all.iter().map(|(_, b)| b.len()).sum();
    writeln!(
        out,
        "archive {} ({packed} bytes, {:.2} MiB) holds {} files, {raw} bytes ({:.1}x)",
        ithor_data::archive_id(),
        packed as f64 / 1048576.0,
        all.len(),
        raw as f64 / packed as f64
    )?;
    writeln!(
        out,
        "decode + SHA-256 of everything (best of 5): {decode:.2?}"
    )?;
    let (one, _) = best(5, || ithor_data::read("ithor/objects/FloorPlan1.json"));
    writeln!(out, "read of the first file (best of 5): {one:.2?}")?;
    let (last, _) = best(5, || {
        ithor_data::read("priors/savn_gcn_glove_map300d_83.json")
    });
    writeln!(out, "read of a late file (best of 5): {last:.2?}")?;

    let mut firsts = Duration::MAX;
    for _ in 0..3 {
        let cache = tempfile::tempdir()?;
        let t = Instant::now();
        ithor_data::materialize(cache.path())?;
        firsts = firsts.min(t.elapsed());
    }
    writeln!(out, "first materialize (best of 3): {firsts:.2?}")?;
    let cache = tempfile::tempdir()?;
    let root = ithor_data::materialize(cache.path())?;
    let (reuse, r) = best(5, || ithor_data::materialize(cache.path()));
    assert_eq!(r?, root);
    writeln!(
        out,
        "materialize reusing a folder (re-hash, best of 5): {reuse:.2?}"
    )?;
    Ok(())
}
