//! Temporal reuse (`performance.temporal_phases`, issue 12): each frame draws one pixel of
//! every 2x2 or 4x4 block and fills the rest from the reprojected history. Every frame here
//! is compared with the full-resolution frame of the same camera and time, drawn by a second
//! renderer with the reuse off. The scenes are the figure presets at a small size, the sun in
//! view, both lighting modes. Differences are measured over the clouds' pixels (those that
//! differ from the same view without clouds), with the worst 16x16 window beside the mean, so
//! the sky around the cloud neither dilutes a change nor hides a local trail.

mod common;

use common::{
    assert_no_wgpu_errors, cloud_pixels, cloud_pixels_of_either, gpu, masked_difference,
    MaskedDifference,
};
use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::{Camera, Lighting, Renderer, Settings};
use glam::{Quat, Vec3};

const WIDTH: u32 = 160;
const HEIGHT: u32 = 90;

// Bounds over the clouds' pixels (1/255 steps): the largest value measured on lavapipe over
// the one cloud and the sky of one cloud, plus a stated margin. The frames are deterministic
// (the same bytes run to run), so the margin is for another driver's rounding and harmless
// changes of summation order: a quarter of the measured value, more where it is near 0.

/// Physical lighting's converged still against the full-resolution frame: measured 0.066
/// (mean) and 0.139 (worst 16x16 window); the jittered march averages its samples, which differ
/// from the unjittered steps.
const PHYSICAL_CONVERGED_MEAN: f64 = 0.1;
const PHYSICAL_CONVERGED_WINDOW: f64 = 0.2;
/// Still frames' per-pixel standard deviation over the cloud, over `STILL_FRAMES`: measured
/// mean 0.0224 and worst 0.866 (physical; paper lighting 0). Over 60 frames (until
/// 2026-12-24) they read 0.032 and 0.98, bounded by 0.04 and 1.25.
const FLICKER_MEAN: f64 = 0.028;
const FLICKER_WORST: f64 = 1.1;

/// The worst frame's mean over the cloud and the worst window's, during a pan or an orbit:
/// measured (paper 4 / 16 phases) 1.009 / 2.962 and windows 2.335 / 6.701; (physical) 0.603 /
/// 1.483, windows 1.545 / 4.305. Each bound is about a quarter above.
fn ghosting_bounds(lighting: Lighting, phases: u32) -> (f64, f64) {
    match (lighting, phases) {
        (Lighting::Paper, 4) => (1.3, 2.9),
        (Lighting::Paper, _) => (3.7, 8.4),
        (Lighting::Physical, 4) => (0.75, 1.95),
        (Lighting::Physical, _) => (1.85, 5.4),
    }
}

fn scene(lighting: Lighting) -> Settings {
    let name = match lighting {
        Lighting::Paper => "paper-fig9",
        Lighting::Physical => "paper-fig9-physical",
    };
    common::octaves(cumulo::presets::preset(name).expect("preset"))
}

/// A renderer and its target: the reuse at `phases`, or off.
struct Frames {
    renderer: Renderer,
    target: OffscreenTarget,
}

impl Frames {
    fn new(gpu: &GpuContext, settings: &Settings, phases: u32) -> Self {
        let mut settings = settings.clone();
        settings.performance.temporal_phases = phases;
        let format = wgpu::TextureFormat::Rgba8Unorm;
        Self {
            renderer: Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer"),
            target: OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, format).expect("target"),
        }
    }

    fn draw(&mut self, gpu: &GpuContext, camera: &Camera, time: f32) -> Vec<u8> {
        render_and_read(gpu, &mut self.renderer, &self.target, camera, time).expect("render")
    }
}

/// The scene, or with `sky` a sky (`[field]`) of one cloud in the cloud's place.
fn scene_or_sky(lighting: Lighting, sky: bool) -> Settings {
    if sky {
        common::as_sky(&scene(lighting))
    } else {
        scene(lighting)
    }
}

/// Mean absolute difference (1/255 steps, rgb) over the whole frame and share of pixels with a
/// channel more than 8/255 off.
fn difference(a: &[u8], b: &[u8]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let (mut sum, mut over) = (0u64, 0usize);
    for (pa, pb) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        let d: Vec<u8> = (0..3).map(|c| pa[c].abs_diff(pb[c])).collect();
        sum += d.iter().map(|&x| u64::from(x)).sum::<u64>();
        over += usize::from(d.iter().any(|&x| x > 8));
    }
    let pixels = (a.len() / 4) as f64;
    (sum as f64 / (3.0 * pixels), over as f64 / pixels)
}

/// `image` against `reference` over the clouds' pixels in either (against `backdrop`, the
/// same view without clouds).
fn over_the_clouds(image: &[u8], reference: &[u8], backdrop: &[u8]) -> MaskedDifference {
    let mask = cloud_pixels_of_either(image, reference, backdrop);
    masked_difference(image, reference, WIDTH, &mask)
}

