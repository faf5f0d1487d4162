//! A sky of many clouds (`[field]`, `cloudscape.rs`, issue 13), drawn through the same
//! `Renderer` as one cloud: determinism, culling (counted, and proved by the image), the image
//! change at a level-of-detail switch, the frame-to-frame change over an hour of the life
//! cycle, the pool's cap, and bad input.

mod common;

use common::{assert_no_wgpu_errors, cloud_pixels, cloud_pixels_of_either, gpu, masked_difference};
use cumulo::cloudscape::{frustum_planes, half_box, lod_of};
use cumulo::field::{CloudType, FieldCloud, PlacedCloud};
use cumulo::headless::{render_and_read, render_frame_and_read, GpuContext, OffscreenTarget};
use cumulo::view::CameraMatrices;
use cumulo::{Camera, CloudscapeStats, Lighting, Renderer, Settings};
use glam::Vec3;

const WIDTH: u32 = 160;
const HEIGHT: u32 = 90;
/// The hour's consecutive frames over the clouds' pixels: the largest mean change (measured
/// 0.888/255 on lavapipe) and the largest in a 16x16 window (1.208/255). The margins, +0.3 and
/// +0.8, are a third and two thirds of the measured values: an 8-bit frame's rounding on another
/// driver, not a cloud that jumps (a billboard reseeded: over 3/255 over the whole frame).
const HOUR_CHANGE: f64 = 1.2;
const HOUR_WINDOW: f64 = 2.0;

/// `scattered-cumulus` re-voxelizing every cloud every frame (the preset keeps what moved by
/// less than a quarter of a voxel), so that a frame depends on its settings and time alone;
/// the tests of the keeping set it themselves.
fn sky(lighting: Lighting) -> Settings {
    let mut settings = cumulo::presets::preset("scattered-cumulus").expect("preset");
    settings.performance.revoxelize_voxels = 0.0;
    settings.performance.grids_per_frame = 0;
    settings.lighting = lighting;
    if lighting == Lighting::Physical {
        settings.sun.visible = false;
    }
    common::octaves(settings)
}

/// Renders `camera` at `time` into a new RGBA8 target; the pixels and the cloudscape's stats.
fn frame(
    gpu: &GpuContext,
    renderer: &mut Renderer,
    camera: &Camera,
    time: f32,
) -> (Vec<u8>, CloudscapeStats) {
    frame_sized(gpu, renderer, camera, time, (WIDTH, HEIGHT))
}

fn frame_sized(
    gpu: &GpuContext,
    renderer: &mut Renderer,
    camera: &Camera,
    time: f32,
    (width, height): (u32, u32),
) -> (Vec<u8>, CloudscapeStats) {
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let target = OffscreenTarget::new(&gpu.device, width, height, format).expect("target");
    let pixels = render_and_read(gpu, renderer, &target, camera, time).expect("render");
    let stats = renderer
        .cloudscape()
        .expect("field.enabled makes a cloudscape")
        .stats();
    (pixels, stats)
}

/// Mean absolute difference of two RGBA8 images' colour channels (0-255) over the pixels
/// `mask` selects, and the count of them.
fn mean_difference(a: &[u8], b: &[u8], mask: impl Fn(usize) -> bool) -> (f64, usize) {
    let (mut sum, mut count) = (0.0, 0usize);
    for (i, (p, q)) in a.chunks_exact(4).zip(b.chunks_exact(4)).enumerate() {
        if mask(i) {
            sum += (0..3).map(|c| f64::from(p[c].abs_diff(q[c]))).sum::<f64>() / 3.0;
            count += 1;
        }
    }
    (sum / count.max(1) as f64, count)
}

/// The settings with no field clouds and these hand-placed ones.
fn placed(mut settings: Settings, clouds: Vec<PlacedCloud>) -> Settings {
    settings.field.coverage = 0.0;
    settings.field.placed = clouds;
    settings
}

#[test]
fn the_same_settings_and_time_give_the_same_image() {
    let gpu = gpu();
    for lighting in [Lighting::Paper, Lighting::Physical] {
        let settings = sky(lighting);
        let camera = Camera::from(&settings.camera);
        let mut first = common::renderer(&gpu, &settings);
        let (a, stats) = frame(&gpu, &mut first, &camera, 300.0);
        assert!(stats.drawn > 10, "{stats:?}");
        let mut second = common::renderer(&gpu, &settings);
        let (b, _) = frame(&gpu, &mut second, &camera, 300.0);
        assert!(a == b, "{lighting:?}: two renderers drew different frames");
        // The same renderer drawing the time again, after another time, is the same too.
        let (later, _) = frame(&gpu, &mut first, &camera, 360.0);
        let (again, _) = frame(&gpu, &mut first, &camera, 300.0);
        assert!(
            a == again,
            "{lighting:?}: the frame depends on what was drawn before"
        );
        let mut fresh = common::renderer(&gpu, &settings);
        let (fresh_later, _) = frame(&gpu, &mut fresh, &camera, 360.0);
        assert!(
            later == fresh_later,
            "{lighting:?}: a renderer that drew another time first drew a different frame"
        );
        let (changed, _) = mean_difference(&a, &later, |_| true);
        assert!(
            changed > 0.05,
            "{lighting:?}: a minute later changed nothing"
        );
        let mut other_seed = settings.clone();
        other_seed.field.seed += 1;
        let mut third = common::renderer(&gpu, &other_seed);
        let (c, _) = frame(&gpu, &mut third, &camera, 300.0);
        assert!(a != c, "{lighting:?}: another seed drew the same sky");
    }
    assert_no_wgpu_errors(&gpu);
}

