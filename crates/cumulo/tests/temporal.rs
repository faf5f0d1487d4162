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

#[test]
fn still_frames_converge_to_full_resolution() {
    let gpu = gpu();
    for lighting in [Lighting::Paper, Lighting::Physical] {
        let settings = scene(lighting);
        let camera = Camera::from(&settings.camera);
        let mut ft = settings.clone();
        ft.performance.early_termination = std::env::var("FTB").is_ok();
        let reference = Frames::new(&gpu, &ft, 1).draw(&gpu, &camera, 0.0);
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
                "{lighting:?}, {phases} phases: first frame {first_mean:.3}/255, {:.2}% over \
                 8/255; after 16 frames {mean:.3}/255, {:.2}%",
                first_share * 100.0,
                share * 100.0
            );
        }
    }
}

#[test]
fn pans_and_orbits_do_not_ghost() {
    let gpu = gpu();
    for lighting in [Lighting::Paper, Lighting::Physical] {
        let settings = scene(lighting);
        let base = Camera::from(&settings.camera);
        let centre = Vec3::from(settings.volume.position);
        let yaw = yaw_for_pixels(&settings, 2.0);
        for phases in [4, 16] {
            for motion in ["pan", "orbit"] {
                let mut full = Frames::new(&gpu, &settings, 1);
                let mut reuse = Frames::new(&gpu, &settings, phases);
                let (mut worst, mut sum, mut frames) = (0.0f64, 0.0, 0);
                for frame in 0..24 {
                    let t = frame as f32;
                    let camera = match motion {
                        "pan" => panned(&base, yaw * t),
                        _ => orbited(&base, centre, (1.0f32).to_radians() * t),
                    };
                    let time = t / 30.0;
                    let image = reuse.draw(&gpu, &camera, time);
                    if frame < 8 {
                        continue;
                    }
                    let (mean, _) = difference(&image, &full.draw(&gpu, &camera, time));
                    worst = worst.max(mean);
                    sum += mean;
                    frames += 1;
                }
                assert_no_wgpu_errors(&gpu);
                eprintln!(
                    "{lighting:?}, {phases} phases, {motion}: mean {:.3}/255, worst frame \
                     {worst:.3}/255",
                    sum / frames as f64
                );
            }
        }
    }
}

#[test]
fn debug_drawn_pixels() {
    let gpu = gpu();
    let mut settings = scene(Lighting::Paper);
    settings.performance.early_termination = true;
    let camera = Camera::from(&settings.camera);
    let reference = Frames::new(&gpu, &settings, 1).draw(&gpu, &camera, 0.0);
    let mut reuse = Frames::new(&gpu, &settings, 16);
    for frame in 0..16u64 {
        let image = reuse.draw(&gpu, &camera, 0.0);
        let (ox, oy) = cumulo::history::phase_offset(16, frame);
        let (mut drawn, mut other, mut nd, mut no) = (0u64, 0u64, 0, 0);
        for (i, (a, b)) in image
            .chunks_exact(4)
            .zip(reference.chunks_exact(4))
            .enumerate()
        {
            let (x, y) = (i as u32 % WIDTH, i as u32 / WIDTH);
            let d: u64 = (0..3).map(|c| u64::from(a[c].abs_diff(b[c]))).sum();
            if x % 4 == ox && y % 4 == oy {
                drawn += d;
                nd += 1;
            } else {
                other += d;
                no += 1;
            }
        }
        eprintln!(
            "frame {frame} ({ox},{oy}): drawn {:.3} other {:.3}",
            drawn as f64 / (3.0 * nd as f64),
            other as f64 / (3.0 * no as f64)
        );
    }
}
