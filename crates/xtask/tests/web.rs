//! The browser page, tested in headless Chromium with WebGPU on SwiftShader: the page built as
//! `cargo run -p xtask -- web` builds it, served on 127.0.0.1, opened headless; its first
//! canvas frame (posted back as a PNG) must show the cloud and match the native render of the
//! same preset, size and time on this machine's Vulkan device (lavapipe without a GPU). A bad
//! option in the address must be shown on the page, not leave a blank canvas.
//! `cargo test --workspace web` runs these.

use std::time::Duration;

use xtask::{Report, Server};

const WIDTH: u32 = 320;
const HEIGHT: u32 = 180;
const TIME: f32 = 1.0;

/// Opens the page with `query` and returns what it reported (waiting up to 5 minutes:
/// SwiftShader compiles the shaders on the CPU).
fn page_report(query: &str) -> Report {
    // Built once for the tests of this run.
    static SITE: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    let site = SITE.get_or_init(|| xtask::build_page().expect("the page builds"));
    let chromium = xtask::ensure_chromium().expect("chromium");
    let server = Server::start(site, 0).expect("server");
    let profile = xtask::web_target_dir().join(format!("profile-{}", server.port));
    let _browser = xtask::open_headless(&chromium, &server.url(query), &profile).expect("browser");
    let report = server
        .next_report(Duration::from_secs(300))
        .expect("the page reported within 5 minutes");
    let _ = std::fs::remove_dir_all(&profile);
    report
}

/// The native frame: the library on this machine's device, into an `Rgba8Unorm` target (the
/// page's canvas is non-sRGB too; cumulo encodes sRGB itself there).
fn native_frame(preset: &str) -> Vec<u8> {
    let context = pollster::block_on(cumulo::headless::GpuContext::new(
        wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN),
    ))
    .expect("device");
    let settings = cumulo::presets::preset(preset).expect("preset");
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut renderer = cumulo::Renderer::new(&context.device, &context.queue, format, &settings)
        .expect("renderer");
    let target = cumulo::headless::OffscreenTarget::new(&context.device, WIDTH, HEIGHT, format)
        .expect("target");
    let camera = cumulo::Camera::from(&settings.camera);
    cumulo::headless::render_and_read(&context, &mut renderer, &target, &camera, TIME)
        .expect("frame")
}

#[test]
fn web_page_draws_the_preset_as_the_native_renderer_does() {
    let preset = "paper-fig9";
    let query = format!("?preset={preset}&size={WIDTH}x{HEIGHT}&time={TIME}&report=1");
    let pixels = match page_report(&query) {
        Report::Frame(pixels) => pixels,
        Report::Error(message) | Report::Timing(message) => {
            panic!("the page could not draw: {message}")
        }
    };
    assert_eq!(
        pixels.len(),
        (WIDTH * HEIGHT * 4) as usize,
        "the canvas's size"
    );
    let page = image::RgbaImage::from_raw(WIDTH, HEIGHT, pixels).expect("an image");
    // Kept for a look: target/web/page-PRESET.png.
    let _ = page.save(xtask::web_target_dir().join(format!("page-{preset}.png")));
    let native = native_frame(preset);
    let sky = [native[0], native[1], native[2]];
    let (mut cloud, mut sum, mut over, mut worst) = (0usize, 0.0f64, 0usize, 0u8);
    for (p, n) in page.as_raw().chunks_exact(4).zip(native.chunks_exact(4)) {
        let far_from_sky = (0..3).any(|c| n[c].abs_diff(sky[c]) > 24);
        if far_from_sky {
            cloud += 1;
        }
        for c in 0..3 {
            let d = p[c].abs_diff(n[c]);
            sum += f64::from(d);
            worst = worst.max(d);
            if d > 8 {
                over += 1;
            }
        }
    }
    let values = (WIDTH * HEIGHT * 3) as f64;
    let mean = sum / values;
    let share_over = over as f64 / values;
    let page_cloud = page
        .as_raw()
        .chunks_exact(4)
        .filter(|p| (0..3).any(|c| p[c].abs_diff(sky[c]) > 24))
        .count();
    println!(
        "page vs native: mean {mean:.3}/255, {:.2}% over 8/255, worst {worst}; cloud pixels: native {cloud}, page {page_cloud}",
        share_over * 100.0
    );
    assert!(
        cloud > 2000,
        "the native frame shows the cloud ({cloud} px)"
    );
    assert!(
        page_cloud > 2000,
        "the page shows the cloud ({page_cloud} px)"
    );
    assert!(mean < 1.0, "mean difference {mean}/255");
    assert!(
        share_over < 0.01,
        "{:.2}% of values differ by more than 8/255",
        share_over * 100.0
    );
}

#[test]
fn web_page_says_what_is_wrong_with_a_bad_address() {
    match page_report("?preset=nope&report=1") {
        Report::Error(message) => {
            assert!(
                message.contains("nope"),
                "the message names the value: {message}"
            )
        }
        Report::Frame(_) | Report::Timing(_) => panic!("the page drew for an unknown preset"),
    }
}