/// One cloud ahead, one behind the camera, one whose centre lies just beyond the frustum's
/// right edge with its box across it: the one behind is counted as culled and is neither
/// voxelized nor drawn (the frame without it is the same to the bit); the one across the edge
/// is drawn (the right columns change).
#[test]
fn clouds_outside_the_frustum_are_culled_and_ones_across_its_edge_drawn() {
    let gpu = gpu();
    for lighting in [Lighting::Paper, Lighting::Physical] {
        let base = sky(lighting);
        let camera = Camera::from(&base.camera);
        let matrices = CameraMatrices::from_camera(&camera, WIDTH as f32 / HEIGHT as f32);
        let eye = camera.position;
        let forward = (camera.target - eye).normalize();
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        let depth = 40.0;
        let tan_y = (camera.fov_y_radians * 0.5).tan();
        let tan_x = tan_y * WIDTH as f32 / HEIGHT as f32;
        let cloud = |centre: Vec3| PlacedCloud {
            centre: centre.into(),
            half_extent: [4.0, 3.0, 4.0],
            kind: CloudType::Cumulus,
            seed: 3,
        };
        let ahead = cloud(eye + forward * depth - right * 8.0);
        let behind = cloud(eye - forward * depth);
        // 2.5 units beyond the edge: since the cumulus have flat bases, 3 left only 7 of its
        // pixels in the last columns.
        let across = cloud(eye + forward * depth + right * (depth * tan_x + 2.5) + up * 2.0);
        // The test's premise: the centre outside, its bounding sphere across the edge.
        let planes = frustum_planes(&matrices.clip_from_world());
        let inside = |p: Vec3| planes.iter().all(|pl| pl.truncate().dot(p) + pl.w >= 0.0);
        assert!(!inside(Vec3::from(across.centre)));
        let as_field = |c: &PlacedCloud| FieldCloud {
            id: (0, 0),
            kind: c.kind,
            centre: Vec3::from(c.centre),
            half_extent: Vec3::from(c.half_extent),
            growth: 1.0,
            density: 1.0,
            extinction: None,
            base: None,
            seed: c.seed,
        };
        let radius = half_box(&as_field(&across)).length();
        assert!(cumulo::cloudscape::sphere_in_frustum(
            &planes,
            Vec3::from(across.centre),
            radius
        ));

        let all = placed(
            base.clone(),
            vec![ahead.clone(), behind.clone(), across.clone()],
        );
        let mut renderer = common::renderer(&gpu, &all);
        let (image, stats) = frame(&gpu, &mut renderer, &camera, 10.0);
        assert_eq!(stats.clouds, 3, "{stats:?}");
        assert_eq!(stats.culled, 1, "{lighting:?}: {stats:?}");
        assert_eq!(stats.drawn, 2, "{lighting:?}: {stats:?}");
        assert_eq!(stats.voxelized, 2, "{lighting:?}: {stats:?}");

        let without_behind = placed(base.clone(), vec![ahead.clone(), across.clone()]);
        renderer
            .set_settings(&gpu.device, &gpu.queue, &without_behind)
            .expect("settings");
        let (same, _) = frame(&gpu, &mut renderer, &camera, 10.0);
        assert!(
            image == same,
            "{lighting:?}: the culled cloud changed the frame"
        );

        let clear = placed(base.clone(), Vec::new());
        renderer
            .set_settings(&gpu.device, &gpu.queue, &clear)
            .expect("settings");
        let (backdrop, none) = frame(&gpu, &mut renderer, &camera, 10.0);
        assert_eq!(none.drawn, 0);
        let mask = cloud_pixels(&image, &backdrop);
        let right_columns = mask
            .iter()
            .enumerate()
            .filter(|&(i, &m)| m && (i as u32 % WIDTH) >= WIDTH - 4)
            .count();
        let total = mask.iter().filter(|&&m| m).count();
        eprintln!("{lighting:?}: {total} cloud pixels, {right_columns} in the right 4 columns");
        assert!(
            right_columns > 8,
            "{lighting:?}: the cloud across the edge was not drawn ({right_columns})"
        );
        let only_across = placed(base.clone(), vec![across.clone()]);
        renderer
            .set_settings(&gpu.device, &gpu.queue, &only_across)
            .expect("settings");
        let (edge, edge_stats) = frame(&gpu, &mut renderer, &camera, 10.0);
        assert_eq!(edge_stats.drawn, 1);
        let edge_pixels = cloud_pixels(&edge, &backdrop)
            .iter()
            .filter(|&&m| m)
            .count();
        assert!(
            edge_pixels > 8 && edge_pixels < total,
            "{edge_pixels} of {total}"
        );
    }
    assert_no_wgpu_errors(&gpu);
}

/// The distance at which `lod_of` changes from `level` to `level + 1` for this camera, found
/// by bisection.
fn switch_depth(camera: &Camera, half: f32, settings: &Settings, level: u32) -> f32 {
    let (width, height) = LOD_SIZE;
    let matrices = CameraMatrices::from_camera(camera, width as f32 / height as f32);
    let forward = (camera.target - camera.position).normalize();
    let lod = |d: f32| {
        lod_of(
            &matrices,
            height,
            camera.position + forward * d,
            half,
            settings.volume.resolution,
            settings.field.lod_voxel_pixels,
        )
    };
    let (mut near, mut far) = (1.0f32, 1e4f32);
    assert!(lod(near) <= level && lod(far) > level);
    for _ in 0..60 {
        let mid = 0.5 * (near + far);
        if lod(mid) <= level {
            near = mid;
        } else {
            far = mid;
        }
    }
    0.5 * (near + far)
}

/// The size of the level-of-detail test's frames. At a switch a cloud is as many pixels wide
/// as its volume has voxels at the coarser level (16 here, about 75 pixels of cloud), whatever
/// the frame's size.
const LOD_SIZE: (u32, u32) = (WIDTH, HEIGHT);

/// One cloud seen from just before and just after the distance where it changes level: the
/// change over the cloud's pixels is at most a bound more than the change the same camera move
/// makes without levels.
#[test]
fn an_lod_switch_changes_the_image_by_little() {
    let gpu = gpu();
    for (lighting, resolution) in [
        (Lighting::Paper, 32),
        (Lighting::Paper, 64),
        (Lighting::Physical, 32),
    ] {
        let mut base = sky(lighting);
        base.volume.resolution = resolution;
        let cloud = PlacedCloud {
            centre: [0.0, 15.0, 0.0],
            half_extent: [4.5, 3.5, 4.5],
            kind: CloudType::Cumulus,
            seed: 11,
        };
        let half = half_box(&FieldCloud {
            id: (0, 0),
            kind: cloud.kind,
            centre: Vec3::from(cloud.centre),
            half_extent: Vec3::from(cloud.half_extent),
            growth: 1.0,
            density: 1.0,
            extinction: None,
            base: None,
            seed: 1,
        })
        .max_element();
        let settings = placed(base.clone(), vec![cloud.clone()]);
        let look = Vec3::new(0.6, -0.15, 0.8).normalize();
        let camera_at = |d: f32| {
            let mut camera = Camera::from(&settings.camera);
            camera.target = Vec3::from(cloud.centre);
            camera.position = camera.target - look * d;
            camera
        };
        let mut renderer = common::renderer(&gpu, &settings);
        let mut without_levels = settings.clone();
        without_levels.field.lod = false;
        let mut full = common::renderer(&gpu, &without_levels);
        let clear = placed(base.clone(), Vec::new());
        let mut backdrop_renderer = common::renderer(&gpu, &clear);
        let levels = (settings.volume.resolution / cumulo::cloudscape::MIN_LOD_RESOLUTION).ilog2();
        assert!(levels >= 1);
        for level in 0..levels {
            let d = switch_depth(&camera_at(100.0), half, &settings, level);
            let (before, after) = (camera_at(d * 0.995), camera_at(d * 1.005));
            let (a, sa) = frame_sized(&gpu, &mut renderer, &before, 10.0, LOD_SIZE);
            let (b, sb) = frame_sized(&gpu, &mut renderer, &after, 10.0, LOD_SIZE);
            assert_eq!(sa.per_lod[level as usize], 1, "{sa:?}");
            assert_eq!(sb.per_lod[level as usize + 1], 1, "{sb:?}");
            let (fa, _) = frame_sized(&gpu, &mut full, &before, 10.0, LOD_SIZE);
            let (fb, _) = frame_sized(&gpu, &mut full, &after, 10.0, LOD_SIZE);
            let (backdrop, _) = frame_sized(&gpu, &mut backdrop_renderer, &before, 10.0, LOD_SIZE);
            let mask = cloud_pixels(&a, &backdrop);
            let (switch, pixels) = mean_difference(&a, &b, |i| mask[i]);
            let (moved, _) = mean_difference(&fa, &fb, |i| mask[i]);
            let (from_full, _) = mean_difference(&b, &fb, |i| mask[i]);
            eprintln!(
                "{lighting:?} {resolution}³ level {level} -> {}: at {d:.1} units, {pixels} cloud pixels, \
                 mean change {switch:.2}/255 (the camera move alone {moved:.2}/255; \
                 level {} against level 0: {from_full:.2}/255)",
                level + 1,
                level + 1
            );
            assert!(pixels > 40, "{pixels}");
            // Measured on lavapipe: the switch changes the cloud by 4.64, 3.56, 5.38 and
            // 4.01/255 where the same camera move without levels changes it by 1.38, 1.28, 1.26
            // and 0.56: the switch's own part is at most 4.12/255. Bound: the move's change
            // plus 5 (that part and a fifth).
            assert!(
                switch <= moved + 5.0,
                "{lighting:?}: the switch to level {} changed the cloud by {switch:.2}/255, the \
                 camera move alone by {moved:.2}",
                level + 1
            );
        }
    }
    assert_no_wgpu_errors(&gpu);
}

