//! A long run: thousands of frames with the wind blowing and the settings changing every few
//! frames (sizes and counts included, so buffers and textures are rebuilt). GPU-visible memory
//! (wgpu's count of live buffers, and the bytes of buffers and textures) must return to the
//! same level, process
//! memory must stay within 5% after warm-up, and frame N must equal frame N of a fresh run.

mod common;

use common::{assert_no_wgpu_errors, gpu};
use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::{Camera, Renderer, Settings};

const FRAMES: u32 = 4000;
const WARM_UP: u32 = 200;
const COMPARED_FRAME: u32 = 900;

/// The settings of frame `i`: a small cloud whose knobs cycle every 5 frames through 8 states.
fn settings_at(i: u32) -> Settings {
    let mut s = Settings::default();
    s.volume.light_map_resolution = 64;
    s.billboards.count = 12;
    s.noise.wind = [0.05, 0.01, 0.02];
    match (i / 5) % 8 {
        0 => {}
        1 => s.cone_trace.steps = 8,
        2 => s.billboards.count = 40,  // a bigger instance buffer
        3 => s.volume.resolution = 16, // a smaller volume: rebuilt
        4 => s.noise.octaves = 2,
        5 => s.noise.seed = 3, // a new noise texture
        6 => {
            s.volume.light_map_resolution = 32; // a smaller light map: rebuilt
            s.performance.temporal_phases = 4; // history images made, then dropped
        }
        _ => s.sun.position = [40.0, 10.0, 10.0],
    }
    s
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Memory {
    buffers: isize,
    buffer_bytes: isize,
    texture_bytes: isize,
    resident_bytes: u64,
}

fn memory(gpu: &GpuContext) -> Memory {
    let hal = gpu.device.get_internal_counters().hal;
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .unwrap_or(0);
    Memory {
        buffers: hal.buffers.read(),
        buffer_bytes: hal.buffer_memory.read(),
        texture_bytes: hal.texture_memory.read(),
        resident_bytes: pages * 4096,
    }
}

/// Renders frames `0..frames`, calling `inspect` after each with the frame's index.
fn run(
    gpu: &GpuContext,
    frames: u32,
    mut inspect: impl FnMut(u32, &mut Renderer, &OffscreenTarget),
) {
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let target = OffscreenTarget::new(&gpu.device, 32, 18, format).expect("target");
    let mut renderer =
        Renderer::new(&gpu.device, &gpu.queue, format, &settings_at(0)).expect("renderer");
    for i in 0..frames {
        let settings = settings_at(i);
        renderer
            .set_settings(&gpu.device, &gpu.queue, &settings)
            .expect("valid settings");
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        renderer
            .render(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &target.target(),
                &Camera::from(&settings.camera),
                i as f32 / 30.0,
            )
            .expect("render");
        gpu.queue.submit([encoder.finish()]);
        renderer.after_submit();
        let _ = gpu.device.poll(wgpu::PollType::wait_indefinitely());
        inspect(i, &mut renderer, &target);
    }
}

#[test]
fn thousands_of_changing_frames_keep_memory_flat_and_are_deterministic() {
    let gpu = gpu();
    let mut after_warm_up = None;
    let mut at_end = None;
    let mut compared = None;
    run(&gpu, FRAMES, |i, renderer, target| {
        // Sample at the same point of the 40-frame settings cycle.
        if i == WARM_UP {
            after_warm_up = Some(memory(&gpu));
        }
        if i == FRAMES - 1 - ((FRAMES - 1 - WARM_UP) % 40) {
            at_end = Some(memory(&gpu));
        }
        if i == COMPARED_FRAME {
            let camera = Camera::from(&settings_at(i).camera);
            compared = Some(
                render_and_read(&gpu, renderer, target, &camera, i as f32 / 30.0).expect("frame"),
            );
        }
    });
    assert_no_wgpu_errors(&gpu);
    let (before, after) = (after_warm_up.expect("sampled"), at_end.expect("sampled"));
    eprintln!("memory after {WARM_UP} frames: {before:?}\nmemory after {FRAMES} frames: {after:?}");
    assert_eq!(before.buffers, after.buffers, "live GPU buffers grew");
    // Not `textures`: wgpu-hal 30's Vulkan backend decrements that counter on destruction but
    // never increments it on creation; texture memory is counted correctly.
    assert!(
        after.buffer_bytes <= before.buffer_bytes,
        "GPU buffer memory grew"
    );
    assert!(
        after.texture_bytes <= before.texture_bytes,
        "GPU texture memory grew"
    );
    let growth = after.resident_bytes as f64 / before.resident_bytes.max(1) as f64 - 1.0;
    eprintln!(
        "process memory growth after warm-up: {:.2}%",
        growth * 100.0
    );
    assert!(growth < 0.05, "process memory grew {:.1}%", growth * 100.0);

    // A fresh run with the same inputs draws the same frame.
    let mut fresh = None;
    run(&gpu, COMPARED_FRAME + 1, |i, renderer, target| {
        if i == COMPARED_FRAME {
            let camera = Camera::from(&settings_at(i).camera);
            fresh = Some(
                render_and_read(&gpu, renderer, target, &camera, i as f32 / 30.0).expect("frame"),
            );
        }
    });
    assert!(
        compared == fresh,
        "frame {COMPARED_FRAME} differs between two runs"
    );
    assert_no_wgpu_errors(&gpu);
}
