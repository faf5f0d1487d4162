//! Clouds that shade each other and the host's world (`sky_shadow.rs`, issue 25): a cloud
//! between the low sun and another darkens it in both lightings; the sky's shadow map agrees
//! with a march through the clouds' own shadow columns, does not swim under a moving camera,
//! and covers clouds outside the view that cast into it.

mod common;

use common::{assert_no_wgpu_errors, gpu};
use cumulo::field::{CloudType, PlacedCloud};
use cumulo::grid::ExtinctionGrid;
use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::{Camera, Lighting, Renderer, Settings};
use glam::Vec3;

const WIDTH: u32 = 192;
const HEIGHT: u32 = 108;

/// A sky of hand-placed clouds, no field clouds, a still low sun along +x (about 8.5° up),
/// seen from the side (looking along -z).
fn row_of_clouds(lighting: Lighting, centres: &[[f32; 3]]) -> Settings {
    let mut s = cumulo::presets::preset("scattered-cumulus").expect("preset");
    // The settings' own sun and sky (physical lighting's two colours), not the time of day's
    // or the atmosphere's: the bounds below were measured under them.
    s.daylight.enabled = false;
    s.atmosphere.enabled = false;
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
    s.lighting = lighting;
    if lighting == Lighting::Physical {
        s.sun.visible = false;
    }
    common::octaves(s)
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
/// against the same cloud alone: darker in both lightings, by the measured share within a
/// stated margin (paper 0.80 of alone: its cone trace times the near cloud's diffuse
/// transmittance over the `noise.min_color` floor; physical 0.925: the sky's light and the
/// scattering orders through the near cloud stay; the
/// path tracer's amount is checked in tests/physical.rs); and with `field.shade_each_other`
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
        let ratio = shaded / lit;
        let (low, high) = match lighting {
            Lighting::Paper => (0.7, 0.88),
            Lighting::Physical => (0.8, 0.96),
        };
        assert!(
            ratio > low && ratio < high,
            "{lighting:?}: the shaded cloud at {ratio:.3} of alone, not in ({low}, {high})"
        );
        assert!(
            (unshaded - lit).abs() < 0.5,
            "{lighting:?}: {unshaded} vs {lit}"
        );
    }
    assert_no_wgpu_errors(&gpu);
}

/// The sky's shadow map read back (its columns, texels per side and matrix).
fn sky_map(gpu: &GpuContext, renderer: &Renderer) -> (Vec<[f32; 4]>, u32, glam::Mat4) {
    let shadow = renderer
        .cloud_shadow()
        .expect("a sky with shadows.enabled has a map");
    let texels = bytemuck::cast_slice::<u8, f32>(&gpu.read_texture(shadow.texture, 0))
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect();
    (texels, shadow.texture.width(), shadow.map_from_world)
}

/// Points of the ground (y = 0) on a square grid of `n`² over `half` units around `centre`.
fn ground_grid(centre: Vec3, half: f32, n: usize) -> Vec<Vec3> {
    (0..n * n)
        .map(|i| {
            let (ix, iz) = ((i % n) as f32, (i / n) as f32);
            let step = 2.0 * half / (n - 1) as f32;
            Vec3::new(
                centre.x - half + ix * step,
                0.0,
                centre.z - half + iz * step,
            )
        })
        .collect()
}

/// The shadow's centre: the (1 - T)-weighted mean of the points (x, z).
fn shadow_centre(points: &[Vec3], transmittance: &[f32]) -> glam::Vec2 {
    let (mut sum, mut weight) = (glam::Vec2::ZERO, 0.0);
    for (p, t) in points.iter().zip(transmittance) {
        sum += glam::Vec2::new(p.x, p.z) * (1.0 - t);
        weight += 1.0 - t;
    }
    sum / weight.max(1e-6)
}

/// The transmittance toward the sun through every cloud the renderer's last frame prepared,
/// marched on the CPU through their soft bodies (paper lighting's volume at mip level 1, its
/// "inside" times `shadows.paper_extinction`, as the GPU holds it).
fn paper_march(gpu: &GpuContext, renderer: &Renderer) -> impl Fn(Vec3) -> f32 {
    let settings = renderer.effective_settings();
    let toward_sun = -cumulo::scene::LightCamera::new(settings).direction;
    let k = settings.shadows.paper_extinction;
    let grids: Vec<ExtinctionGrid> = renderer
        .prepared_clouds()
        .iter()
        .map(|c| {
            let texels = gpu.read_texture(c.volume, 1);
            let dim = c.volume.width() >> 1;
            ExtinctionGrid::from_rgba8_channel(dim, c.bounds_min, c.bounds_max, &texels, 1, k)
                .expect("volume")
        })
        .collect();
    move |p| {
        let tau: f32 = grids
            .iter()
            .map(|g| g.optical_depth_along(p, toward_sun, 0.1))
            .sum();
        (-tau).exp()
    }
}