/// Twelve moments of an hour, each drawn with the frame 1/30 s later: consecutive frames
/// differ by little over the clouds' pixels (the clouds grow, drift and fade smoothly), in the
/// mean and in the worst 16x16 window, with the preset's clouds gathered into groups as shipped
/// (more clouds in a view toward a group: none may pop in or out at the cap). With the field
/// even (`gathering = 0`), the share of the frame under cloud stays near the hour's mean (the
/// field keeps its coverage; gathered, a group drifting through the view moves it by design).
#[test]
fn over_an_hour_consecutive_frames_change_by_little_and_the_cover_holds() {
    let gpu = gpu();
    let settings = sky(Lighting::Paper);
    assert!(settings.field.weather.gathering > 0.0, "the preset gathers");
    let camera = Camera::from(&settings.camera);
    let mut renderer = common::renderer(&gpu, &settings);
    // The even field as this check measured it before the preset gathered (seed 7).
    let mut even = settings.clone();
    even.field.weather.gathering = 0.0;
    even.field.seed = 7;
    let mut even_renderer = common::renderer(&gpu, &even);
    let clear = placed(settings.clone(), Vec::new());
    let mut backdrop_renderer = common::renderer(&gpu, &clear);
    let (backdrop, _) = frame(&gpu, &mut backdrop_renderer, &camera, 0.0);
    let (mut worst, mut worst_window, mut worst_whole) = (0.0f64, 0.0f64, 0.0f64);
    let mut shares = Vec::new();
    let mut most_capped = 0;
    for step in 0..12 {
        let t = step as f32 * 300.0;
        let (a, stats) = frame(&gpu, &mut renderer, &camera, t);
        let (b, _) = frame(&gpu, &mut renderer, &camera, t + 1.0 / 30.0);
        most_capped = most_capped.max(stats.capped);
        let either = cloud_pixels_of_either(&a, &b, &backdrop);
        let change = masked_difference(&a, &b, WIDTH, &either);
        // The whole frame's mean, as this test measured before issue 26: printed to compare.
        worst_whole = worst_whole.max(mean_difference(&a, &b, |_| true).0);
        worst = worst.max(change.mean);
        worst_window = worst_window.max(change.worst_window);
        let (spread, _) = frame(&gpu, &mut even_renderer, &camera, t);
        let mask = cloud_pixels(&spread, &backdrop);
        shares.push(mask.iter().filter(|&&m| m).count() as f64 / mask.len() as f64);
    }
    eprintln!("at most {most_capped} clouds in view beyond field.max_visible");
    let mean = shares.iter().sum::<f64>() / shares.len() as f64;
    eprintln!(
        "over the clouds' pixels: worst consecutive change {worst:.3}/255, worst window \
         {worst_window:.3}/255 (the whole frame's worst {worst_whole:.3}); cloud share {mean:.3} \
         ({shares:.3?})"
    );
    assert!(
        worst < HOUR_CHANGE && worst_window < HOUR_WINDOW,
        "consecutive frames changed by {worst:.3}/255 over the clouds (allowed {HOUR_CHANGE}), \
         {worst_window:.3}/255 in a window (allowed {HOUR_WINDOW})"
    );
    assert!(mean > 0.02, "no clouds in view ({mean})");
    for share in &shares {
        assert!(
            (share - mean).abs() < 0.5 * mean,
            "the cover moved from the mean {mean:.3} to {share:.3}"
        );
    }
    assert_no_wgpu_errors(&gpu);
}

#[test]
fn max_visible_caps_the_clouds_drawn_largest_first() {
    let gpu = gpu();
    let mut settings = sky(Lighting::Paper);
    let camera = Camera::from(&settings.camera);
    let mut renderer = common::renderer(&gpu, &settings);
    let (all_image, all) = frame(&gpu, &mut renderer, &camera, 100.0);
    let clear = placed(settings.clone(), Vec::new());
    let mut backdrop_renderer = common::renderer(&gpu, &clear);
    let (backdrop, _) = frame(&gpu, &mut backdrop_renderer, &camera, 100.0);
    settings.field.max_visible = 5;
    renderer
        .set_settings(&gpu.device, &gpu.queue, &settings)
        .expect("settings");
    let (capped_image, capped) = frame(&gpu, &mut renderer, &camera, 100.0);
    // The five covering the most pixels are kept.
    let covered = |image: &[u8]| {
        cloud_pixels(image, &backdrop)
            .iter()
            .filter(|&&m| m)
            .count()
    };
    let (all_pixels, capped_pixels) = (covered(&all_image), covered(&capped_image));
    eprintln!("{all_pixels} cloud pixels with every cloud, {capped_pixels} with the nearest 5");
    assert!(
        capped_pixels * 3 > all_pixels,
        "the five drawn cover {capped_pixels} of {all_pixels} pixels: not the largest"
    );
    assert_eq!(capped.drawn, 5, "{capped:?}");
    assert_eq!(capped.capped, all.drawn - 5, "{all:?} {capped:?}");
    assert_eq!(capped.culled, all.culled);
    assert!(capped.slots <= all.slots);
    assert_no_wgpu_errors(&gpu);
}

#[test]
fn bad_field_values_are_refused_by_name() {
    let gpu = gpu();
    type Edit = fn(&mut Settings);
    let cases: [(&str, Edit); 9] = [
        ("field.coverage", |s| s.field.coverage = 1.5),
        ("field.coverage", |s| s.field.coverage = -0.1),
        ("field.max_visible", |s| s.field.max_visible = 10_000),
        ("field.area", |s| s.field.area = 1e6),
        ("field.cell", |s| {
            s.field.area = 10_000.0;
            s.field.cell = 20.0;
        }),
        ("field.wind[0]", |s| s.field.wind[0] = f32::INFINITY),
        // The sky's shadow map too large, or too small to hold a cloud's shadow.
        ("field.shadow_resolution", |s| {
            s.field.shadow_resolution = 8192
        }),
        ("field.shadow_resolution", |s| s.field.shadow_resolution = 8),
        ("daylight.latitude_degrees", |s| {
            s.daylight.latitude_degrees = 95.0
        }),
    ];
    for (key, edit) in cases {
        let mut settings = sky(Lighting::Paper);
        edit(&mut settings);
        let message = match Renderer::new(
            &gpu.device,
            &gpu.queue,
            wgpu::TextureFormat::Rgba8Unorm,
            &settings,
        ) {
            Ok(_) => panic!("{key}: accepted"),
            Err(e) => e.to_string(),
        };
        assert!(message.contains(key), "{key}: {message}");
    }
    // A bad value in set_settings keeps the sky drawn before.
    let settings = sky(Lighting::Paper);
    let mut renderer = common::renderer(&gpu, &settings);
    let mut bad = settings.clone();
    bad.field.coverage = 2.0;
    assert!(renderer
        .set_settings(&gpu.device, &gpu.queue, &bad)
        .is_err());
    assert_eq!(renderer.settings(), &settings);
    assert_eq!(
        renderer.cloudscape().map(|sky| sky.settings()),
        Some(&settings)
    );
    assert_no_wgpu_errors(&gpu);
}

