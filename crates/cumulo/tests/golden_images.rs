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

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn failure_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/golden-failures")
}

#[test]
fn every_preset_matches_its_golden_image() {
    let gpu = gpu();
    let bless = std::env::var_os("CUMULO_BLESS").is_some();
    let mut failures = Vec::new();
    for name in presets::NAMES {
        let settings = presets::preset(name).expect("preset");
        let mut renderer = renderer(&gpu, &settings);
        let actual = render(&gpu, &mut renderer, &settings, WIDTH, HEIGHT, 1.0);
        assert_no_wgpu_errors(&gpu);
        let path = golden_dir().join(format!("{name}.png"));
        if bless {
            image::save_buffer(&path, &actual, WIDTH, HEIGHT, image::ColorType::Rgba8)
                .expect("write golden image");
            continue;
        }
        let expected = match image::open(&path) {
            Ok(image) => image.to_rgba8().into_raw(),
            Err(e) => {
                failures.push(format!(
                    "{name}: no golden image at {} ({e})",
                    path.display()
                ));
                continue;
            }
        };
        assert_eq!(
            expected.len(),
            actual.len(),
            "{name}: golden image has another size"
        );
        let mut total = 0u64;
        let mut outliers = 0usize;
        let mut difference = Vec::with_capacity(actual.len());
        for (a, e) in actual.chunks_exact(4).zip(expected.chunks_exact(4)) {
            let worst = (0..3).map(|c| a[c].abs_diff(e[c])).max().unwrap_or(0);
            total += (0..3).map(|c| u64::from(a[c].abs_diff(e[c]))).sum::<u64>();
            if worst > OUTLIER_LEVEL {
                outliers += 1;
            }
            let shown = worst.saturating_mul(8);
            difference.extend([shown, shown, shown, 255]);
        }
        let pixels = (WIDTH * HEIGHT) as f64;
        let mean = total as f64 / (pixels * 3.0);
        let outlier_fraction = outliers as f64 / pixels;
        if mean > MEAN_TOLERANCE || outlier_fraction > OUTLIER_FRACTION {
            std::fs::create_dir_all(failure_dir()).expect("failure folder");
            let save = |suffix: &str, data: &[u8]| {
                let path = failure_dir().join(format!("{name}-{suffix}.png"));
                image::save_buffer(&path, data, WIDTH, HEIGHT, image::ColorType::Rgba8)
                    .expect("write failure image");
                path
            };
            let actual_path = save("actual", &actual);
            save("difference", &difference);
            failures.push(format!(
                "{name}: mean difference {mean:.3}/255 (allowed {MEAN_TOLERANCE}), {:.2}% pixels over {OUTLIER_LEVEL}/255 (allowed {:.2}%); actual image at {}",
                outlier_fraction * 100.0,
                OUTLIER_FRACTION * 100.0,
                actual_path.display()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "golden images differ:\n{}",
        failures.join("\n")
    );
}
