//! A checkpoint's sidecar (`model.json`) and its counters (`state.json`).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = agents::checkpoint::parse_meta(text, std::path::Path::new("model.json"));
    let _ = serde_json::from_str::<trainer::checkpoint::TrainState>(text);
});
