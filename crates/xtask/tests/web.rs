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
/// The photons the every-preset check traces in a physical preset (`photons=N`).
const PHOTONS: u32 = 100_000;
/// The most clouds the every-preset check draws of a sky (`clouds=N`): each cloud costs its
/// own passes, and at 96x54 `overcast`'s 200 took 106 s (two pages at once) in SwiftShader and
/// natively; the passes are the same for 32 of them.
const SKY_CLOUDS: u32 = 32;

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

/// The native frame of `settings` at `size`, drawn as the viewer draws it (its demo world
/// where the settings have a terrain, its camera controller's view): the library on this
/// machine's device, into an `Rgba8Unorm` target (the viewer's cloud image is non-sRGB too;
/// cumulo encodes sRGB itself there).
fn native_frame(settings: &cumulo::Settings, (width, height): (u32, u32)) -> Vec<u8> {
    let context = pollster::block_on(cumulo::headless::GpuContext::new(
        wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN),
    ))
    .expect("device");
    let (device, queue) = (&context.device, &context.queue);
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut renderer = cumulo::Renderer::new(device, queue, format, settings).expect("renderer");
    let mut world = cumulo_viewer::world::World::new(device, format, settings);
    let target =
        cumulo::headless::OffscreenTarget::new(device, width, height, format).expect("target");
    let mode = if settings.field.enabled {
        cumulo_viewer::CameraMode::Fly
    } else {
        cumulo_viewer::CameraMode::Orbit
    };
    let camera =
        cumulo_viewer::CameraController::new(&cumulo::Camera::from(&settings.camera), mode)
            .camera();
    let mut encoder = device.create_command_encoder(&Default::default());
    world
        .render(
            device,
            queue,
            &mut encoder,
            &mut renderer,
            &target.target(),
            &camera,
            TIME,
        )
        .expect("frame");
    queue.submit([encoder.finish()]);
    renderer.after_submit();
    context.read_texture(&target.texture, 0)
}

fn preset(name: &str) -> cumulo::Settings {
    cumulo::presets::preset(name).expect("preset")
}

/// How a frame the page posted differs from the native one.
struct Difference {
    /// Mean absolute difference of the colour values, in 1/255.
    mean: f64,
    /// Share of the colour values more than 8/255 apart.
    share_over: f64,
    worst: u8,
    /// Pixels away from the sky (the top-left pixel's colour) in the native frame and the page.
    cloud_native: usize,
    cloud_page: usize,
}

/// Compares the page's frame of `settings` at `size` with the native frame, keeping the page's
/// in target/web/page-WHAT.png for a look.
fn compare(
    pixels: Vec<u8>,
    settings: &cumulo::Settings,
    size: (u32, u32),
    what: &str,
) -> Difference {
    assert_eq!(
        pixels.len(),
        (size.0 * size.1 * 4) as usize,
        "{what}: the cloud image's size"
    );
    let page = image::RgbaImage::from_raw(size.0, size.1, pixels).expect("an image");
    let _ = page.save(xtask::web_target_dir().join(format!("page-{what}.png")));
    let native = native_frame(settings, size);
    let sky = [native[0], native[1], native[2]];
    let off_sky = |p: &[u8]| (0..3).any(|c| p[c].abs_diff(sky[c]) > 24);
    let (mut sum, mut over, mut worst) = (0.0f64, 0usize, 0u8);
    for (p, n) in page.as_raw().chunks_exact(4).zip(native.chunks_exact(4)) {
        for c in 0..3 {
            let d = p[c].abs_diff(n[c]);
            sum += f64::from(d);
            worst = worst.max(d);
            if d > 8 {
                over += 1;
            }
        }
    }
    let values = (size.0 * size.1 * 3) as f64;
    let difference = Difference {
        mean: sum / values,
        share_over: over as f64 / values,
        worst,
        cloud_native: native.chunks_exact(4).filter(|p| off_sky(p)).count(),
        cloud_page: page.as_raw().chunks_exact(4).filter(|p| off_sky(p)).count(),
    };
    println!(
        "{what}: page vs native: mean {:.3}/255, {:.2}% over 8/255, worst {}; cloud pixels: native {}, page {}",
        difference.mean,
        difference.share_over * 100.0,
        difference.worst,
        difference.cloud_native,
        difference.cloud_page
    );
    difference
}

