//! Flying through a cloud (issue 11): 60 frames along a straight path from outside a cloud,
//! through its middle and out of the other side, in both lighting modes. No pixel may be NaN
//! or infinite, no frame dark, and consecutive frames must change smoothly: the worst change
//! between two frames stays under a bound, and flying the same path in 120 frames must
//! nearly halve it. A change that does not shrink with the step is a pop (a billboard clipped
//! by the near plane, a slab); leaving a dense cloud's edge shrinks.

mod common;

use common::{assert_no_wgpu_errors, gpu};
use cumulo::headless::{render_and_read, OffscreenTarget};
use cumulo::{presets, Camera, Renderer};
use glam::Vec3;

const FRAMES: usize = 60;
const WIDTH: u32 = 64;
const HEIGHT: u32 = 36;

/// The camera of frame `i` of `frames`: from 12 units before the cloud's center to 12 after,
/// along +x, a little off the center line.
fn camera(center: Vec3, i: usize, frames: usize, base: &Camera) -> Camera {
    let s = i as f32 / (frames - 1) as f32;
    let position = center + Vec3::new(-12.0 + 24.0 * s, 0.4, 0.3);
    Camera {
        position,
        target: position + Vec3::X,
        near: 0.1,
        ..*base
    }
}

/// The frames' luminance in the target's own units, per pixel.
fn fly(preset: &str, format: wgpu::TextureFormat, count: usize) -> Vec<Vec<f32>> {
    let gpu = gpu();
    let settings = common::octaves(presets::preset(preset).expect("preset"));
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let target = OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, format).expect("target");
    let base = Camera::from(&settings.camera);
    let center = Vec3::from(settings.volume.position);
    let frames: Vec<Vec<f32>> = (0..count)
        .map(|i| {
            let camera = camera(center, i, count, &base);
            let bytes = render_and_read(&gpu, &mut renderer, &target, &camera, 0.0).expect("frame");
            let rgba: Vec<f32> = if format == wgpu::TextureFormat::Rgba16Float {
                bytes
                    .chunks_exact(2)
                    .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                    .collect()
            } else {
                bytes.iter().map(|&b| f32::from(b) / 255.0).collect()
            };
            rgba.chunks_exact(4)
                .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
                .collect()
        })
        .collect();
    assert_no_wgpu_errors(&gpu);
    // CUMULO_FLY_DUMP=DIR writes each frame's luminance as a grey PNG, to look at a failure.
    if let Some(dir) = std::env::var_os("CUMULO_FLY_DUMP").filter(|_| count == FRAMES) {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).expect("dump folder");
        for (i, frame) in frames.iter().enumerate() {
            let grey: Vec<u8> = frame
                .iter()
                .map(|l| (l.clamp(0.0, 1.0) * 255.0) as u8)
                .collect();
            image::save_buffer(
                dir.join(format!("{preset}-{i:02}.png")),
                &grey,
                WIDTH,
                HEIGHT,
                image::ColorType::L8,
            )
            .expect("dump");
        }
    }
    frames
}

/// The mean luminance of the frames, and the mean change between consecutive frames relative
/// to it, pair by pair.
fn changes(preset: &str, frames: &[Vec<f32>]) -> (f32, Vec<f32>) {
    for (i, frame) in frames.iter().enumerate() {
        assert!(
            frame.iter().all(|l| l.is_finite()),
            "{preset}: frame {i} has a NaN or infinite pixel"
        );
    }
    let mean_luminance =
        frames.iter().flatten().sum::<f32>() / (frames.len() * frames[0].len()) as f32;
    let changes = frames
        .windows(2)
        .map(|pair| {
            pair[0]
                .iter()
                .zip(&pair[1])
                .map(|(a, b)| (a - b).abs())
                .sum::<f32>()
                / pair[0].len() as f32
                / mean_luminance
        })
        .collect();
    (mean_luminance, changes)
}

/// Checks the flight: finite, no dark frame, the worst change between frames at most `bound`
/// and at most 0.75 of it when the path is flown in twice the frames. The path's step is 0.41
/// units; leaving the back of paper-fig9-physical (σt up to 4) changes the whole frame by
/// 28% in one step, by 19% in half of it (measured on lavapipe).
fn check(preset: &str, format: wgpu::TextureFormat, bound: f32) {
    let frames = fly(preset, format, FRAMES);
    let (mean_luminance, steps) = changes(preset, &frames);
    let finer = fly(preset, format, 2 * FRAMES);
    let worst_finer = changes(preset, &finer).1.into_iter().fold(0.0f32, f32::max);
    let (worst, at) =
        steps.iter().enumerate().fold(
            (0.0f32, 0),
            |(w, at), (i, &c)| if c > w { (c, i) } else { (w, at) },
        );
    let median = {
        let mut sorted = steps.clone();
        sorted.sort_by(f32::total_cmp);
        sorted[sorted.len() / 2]
    };
    // Inside the cloud the picture stays bright: no frame darker than a third of the mean.
    let darkest = frames
        .iter()
        .map(|f| f.iter().sum::<f32>() / f.len() as f32)
        .fold(f32::INFINITY, f32::min);
    eprintln!(
        "{preset}: mean luminance {mean_luminance:.3}, darkest frame {darkest:.3}; change between \
         frames: median {:.2}%, worst {:.2}% (frames {at}-{}); in {} frames worst {:.2}%",
        median * 100.0,
        worst * 100.0,
        at + 1,
        2 * FRAMES,
        worst_finer * 100.0
    );
    assert!(
        worst <= bound,
        "{preset}: frames {at} and {} differ by {:.1}% of the mean luminance (allowed {:.1}%)",
        at + 1,
        worst * 100.0,
        bound * 100.0
    );
    assert!(
        worst_finer <= 0.75 * worst,
        "{preset}: halving the step left the worst change at {:.1}% (from {:.1}%): a pop",
        worst_finer * 100.0,
        worst * 100.0
    );
    assert!(
        darkest > mean_luminance / 3.0,
        "{preset}: a frame of mean luminance {darkest} (the flight's mean is {mean_luminance})"
    );
}

#[test]
fn flying_through_a_paper_cloud_is_continuous() {
    check("paper-fig9", wgpu::TextureFormat::Rgba8Unorm, 0.25);
}

#[test]
fn flying_through_a_physical_cloud_is_continuous() {
    check(
        "paper-fig9-physical",
        wgpu::TextureFormat::Rgba16Float,
        0.30,
    );
}
