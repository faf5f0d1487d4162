//! A pan across `paper-fig9`, drawn at full resolution, with temporal reuse of 4 and 16
//! phases, and at render scale 1/4 (about the cost of 16 phases, no reuse): writes the last
//! frame of each, and each one's difference from the full-resolution frame magnified 8 times,
//! as PNGs into a folder (docs/PERFORMANCE.md shows them).
//!
//! ```sh
//! cargo run --release -p cumulo --example temporal_pan -- docs/renders
//! ```

use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::{Camera, Renderer};
use glam::Quat;

const WIDTH: u32 = 640;
const HEIGHT: u32 = 360;
/// Frames of the pan, and pixels the image moves each frame at its centre.
const FRAMES: u32 = 24;
const PIXELS_PER_FRAME: f32 = 8.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let folder = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "temporal-pan".into()),
    );
    std::fs::create_dir_all(&folder)?;
    let context = pollster::block_on(GpuContext::new(wgpu::Backends::all()))?;
    let settings = cumulo::presets::preset("paper-fig9")?;
    let base = Camera::from(&settings.camera);
    let (fov_y, aspect) = base.projection(WIDTH as f32 / HEIGHT as f32);
    let yaw = (PIXELS_PER_FRAME * 2.0 * (fov_y * 0.5).tan() * aspect / WIDTH as f32).atan();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let target = OffscreenTarget::new(&context.device, WIDTH, HEIGHT, format)?;
    let mut last = Vec::new();
    // (phases, render scale); 0 phases: render scale 1/4 without reuse.
    for phases in [1, 4, 16, 0] {
        let mut settings = settings.clone();
        settings.performance.temporal_phases = phases.max(1);
        if phases == 0 {
            settings.performance.render_scale = 0.25;
        }
        // Every frame here drawn front to back, as the smaller images are, so that the
        // differences are the reuse's and the upsample's, not the blending's rounding.
        settings.performance.early_termination = true;
        let mut renderer = Renderer::new(&context.device, &context.queue, format, &settings)?;
        let mut pixels = Vec::new();
        for frame in 0..FRAMES {
            let mut camera = base;
            let turn = Quat::from_rotation_y(yaw * frame as f32);
            camera.target = camera.position + turn * (base.target - base.position);
            pixels = render_and_read(
                &context,
                &mut renderer,
                &target,
                &camera,
                frame as f32 / 30.0,
            )?;
        }
        let stem = match phases {
            1 => "pan-full-resolution".to_string(),
            0 => "pan-render-scale-quarter".to_string(),
            n => format!("pan-temporal-{n}"),
        };
        let name = format!("{stem}.png");
        image::save_buffer(
            folder.join(&name),
            &pixels,
            WIDTH,
            HEIGHT,
            image::ColorType::Rgba8,
        )?;
        if phases == 1 {
            last = pixels;
        } else {
            let (mut sum, mut over) = (0u64, 0u64);
            for (a, b) in pixels.chunks_exact(4).zip(last.chunks_exact(4)) {
                let d: Vec<u8> = (0..3).map(|c| a[c].abs_diff(b[c])).collect();
                sum += d.iter().map(|&x| u64::from(x)).sum::<u64>();
                over += u64::from(d.iter().any(|&x| x > 8));
            }
            let count = u64::from(WIDTH * HEIGHT);
            println!(
                "{stem}: mean difference from full resolution {:.3}/255, {:.2}% of pixels over \
                 8/255",
                sum as f64 / (3 * count) as f64,
                100.0 * over as f64 / count as f64
            );
            let magnified: Vec<u8> = pixels
                .chunks_exact(4)
                .zip(last.chunks_exact(4))
                .flat_map(|(a, b)| {
                    let d = |c: usize| (a[c].abs_diff(b[c]) as u32 * 8).min(255) as u8;
                    [d(0), d(1), d(2), 255]
                })
                .collect();
            let name = format!("{stem}-difference.png");
            image::save_buffer(
                folder.join(&name),
                &magnified,
                WIDTH,
                HEIGHT,
                image::ColorType::Rgba8,
            )?;
        }
        println!("wrote {name}");
    }
    Ok(())
}
