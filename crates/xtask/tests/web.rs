//! The browser page, tested in headless Chromium with WebGPU on SwiftShader: the page built as
//! `cargo run -p xtask -- web` builds it, served on 127.0.0.1, opened headless. The viewer's
//! first cloud image (read back in the page and posted) must show the cloud and match the
//! native render of the same preset, size and time on this machine's Vulkan device (lavapipe
//! without a GPU); a bad settings file must be refused with the settings kept; the screenshot
//! button's path must save the page with its panels and the cloud; a bad option in the address
//! must be shown on the page, not leave a blank canvas. `cargo test --workspace web` runs
//! these.

use std::time::Duration;

use xtask::{Report, Server};

const WIDTH: u32 = 320;
const HEIGHT: u32 = 180;
const TIME: f32 = 1.0;

/// The page, built once for the tests of this run.
fn site() -> &'static std::path::Path {
    static SITE: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    SITE.get_or_init(|| xtask::build_page().expect("the page builds"))
}

/// The page opened with `query` in headless Chromium, and the server that hears its reports.
fn open_page(query: &str) -> (Server, xtask::Browser) {
    let chromium = xtask::ensure_chromium().expect("chromium");
    let server = Server::start(site(), 0).expect("server");
    let profile = xtask::web_target_dir().join(format!("profile-{}", server.port));
    let browser = xtask::open_headless(&chromium, &server.url(query), &profile).expect("browser");
    (server, browser)
}

/// The page's next report (waiting up to 5 minutes: SwiftShader compiles the shaders and
/// draws on the CPU).
fn next(server: &Server) -> Report {
    server
        .next_report(Duration::from_secs(300))
        .expect("the page reported within 5 minutes")
}

/// Opens the page with `query` and returns the first thing it reported.
fn page_report(query: &str) -> Report {
    let (server, _browser) = open_page(query);
    next(&server)
}

/// The native frame of `settings`: the library on this machine's device, into an
/// `Rgba8Unorm` target (the viewer's cloud image is non-sRGB too; cumulo encodes sRGB itself
/// there).
fn native_frame(settings: &cumulo::Settings) -> Vec<u8> {
    let context = pollster::block_on(cumulo::headless::GpuContext::new(
        wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN),
    ))
    .expect("device");
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut renderer =
        cumulo::Renderer::new(&context.device, &context.queue, format, settings).expect("renderer");
    let target = cumulo::headless::OffscreenTarget::new(&context.device, WIDTH, HEIGHT, format)
        .expect("target");
    let camera = cumulo::Camera::from(&settings.camera);
    cumulo::headless::render_and_read(&context, &mut renderer, &target, &camera, TIME)
        .expect("frame")
}

fn preset(name: &str) -> cumulo::Settings {
    cumulo::presets::preset(name).expect("preset")
}