/// Mean absolute difference (0-255, colour channels) over the pixels where either image differs
/// from `backdrop` (the same view without clouds): the clouds' pixels, not the sky's.
fn cloud_difference(a: &[u8], b: &[u8], backdrop: &[u8]) -> (f64, usize) {
    let either = cloud_pixels_of_either(a, b, backdrop);
    mean_difference(a, b, |i| either[i])
}

/// A hand-placed cumulus of `half_extent` around `centre`.
fn cumulus(centre: Vec3, half_extent: [f32; 3], seed: u64) -> PlacedCloud {
    PlacedCloud {
        centre: centre.into(),
        half_extent,
        kind: CloudType::Cumulus,
        seed,
    }
}

/// The centres of two cumulus of [`pair`] that interpenetrate ahead of `camera` (the farther
/// one's billboards in front of parts of the nearer): the nearer, then the farther.
fn interpenetrating(camera: &Camera) -> (Vec3, Vec3) {
    let forward = (camera.target - camera.position).normalize();
    let right = forward.cross(Vec3::Y).normalize();
    let near = camera.position + forward * 13.0 - right * 1.5;
    let far = camera.position + forward * 15.0 + right * 1.5 + Vec3::Y * 0.5;
    (near, far)
}

/// `base` with two 12 x 7 x 12 cumulus placed at `near` and `far`.
fn pair(base: Settings, near: Vec3, far: Vec3) -> Settings {
    let cloud = |centre: Vec3, seed| cumulus(centre, [6.0, 3.5, 6.0], seed);
    placed(base, vec![cloud(near, 3), cloud(far, 8)])
}

/// Two placed clouds side by side ahead of the settings' camera, one nearer than the other,
/// overlapping on screen.
fn two_clouds(lighting: Lighting) -> Settings {
    let base = sky(lighting);
    let camera = Camera::from(&base.camera);
    let forward = (camera.target - camera.position).normalize();
    let right = forward.cross(Vec3::Y).normalize();
    let cloud = |centre: Vec3, seed| cumulus(centre, [8.0, 4.0, 8.0], seed);
    placed(
        base,
        vec![
            cloud(camera.position + forward * 48.0 - right * 6.0, 5),
            cloud(camera.position + forward * 30.0 + right * 3.0, 9),
        ],
    )
}

/// Render scale and temporal reuse now draw a sky too (they used to be switched off in one):
/// at half scale the clouds' pixels stay near the full-resolution frame, and with 4 phases the
/// still frames converge to it, in both lightings. Paper lighting's full frame is drawn front
/// to back, as the smaller image is.
#[test]
fn a_sky_draws_at_render_scale_and_with_temporal_reuse() {
    let gpu = gpu();
    for lighting in [Lighting::Paper, Lighting::Physical] {
        let mut settings = two_clouds(lighting);
        settings.performance.early_termination = true;
        let camera = Camera::from(&settings.camera);
        let full = frame(&gpu, &mut common::renderer(&gpu, &settings), &camera, 5.0).0;
        let mut clear = settings.clone();
        clear.field.placed.clear();
        let backdrop = frame(&gpu, &mut common::renderer(&gpu, &clear), &camera, 5.0).0;
        let mut half = settings.clone();
        half.performance.render_scale = 0.5;
        let (scaled, stats) = frame(&gpu, &mut common::renderer(&gpu, &half), &camera, 5.0);
        assert_eq!(stats.drawn, 2, "{stats:?}");
        let (scale_error, pixels) = cloud_difference(&scaled, &full, &backdrop);
        let mut reuse = settings.clone();
        reuse.performance.temporal_phases = 4;
        let mut renderer = common::renderer(&gpu, &reuse);
        let first = frame(&gpu, &mut renderer, &camera, 5.0).0;
        let mut last = first.clone();
        for _ in 1..8 {
            last = frame(&gpu, &mut renderer, &camera, 5.0).0;
        }
        let (first_error, _) = cloud_difference(&first, &full, &backdrop);
        let (reuse_error, _) = cloud_difference(&last, &full, &backdrop);
        eprintln!(
            "{lighting:?}: {pixels} cloud pixels; render scale 1/2 {scale_error:.3}/255; \
             4 phases: first frame {first_error:.3}/255, after 8 frames {reuse_error:.3}/255"
        );
        assert!(
            pixels > 500,
            "{lighting:?}: too few cloud pixels ({pixels})"
        );
        // Measured on lavapipe (deterministic over 3 runs): render scale paper 5.33/255,
        // physical 2.17/255; converged paper 0.015/255, physical 0.031/255 (the jittered
        // march). With the atmosphere's sky (2026-12-24: a deeper blue behind the clouds'
        // edges than the daylight's gradient, so an edge's error is larger) paper 5.16, physical
        // 4.03; converged 0.034, 0.106 (without it, on the same build: 5.00, 2.24; 0.033,
        // 0.067). The bounds are those plus a quarter.
        let (scale_bound, reuse_bound) = match lighting {
            Lighting::Paper => (6.7, 0.05),
            Lighting::Physical => (5.0, 0.13),
        };
        assert!(
            scale_error < scale_bound,
            "{lighting:?}: render scale {scale_error} (allowed {scale_bound})"
        );
        assert!(
            scale_error > 0.05,
            "{lighting:?}: render scale changed nothing: was it applied?"
        );
        assert!(
            reuse_error < reuse_bound,
            "{lighting:?}: after 8 frames {reuse_error} (allowed {reuse_bound})"
        );
        assert!(
            first_error > 4.0 * reuse_error.max(0.05),
            "{lighting:?}: the history added nothing ({first_error} then {reuse_error})"
        );
    }
    assert_no_wgpu_errors(&gpu);
}

/// A sky holds no phantom of the settings' own cloud: before its first frame it has no cloud
/// to show (no billboards, no volume, a debug view refused by name), after a frame the views of
/// one cloud show its nearest drawn cloud.
#[test]
fn a_sky_has_no_phantom_cloud() {
    let gpu = gpu();
    let settings = two_clouds(Lighting::Paper);
    let camera = Camera::from(&settings.camera);
    let mut renderer = common::renderer(&gpu, &settings);
    assert!(renderer.spheres().is_empty());
    assert!(renderer.volume_texture().is_none());
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let target = OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, format).expect("target");
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    let refused = renderer.render_debug(
        &gpu.queue,
        &mut encoder,
        &target.target(),
        &camera,
        0.0,
        cumulo::DebugView::PositionMap,
    );
    let message = refused.expect_err("a debug view of no cloud").to_string();
    assert!(message.contains("[field]"), "{message}");
    let (_, stats) = frame(&gpu, &mut renderer, &camera, 0.0);
    assert_eq!(stats.drawn, 2);
    assert!(!renderer.spheres().is_empty());
    assert!(renderer.volume_texture().is_some());
    // Two slots, each a cloud's, and the view's images: nothing for a cloud never drawn.
    assert_eq!(stats.slots, 2);
    assert_no_wgpu_errors(&gpu);
}

