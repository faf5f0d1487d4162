//! The demo world (`--scene valley`, presets `valley`, `valley-physical` and the sky
//! `valley-sky`) as a user renders it: the terrain drawn with its own depth, shadowed by the
//! clouds, the clouds hidden and cut by the hills, cumulo's sky behind. Golden images (bless with `CUMULO_BLESS=1`), and what the
//! terrain changes in the picture.

use std::path::{Path, PathBuf};
use std::process::Command;

const WIDTH: u32 = 160;
const HEIGHT: u32 = 90;

/// `cumulo render ARGS --size 160x90 -o NAME.png` in `dir`; the image's pixels.
fn render(dir: &Path, name: &str, args: &[&str]) -> image::RgbaImage {
    let size = format!("{WIDTH}x{HEIGHT}");
    let output = Command::new(env!("CARGO_BIN_EXE_cumulo"))
        .args(["render", "--size", &size, "-o", &format!("{name}.png")])
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("run cumulo");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    image::open(dir.join(format!("{name}.png")))
        .expect("png")
        .to_rgba8()
}

fn golden(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"))
}

/// The golden-image tolerance of the library's golden images: mean difference under 1/255 and
/// at most 0.5% of pixels off by more than 24/255 in a channel.
fn assert_matches(name: &str, actual: &image::RgbaImage) {
    if std::env::var_os("CUMULO_BLESS").is_some() {
        std::fs::create_dir_all(golden(name).parent().expect("folder")).expect("golden folder");
        actual.save(golden(name)).expect("bless");
        return;
    }
    let expected = image::open(golden(name))
        .unwrap_or_else(|e| panic!("golden image {name}: {e} (bless with CUMULO_BLESS=1)"))
        .to_rgba8();
    let (mut total, mut outliers) = (0u64, 0usize);
    for (a, e) in actual.pixels().zip(expected.pixels()) {
        let worst = (0..3).map(|c| a.0[c].abs_diff(e.0[c])).max().unwrap_or(0);
        total += (0..3)
            .map(|c| u64::from(a.0[c].abs_diff(e.0[c])))
            .sum::<u64>();
        outliers += usize::from(worst > 24);
    }
    let pixels = (WIDTH * HEIGHT) as f64;
    let mean = total as f64 / (pixels * 3.0);
    let share = outliers as f64 / pixels;
    assert!(
        mean <= 1.0 && share <= 0.005,
        "{name}: mean difference {mean:.3}/255, {:.2}% of pixels over 24/255",
        share * 100.0
    );
}

/// Share of pixels whose color differs between two images by more than 8/255.
fn changed_share(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let changed = a
        .pixels()
        .zip(b.pixels())
        .filter(|(x, y)| (0..3).any(|c| x.0[c].abs_diff(y.0[c]) > 8))
        .count();
    changed as f64 / a.pixels().len() as f64
}

#[test]
fn valley_renders_as_its_golden_images_and_the_terrain_is_in_the_picture() {
    let dir = tempfile::tempdir().expect("tempdir");
    for preset in ["valley", "valley-physical", "valley-sky"] {
        let world = render(dir.path(), preset, &["--preset", preset]);
        assert_matches(&format!("{preset}-world"), &world);
        // The same clouds without the terrain: the ground rows change, the sky rows with no
        // cloud and no hill stay.
        let clouds = render(
            dir.path(),
            "clouds",
            &["--preset", preset, "--scene", "none"],
        );
        let bottom = |image: &image::RgbaImage| {
            image::imageops::crop_imm(image, 0, HEIGHT * 3 / 4, WIDTH, HEIGHT / 4).to_image()
        };
        let ground_changed = changed_share(&bottom(&world), &bottom(&clouds));
        let top = |image: &image::RgbaImage| {
            image::imageops::crop_imm(image, WIDTH / 2, 0, WIDTH / 2, HEIGHT / 8).to_image()
        };
        let sky_changed = changed_share(&top(&world), &top(&clouds));
        eprintln!(
            "{preset}: the terrain changes {:.0}% of the bottom quarter, {:.0}% of the sky corner",
            ground_changed * 100.0,
            sky_changed * 100.0
        );
        // The sky's clouds hang low over the valley's far end, in front of the hills (measured
        // 89% changed).
        let bound = if preset == "valley-sky" { 0.85 } else { 0.9 };
        assert!(ground_changed > bound, "{preset}: the terrain is missing");
        assert!(
            sky_changed < 0.05,
            "{preset}: the sky changed under the terrain's draw"
        );
    }
}

