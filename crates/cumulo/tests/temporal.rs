//! Temporal reuse (`performance.temporal_phases`, issue 12): each frame draws one pixel of
//! every 2x2 or 4x4 block and fills the rest from the reprojected history. Every frame here
//! is compared with the full-resolution frame of the same camera and time, drawn by a second
//! renderer with the reuse off. The scenes are the figure presets at a small size, the sun in
//! view, both lighting modes.

mod common;

use common::{assert_no_wgpu_errors, gpu};
use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::{Camera, Lighting, Renderer, Settings};
use glam::{Quat, Vec3};

const WIDTH: u32 = 160;
const HEIGHT: u32 = 90;

fn scene(lighting: Lighting) -> Settings {
    let name = match lighting {
        Lighting::Paper => "paper-fig9",
        Lighting::Physical => "paper-fig9-physical",
    };
    cumulo::presets::preset(name).expect("preset")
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

/// Mean absolute difference (1/255 steps, rgb) and share of pixels with a channel more than
/// 8/255 off.
/// The scene, or with `sky` a sky (`[field]`) of one cloud in the cloud's place.
fn scene_or_sky(lighting: Lighting, sky: bool) -> Settings {
    if sky {
        common::as_sky(&scene(lighting))
    } else {
        scene(lighting)
    }
}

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

#[test]
fn still_frames_converge_to_full_resolution() {
    let gpu = gpu();
    let cases = [Lighting::Paper, Lighting::Physical];
    // Each lighting with its one cloud, and as a sky (`[field]`) of one cloud in its place.
    for (lighting, sky) in cases.into_iter().flat_map(|l| [(l, false), (l, true)]) {
        let settings = scene_or_sky(lighting, sky);
        let camera = Camera::from(&settings.camera);
        let reference = Frames::new(&gpu, &front_to_back(&settings), 1).draw(&gpu, &camera, 0.0);
        for phases in [4, 16] {
            let mut reuse = Frames::new(&gpu, &settings, phases);
            let first = reuse.draw(&gpu, &camera, 0.0);
            let mut last = first.clone();
            for _ in 1..16 {
                last = reuse.draw(&gpu, &camera, 0.0);
            }
            assert_no_wgpu_errors(&gpu);
            let (first_mean, first_share) = difference(&first, &reference);
            let (mean, share) = difference(&last, &reference);
            eprintln!(
                "{lighting:?} (sky {sky}), {phases} phases: first frame {first_mean:.3}/255, \
                 {:.2}% over 8/255; after 16 frames {mean:.3}/255, {:.3}%",
                first_share * 100.0,
                share * 100.0
            );
            // Paper lighting draws each pixel exactly once in 16 frames; physical lighting's
            // jittered march averages its samples, which differ from the unjittered steps.
            let bound = match lighting {
                Lighting::Paper => 0.02,
                Lighting::Physical => 0.1,
            };
            assert!(
                mean < bound && share < 0.001,
                "{lighting:?}, {phases} phases: after 16 frames {mean}/255, {share} of pixels off"
            );
            assert!(
                first_mean > 4.0 * mean,
                "{lighting:?}, {phases} phases: the history added nothing ({first_mean} then \
                 {mean})"
            );
        }
    }
}

#[test]
fn still_frames_do_not_flicker() {
    let gpu = gpu();
    let cases = [Lighting::Paper, Lighting::Physical];
    for (lighting, sky) in cases.into_iter().flat_map(|l| [(l, false), (l, true)]) {
        let settings = scene_or_sky(lighting, sky);
        let camera = Camera::from(&settings.camera);
        for phases in [4, 16] {
            let mut reuse = Frames::new(&gpu, &settings, phases);
            for _ in 0..16 {
                reuse.draw(&gpu, &camera, 0.0);
            }
            let frames: Vec<Vec<u8>> = (0..60).map(|_| reuse.draw(&gpu, &camera, 0.0)).collect();
            assert_no_wgpu_errors(&gpu);
            let (mut sum, mut worst) = (0.0f64, 0.0f64);
            let values = (WIDTH * HEIGHT * 4) as usize;
            for i in (0..values).filter(|i| i % 4 != 3) {
                let mean = frames.iter().map(|f| f64::from(f[i])).sum::<f64>() / 60.0;
                let variance = frames
                    .iter()
                    .map(|f| (f64::from(f[i]) - mean).powi(2))
                    .sum::<f64>()
                    / 60.0;
                sum += variance.sqrt();
                worst = worst.max(variance.sqrt());
            }
            let mean_deviation = sum / (values / 4 * 3) as f64;
            eprintln!(
                "{lighting:?} (sky {sky}), {phases} phases: per-pixel standard deviation over 60 \
                 still frames: mean {mean_deviation:.4}/255, worst {worst:.3}/255"
            );
            assert!(
                mean_deviation < 0.1 && worst < 3.0,
                "{lighting:?}, {phases} phases flickers: mean {mean_deviation}, worst {worst}"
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
        for phases in [4, 16] {
            for motion in ["pan", "orbit"] {
                let mut full = Frames::new(&gpu, &front_to_back(&settings), 1);
                let mut reuse = Frames::new(&gpu, &settings, phases);
                let mut references = Vec::new();
                let (mut worst, mut sum, mut frames, mut stale) = (0.0f64, 0.0, 0, f64::MAX);
                for frame in 0..24 {
                    let t = frame as f32;
                    let camera = match motion {
                        "pan" => panned(&base, yaw * t),
                        _ => orbited(&base, centre, 1f32.to_radians() * t),
                    };
                    let time = t / 30.0;
                    let image = reuse.draw(&gpu, &camera, time);
                    references.push(full.draw(&gpu, &camera, time));
                    if frame < 8 {
                        continue;
                    }
                    let (mean, _) = difference(&image, &references[frame]);
                    let (old, _) = difference(&image, &references[frame - 8]);
                    worst = worst.max(mean);
                    stale = stale.min(old);
                    sum += mean;
                    frames += 1;
                }
                assert_no_wgpu_errors(&gpu);
                let mean = sum / frames as f64;
                eprintln!(
                    "{lighting:?}{case}, {phases} phases, {motion}: against the same camera mean \
                     {mean:.3}/255, worst frame {worst:.3}/255; against 8 frames before at \
                     least {stale:.3}/255"
                );
                let bound = match (lighting, phases) {
                    (Lighting::Paper, 4) => 0.6,
                    (Lighting::Paper, _) => 1.5,
                    (Lighting::Physical, 4) => 0.5,
                    (Lighting::Physical, _) => 1.1,
                };
                assert!(
                    worst < bound,
                    "{lighting:?}{case}, {phases} phases, {motion}: worst frame {worst}/255 (bound \
                     {bound})"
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
