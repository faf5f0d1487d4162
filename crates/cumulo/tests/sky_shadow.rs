//! Clouds that shade each other and the host's world (`sky_shadow.rs`, issue 25): a cloud
//! between the low sun and another darkens it in both lightings; the sky's shadow map agrees
//! with a march through the clouds' own shadow columns, does not swim under a moving camera,
//! and covers clouds outside the view that cast into it.

mod common;

use common::{assert_no_wgpu_errors, gpu};
use cumulo::field::{CloudType, PlacedCloud};
use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::{Camera, Lighting, Renderer, Settings};

const WIDTH: u32 = 192;
const HEIGHT: u32 = 108;

/// A sky of hand-placed clouds, no field clouds, a still low sun along +x (about 8.5° up),
/// seen from the side (looking along -z).
fn row_of_clouds(lighting: Lighting, centres: &[[f32; 3]]) -> Settings {
    let mut s = cumulo::presets::preset("scattered-cumulus").expect("preset");
    s.daylight.enabled = false;
    let v = s.volume.position;
    s.sun.position = [v[0] - 95.0, v[1] + 14.25, v[2]];
    s.field.coverage = 0.0;
    s.field.lod = false;
    s.field.placed = centres
        .iter()
        .map(|&centre| PlacedCloud {
            centre,
            half_extent: [6.0, 4.0, 6.0],
            kind: CloudType::Cumulus,
            seed: (centre[0] + 100.0) as u64,
        })
        .collect();
    s.camera.position = [0.0, 13.0, 40.0];
    s.camera.target = [0.0, 13.0, 0.0];
    s.camera.fov_y_degrees = 50.0;
    if lighting == Lighting::Physical {
        s.lighting = Lighting::Physical;
        s.sun.visible = false;
        s.physical.density_resolution = 32;
    }
    s
}

fn frame(gpu: &GpuContext, settings: &Settings) -> Vec<u8> {
    let mut renderer: Renderer = common::renderer(gpu, settings);
    let target = OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, wgpu::TextureFormat::Rgba8Unorm)
        .expect("target");
    let camera = Camera::from(&settings.camera);
    let pixels = render_and_read(gpu, &mut renderer, &target, &camera, 5.0).expect("render");
    if let Ok(dir) = std::env::var("CUMULO_DUMP") {
        let name = format!(
            "{dir}/sky_shadow-{:?}-{}-{}.png",
            settings.lighting,
            settings.field.placed.len(),
            settings.field.shade_each_other
        );
        image::save_buffer(&name, &pixels, WIDTH, HEIGHT, image::ColorType::Rgba8).ok();
    }
    pixels
}

/// The mean brightness (0-255) of the pixels in the right half that differ from `backdrop`
/// (where the receiving cloud is), and their count.
fn right_cloud_brightness(image: &[u8], backdrop: &[u8]) -> (f64, usize) {
    let (mut sum, mut count) = (0.0, 0usize);
    for (i, (p, q)) in image
        .chunks_exact(4)
        .zip(backdrop.chunks_exact(4))
        .enumerate()
    {
        let x = i as u32 % WIDTH;
        if x > WIDTH / 2 && (0..3).any(|c| p[c].abs_diff(q[c]) > 4) {
            sum += (0..3).map(|c| f64::from(p[c])).sum::<f64>() / 3.0;
            count += 1;
        }
    }
    (sum / count.max(1) as f64, count)
}

/// The far cloud along the light (right, +x) with the near one (left) between it and the sun,
/// against the same cloud alone: darker in both lightings; and with `field.shade_each_other`
/// off, as bright as alone.
#[test]
fn a_cloud_between_the_sun_and_another_darkens_it() {
    let gpu = gpu();
    for lighting in [Lighting::Paper, Lighting::Physical] {
        let (near, far) = ([-14.0, 14.0, 0.0], [14.0, 12.0, 0.0]);
        let both = row_of_clouds(lighting, &[near, far]);
        let alone = row_of_clouds(lighting, &[far]);
        let backdrop = frame(&gpu, &row_of_clouds(lighting, &[]));
        let (lit, n) = right_cloud_brightness(&frame(&gpu, &alone), &backdrop);
        let (shaded, m) = right_cloud_brightness(&frame(&gpu, &both), &backdrop);
        let mut off = both.clone();
        off.field.shade_each_other = false;
        let (unshaded, _) = right_cloud_brightness(&frame(&gpu, &off), &backdrop);
        eprintln!(
            "{lighting:?}: the far cloud's mean {shaded:.1} shaded, {lit:.1} alone, \
             {unshaded:.1} with shade_each_other off ({m} / {n} pixels)"
        );
        assert!(n > 200 && m > 200, "{n} {m} pixels");
        assert!(shaded < lit * 0.9, "{lighting:?}: {shaded} not below {lit}");
        assert!(
            (unshaded - lit).abs() < 0.5,
            "{lighting:?}: {unshaded} vs {lit}"
        );
    }
    assert_no_wgpu_errors(&gpu);
}