/// The camera turned about the vertical axis through its eye by `radians`.
fn panned(camera: &Camera, radians: f32) -> Camera {
    let mut c = *camera;
    c.target = c.position + Quat::from_rotation_y(radians) * (c.target - c.position);
    c
}

/// The camera moved about the vertical axis through the cloud's centre by `radians`.
fn orbited(camera: &Camera, centre: Vec3, radians: f32) -> Camera {
    let mut c = *camera;
    let turn = Quat::from_rotation_y(radians);
    c.position = centre + turn * (c.position - centre);
    c.target = centre + turn * (c.target - centre);
    c
}

/// Radians of yaw that move the image by `pixels` pixels at its centre.
fn yaw_for_pixels(settings: &Settings, pixels: f32) -> f32 {
    let camera = Camera::from(&settings.camera);
    let (fov_y, aspect) = camera.projection(WIDTH as f32 / HEIGHT as f32);
    let tan_half_x = (fov_y * 0.5).tan() * aspect;
    (pixels * 2.0 * tan_half_x / WIDTH as f32).atan()
}

/// The full-resolution frame drawn front to back, as the layer is: the reuse's converged
/// image must equal it; the default back-to-front frame differs from it by the blending's
/// rounding (about 0.47/255 in paper lighting, docs/PERFORMANCE.md).
fn front_to_back(settings: &Settings) -> Settings {
    let mut settings = settings.clone();
    settings.performance.early_termination = true;
    settings
}

/// Still frames after the first 16, over which the flicker is measured.
const STILL_FRAMES: usize = 32;

/// A still camera: after 16 frames the reuse's image is the full-resolution frame (drawn front
/// to back, as the layer is), and over the `STILL_FRAMES` after them no pixel of the cloud
/// flickers (its standard deviation over them). Each lighting with its one cloud, and as a sky
/// (`[field]`) of one cloud in its place; 4 and 16 phases. One test for both, as they draw the
/// same first 16 frames.
#[test]
fn still_frames_converge_to_full_resolution_and_do_not_flicker() {
    let gpu = gpu();
    let cases = [Lighting::Paper, Lighting::Physical];
    for (lighting, sky) in cases.into_iter().flat_map(|l| [(l, false), (l, true)]) {
        let settings = scene_or_sky(lighting, sky);
        let camera = Camera::from(&settings.camera);
        let reference = Frames::new(&gpu, &front_to_back(&settings), 1).draw(&gpu, &camera, 0.0);
        let backdrop =
            Frames::new(&gpu, &common::without_clouds(&settings), 1).draw(&gpu, &camera, 0.0);
        for phases in [4, 16] {
            let mut reuse = Frames::new(&gpu, &settings, phases);
            let first = reuse.draw(&gpu, &camera, 0.0);
            let mut last = first.clone();
            for _ in 1..16 {
                last = reuse.draw(&gpu, &camera, 0.0);
            }
            let still: Vec<Vec<u8>> = (0..STILL_FRAMES)
                .map(|_| reuse.draw(&gpu, &camera, 0.0))
                .collect();
            assert_no_wgpu_errors(&gpu);
            let (_, first_share) = difference(&first, &reference);
            let (_, share) = difference(&last, &reference);
            let first = over_the_clouds(&first, &reference, &backdrop);
            let last = over_the_clouds(&last, &reference, &backdrop);
            eprintln!(
                "{lighting:?} (sky {sky}), {phases} phases, over {} cloud pixels: first frame \
                 {:.3}/255 (worst window {:.3}), {:.2}% of the frame over 8/255; after 16 \
                 frames {:.3}/255 (worst window {:.3}), {:.3}%",
                last.pixels,
                first.mean,
                first.worst_window,
                first_share * 100.0,
                last.mean,
                last.worst_window,
                share * 100.0
            );
            // The flicker: each cloud value's standard deviation over the still frames.
            let cloud = cloud_pixels(&still[0], &backdrop);
            let count = still.len() as f64;
            let (mut sum, mut worst, mut values) = (0.0f64, 0.0f64, 0usize);
            for i in (0..still[0].len()).filter(|i| i % 4 != 3 && cloud[i / 4]) {
                let mean = still.iter().map(|f| f64::from(f[i])).sum::<f64>() / count;
                let variance = still
                    .iter()
                    .map(|f| (f64::from(f[i]) - mean).powi(2))
                    .sum::<f64>()
                    / count;
                sum += variance.sqrt();
                worst = worst.max(variance.sqrt());
                values += 1;
            }
            let mean_deviation = sum / values.max(1) as f64;
            eprintln!(
                "{lighting:?} (sky {sky}), {phases} phases: per-pixel standard deviation over \
                 {STILL_FRAMES} still frames, over {} cloud pixels: mean \
                 {mean_deviation:.4}/255, worst {worst:.3}/255",
                values / 3
            );
            // Paper lighting draws each pixel exactly once in 16 frames; physical lighting's
            // jittered march averages its samples, which differ from the unjittered steps.
            // Paper lighting measured at most 0.004 (window 0.026): the bounds allow a few
            // pixels of a driver's rounding and nothing more.
            let (bound, window_bound) = match lighting {
                Lighting::Paper => (0.02, 0.05),
                Lighting::Physical => (PHYSICAL_CONVERGED_MEAN, PHYSICAL_CONVERGED_WINDOW),
            };
            assert!(
                last.pixels > 300,
                "{lighting:?}: {} cloud pixels",
                last.pixels
            );
            assert!(
                last.mean < bound && last.worst_window < window_bound && share < 0.001,
                "{lighting:?}, {phases} phases: after 16 frames {:.3}/255 over the cloud (allowed \
                 {bound}), worst window {:.3} (allowed {window_bound}), {share} of pixels off",
                last.mean,
                last.worst_window
            );
            assert!(
                first.mean > 4.0 * last.mean,
                "{lighting:?}, {phases} phases: the history added nothing ({} then {})",
                first.mean,
                last.mean
            );
            assert!(values > 900, "{lighting:?}: {} cloud pixels", values / 3);
            assert!(
                mean_deviation < FLICKER_MEAN && worst < FLICKER_WORST,
                "{lighting:?}, {phases} phases flickers: mean {mean_deviation} over the cloud \
                 (allowed {FLICKER_MEAN}), worst {worst} (allowed {FLICKER_WORST})"
            );
        }
    }
}