/// The sky's shadow map over scattered-cumulus agrees with a march through every cloud the
/// frame prepared, and follows the eye in whole texels: as the camera slides by fractions of a
/// texel (fixed sun, fixed time, no levels of detail), the shadow on a fixed patch of ground
/// stays put. Measured: the transmittance at fixed points of the ground every frame sees and
/// the shadow's centre, each frame against the first.
#[test]
fn the_sky_shadow_does_not_swim_as_the_camera_moves() {
    let gpu = gpu();
    let mut settings = cumulo::presets::preset("scattered-cumulus").expect("preset");
    settings.lighting = Lighting::Paper;
    settings.field.lod = false;
    let mut renderer = common::renderer(&gpu, &settings);
    let target =
        OffscreenTarget::new(&gpu.device, 64, 36, wgpu::TextureFormat::Rgba8Unorm).expect("target");
    let base = Camera::from(&settings.camera);
    let slide = |step: usize| Vec3::new(0.37, 0.0, -0.23) * step as f32;
    // The ground in view of every frame: a cloud whose shadow falls only outside the view is
    // not prepared (nothing there is drawn), so out of view a shadow may come and go.
    let seen = |p: Vec3| {
        (0..8).all(|step| {
            let mut camera = base;
            camera.position += slide(step);
            camera.target += slide(step);
            let clip = cumulo::view::CameraMatrices::from_camera(&camera, 64.0 / 36.0)
                .clip_from_world()
                * p.extend(1.0);
            clip.w > 0.0 && clip.x.abs() < clip.w && clip.y.abs() < clip.w
        })
    };
    let points: Vec<Vec3> = ground_grid(base.position, 40.0, 48)
        .into_iter()
        .filter(|&p| seen(p))
        .collect();
    let texel = 2.0 * settings.field.area * std::f32::consts::FRAC_1_SQRT_2
        / settings.field.shadow_resolution as f32;
    let (mut first, mut worst_change, mut worst_shift, mut shadowed) = (None, 0.0f32, 0.0f32, 0);
    let mut march_error = 0.0f32;
    for step in 0..8 {
        let mut camera = base;
        camera.position += slide(step);
        camera.target += slide(step);
        render_and_read(&gpu, &mut renderer, &target, &camera, 100.0).expect("render");
        let (texels, size, map_from_world) = sky_map(&gpu, &renderer);
        let t: Vec<f32> = points
            .iter()
            .map(|p| cumulo::shadow::transmittance(&texels, size, map_from_world, *p))
            .collect();
        let centre = shadow_centre(&points, &t);
        let Some((t0, c0)) = &first else {
            shadowed = t.iter().filter(|&&x| x < 0.9).count();
            // The whole sky's map against a march through every prepared cloud's soft body.
            let march = paper_march(&gpu, &renderer);
            let (mut sum, mut count) = (0.0f32, 0usize);
            for (p, on_map) in points.iter().zip(&t) {
                let marched = march(*p);
                if marched.min(*on_map) < 0.99 {
                    sum += (marched - on_map).abs();
                    count += 1;
                }
            }
            march_error = sum / count.max(1) as f32;
            first = Some((t, centre));
            continue;
        };
        let (mut sum, mut count) = (0.0f32, 0usize);
        for (a, b) in t.iter().zip(t0) {
            if a.min(*b) < 0.99 {
                sum += (a - b).abs();
                count += 1;
            }
        }
        worst_change = worst_change.max(sum / count.max(1) as f32);
        worst_shift = worst_shift.max((centre - *c0).length());
    }
    eprintln!(
        "the sky's map {march_error:.4} from the march over the points in either shadow; over \
         7 slides of 0.44 units ({texel:.2}-unit texels): the transmittance of the {shadowed} \
         shadowed points changed by at most {worst_change:.5} on average, the shadow's centre \
         by {worst_shift:.4} units"
    );
    assert!(shadowed > 50, "only {shadowed} shadowed ground points");
    // Measured 0.033 with 0.55-unit texels (0.016 over every point).
    assert!(
        march_error < 0.05,
        "the map is {march_error} from the march"
    );
    assert!(worst_change < 0.002, "the shadow swims: {worst_change}");
    assert!(
        worst_shift < 0.01,
        "the shadow's centre moved {worst_shift}"
    );
    assert_no_wgpu_errors(&gpu);
}

