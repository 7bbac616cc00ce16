//! An episode file (`objnav episodes --out`, `eval --episodes`).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = nav_env::episodes::EpisodeSet::parse(text, std::path::Path::new("fuzz-episodes.json"));
});