/// During a pan of 2 pixels a frame (16 a frame at 1280 pixels across) and an orbit of 1
/// degree a frame around the cloud, both with the wind blowing (time 1/30 s a frame), each
/// frame after the first 8 is compared with the full-resolution frame of its camera and time,
/// and with the full-resolution frame of 8 frames before: it must be near the first and
/// at least 1.2 times farther from the second (the image follows the motion, no trail of the old view).
/// Each lighting with its one cloud, and as a sky (`[field]`) of one cloud in its place.
#[test]
fn pans_and_orbits_do_not_ghost() {
    let gpu = gpu();
    let cases = [Lighting::Paper, Lighting::Physical];
    for (lighting, sky) in cases.into_iter().flat_map(|l| [(l, false), (l, true)]) {
        let settings = scene_or_sky(lighting, sky);
        let case = if sky { " (sky)" } else { "" };
        let base = Camera::from(&settings.camera);
        let centre = Vec3::from(settings.volume.position);
        let yaw = yaw_for_pixels(&settings, 2.0);
        for motion in ["pan", "orbit"] {
            // The full-resolution frames of each camera and time, and the clouds' backdrops:
            // the same for every number of phases.
            let camera_at = |frame: usize| {
                let t = frame as f32;
                match motion {
                    "pan" => panned(&base, yaw * t),
                    _ => orbited(&base, centre, 1f32.to_radians() * t),
                }
            };
            let time_at = |frame: usize| frame as f32 / 30.0;
            let mut full = Frames::new(&gpu, &front_to_back(&settings), 1);
            let mut clear = Frames::new(&gpu, &common::without_clouds(&settings), 1);
            let (references, backdrops): (Vec<_>, Vec<_>) = (0..24)
                .map(|frame| {
                    let (camera, time) = (camera_at(frame), time_at(frame));
                    (
                        full.draw(&gpu, &camera, time),
                        clear.draw(&gpu, &camera, time),
                    )
                })
                .unzip();
            for phases in [4, 16] {
                let mut reuse = Frames::new(&gpu, &settings, phases);
                let (mut worst, mut sum, mut frames, mut stale) = (0.0f64, 0.0, 0, f64::MAX);
                let (mut worst_window, mut worst_whole) = (0.0f64, 0.0f64);
                for frame in 0..24 {
                    let image = reuse.draw(&gpu, &camera_at(frame), time_at(frame));
                    if frame < 8 {
                        continue;
                    }
                    let now = over_the_clouds(&image, &references[frame], &backdrops[frame]);
                    // The old view's cloud, where it stood in the old frame, against this one.
                    let old =
                        over_the_clouds(&image, &references[frame - 8], &backdrops[frame - 8]);
                    worst = worst.max(now.mean);
                    // The whole frame's mean, as this test measured before issue 26 (the sky
                    // around the cloud dilutes it): printed to compare.
                    worst_whole = worst_whole.max(difference(&image, &references[frame]).0);
                    worst_window = worst_window.max(now.worst_window);
                    stale = stale.min(old.mean);
                    sum += now.mean;
                    frames += 1;
                }
                assert_no_wgpu_errors(&gpu);
                let mean = sum / frames as f64;
                eprintln!(
                    "{lighting:?}{case}, {phases} phases, {motion}: over the cloud, against the \
                     same camera mean {mean:.3}/255, worst frame {worst:.3}/255, worst window \
                     {worst_window:.3}/255 (the whole frame's worst {worst_whole:.3}); against 8 \
                     frames before at least {stale:.3}/255"
                );
                let (bound, window_bound) = ghosting_bounds(lighting, phases);
                assert!(
                    worst < bound && worst_window < window_bound,
                    "{lighting:?}{case}, {phases} phases, {motion}: worst frame {worst}/255 (bound \
                     {bound}), worst window {worst_window}/255 (bound {window_bound})"
                );
                assert!(
                    stale > 1.2 * worst,
                    "{lighting:?}{case}, {phases} phases, {motion}: as near the old view ({stale}) as \
                     the current ({worst})"
                );
            }
        }
    }
}