/// A camera looking down and away from the sun sees ground in the shadows of clouds behind
/// and above it, out of its view: those clouds are prepared for the frame (counted in
/// `casters`, not drawn), and the sky's map holds their shadows where a march through their
/// grids puts them.
#[test]
fn clouds_out_of_view_cast_their_shadows_into_it() {
    let gpu = gpu();
    let mut settings =
        common::octaves(cumulo::presets::preset("scattered-cumulus").expect("preset"));
    let effective = cumulo::daylight::apply(&settings);
    let toward_sun = -cumulo::scene::LightCamera::new(&effective).direction;
    let away = glam::Vec3::new(-toward_sun.x, 0.0, -toward_sun.z).normalize();
    let eye = Vec3::new(0.0, 2.0, 0.0);
    settings.camera.position = eye.into();
    settings.camera.target = (eye + away * 10.0 - Vec3::Y * 4.0).into();
    let mut renderer = common::renderer(&gpu, &settings);
    let target =
        OffscreenTarget::new(&gpu.device, 96, 54, wgpu::TextureFormat::Rgba8Unorm).expect("target");
    let camera = Camera::from(&settings.camera);
    render_and_read(&gpu, &mut renderer, &target, &camera, 100.0).expect("render");
    let stats = renderer.cloudscape().expect("a sky").stats();
    let (texels, size, map_from_world) = sky_map(&gpu, &renderer);
    let matrices = cumulo::view::CameraMatrices::from_camera(&camera, 96.0 / 54.0);
    let clip_from_world = matrices.clip_from_world();
    // The ground the camera sees.
    let visible: Vec<Vec3> = ground_grid(eye + away * 20.0, 20.0, 60)
        .into_iter()
        .filter(|p| {
            let c = clip_from_world * p.extend(1.0);
            c.w > 0.0 && c.x.abs() < c.w && c.y.abs() < c.w
        })
        .collect();
    // Marches through the drawn clouds' grids, and through the casters' (measured: 710 of
    // 2671 visible points in the casters' shadows alone, the map 0.031 from the march there).
    let (mut drawn, mut casters) = (Vec::new(), Vec::new());
    for cloud in renderer.prepared_clouds() {
        let density = cloud.density.expect("physical grids");
        let grid = ExtinctionGrid::from_r16_bytes(
            density.width(),
            cloud.bounds_min,
            cloud.bounds_max,
            &gpu.read_texture(density, 0),
        )
        .expect("grid");
        if cloud.drawn {
            drawn.push(grid);
        } else {
            casters.push(grid);
        }
    }
    let tau = |grids: &[ExtinctionGrid], p: Vec3| -> f32 {
        grids
            .iter()
            .map(|g| g.optical_depth_along(p, toward_sun, 0.1))
            .sum()
    };
    let (mut by_casters, mut error) = (0usize, 0.0f32);
    for p in &visible {
        let from_casters = (-tau(&casters, *p)).exp();
        let from_drawn = (-tau(&drawn, *p)).exp();
        if from_casters < 0.5 && from_drawn > 0.99 {
            by_casters += 1;
            let on_map = cumulo::shadow::transmittance(&texels, size, map_from_world, *p);
            error += (on_map - from_casters).abs();
        }
    }
    let mean = error / by_casters.max(1) as f32;
    eprintln!(
        "{} clouds drawn, {} out of view casting into it; of {} visible ground points, \
         {by_casters} lie in the casters' shadows alone, where the map is {mean:.3} from the march",
        stats.drawn,
        stats.casters,
        visible.len()
    );
    assert!(stats.casters > 0, "{stats:?}");
    assert!(
        by_casters > 20,
        "{by_casters} points in the casters' shadows"
    );
    assert!(mean < 0.1, "the map misses the casters' shadows: {mean}");
    assert_no_wgpu_errors(&gpu);
}
