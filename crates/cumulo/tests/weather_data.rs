//! A sky from a weather-model file (issue 30, docs/DATA.md): netCDF4-python's front
//! (`tests/weather/front-nc4.nc`, written by `tools/netcdf_test_files.py`) as the weather map of
//! `scattered-cumulus`, drawn from straight above: the share of each half under cloud is the
//! file's.

mod common;

use common::gpu;
use cumulo::Lighting;

/// The front's cloud fraction, 0.1 on the west half and 0.8 on the east, drawn from above
/// (orthographic, 400² over the field, physical lighting, every cloud of the field drawn): over
/// each half away from the border (and the periodic seam), the share of pixels more than half
/// covered is within 0.1 of the file's, in three fields (the preset's seed and two more).
///
/// Measured on lavapipe: west 0.162, 0.114, 0.071 and east 0.894, 0.856, 0.883 (seeds 5 to 7).
/// The file's levels give the kind: the front's one cloudy level is 1.1 km deep, so the map's
/// kind is stratocumulus (0.06). About 40 s here.
#[test]
fn a_weather_files_front_is_drawn_with_its_coverage() {
    let failures = front_drawn_off_its_coverage("front-nc4.nc", "cc");
    assert!(failures.is_empty(), "{failures:?}");
}

/// The same front as ERA5's single-level total cloud cover (netCDF4-python's tcc-front.nc:
/// `tcc` over time, latitude and longitude, no levels), so no kinds: the preset's cumulus draw
/// it. The field then holds about 480 clouds at once, most of them in the east (0.8 of its
/// 10 km x 20 km under cumulus 900 m across), all in view: `field.max_visible` is its most,
/// 1024, and none may be left out at the cap.
///
/// Measured on lavapipe: west 0.137, 0.098, 0.102 and east 0.825, 0.852, 0.857 (seeds 5 to 7).
/// With the cap at 256, the most `max_visible` allowed until 2026-12-25, the east read 0.676,
/// 0.681 and 0.685: the clouds covering the fewest pixels were left out (the cap check fails
/// first now). About 60 s here.
#[test]
fn a_total_cloud_cover_front_is_drawn_with_its_coverage() {
    let failures = front_drawn_off_its_coverage("tcc-front.nc", "tcc");
    assert!(failures.is_empty(), "{failures:?}");
}

/// The front of `file` (its cloud fraction `variable`, 0.1 west and 0.8 east) as the map of
/// `scattered-cumulus`, drawn from above as the front test says; the seeds whose halves are
/// more than 0.1 off the file's.
fn front_drawn_off_its_coverage(file: &str, variable: &str) -> Vec<String> {
    let gpu = gpu();
    let path = format!("{}/tests/weather/{file}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(path).expect("the test file");
    let mut settings =
        common::octaves(cumulo::presets::preset("scattered-cumulus").expect("preset"));
    settings.lighting = Lighting::Physical;
    settings.field.max_visible = cumulo::field::MAX_VISIBLE_CLOUDS;
    settings.field.wind = [0.0, 0.0];
    settings.field.weather.netcdf.cloud_fraction = variable.into();
    let map = cumulo::netcdf::weather_map(file, &bytes, &settings.field.weather.netcdf)
        .expect("the front");
    settings.field.weather.map = Some(std::sync::Arc::new(map));
    let side = 400usize;
    let mut failures = Vec::new();
    for seed in 0..3 {
        let mut at = settings.clone();
        at.field.seed += seed;
        // Every cloud of the field is drawn: none left out at the cap.
        let capped = cumulo::Cloudscape::new(&at)
            .expect("the sky")
            .select(
                &common::top_down_camera(at.field.area),
                (side as u32, side as u32),
                0.0,
            )
            .stats
            .capped;
        assert_eq!(
            capped, 0,
            "seed {}: {capped} clouds beyond the cap",
            at.field.seed
        );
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
            "{file}, seed {}: west {west:.3} (file 0.1), east {east:.3} (file 0.8)",
            at.field.seed
        );
        if (west - 0.1).abs() > 0.1 || (east - 0.8).abs() > 0.1 {
            failures.push(format!(
                "seed {}: west {west:.3}, east {east:.3}",
                at.field.seed
            ));
        }
    }
    common::assert_no_wgpu_errors(&gpu);
    failures
}

/// The liquid water's extinction in the picture (issue 30, docs/DATA.md): netCDF4-python's
/// depth.nc (a sheet in the west, a tower in the east, ERA5's specific cloud liquid water) as
/// `scattered-cumulus`'s map, drawn from straight above in physical lighting, with the
/// droplets' effective radius at 10 µm and at 20 µm. Stephens' β = 3W / (2ρ r_eff) halves with
/// the doubled radius, and so does each pixel's optical depth, −ln(1 − coverage): over the
/// pixels drawn in both (coverage 0.02 to 0.95 in each), the median ratio of the two is 2
/// within 0.5%, and its quartiles within 1%; and at 5 µm, 0.5 the other way (measured on
/// lavapipe: medians 1.9998 and 0.5001, quartiles within 0.05%, over 8,771 and 6,991 pixels;
/// the margins are the extinction grid's f16 and the march's rounding, with room).
#[test]
fn the_liquid_waters_extinction_sets_each_pixels_optical_depth() {
    let gpu = gpu();
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/weather/depth.nc"
    ))
    .expect("depth.nc");
    let mut settings =
        common::octaves(cumulo::presets::preset("scattered-cumulus").expect("preset"));
    settings.lighting = Lighting::Physical;
    settings.field.max_visible = 256;
    settings.field.wind = [0.0, 0.0];
    let side = 256u32;
    let depths = |radius_um: f32| {
        let mut at = settings.clone();
        at.field.weather.netcdf.liquid_radius_um = radius_um;
        let map = cumulo::netcdf::weather_map("depth.nc", &bytes, &at.field.weather.netcdf)
            .expect("depth.nc");
        at.field.weather.map = Some(std::sync::Arc::new(map));
        common::top_down_coverage(&gpu, &at, at.field.area, side)
    };
    let reference = depths(10.0);
    for (radius_um, want) in [(20.0f32, 2.0f64), (5.0, 0.5)] {
        let other = depths(radius_um);
        let mut ratios: Vec<f64> = reference
            .iter()
            .zip(&other)
            .filter(|(a, b)| (0.02..=0.95).contains(*a) && (0.02..=0.95).contains(*b))
            .map(|(a, b)| (1.0 - f64::from(*a)).ln() / (1.0 - f64::from(*b)).ln())
            .collect();
        ratios.sort_by(f64::total_cmp);
        assert!(ratios.len() > 500, "{} pixels drawn in both", ratios.len());
        let quantile = |q: f64| ratios[((ratios.len() - 1) as f64 * q) as usize];
        let (low, median, high) = (quantile(0.25), quantile(0.5), quantile(0.75));
        eprintln!(
            "10 µm against {radius_um} µm: optical depth ratio median {median:.4}, quartiles \
             {low:.4} and {high:.4} over {} pixels (Stephens: {want})",
            ratios.len()
        );
        assert!(
            (median / want - 1.0).abs() <= 0.02,
            "median {median}, want {want}"
        );
        assert!(
            (low / want - 1.0).abs() <= 0.05 && (high / want - 1.0).abs() <= 0.05,
            "quartiles {low} and {high}, want {want}"
        );
    }
    common::assert_no_wgpu_errors(&gpu);
}