/// Renderers made with one set of pipelines share them (a host with two views compiles them
/// once) and draw what a renderer with its own draws, to the bit.
#[test]
fn renderers_share_one_set_of_pipelines() {
    let gpu = gpu();
    let settings = two_clouds(Lighting::Paper);
    let camera = Camera::from(&settings.camera);
    let mut own = common::renderer(&gpu, &settings);
    let pipelines = own.pipelines().clone();
    let mut shared =
        Renderer::with_pipelines(&gpu.device, &gpu.queue, &pipelines, &settings).expect("renderer");
    assert!(std::sync::Arc::ptr_eq(own.pipelines(), shared.pipelines()));
    let single = cumulo::presets::preset("paper-fig9").expect("preset");
    let mut other =
        Renderer::with_pipelines(&gpu.device, &gpu.queue, &pipelines, &single).expect("renderer");
    let a = frame(&gpu, &mut own, &camera, 2.0).0;
    let b = frame(&gpu, &mut shared, &camera, 2.0).0;
    assert!(
        a == b,
        "a renderer sharing the pipelines drew another frame"
    );
    let fig9 = common::render(&gpu, &mut other, &single, WIDTH, HEIGHT, 0.0);
    let fig9_own = common::render(
        &gpu,
        &mut common::renderer(&gpu, &single),
        &single,
        WIDTH,
        HEIGHT,
        0.0,
    );
    assert!(fig9 == fig9_own);
    assert_no_wgpu_errors(&gpu);
}

/// `performance.revoxelize_voxels`: a cloud is re-voxelized only when its billboards or its
/// lit side moved by more than that many voxels. The same time again re-voxelizes nothing and
/// draws the same frame; the sun moved re-voxelizes every cloud; over a second of drift and
/// growth (30 frames) the frames stay near those of a sky re-voxelized every frame, with fewer
/// voxelizations.
#[test]
fn a_sky_re_voxelizes_only_the_clouds_that_moved() {
    let gpu = gpu();
    let mut every = sky(Lighting::Paper);
    every.performance.early_termination = true;
    let mut settings = every.clone();
    settings.performance.revoxelize_voxels = 0.25;
    let camera = Camera::from(&settings.camera);
    let mut renderer = common::renderer(&gpu, &settings);
    let (first, stats) = frame(&gpu, &mut renderer, &camera, 100.0);
    // The drawn clouds and those out of view that cast shadows into it.
    assert_eq!(stats.voxelized, stats.drawn + stats.casters, "{stats:?}");
    let (again, still) = frame(&gpu, &mut renderer, &camera, 100.0);
    assert_eq!(still.voxelized, 0, "{still:?}");
    assert!(first == again, "the same time drew another frame");
    let mut moved = settings.clone();
    moved.daylight.azimuth_degrees += 10.0;
    renderer
        .set_settings(&gpu.device, &gpu.queue, &moved)
        .expect("settings");
    let (_, relit) = frame(&gpu, &mut renderer, &camera, 100.0);
    assert_eq!(relit.voxelized, relit.drawn + relit.casters, "{relit:?}");
    renderer
        .set_settings(&gpu.device, &gpu.queue, &settings)
        .expect("settings");
    let mut reference = common::renderer(&gpu, &every);
    let clear = placed(every.clone(), Vec::new());
    let backdrop = frame(&gpu, &mut common::renderer(&gpu, &clear), &camera, 100.0).0;
    let kept = KeptAgainstExact {
        renderer: &mut renderer,
        reference: &mut reference,
        camera: &camera,
        backdrop: &backdrop,
    };
    let (worst, voxelized, all) = kept.compare(&gpu, 30, |s| s.voxelized);
    eprintln!(
        "over 30 frames: {voxelized} voxelizations against {all}; the worst frame's cloud \
         pixels {worst:.3}/255 from the sky re-voxelized every frame"
    );
    // 20 s later the clouds have drifted 1.7 units (about 4 voxels) with the wind, and grown
    // little: the voxelizations move with their volumes. Measured: 27 of 69 re-voxelized (the
    // grown, the ones whose level changed, the casters new to the frame), 0.103/255 off; bounds
    // half, and 0.25/255.
    let (later, drifted) = frame(&gpu, &mut renderer, &camera, 121.0);
    let (exact_later, _) = frame(&gpu, &mut reference, &camera, 121.0);
    let drift_error = cloud_difference(&later, &exact_later, &backdrop).0;
    // The clouds prepared: those drawn and those out of view casting shadows into it.
    let prepared = drifted.drawn + drifted.casters;
    eprintln!(
        "20 s later: {} of {prepared} clouds re-voxelized; cloud pixels {drift_error:.3}/255 off",
        drifted.voxelized
    );
    assert!(
        drifted.voxelized * 2 < prepared,
        "a drift re-voxelized {} of {prepared} clouds",
        drifted.voxelized
    );
    assert!(drift_error < 0.25, "after the drift: {drift_error}/255");
    // Measured on lavapipe: 86 of 2010 voxelizations (with the casters), the worst frame
    // 0.091/255. The bounds are a tenth of them, and 0.2/255.
    assert!(
        voxelized * 10 < all,
        "{voxelized} of {all}: little was kept"
    );
    assert!(
        worst < 0.2,
        "the kept voxelizations changed a frame by {worst}/255"
    );
    assert_no_wgpu_errors(&gpu);
}

/// The one cloud of settings without `[field]` is a sky of one cloud whose slot is never freed:
/// past the frames after which a sky frees the slots of clouds out of view (120), it is still
/// drawn, the same as in its first frame.
#[test]
fn one_cloud_keeps_its_slot_past_the_pools_keep_frames() {
    let gpu = gpu();
    let mut settings = cumulo::presets::preset("paper-fig9").expect("preset");
    settings.volume.resolution = 32;
    settings.volume.light_map_resolution = 64;
    settings.billboards.count = 16;
    let mut renderer = common::renderer(&gpu, &settings);
    let first = common::render(&gpu, &mut renderer, &settings, 32, 18, 0.0);
    let mut last = first.clone();
    for _ in 0..130 {
        last = common::render(&gpu, &mut renderer, &settings, 32, 18, 0.0);
    }
    assert!(!renderer.spheres().is_empty());
    assert!(first == last, "the 131st frame differs from the first");
    assert_no_wgpu_errors(&gpu);
}

