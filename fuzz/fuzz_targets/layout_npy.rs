//! A reachable-grid layout (`ithor/layouts/FloorPlanN-layout.npy`): the `.npy` parser, then
//! the points snapped to the grid.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz-layout.npy");
    if let Ok(a) = scene_core::npy::parse_2d(data, path) {
        if let Ok(points) = scene_core::layout_points(&a, path, 0.25) {
            let _ = scene_core::Grid::new(0.25, points);
        }
    }
});