/// Checks a frame the page posted against the native frame of `settings`: the cloud in both,
/// a mean difference under 1/255 and under 1% of values more than 8/255 apart.
fn assert_matches_native(pixels: Vec<u8>, settings: &cumulo::Settings, what: &str) {
    assert_eq!(
        pixels.len(),
        (WIDTH * HEIGHT * 4) as usize,
        "the canvas's size"
    );
    let page = image::RgbaImage::from_raw(WIDTH, HEIGHT, pixels).expect("an image");
    // Kept for a look: target/web/page-WHAT.png.
    let _ = page.save(xtask::web_target_dir().join(format!("page-{what}.png")));
    let native = native_frame(settings);
    let sky = [native[0], native[1], native[2]];
    let (mut cloud, mut sum, mut over, mut worst) = (0usize, 0.0f64, 0usize, 0u8);
    for (p, n) in page.as_raw().chunks_exact(4).zip(native.chunks_exact(4)) {
        if (0..3).any(|c| n[c].abs_diff(sky[c]) > 24) {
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
        "{what}: page vs native: mean {mean:.3}/255, {:.2}% over 8/255, worst {worst}; cloud pixels: native {cloud}, page {page_cloud}",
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
    assert!(mean < 1.0, "{what}: mean difference {mean}/255");
    assert!(
        share_over < 0.01,
        "{what}: {:.2}% of values differ by more than 8/255",
        share_over * 100.0
    );
}

#[test]
fn web_page_draws_the_preset_as_the_native_renderer_does() {
    let preset = "paper-fig9";
    let query = format!("?preset={preset}&size={WIDTH}x{HEIGHT}&time={TIME}&report=1");
    match page_report(&query) {
        Report::Frame(pixels) => {
            assert_matches_native(pixels, &self::preset(preset), "first-frame")
        }
        other => panic!("the page could not draw: {other:?}"),
    }
}

#[test]
fn web_page_keeps_its_settings_when_a_bad_file_is_loaded() {
    // The file the page loads after its first frame, as "load settings" would.
    std::fs::write(site().join("bad-settings.toml"), "[noise]\noctaves = 99\n").expect("write");
    let preset = "paper-fig9";
    let query = format!(
        "?preset={preset}&size={WIDTH}x{HEIGHT}&time={TIME}&report=1&settings=bad-settings.toml"
    );
    let (server, _browser) = open_page(&query);
    let mut frames = Vec::new();
    let mut outcome = None;
    while frames.len() < 2 {
        match next(&server) {
            Report::Frame(pixels) => frames.push(pixels),
            Report::Settings(text) => outcome = Some(text),
            Report::Error(message) => panic!("the page stopped: {message}"),
            Report::Timing(_) | Report::Saved { .. } => {}
        }
    }
    let outcome = outcome.expect("the page said what became of the file");
    assert!(
        outcome.starts_with("refused") && outcome.contains("noise.octaves"),
        "the error names the value: {outcome}"
    );
    // The frame after the refusal is still the preset's.
    assert_matches_native(
        frames.pop().expect("a frame"),
        &self::preset(preset),
        "after-a-bad-file",
    );
}

#[test]
fn web_page_applies_a_good_settings_file() {
    // Another cloud under another sky, handed to the viewer's Load after the first frame.
    let text =
        "extends = \"paper-fig9\"\n[sky]\ncolor = [0.45, 0.25, 0.2]\n[billboards]\nseed = 7\n";
    std::fs::write(site().join("good-settings.toml"), text).expect("write");
    let query = format!(
        "?preset=paper-fig9&size={WIDTH}x{HEIGHT}&time={TIME}&report=1&settings=good-settings.toml"
    );
    let (server, _browser) = open_page(&query);
    let mut frames = Vec::new();
    let mut outcome = None;
    while frames.len() < 2 {
        match next(&server) {
            Report::Frame(pixels) => frames.push(pixels),
            Report::Settings(text) => outcome = Some(text),
            Report::Error(message) => panic!("the page stopped: {message}"),
            Report::Timing(_) | Report::Saved { .. } => {}
        }
    }
    let outcome = outcome.expect("the page said what became of the file");
    assert_eq!(outcome, "applied good-settings.toml");
    let loaded = cumulo::presets::settings_from_toml(text, "good", &mut |_| None).expect("valid");
    assert_ne!(loaded, self::preset("paper-fig9"));
    // The frame after it is the file's, not the preset's.
    assert_matches_native(frames.pop().expect("a frame"), &loaded, "after-a-good-file");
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
        other => panic!("the page drew for an unknown preset: {other:?}"),
    }
}

#[test]
fn web_page_screenshot_shows_the_viewer_panels_and_the_cloud() {
    // The viewer's own screenshot path (the Screenshot button, F12) at frame 3; headless, the
    // page posts the file it would download.
    let (server, _browser) = open_page("?preset=paper-fig9&time=1&report=1&screenshot=3");
    let png = loop {
        match next(&server) {
            Report::Saved { name, bytes } => {
                assert_eq!(name, "cumulo-screenshot.png");
                break bytes;
            }
            Report::Error(message) => panic!("the page stopped: {message}"),
            _ => {}
        }
    };
    let image = image::load_from_memory(&png)
        .expect("the screenshot is a PNG")
        .to_rgba8();
    let _ = image.save(xtask::web_target_dir().join("page-screenshot.png"));
    let (width, height) = image.dimensions();
    println!("screenshot {width}x{height}");
    assert!(
        width >= 800 && height >= 400,
        "the screenshot is the page's canvas ({width}x{height})"
    );
    // The settings panel on the left: egui's dark panel with lighter text on it.
    let (mut dark, mut text, mut panel) = (0, 0, 0);
    for x in 10..300 {
        for y in 80..height - 20 {
            panel += 1;
            let [r, g, b, _] = image.get_pixel(x, y).0;
            if r.abs_diff(g) < 6 && g.abs_diff(b) < 6 {
                if r < 60 {
                    dark += 1;
                } else if r > 140 {
                    text += 1;
                }
            }
        }
    }
    println!("panel: {dark} dark and {text} text pixels of {panel}");
    assert!(
        dark * 2 > panel,
        "no dark UI panel on the left ({dark} of {panel} pixels)"
    );
    assert!(text > 500, "no text in the panel ({text} pixels)");
    // The view on the right: the paper's sky and the bright cloud.
    let (mut sky, mut cloud, mut total) = (0, 0, 0);
    for x in (400..width - 20).step_by(2) {
        for y in (100..height - 20).step_by(2) {
            total += 1;
            let [r, g, b, _] = image.get_pixel(x, y).0;
            if r.abs_diff(51) <= 3 && g.abs_diff(77) <= 3 && b.abs_diff(128) <= 3 {
                sky += 1;
            }
            if r > 150 && g > 150 && b > 150 {
                cloud += 1;
            }
        }
    }
    println!("view: {sky} sky and {cloud} cloud pixels of {total}");
    assert!(
        sky * 10 > total,
        "too little sky in the view: {sky} of {total}"
    );
    assert!(
        cloud * 50 > total,
        "no bright cloud in the view: {cloud} of {total}"
    );
}

#[test]
fn web_page_says_so_when_the_device_is_lost() {
    // The device destroyed at frame 2 (fault injection, the path a lost GPU takes): the page
    // must say so instead of leaving a still canvas.
    let (server, _browser) = open_page("?preset=paper-fig9&size=64x36&time=1&report=1&lose=2");
    loop {
        match next(&server) {
            Report::Error(message) => {
                assert!(
                    message.contains("device was lost"),
                    "the page says the device was lost: {message}"
                );
                break;
            }
            Report::Frame(_) => {}
            other => panic!("unexpected report: {other:?}"),
        }
    }
}