/// Physical lighting's grids with `performance.revoxelize_voxels`: a cloud's extinction and
/// lighting grids are made again only where it was re-voxelized, its noise moved by more than
/// that many grid cells relative to it, its extinction changed by 2%, or (the lighting grid)
/// another set of clouds shades it. The same
/// time again makes none and draws the same frame; over half a second of wind (15 frames) the
/// frames stay near those of a sky whose grids are made every frame, with fewer grids.
#[test]
fn a_physical_sky_keeps_the_grids_of_clouds_that_did_not_change() {
    let gpu = gpu();
    let every = sky(Lighting::Physical);
    let mut settings = every.clone();
    settings.performance.revoxelize_voxels = 0.25;
    let camera = Camera::from(&settings.camera);
    let mut renderer = common::renderer(&gpu, &settings);
    let (first, stats) = frame(&gpu, &mut renderer, &camera, 100.0);
    assert_eq!(stats.grids, stats.drawn + stats.casters, "{stats:?}");
    let (again, still) = frame(&gpu, &mut renderer, &camera, 100.0);
    assert_eq!(still.grids, 0, "{still:?}");
    assert!(first == again, "the same time drew another frame");
    let mut reference = common::renderer(&gpu, &every);
    let clear = placed(every.clone(), Vec::new());
    let backdrop = frame(&gpu, &mut common::renderer(&gpu, &clear), &camera, 100.0).0;
    let kept = KeptAgainstExact {
        renderer: &mut renderer,
        reference: &mut reference,
        camera: &camera,
        backdrop: &backdrop,
    };
    let (worst, kept_grids, all_grids) = kept.compare(&gpu, 15, |s| s.grids);
    eprintln!(
        "over 15 frames: {kept_grids} extinction grids made against {all_grids}; the worst \
         frame's cloud pixels {worst:.3}/255 from the sky whose grids are made every frame"
    );
    // Measured on lavapipe: 43 of 1005 grids, the worst frame 1.237/255 (the noise moves up
    // to a quarter of a grid cell before a cloud's grids are made again, and a caster
    // re-voxelized shows in its receivers' next grids). Bounds: a tenth of the grids, and the
    // measured difference plus half.
    assert!(
        kept_grids * 10 < all_grids,
        "{kept_grids} of {all_grids}: little was kept"
    );
    assert!(worst < 1.85, "the kept grids are {worst}/255 off");
    assert_no_wgpu_errors(&gpu);
}

/// `performance.grids_per_frame`: a physical sky whose clouds fall due faster than its budget
/// (about four a frame here, against two) makes at most that many drawn clouds' lighting grids
/// a frame after the first, makes that many every frame, and over a second of wind (30 frames)
/// its frames stay near those of a sky whose grids are made every frame.
#[test]
fn a_physical_sky_makes_its_grids_in_turn_within_the_budget() {
    let gpu = gpu();
    let every = sky(Lighting::Physical);
    let mut settings = every.clone();
    settings.performance.revoxelize_voxels = 0.25;
    settings.performance.grids_per_frame = 2;
    let camera = Camera::from(&settings.camera);
    let mut renderer = common::renderer(&gpu, &settings);
    let (_, first) = frame(&gpu, &mut renderer, &camera, 100.0);
    // The first frame makes every drawn cloud's: none had grids.
    assert_eq!(first.lighting_grids, first.drawn, "{first:?}");
    let mut reference = common::renderer(&gpu, &every);
    let clear = placed(every.clone(), Vec::new());
    let backdrop = frame(&gpu, &mut common::renderer(&gpu, &clear), &camera, 100.0).0;
    let (mut worst, mut made, mut most) = (0.0f64, 0, 0);
    for step in 1..=30 {
        let time = 100.0 + step as f32 / 30.0;
        let (image, stats) = frame(&gpu, &mut renderer, &camera, time);
        let (exact, _) = frame(&gpu, &mut reference, &camera, time);
        made += stats.lighting_grids;
        most = most.max(stats.lighting_grids);
        worst = worst.max(cloud_difference(&image, &exact, &backdrop).0);
    }
    eprintln!(
        "over 30 frames: {made} lighting grids, at most {most} a frame; the worst frame's cloud \
         pixels {worst:.3}/255 from the sky whose grids are made every frame"
    );
    // Measured on lavapipe: 57 lighting grids (a frame or two had fewer than two due), the
    // worst frame 1.424/255 (grids alone by the tolerance, 60 frames: 1.215). Bounds: the
    // budget; nine tenths of it used; the measured difference plus 0.43 (the bound of the
    // tolerance alone).
    assert!(
        most <= 2,
        "a frame made {most} lighting grids, with a budget of 2"
    );
    assert!(
        made >= 54,
        "{made} lighting grids in 30 frames: the budget of 2 went unused"
    );
    assert!(worst < 1.85, "the grids made in turn are {worst}/255 off");
    assert_no_wgpu_errors(&gpu);
}

/// A renderer that keeps work (`performance.revoxelize_voxels`) and one that makes it every
/// frame, drawing the same sky.
struct KeptAgainstExact<'a> {
    renderer: &'a mut Renderer,
    reference: &'a mut Renderer,
    camera: &'a Camera,
    backdrop: &'a [u8],
}

impl KeptAgainstExact<'_> {
    /// Over `frames` frames 1/30 s apart from 100 s on: the worst frame's mean difference over
    /// the clouds' pixels, and the sums of `count` of each renderer's stats.
    fn compare(
        self,
        gpu: &GpuContext,
        frames: u32,
        count: impl Fn(&CloudscapeStats) -> u32,
    ) -> (f64, u32, u32) {
        let (mut worst, mut kept, mut all) = (0.0f64, 0, 0);
        for step in 1..=frames {
            let time = 100.0 + step as f32 / 30.0;
            let (image, stats) = frame(gpu, self.renderer, self.camera, time);
            let (exact, exact_stats) = frame(gpu, self.reference, self.camera, time);
            kept += count(&stats);
            all += count(&exact_stats);
            worst = worst.max(cloud_difference(&image, &exact, self.backdrop).0);
        }
        (worst, kept, all)
    }
}

/// The GPU's differences from a reference that orders per pixel (`[0]`) and from the order by
/// cloud centre (`[1]`), summed over the pixels both clouds cover and over those where the two
/// orders disagree, and the count of pixels off the reference by more than a tolerance.
#[derive(Default)]
struct OrderErrors {
    count: usize,
    disputed_count: usize,
    over: usize,
    all: [f64; 2],
    disputed: [f64; 2],
}

impl OrderErrors {
    /// One pixel: its two differences, whether it is off the reference, whether the orders
    /// disagree there.
    fn add(&mut self, errors: [f64; 2], over: bool, disputed: bool) {
        self.count += 1;
        self.over += usize::from(over);
        for (k, error) in errors.into_iter().enumerate() {
            self.all[k] += error;
            if disputed {
                self.disputed[k] += error;
            }
        }
        self.disputed_count += usize::from(disputed);
    }

    /// The means over all pixels and over the disputed ones, and the share off the reference.
    fn means(&self) -> ([f64; 2], [f64; 2], f64) {
        let n = self.count.max(1) as f64;
        let d = self.disputed_count.max(1) as f64;
        (
            self.all.map(|e| e / n),
            self.disputed.map(|e| e / d),
            self.over as f64 / n,
        )
    }
}

