//! A run configuration (`config.toml`, `--config`): TOML, then every field's validation.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = trainer::config::RunConfig::parse(text, std::path::Path::new("fuzz.toml"));
});