/// Checks a frame the page posted against the native frame of `settings`: the cloud in both,
/// a mean difference under 1/255 and under 1% of values more than 8/255 apart.
fn assert_matches_native(pixels: Vec<u8>, settings: &cumulo::Settings, what: &str) {
    let d = compare(pixels, settings, (WIDTH, HEIGHT), what);
    assert!(
        d.cloud_native > 2000,
        "the native frame shows the cloud ({} px)",
        d.cloud_native
    );
    assert!(
        d.cloud_page > 2000,
        "the page shows the cloud ({} px)",
        d.cloud_page
    );
    assert!(d.mean < 1.0, "{what}: mean difference {}/255", d.mean);
    assert!(
        d.share_over < 0.01,
        "{what}: {:.2}% of values differ by more than 8/255",
        d.share_over * 100.0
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

/// Opens the page on `preset` with the settings file `file` (beside the page) handed to the
/// viewer's Load after the first frame; returns what the page said of the file and the cloud
/// image of the frame after it.
fn load_settings_file(preset: &str, file: &str) -> (String, Vec<u8>) {
    load_file(preset, file, "")
}

/// As [`load_settings_file`], the page's address ending in `extra` (`&photons=N`).
fn load_file(preset: &str, file: &str, extra: &str) -> (String, Vec<u8>) {
    let query = format!(
        "?preset={preset}&size={WIDTH}x{HEIGHT}&time={TIME}&report=1&settings={file}{extra}"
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
    (outcome, frames.pop().expect("a frame"))
}

#[test]
fn web_page_keeps_its_settings_when_a_bad_file_is_loaded() {
    // The file the page loads after its first frame, as "load settings" would.
    std::fs::write(site().join("bad-settings.toml"), "[noise]\noctaves = 99\n").expect("write");
    let preset = "paper-fig9";
    let (outcome, frame) = load_settings_file(preset, "bad-settings.toml");
    assert!(
        outcome.starts_with("refused") && outcome.contains("noise.octaves"),
        "the error names the value: {outcome}"
    );
    // The frame after the refusal is still the preset's.
    assert_matches_native(frame, &self::preset(preset), "after-a-bad-file");
}

#[test]
fn web_page_applies_a_good_settings_file() {
    // Another cloud under another sky, handed to the viewer's Load after the first frame.
    let text =
        "extends = \"paper-fig9\"\n[sky]\ncolor = [0.45, 0.25, 0.2]\n[billboards]\nseed = 7\n";
    std::fs::write(site().join("good-settings.toml"), text).expect("write");
    let (outcome, frame) = load_settings_file("paper-fig9", "good-settings.toml");
    assert_eq!(outcome, "applied good-settings.toml");
    let loaded = cumulo::presets::settings_from_toml(text, "good", &mut |_| None).expect("valid");
    assert_ne!(loaded, self::preset("paper-fig9"));
    // The frame after it is the file's, not the preset's.
    assert_matches_native(frame, &loaded, "after-a-good-file");
}

/// A sphere list (docs/DATA.md) handed to the page's Load becomes the cloud, its box fitted,
/// drawn as the native renderer draws the same settings; a bad list is refused by name and the
/// cloud kept.
#[test]
fn web_page_loads_a_sphere_list_and_refuses_a_bad_one() {
    // The preset's own billboards, moved 1.5 units across the view and 20% smaller: as solid
    // a cloud as the preset's, somewhere else.
    let moved: Vec<cumulo::settings::Billboard> =
        cumulo::scene::billboards(&self::preset("paper-fig9"))
            .into_iter()
            .map(|b| cumulo::settings::Billboard {
                offset: [b.offset[0], b.offset[1], b.offset[2] + 1.5],
                radius: b.radius * 0.8,
                density: b.density,
            })
            .collect();
    let list = cumulo::spheres::SphereList::to_csv(&moved);
    std::fs::write(site().join("cloud.csv"), &list).expect("write");
    let (outcome, frame) = load_settings_file("paper-fig9", "cloud.csv");
    assert_eq!(outcome, "applied cloud.csv");
    let mut loaded = self::preset("paper-fig9");
    let parsed = cumulo::spheres::SphereList::parse("cloud.csv", list.as_bytes()).expect("valid");
    std::sync::Arc::new(parsed)
        .apply(&mut loaded)
        .expect("fits");
    assert_matches_native(frame, &loaded, "after-a-sphere-list");

    std::fs::write(site().join("bad.json"), "{\"spheres\": [{\"radius\": 1}]}").expect("write");
    let preset = "paper-fig9";
    let (outcome, frame) = load_settings_file(preset, "bad.json");
    assert!(
        outcome.starts_with("refused")
            && outcome.contains("bad.json")
            && outcome.contains("centre"),
        "the error names the file and what is missing: {outcome}"
    );
    assert_matches_native(frame, &self::preset(preset), "after-a-bad-sphere-list");
}

/// An OpenVDB file (OpenVDB 10's fog ball, `crates/cumulo/tests/vdb/`) handed to the page's
/// Load (its bytes, as the file picker reads them) becomes the cloud in physical lighting,
/// drawn as the native renderer draws the same grid; a file cut short is refused by name and
/// the cloud kept.
#[test]
fn web_page_loads_a_vdb_grid_and_refuses_a_bad_one() {
    let grid = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cumulo/tests/vdb/sphere.vdb"
    );
    let bytes = std::fs::read(grid).expect("the test file");
    std::fs::write(site().join("cloud.vdb"), &bytes).expect("write");
    std::fs::write(site().join("cut.vdb"), &bytes[..bytes.len() / 2]).expect("write");
    // The photons of the every-preset check, in the page and the native frame alike.
    let preset = "cumulus-physical";
    let photons = format!("&photons={PHOTONS}");
    let (outcome, frame) = load_file(preset, "cloud.vdb", &photons);
    assert_eq!(outcome, "applied cloud.vdb");
    let mut loaded = self::preset(preset);
    loaded.physical.photons = PHOTONS;
    let read = cumulo::vdb::DensityGrid::read("cloud.vdb", &bytes, "density").expect("valid");
    std::sync::Arc::new(read).apply(&mut loaded).expect("fits");
    assert_matches_native(frame, &loaded, "after-a-vdb-grid");

    // The refusal under a paper-lit preset, whose second frame is its first (a physical
    // preset's photons go on adding to their estimate).
    let preset = "paper-fig9";
    let (outcome, frame) = load_settings_file(preset, "cut.vdb");
    assert!(
        outcome.starts_with("refused")
            && outcome.contains("cut.vdb")
            && outcome.contains("truncated"),
        "the error names the file and what is wrong: {outcome}"
    );
    assert_matches_native(frame, &self::preset(preset), "after-a-bad-vdb-file");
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

/// Pages the every-preset check keeps open at once: a page waits on its browser part of the
/// time, leaving the CPU idle (measured on this 2-core machine with every cloud of the skies:
/// one page at a time 363 s, two at once 281 s, the CPU then 92% busy).
const PAGES_AT_ONCE: usize = 2;

/// Preset `name`'s first frame in the page (`size`) against the native one: `None` where they
/// match as the every-preset check requires, else what is wrong.
fn check_preset(name: &str, size: (u32, u32)) -> Option<String> {
    let started = std::time::Instant::now();
    let mut settings = preset(name);
    let mut query = format!(
        "?preset={name}&size={}x{}&time={TIME}&report=1",
        size.0, size.1
    );
    if settings.lighting == cumulo::settings::Lighting::Physical {
        // A sky's photons are traced for each of its clouds (overcast's 260).
        let photons = if settings.field.enabled {
            cumulo::settings::MIN_PHOTONS
        } else {
            PHOTONS
        };
        settings.physical.photons = photons;
        query.push_str(&format!("&photons={photons}"));
    }
    if settings.field.enabled && settings.field.max_visible > SKY_CLOUDS {
        settings.field.max_visible = SKY_CLOUDS;
        query.push_str(&format!("&clouds={SKY_CLOUDS}"));
    }
    let failure = match page_report(&query) {
        Report::Frame(pixels) => {
            let d = compare(pixels, &settings, size, name);
            // Looser than the 320x180 checks above: at 96x54 a pixel is a larger share of an
            // edge, and the skies' far clouds are a few pixels each. The skies looser still
            // since they draw the atmosphere's sky (2026-12-24): a deeper blue behind their
            // edges, so the same edge differs by more; `stratocumulus-deck` read 2.426/255 and
            // 5.38% over 8 (1.829 and under 3% before), the bound that plus a quarter.
            let (mean, share) = if settings.field.enabled {
                (3.0, 0.07)
            } else {
                (2.0, 0.03)
            };
            (d.mean >= mean || d.share_over >= share).then(|| {
                format!(
                    "{name}: mean {:.3}/255, {:.2}% over 8/255",
                    d.mean,
                    d.share_over * 100.0
                )
            })
        }
        other => Some(format!("{name}: {other:?}")),
    };
    println!(
        "{name}: checked in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    failure
}

#[test]
fn web_page_draws_every_preset_as_the_native_renderer_does() {
    // Every preset of the viewer's menu, small (the skies take seconds a frame on the CPU):
    // the first cloud image in the page, without a WebGPU error, against the native frame,
    // `PAGES_AT_ONCE` presets at a time (each its own browser, server and native device).
    // The physical presets trace PHOTONS photons (`photons=N`) instead of their 2 million: the
    // first frame traces a whole estimate, a minute or more a preset in SwiftShader; the
    // photons' passes are the same whatever their count. The skies draw at most SKY_CLOUDS
    // clouds (`clouds=N`).
    let size = (96, 54);
    let names = cumulo::presets::NAMES;
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut failures: Vec<(usize, String)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..PAGES_AT_ONCE)
            .map(|_| {
                scope.spawn(|| {
                    let mut failures = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(name) = names.get(i) else {
                            return failures;
                        };
                        failures.extend(check_preset(name, size).map(|f| (i, f)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().expect("a preset's check panicked"))
            .collect()
    });
    failures.sort();
    let failures: Vec<String> = failures.into_iter().map(|(_, f)| f).collect();
    assert!(
        failures.is_empty(),
        "presets that differ in the page: {failures:#?}"
    );
}