/// Correct overlap in paper lighting: two clouds that interpenetrate, the nearer one's centre
/// in front but billboards of the farther one in front of parts of it. Each pixel both cover
/// is checked against the CPU reference (`reference.rs`, shading each billboard from its cloud's
/// own volume read back from the GPU) that blends every billboard of both clouds in one order
/// by distance; the order by cloud centre, the nearer cloud over the farther, is measured too
/// and must be far from it, so this fails for a sky that orders by cloud. Both of the frame's
/// blendings: back to front over the sky, and front to back with early termination in batches
/// counted across the clouds.
#[test]
fn interpenetrating_clouds_blend_their_billboards_by_distance() {
    use cumulo::reference::{ReferenceFrame, VolumeLevel, NO_SCENE};
    let gpu = gpu();
    let (width, height) = (128, 72);
    let mut base = sky(Lighting::Paper);
    base.field.lod = false;
    base.field.shade_each_other = false;
    base.field.billboards = 48;
    base.shadows.enabled = false;
    // The CPU reference shades the billboards without the air between them and the eye
    // (paper lighting's aerial perspective fades each by its own distance).
    base.atmosphere.aerial_perspective = false;
    let camera = Camera::from(&base.camera);
    let (near, far) = interpenetrating(&camera);
    for early_termination in [false, true] {
        let mut settings = pair(base.clone(), near, far);
        settings.performance.early_termination = early_termination;
        settings.performance.batch_size = 8;
        let mut renderer = common::renderer(&gpu, &settings);
        let (image, stats) = frame_sized(&gpu, &mut renderer, &camera, 0.0, (width, height));
        assert_eq!(stats.drawn, 2, "both clouds drawn");
        let mut empty = common::renderer(&gpu, &placed(settings.clone(), vec![]));
        let (backdrop, _) = frame_sized(&gpu, &mut empty, &camera, 0.0, (width, height));
        let prepared = renderer.prepared_clouds();
        let levels: Vec<Vec<VolumeLevel>> = prepared
            .iter()
            .map(|cloud| common::read_levels(&gpu, cloud.volume))
            .collect();
        let noise = renderer.noise().expect("the clouds' noise");
        let frames: Vec<ReferenceFrame> = prepared
            .iter()
            .zip(&levels)
            .map(|(cloud, levels)| {
                ReferenceFrame::new(cloud.settings, levels, noise, width, height, 0.0)
            })
            .collect();
        assert_no_wgpu_errors(&gpu);
        // The frames by centre, far to near.
        let eye = camera.position;
        let mut by_centre: Vec<&ReferenceFrame> = frames.iter().collect();
        by_centre.sort_by(|a, b| {
            let distance = |f: &ReferenceFrame| {
                glam::Vec4::from(f.uniforms.volume_center)
                    .truncate()
                    .distance(eye)
            };
            distance(b).total_cmp(&distance(a))
        });
        let difference = |a: [u8; 3], b: [u8; 3]| {
            (0..3).map(|c| f64::from(a[c].abs_diff(b[c]))).sum::<f64>() / 3.0
        };
        // Over every pixel both clouds cover, and over those where the two orders differ by
        // more than 3 steps: the GPU's difference from each order.
        let mut tally = OrderErrors::default();
        for y in 0..height {
            for x in 0..width {
                let i = ((y * width + x) * 4) as usize;
                let sky = [backdrop[i], backdrop[i + 1], backdrop[i + 2]];
                let both = frames
                    .iter()
                    .all(|f| f.pixel_over(x, y, sky, NO_SCENE) != sky);
                if !both {
                    continue;
                }
                let reference = ReferenceFrame::pixel_of_clouds(&frames, x, y, sky);
                let centre_order = by_centre
                    .iter()
                    .fold(sky, |under, f| f.pixel_over(x, y, under, NO_SCENE));
                let gpu_rgb = [image[i], image[i + 1], image[i + 2]];
                let errors = [
                    difference(gpu_rgb, reference),
                    difference(gpu_rgb, centre_order),
                ];
                let worst = (0..3).map(|c| gpu_rgb[c].abs_diff(reference[c])).max();
                tally.add(
                    errors,
                    worst > Some(3),
                    difference(centre_order, reference) > 3.0,
                );
            }
        }
        let (count, disputed_count) = (tally.count, tally.disputed_count);
        let (all, disputed, over) = tally.means();
        println!(
            "early termination {early_termination}: {count} pixels both clouds cover, GPU from \
             the order by distance {:.3}/255 ({:.1}% over 3 steps), from the order by centre \
             {:.3}/255; {disputed_count} where the orders differ by over 3 steps: {:.3} and \
             {:.3}/255",
            all[0],
            over * 100.0,
            all[1],
            disputed[0],
            disputed[1]
        );
        // Measured on lavapipe: 985-1008 pixels, 301-302 disputed; 1.135 and 0.560/255 from the
        // order by distance (9.7% and 0% over 3 steps); 0.13 of the centre order's where
        // disputed. Since the cumulus have flat bases (issue 28): 820 pixels, 140 disputed,
        // 1.230/255 (11.1% over 3 steps), 0.21 of the centre order's. Bounds: those plus a
        // margin.
        assert!(count > 600, "the clouds overlap on screen: {count} pixels");
        assert!(
            disputed_count > 100,
            "the orders differ: {disputed_count} pixels"
        );
        assert!(all[0] < 1.5 && over < 0.15, "GPU off the order by distance");
        assert!(
            disputed[0] < 0.25 * disputed[1],
            "where the orders differ the GPU follows distance, not centres"
        );
    }
}

