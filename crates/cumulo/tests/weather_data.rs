//! A sky from a weather-model file (issue 30, docs/DATA.md): netCDF4-python's front
//! (`tests/weather/front-nc4.nc`, written by `tools/netcdf_test_files.py`) as the weather map of
//! `scattered-cumulus`, drawn from straight above: the share of each half under cloud is the
//! file's.

mod common;

use common::gpu;
use cumulo::Lighting;

/// The front's cloud fraction, 0.1 on the west half and 0.8 on the east, drawn from above
/// (orthographic, 400² over the field, physical lighting): over each half away from the
/// border (and the periodic seam), the share of pixels more than half covered is within 0.1
/// of the file's, in three fields (the preset's seed and two more).
///
/// Measured on lavapipe: west 0.162, 0.113, 0.071 and east 0.894, 0.855, 0.883 (seeds 5 to 7),
/// since the file's levels give the kind (issue 30): the front's one cloudy level is 1.1 km
/// deep, so the map's kind is stratocumulus (0.06), whose sheets fill more of their
/// footprints than cumulus do. Before, with the preset's cumulus, the east read 0.68: the field
/// counts each cloud's footprint as its whole ellipse at maturity, and a drawn cumulus fills
/// less of it more than half opaque (the same shortfall leaves `overcast` showing more sky
/// than its coverage, docs/SKY.md). A front of deep cumulus would still read short: the fix
/// belongs to the field's coverage model (the area a cloud draws). The east's margin is thin
/// (0.006 at seed 5). About 40 s here.
#[test]
fn a_weather_files_front_is_drawn_with_its_coverage() {
    let gpu = gpu();
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/weather/front-nc4.nc"
    ))
    .expect("the test file");
    let mut settings =
        common::octaves(cumulo::presets::preset("scattered-cumulus").expect("preset"));
    settings.lighting = Lighting::Physical;
    settings.field.max_visible = 256;
    settings.field.wind = [0.0, 0.0];
    let map = cumulo::netcdf::weather_map("front-nc4.nc", &bytes, &settings.field.weather.netcdf)
        .expect("the front");
    settings.field.weather.map = Some(std::sync::Arc::new(map));
    let side = 400usize;
    let mut failures = Vec::new();
    for seed in 0..3 {
        let mut at = settings.clone();
        at.field.seed += seed;
        let coverage = common::top_down_coverage(&gpu, &at, at.field.area, side as u32);
        // Columns from the west (the map's first column at x = −area/2, so the frame's left).
        let share = |from: f32, to: f32| {
            let (mut covered, mut all) = (0usize, 0usize);
            for (i, c) in coverage.iter().enumerate() {
                let u = ((i % side) as f32 + 0.5) / side as f32;
                if (from..to).contains(&u) {
                    all += 1;
                    covered += usize::from(*c > 0.5);
                }
            }
            covered as f32 / all as f32
        };
        let (west, east) = (share(0.05, 0.45), share(0.55, 0.95));
        eprintln!(
            "seed {}: west {west:.3} (file 0.1), east {east:.3} (file 0.8)",
            at.field.seed
        );
        if (west - 0.1).abs() > 0.1 || (east - 0.8).abs() > 0.1 {
            failures.push(format!(
                "seed {}: west {west:.3}, east {east:.3}",
                at.field.seed
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
