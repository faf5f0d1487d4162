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
/// **Not met yet** (issue 30 is open): measured west 0.099, 0.069, 0.078 and east 0.676,
/// 0.681, 0.685. The field counts each cloud's footprint as its whole ellipse at maturity,
/// and a drawn cloud fills less of it more than half opaque: the same shortfall leaves
/// `overcast` showing more sky than its coverage (docs/SKY.md). Counting pixels over 0.05
/// opaque instead reads east 0.74 to 0.75; no threshold was chosen to pass. About 60 s here.
#[test]
#[ignore = "issue 30: the drawn coverage falls short of the map's (east 0.68 against 0.8)"]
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