/// Physical lighting's overlap, per ray (`march_order.rs`): the two interpenetrating clouds
/// of the paper test above, lit physically and drawn into a linear layer. Their boxes meet, so
/// no order of the two marches is right for every ray; the frame marches them jointly, their
/// steps taken in the order of distance along each ray. Each
/// pixel both cover is checked against the CPU march (`reference::physical_march`) that samples
/// both clouds' grids (read back from the GPU) at every step of the ray, 512 steps over their
/// span; the old order by centre (each cloud marched alone, the nearer laid over the farther)
/// is measured too and must be far from it where the two disagree. The reference shares the
/// shading of a sample with the shader (it is the blend along the ray that is checked).
#[test]
fn interpenetrating_physical_clouds_are_marched_per_ray() {
    use cumulo::reference::{physical_march, view_ray_ndc, PhysicalGrids};
    use cumulo::uniforms::FrameUniforms;
    use cumulo::view::{AlphaMode, Background};
    let gpu = gpu();
    let (width, height) = (96, 54);
    let mut base = sky(Lighting::Physical);
    // The CPU march lights the grids with the uniforms' two sky colours as the settings give
    // them; the atmosphere's ambient is made on the GPU (docs/SKY.md), so the atmosphere is
    // off here: this test is of the march's order, the same light on both sides.
    base.atmosphere.enabled = false;
    base.field.lod = false;
    base.shadows.enabled = false;
    base.performance.temporal_phases = 1;
    base.performance.render_scale = 1.0;
    let camera = Camera::from(&base.camera);
    let (near, far) = interpenetrating(&camera);
    let settings = pair(base, near, far);
    let format = wgpu::TextureFormat::Rgba16Float;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let target = OffscreenTarget::new(&gpu.device, width, height, format).expect("target");
    let matrices = CameraMatrices::from_camera(&camera, width as f32 / height as f32);
    let premultiplied = Background::Transparent(AlphaMode::Premultiplied);
    let bytes = render_frame_and_read(&gpu, &mut renderer, &target, matrices, 0.0, premultiplied)
        .expect("frame");
    let image = common::linear_pixels(&bytes);
    let prepared = renderer.prepared_clouds();
    assert_eq!(prepared.len(), 2, "both clouds drawn");
    // Far to near by centre, as the frame lists them.
    let grids: Vec<PhysicalGrids> = prepared
        .iter()
        .map(|cloud| {
            let density = cloud.density.expect("physical grids");
            let lighting = cloud.lighting.expect("physical grids");
            PhysicalGrids::from_f16_bytes(
                cloud.settings.physical.density_resolution,
                (cloud.bounds_min, cloud.bounds_max),
                &gpu.read_texture(density, 0),
                &gpu.read_texture(lighting, 0),
            )
            .expect("grids")
        })
        .collect();
    assert_no_wgpu_errors(&gpu);
    let u = FrameUniforms::with_matrices(prepared[0].settings, &matrices, 0.0, false);
    let steps = 512;
    // Linear radiance of a premultiplied pixel under straight luminance weights, and the
    // relative difference of two, over a floor of a tenth of the clouds' mean.
    let luminance = |c: glam::Vec3| c.dot(glam::Vec3::new(0.2126, 0.7152, 0.0722));
    let mut samples = Vec::new();
    for y in 0..height {
        for x in 0..width {
            let ndc = glam::Vec2::new(
                (x as f32 + 0.5) / width as f32 * 2.0 - 1.0,
                1.0 - (y as f32 + 0.5) / height as f32 * 2.0,
            );
            let (eye, direction) = view_ray_ndc(&u, ndc);
            let alone: Vec<(Vec3, f32)> = grids
                .iter()
                .map(|g| physical_march(&u, &[g], eye, direction, steps))
                .collect();
            if alone.iter().any(|&(_, t)| t > 0.95) {
                continue;
            }
            let (radiance, transmittance) =
                physical_march(&u, &grids.iter().collect::<Vec<_>>(), eye, direction, steps);
            // By centre: the far cloud (first), then the near one over it.
            let ((far_l, far_t), (near_l, near_t)) = (alone[0], alone[1]);
            let centre_order = (near_l + near_t * far_l, near_t * far_t);
            let p = image[(y * width + x) as usize];
            let gpu_pixel = (Vec3::new(p[0], p[1], p[2]), 1.0 - p[3]);
            samples.push((gpu_pixel, (radiance, transmittance), centre_order));
        }
    }
    let mean_luminance =
        samples.iter().map(|(_, r, _)| luminance(r.0)).sum::<f32>() / samples.len().max(1) as f32;
    let floor = 0.1 * mean_luminance;
    let relative = |a: (Vec3, f32), b: (Vec3, f32)| {
        f64::from((luminance(a.0) - luminance(b.0)).abs() / luminance(b.0).max(floor))
    };
    let mut tally = OrderErrors::default();
    for &(gpu_pixel, reference, centre_order) in &samples {
        let errors = [
            relative(gpu_pixel, reference),
            relative(gpu_pixel, centre_order),
        ];
        let disputed = relative(centre_order, reference) > 0.05;
        tally.add(errors, errors[0] > 0.05, disputed);
    }
    let (count, disputed_count) = (tally.count, tally.disputed_count);
    let (all, disputed, over) = tally.means();
    println!(
        "{count} pixels both clouds cover: GPU from the per-ray march {:.4} relative ({:.1}% \
         over 5%), from the order by centre {:.4}; {disputed_count} where the two differ by \
         over 5%: {:.4} and {:.4}",
        all[0],
        over * 100.0,
        all[1],
        disputed[0],
        disputed[1]
    );
    // Measured on lavapipe: 937 pixels, 110 disputed; 0.0024 relative from the per-ray march
    // (0% of pixels over 5%), 0.0201 from the order by centre; where disputed 0.0057 against
    // 0.1336 (0.043 of it). Marching the two one by one by centre gives 0.0237 (11.6% over
    // 5%) and 0.164 against 0.0011 where disputed. Since the cumulus have flat bases (issue
    // 28): 955 pixels, 133 disputed; 0.0035 (0%), 0.0189; where disputed 0.0093 against 0.0814
    // (0.11 of it). Bounds: the measured values plus a margin.
    assert!(count > 600, "the clouds overlap on screen: {count} pixels");
    assert!(
        disputed_count > 60,
        "the orders differ: {disputed_count} pixels"
    );
    assert!(all[0] < 0.006 && over < 0.02, "GPU off the per-ray march");
    assert!(
        disputed[0] < 0.2 * disputed[1],
        "where the orders differ the GPU follows the ray, not the centres"
    );
}

/// A joint march copies its members' grids into an atlas of slots at most
/// `JOINT_ATLAS_RESOLUTION` a side: two interpenetrating 32³ clouds are marched jointly (the
/// frame holds the atlas: its bytes over those of the same clouds apart are the atlas's), two
/// of 128³ one by one (no atlas: 302 MB it would take), and both draw without an error.
#[test]
fn clouds_finer_than_the_joint_atlas_are_marched_one_by_one() {
    use cumulo::passes::physical::JOINT_ATLAS_RESOLUTION;
    let gpu = gpu();
    let (width, height) = (96, 54);
    let mut base = sky(Lighting::Physical);
    // The CPU march lights the grids with the uniforms' two sky colours as the settings give
    // them; the atmosphere's ambient is made on the GPU (docs/SKY.md), so the atmosphere is
    // off here: this test is of the march's order, the same light on both sides.
    base.atmosphere.enabled = false;
    base.field.lod = false;
    base.shadows.enabled = false;
    base.performance.temporal_phases = 1;
    let camera = Camera::from(&base.camera);
    let (near, far) = interpenetrating(&camera);
    // Apart: the far cloud 30 units farther, still overlapping the near one on screen.
    let apart = far + (camera.target - camera.position).normalize() * 30.0;
    for resolution in [32, 128] {
        let bytes = |far: Vec3| {
            let mut settings = pair(base.clone(), near, far);
            settings.physical.density_resolution = resolution;
            let mut renderer = common::renderer(&gpu, &settings);
            let (image, stats) = frame_sized(&gpu, &mut renderer, &camera, 0.0, (width, height));
            assert_eq!(stats.drawn, 2, "{resolution}³: both clouds drawn");
            let mut empty = common::renderer(&gpu, &placed(settings.clone(), vec![]));
            let (backdrop, _) = frame_sized(&gpu, &mut empty, &camera, 0.0, (width, height));
            let covered = cloud_pixels(&image, &backdrop)
                .iter()
                .filter(|&&c| c)
                .count();
            assert!(
                covered > 300,
                "{resolution}³: the clouds cover {covered} pixels"
            );
            assert_no_wgpu_errors(&gpu);
            renderer.gpu_bytes()
        };
        let atlas = bytes(far) as i64 - bytes(apart) as i64;
        let slots = u64::from(resolution.min(JOINT_ATLAS_RESOLUTION)).pow(3)
            * cumulo::march_order::MAX_JOINT as u64;
        let expected = if resolution <= JOINT_ATLAS_RESOLUTION {
            // An r16float and an rgba16float pair of MAX_JOINT slots.
            (slots * 2 + 2 * slots * 8) as i64
        } else {
            0
        };
        println!("{resolution}³: the joint frame holds {atlas} bytes more than the apart one");
        assert_eq!(atlas, expected, "{resolution}³: the atlas's bytes");
    }
}
