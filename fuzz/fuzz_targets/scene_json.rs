//! An AI2-THOR metadata dump (`ithor/objects/FloorPlanN.json`), then the scene assembled
//! from it with a small grid (the plausibility checks).
#![no_main]
use libfuzzer_sys::fuzz_target;
use scene_core::{GridPoint, RoomType, Scene};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = std::path::Path::new("fuzz.json");
    if let Ok(objects) = scene_core::parse_objects(text, path, None) {
        let points = vec![GridPoint { x: 0, z: 0 }, GridPoint { x: 1, z: 0 }];
        let _ = Scene::from_parts(
            "fuzz".into(),
            None,
            RoomType::Kitchen,
            objects,
            points,
            0.25,
            path,
        );
    }
});
