//! Golden images of every preset at a small size, rendered on the suite's GPU (lavapipe on a
//! machine without one) and compared with `tests/golden/NAME.png`.
//!
//! Tolerance: the mean absolute difference over all channels must stay under 1.0/255, and at
//! most 0.5% of pixels may differ by more than 16/255 in any channel. Software and hardware
//! rasterizers differ by a step of 255 here and there (filtering weights, blending rounding),
//! which this allows; a changed pass moves whole regions, which it does not.
//!
//! On failure the actual image and a difference image (amplified x8) are written to
//! `target/golden-failures/`. To accept new images: `CUMULO_BLESS=1 cargo test --test golden_images`.

mod common;

use std::path::PathBuf;

use common::{assert_no_wgpu_errors, gpu, render, renderer};
use cumulo::presets;

const WIDTH: u32 = 160;
const HEIGHT: u32 = 90;
const MEAN_TOLERANCE: f64 = 1.0;
const OUTLIER_LEVEL: u8 = 16;
const OUTLIER_FRACTION: f64 = 0.005;
/// The photons of a physical preset of one cloud here (its own are 2 million).
const SINGLE_CLOUD_PHOTONS: u32 = 500_000;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn failure_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/golden-failures")
}

/// What is wrong where `actual` is outside the tolerance of `expected`, or `None`.
fn difference_problem(actual: &[u8], expected: &[u8]) -> Option<String> {
    if actual.len() != expected.len() {
        return Some("no golden image of this size".into());
    }
    let (mean, outlier_fraction) = difference(actual, expected);
    (mean > MEAN_TOLERANCE || outlier_fraction > OUTLIER_FRACTION).then(|| {
        format!(
            "mean difference {mean:.3}/255 (allowed {MEAN_TOLERANCE}), {:.2}% pixels over \
             {OUTLIER_LEVEL}/255 (allowed {:.2}%)",
            outlier_fraction * 100.0,
            OUTLIER_FRACTION * 100.0
        )
    })
}

/// The mean absolute difference over the colour channels (0-255) and the share of pixels with
/// a channel more than `OUTLIER_LEVEL` off.
fn difference(actual: &[u8], expected: &[u8]) -> (f64, f64) {
    let mut total = 0u64;
    let mut outliers = 0usize;
    for (a, e) in actual.chunks_exact(4).zip(expected.chunks_exact(4)) {
        let worst = (0..3).map(|c| a[c].abs_diff(e[c])).max().unwrap_or(0);
        total += (0..3).map(|c| u64::from(a[c].abs_diff(e[c]))).sum::<u64>();
        outliers += usize::from(worst > OUTLIER_LEVEL);
    }
    let pixels = (WIDTH * HEIGHT) as f64;
    (total as f64 / (pixels * 3.0), outliers as f64 / pixels)
}

#[test]
fn every_preset_matches_its_golden_image() {
    let gpu = gpu();
    let bless = std::env::var_os("CUMULO_BLESS").is_some();
    let mut failures = Vec::new();
    for name in presets::NAMES {
        let started = std::time::Instant::now();
        let mut settings = presets::preset(name).expect("preset");
        // A physical sky's first frame traces every cloud's photons (250000 each; overcast's
        // 260 clouds took minutes on lavapipe): its golden image is drawn with the fewest
        // photons, through the same passes; the photons' light is checked against the path
        // tracer in tests/physical.rs. A physical preset of one cloud is drawn with a quarter
        // of its 2 million photons: at 2 million each first frame took about 15 s here, eight
        // of them most of this test's four minutes. The passes are the same; the light's noise
        // is 2x larger. Between drivers the frames differ more with fewer photons (the web page
        // against lavapipe: 0.03 to 0.10/255 at 2 million, 0.35 to 1.42 at 100 000; not
        // measured at 500 000).
        if settings.lighting == cumulo::Lighting::Physical {
            settings.physical.photons = if settings.field.enabled {
                cumulo::settings::MIN_PHOTONS
            } else {
                settings.physical.photons.min(SINGLE_CLOUD_PHOTONS)
            };
        }
        // The light and fog volumes do not pay at this size: the frame as shipped leaves them
        // out, so render with them forced too. Both must match the golden image. They are paper
        // lighting's: physical lighting's passes read neither, so its presets are drawn as
        // shipped alone (each first frame of photons costs seconds on lavapipe).
        let mut images = Vec::new();
        if settings.lighting == cumulo::Lighting::Paper {
            let mut forced = settings.clone();
            forced.performance.automatic = false;
            let mut forced_renderer = renderer(&gpu, &forced);
            let with_grids = render(&gpu, &mut forced_renderer, &forced, WIDTH, HEIGHT, 1.0);
            images.push(("with the grids forced", with_grids));
        }
        let mut renderer = renderer(&gpu, &settings);
        let actual = render(&gpu, &mut renderer, &settings, WIDTH, HEIGHT, 1.0);
        images.push(("as shipped", actual));
        assert_no_wgpu_errors(&gpu);
        eprintln!("{name}: drawn in {:.1} s", started.elapsed().as_secs_f64());
        for (what, image) in &images {
            if bless {
                break;
            }
            let expected = image::open(golden_dir().join(format!("{name}.png")))
                .map(|i| i.to_rgba8().into_raw())
                .unwrap_or_default();
            if image.len() == expected.len() {
                let (mean, outliers) = difference(image, &expected);
                eprintln!(
                    "{name} ({what}): mean {mean:.3}/255, {:.2}% over {OUTLIER_LEVEL}/255",
                    outliers * 100.0
                );
            }
            if let Some(problem) = difference_problem(image, &expected) {
                std::fs::create_dir_all(failure_dir()).expect("failure folder");
                let path = failure_dir().join(format!("{name}-{}.png", what.replace(' ', "-")));
                image::save_buffer(&path, image, WIDTH, HEIGHT, image::ColorType::Rgba8)
                    .expect("write failure image");
                failures.push(format!(
                    "{name} ({what}): {problem}; the image is at {}",
                    path.display()
                ));
            }
        }
        if bless {
            let path = golden_dir().join(format!("{name}.png"));
            let (_, shipped) = images.last().expect("the frame as shipped");
            image::save_buffer(&path, shipped, WIDTH, HEIGHT, image::ColorType::Rgba8)
                .expect("write golden image");
        }
    }
    assert!(
        failures.is_empty(),
        "golden images differ:\n{}",
        failures.join("\n")
    );
}