/// The sky's shadows on the terrain (issue 25): `valley-sky` against the same sky with
/// `shadows.enabled = false`. Where the map puts a shadow the terrain is darker, nowhere
/// brighter. Measured at 160x90: 29.6% of the bottom half darker by more than 8/255, none
/// brighter.
#[test]
fn the_skys_clouds_shadow_the_terrain() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("unshadowed.toml"),
        "extends = \"valley-sky\"\n[shadows]\nenabled = false\n",
    )
    .expect("settings");
    let shadowed = render(dir.path(), "shadowed", &["--preset", "valley-sky"]);
    let unshadowed = render(dir.path(), "unshadowed", &["--settings", "unshadowed.toml"]);
    let (mut darker, mut brighter, mut ground) = (0usize, 0usize, 0usize);
    for (x, y, a) in shadowed.enumerate_pixels() {
        if y < HEIGHT / 2 {
            continue;
        }
        ground += 1;
        let b = unshadowed.get_pixel(x, y);
        let luma = |p: &image::Rgba<u8>| (0..3).map(|c| i32::from(p.0[c])).sum::<i32>() / 3;
        let d = luma(a) - luma(b);
        darker += usize::from(d < -8);
        brighter += usize::from(d > 8);
    }
    let share = darker as f64 / ground as f64;
    eprintln!(
        "{:.1}% of the bottom half darker in the clouds' shadows, {brighter} pixels brighter",
        share * 100.0
    );
    assert!(share > 0.15, "the sky casts {:.1}% shadow", share * 100.0);
    assert!(
        brighter * 200 < ground,
        "{brighter} pixels brighter with the shadows"
    );
}

/// The terrain seen through the same air as the clouds (issue 29): `valley-physical` with the
/// atmosphere, with and without `atmosphere.aerial_perspective`, the terrain reading the
/// renderer's volume through cumulo's shipped `cumulo_aerial_perspective`. Over the bottom
/// quarter (all terrain) the air adds its blue: the terrain bluer and nearer the horizon
/// sky's colour; the sky corner unchanged (its air is in the sky already).
#[test]
fn the_terrain_fades_into_the_same_haze_as_the_clouds() {
    let dir = tempfile::tempdir().expect("tempdir");
    let air =
        "extends = \"valley-physical\"\n[atmosphere]\nenabled = true\nground_height = -14.0\n";
    std::fs::write(dir.path().join("seen.toml"), air).expect("settings");
    std::fs::write(
        dir.path().join("plain.toml"),
        format!("{air}aerial_perspective = false\n"),
    )
    .expect("settings");
    let seen = render(dir.path(), "seen", &["--settings", "seen.toml"]);
    let plain = render(dir.path(), "plain", &["--settings", "plain.toml"]);
    // The horizon's sky: the bright band just above the far end of the valley.
    let mut horizon = [0.0f64; 3];
    let mut samples = 0.0;
    for x in WIDTH * 2 / 5..WIDTH * 3 / 5 {
        let p = plain.get_pixel(x, HEIGHT * 11 / 20);
        for (sum, value) in horizon.iter_mut().zip(p.0) {
            *sum += f64::from(value);
        }
        samples += 1.0;
    }
    let horizon = horizon.map(|h| h / samples);
    let (mut blue, mut nearer, mut count) = (0.0f64, 0.0f64, 0.0f64);
    for y in HEIGHT * 3 / 4..HEIGHT {
        for x in 0..WIDTH {
            let (a, b) = (seen.get_pixel(x, y), plain.get_pixel(x, y));
            blue += f64::from(a.0[2]) - f64::from(b.0[2]);
            let distance = |p: &image::Rgba<u8>| {
                (0..3)
                    .map(|c| (f64::from(p.0[c]) - horizon[c]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            nearer += distance(b) - distance(a);
            count += 1.0;
        }
    }
    let (blue, nearer) = (blue / count, nearer / count);
    let top = |image: &image::RgbaImage| {
        image::imageops::crop_imm(image, WIDTH / 2, 0, WIDTH / 2, HEIGHT / 8).to_image()
    };
    let sky_changed = changed_share(&top(&seen), &top(&plain));
    eprintln!(
        "the terrain through the air: {blue:+.2}/255 bluer, {nearer:+.2}/255 nearer the horizon \
         sky {horizon:.0?}; the sky corner changed {:.1}%",
        sky_changed * 100.0
    );
    // Measured +29.53 and +25.09 (160x90, lavapipe): at least half of each.
    assert!(
        blue > 15.0,
        "the terrain is not seen through the air: {blue:+.2}/255 bluer"
    );
    assert!(
        nearer > 12.0,
        "the air does not bring the terrain toward the haze: {nearer:+.2}"
    );
    assert!(
        sky_changed < 0.01,
        "the sky changed: {:.2}%",
        sky_changed * 100.0
    );
}
