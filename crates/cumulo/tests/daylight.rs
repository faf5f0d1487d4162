//! Time of day (`[daylight]`, issue 13): `paper-fig9` and `paper-fig9-physical` rendered from
//! noon through sunset to night, the sun's azimuth fixed. The frames redden toward the horizon,
//! a night frame is neither black nor as bright as the day, and the cloud stays visible against
//! the night sky.

mod common;

use common::{assert_no_wgpu_errors, gpu, render};
use cumulo::{Lighting, Settings};

const WIDTH: u32 = 160;
const HEIGHT: u32 = 90;

fn at(lighting: Lighting, elevation: f32) -> Settings {
    let name = match lighting {
        Lighting::Paper => "paper-fig9",
        Lighting::Physical => "paper-fig9-physical",
    };
    let mut settings = common::octaves(cumulo::presets::preset(name).expect("preset"));
    settings.daylight.enabled = true;
    settings.daylight.azimuth_degrees = 200.0;
    settings.daylight.elevation_degrees = elevation;
    settings
}

/// Mean red, green, blue (0-255) of the pixels where the frame differs from its corner (the
/// sky there), and of the whole frame.
fn means(pixels: &[u8]) -> ([f64; 3], [f64; 3], usize) {
    let sky = &pixels[..3];
    let (mut cloud, mut all, mut count) = ([0.0f64; 3], [0.0f64; 3], 0usize);
    for p in pixels.chunks_exact(4) {
        let differs = (0..3).any(|c| p[c].abs_diff(sky[c]) > 12);
        for c in 0..3 {
            all[c] += f64::from(p[c]);
            if differs {
                cloud[c] += f64::from(p[c]);
            }
        }
        count += usize::from(differs);
    }
    let n = (pixels.len() / 4) as f64;
    (
        cloud.map(|v| v / count.max(1) as f64),
        all.map(|v| v / n),
        count,
    )
}

#[test]
fn clouds_redden_toward_sunset_and_the_night_is_not_black() {
    let gpu = gpu();
    for lighting in [Lighting::Paper, Lighting::Physical] {
        let mut redness = Vec::new();
        let mut brightness = Vec::new();
        for elevation in [60.0, 30.0, 15.0, 6.0, 2.0, -20.0] {
            let settings = at(lighting, elevation);
            let mut renderer = common::renderer(&gpu, &settings);
            let pixels = render(&gpu, &mut renderer, &settings, WIDTH, HEIGHT, 0.0);
            let (cloud, all, count) = means(&pixels);
            eprintln!(
                "{lighting:?} at {elevation}°: cloud {cloud:.1?} over {count} pixels, frame \
                 {all:.1?}"
            );
            assert!(
                count > 500,
                "{lighting:?} at {elevation}°: the cloud is not seen ({count} pixels)"
            );
            if elevation >= 2.0 {
                redness.push(cloud[0] / cloud[2].max(1.0));
            }
            brightness.push(all.iter().sum::<f64>() / 3.0);
        }
        assert_no_wgpu_errors(&gpu);
        for pair in redness.windows(2) {
            assert!(
                pair[1] >= pair[0] - 0.01,
                "{lighting:?}: the cloud did not redden toward the horizon: {redness:.3?}"
            );
        }
        assert!(
            redness[redness.len() - 1] > 1.15 * redness[0],
            "{lighting:?}: no sunset colour: {redness:.3?}"
        );
        let (day, night) = (brightness[0], brightness[brightness.len() - 1]);
        assert!(
            night > 10.0 && night < 0.8 * day,
            "{lighting:?}: night {night:.1}, day {day:.1} (0-255)"
        );
    }
}

/// Without `[daylight]` nothing changes: the same frame as the preset as shipped.
#[test]
fn daylight_off_keeps_the_settings_own_sun_and_sky() {
    let gpu = gpu();
    let shipped = cumulo::presets::preset("paper-fig9").expect("preset");
    let mut off = shipped.clone();
    off.daylight.elevation_degrees = -20.0;
    let mut a = common::renderer(&gpu, &shipped);
    let mut b = common::renderer(&gpu, &off);
    let first = render(&gpu, &mut a, &shipped, WIDTH, HEIGHT, 0.0);
    let second = render(&gpu, &mut b, &off, WIDTH, HEIGHT, 0.0);
    assert_eq!(first, second);
    assert_eq!(b.settings(), &off, "the settings are kept as set");
    assert_eq!(b.effective_settings().sun.position, shipped.sun.position);
}