/// After a cut (a jump the history cannot follow), a reset, or a settings change, the frame is
/// exactly the first frame of a renderer that never saw the old view; a new time of day alone
/// relights the history instead.
#[test]
fn nothing_of_the_old_view_survives_a_cut() {
    let gpu = gpu();
    let cases = [Lighting::Paper, Lighting::Physical];
    // Each lighting with its one cloud, and as a sky (`[field]`) of one cloud in its place.
    for (lighting, sky) in cases.into_iter().flat_map(|l| [(l, false), (l, true)]) {
        let settings = scene_or_sky(lighting, sky);
        let case = if sky { " (sky)" } else { "" };
        let a = Camera::from(&settings.camera);
        let centre = Vec3::from(settings.volume.position);
        let b = orbited(&a, centre, 90f32.to_radians());
        let phases = 4;
        let fresh = |settings: &Settings, camera: &Camera| {
            Frames::new(&gpu, settings, phases).draw(&gpu, camera, 0.0)
        };
        let mut reuse = Frames::new(&gpu, &settings, phases);
        let converged = |reuse: &mut Frames| {
            for _ in 0..8 {
                reuse.draw(&gpu, &a, 0.0);
            }
        };
        converged(&mut reuse);
        if sky {
            let drawn = reuse.renderer.cloudscape().map(|c| c.stats().drawn);
            assert_eq!(drawn, Some(1), "{lighting:?}: the sky's cloud is not drawn");
        }
        let cut = reuse.draw(&gpu, &b, 0.0);
        assert_eq!(
            difference(&cut, &fresh(&settings, &b)).0,
            0.0,
            "{lighting:?}{case}: the cut frame kept some of the old view"
        );
        // A small step is no cut: the history stays, unless the host resets it.
        converged(&mut reuse);
        let step = panned(&a, 0.01);
        let kept = reuse.draw(&gpu, &step, 0.0);
        assert_ne!(
            difference(&kept, &fresh(&settings, &step)).0,
            0.0,
            "{lighting:?}{case}: a small step threw the history away"
        );
        converged(&mut reuse);
        reuse.renderer.reset_history();
        let reset = reuse.draw(&gpu, &step, 0.0);
        assert_eq!(
            difference(&reset, &fresh(&settings, &step)).0,
            0.0,
            "{lighting:?}{case}: reset_history kept some of the old view"
        );
        // The time of day alone keeps the history (the same clouds, relit).
        converged(&mut reuse);
        let mut later = settings.clone();
        later.performance.temporal_phases = phases;
        later.daylight.enabled = true;
        reuse
            .renderer
            .set_settings(&gpu.device, &gpu.queue, &later)
            .expect("settings");
        reuse.draw(&gpu, &a, 0.0);
        later.daylight.elevation_degrees += 1.0;
        reuse
            .renderer
            .set_settings(&gpu.device, &gpu.queue, &later)
            .expect("settings");
        let relit = reuse.draw(&gpu, &a, 0.0);
        assert_ne!(
            difference(&relit, &fresh(&later, &a)).0,
            0.0,
            "{lighting:?}{case}: a new hour threw the history away"
        );
        converged(&mut reuse);
        let mut changed = settings.clone();
        changed.performance.temporal_phases = phases;
        changed.sun.position[0] += 20.0;
        reuse
            .renderer
            .set_settings(&gpu.device, &gpu.queue, &changed)
            .expect("settings");
        let after = reuse.draw(&gpu, &a, 0.0);
        assert_eq!(
            difference(&after, &fresh(&changed, &a)).0,
            0.0,
            "{lighting:?}{case}: the frame after a settings change kept the old settings' clouds"
        );
        assert_no_wgpu_errors(&gpu);
    }
}
