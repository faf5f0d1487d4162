//! The `cumulo` command as a user runs it: real renders on the suite's GPU, and every kind of
//! bad input answered with a clear error, a non-zero exit and no file left behind.

use std::path::Path;
use std::process::{Command, Output};

/// `cumulo ARGS…` in `dir`, without a display: plain `cumulo` must take its headless path here.
fn cumulo_command(dir: &Path, args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_cumulo"));
    command
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY");
    command
}

fn cumulo(dir: &Path, args: &[&str]) -> Output {
    cumulo_command(dir, args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .expect("run cumulo")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn assert_fails_with(output: &Output, needles: &[&str]) {
    assert!(
        !output.status.success(),
        "expected failure; stdout: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    let message = stderr(output);
    for needle in needles {
        assert!(
            message.contains(needle),
            "expected `{needle}` in: {message}"
        );
    }
    assert!(!message.contains("panicked"), "panicked: {message}");
}

/// `cumulo render --settings SETTINGS --size 96x54 -o OUT EXTRA…` in `dir`.
fn render_settings(dir: &Path, settings: &str, extra: &[&str], out: &str) -> Output {
    let mut args = vec![
        "render",
        "--settings",
        settings,
        "--size",
        "96x54",
        "-o",
        out,
    ];
    args.extend_from_slice(extra);
    cumulo(dir, &args)
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn render_writes_a_png_with_the_paper_sky() {
    let dir = tempfile::tempdir().expect("tempdir");
    let output = cumulo(
        dir.path(),
        &[
            "render",
            "--preset",
            "paper-fig9",
            "--size",
            "96x54",
            "-o",
            "fig9.png",
        ],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let image = image::open(dir.path().join("fig9.png"))
        .expect("png")
        .to_rgba8();
    assert_eq!(image.dimensions(), (96, 54));
    assert_eq!(
        image.get_pixel(0, 53).0,
        [51, 77, 128, 255],
        "the paper's sky, unencoded"
    );
    let center = image.get_pixel(48, 27).0;
    assert!(
        center[0] > 80,
        "the cloud should cover the center: {center:?}"
    );
    assert_eq!(files_in(dir.path()), ["fig9.png"], "no temporary file left");
}

#[test]
fn render_writes_a_linear_exr() {
    let dir = tempfile::tempdir().expect("tempdir");
    let output = cumulo(
        dir.path(),
        &["render", "--size", "32x18", "-o", "clouds.exr"],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let image = image::open(dir.path().join("clouds.exr"))
        .expect("exr")
        .to_rgba32f();
    let corner = image.get_pixel(0, 17).0;
    assert!(
        (corner[0] - 0.2).abs() < 0.01 && (corner[2] - 0.5).abs() < 0.01,
        "{corner:?}"
    );
}

#[test]
fn settings_file_renders_and_bad_files_are_explained() {
    let dir = tempfile::tempdir().expect("tempdir");
    let shown = cumulo(dir.path(), &["presets", "show", "paper-fig12"]);
    assert!(shown.status.success());
    std::fs::write(dir.path().join("mine.toml"), &shown.stdout).expect("write");
    let ok = cumulo(
        dir.path(),
        &[
            "render",
            "--settings",
            "mine.toml",
            "--size",
            "32x18",
            "-o",
            "a.png",
        ],
    );
    assert!(ok.status.success(), "{}", stderr(&ok));

    std::fs::write(dir.path().join("typo.toml"), "[noise]\noctavez = 3\n").expect("write");
    let typo = cumulo(
        dir.path(),
        &["render", "--settings", "typo.toml", "-o", "b.png"],
    );
    assert_fails_with(&typo, &["typo.toml", "octavez", "octaves", "line 2"]);

    std::fs::write(
        dir.path().join("type.toml"),
        "[cone_trace]\nsteps = \"many\"\n",
    )
    .expect("write");
    let wrong_type = cumulo(
        dir.path(),
        &["render", "--settings", "type.toml", "-o", "b.png"],
    );
    assert_fails_with(&wrong_type, &["steps", "line 2", "expected u32"]);

    std::fs::write(dir.path().join("range.toml"), "[cone_trace]\nangle = 7.0\n").expect("write");
    let range = cumulo(
        dir.path(),
        &["render", "--settings", "range.toml", "-o", "b.png"],
    );
    assert_fails_with(&range, &["cone_trace.angle", "7", "[0, 3.1]"]);
    assert!(!dir.path().join("b.png").exists());
}

#[test]
fn unknown_preset_lists_the_presets() {
    let dir = tempfile::tempdir().expect("tempdir");
    let output = cumulo(dir.path(), &["render", "--preset", "fig9", "-o", "x.png"]);
    assert_fails_with(&output, &["unknown preset `fig9`", "paper-fig9", "default"]);
}

#[test]
fn bad_sizes_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let zero = cumulo(dir.path(), &["render", "--size", "0x10", "-o", "x.png"]);
    assert_fails_with(&zero, &["width must be at least 1"]);
    let garbage = cumulo(dir.path(), &["render", "--size", "big", "-o", "x.png"]);
    assert_fails_with(&garbage, &["WIDTHxHEIGHT"]);
    let huge = cumulo(
        dir.path(),
        &["render", "--size", "100000x10", "-o", "x.png"],
    );
    assert_fails_with(&huge, &["max_texture_dimension_2d"]);
    assert_eq!(files_in(dir.path()), Vec::<String>::new());
}

#[test]
fn unwritable_output_leaves_nothing_behind_and_keeps_what_was_there() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = cumulo(
        dir.path(),
        &["render", "--size", "16x16", "-o", "no/such/folder/x.png"],
    );
    assert_fails_with(&missing, &["no/such/folder/x.png"]);
    // A directory where the image should go: the rename fails, the directory stays as it was.
    std::fs::create_dir(dir.path().join("taken.png")).expect("mkdir");
    std::fs::write(dir.path().join("taken.png/keep.txt"), "mine").expect("write");
    let taken = cumulo(
        dir.path(),
        &["render", "--size", "16x16", "-o", "taken.png"],
    );
    assert_fails_with(&taken, &["taken.png"]);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("taken.png/keep.txt")).expect("kept"),
        "mine"
    );
    assert_eq!(
        files_in(dir.path()),
        ["taken.png"],
        "no temporary file left"
    );
    let extension = cumulo(dir.path(), &["render", "--size", "16x16", "-o", "x.jpg"]);
    assert_fails_with(&extension, &[".jpg", ".png or .exr"]);
}

#[test]
fn debug_images_are_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    for mode in ["position-map", "depth-map", "volume", "voxels", "noise"] {
        let file = format!("{mode}.png");
        let output = cumulo(
            dir.path(),
            &["render", "--debug", mode, "--size", "64x64", "-o", &file],
        );
        assert!(output.status.success(), "{mode}: {}", stderr(&output));
        let image = image::open(dir.path().join(&file)).expect("png").to_rgba8();
        let first = image.get_pixel(0, 0).0;
        assert!(
            image.pixels().any(|p| p.0 != first),
            "{mode}: the image is one flat color"
        );
    }
}

#[test]
fn animate_writes_a_gif_and_a_png_sequence() {
    let dir = tempfile::tempdir().expect("tempdir");
    let gif = cumulo(
        dir.path(),
        &["animate", "--frames", "3", "--size", "32x18", "-o", "a.gif"],
    );
    assert!(gif.status.success(), "{}", stderr(&gif));
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.path().join("a.gif")).expect("gif"),
    ))
    .expect("decode");
    use image::AnimationDecoder;
    assert_eq!(decoder.into_frames().count(), 3);
    let folder = cumulo(
        dir.path(),
        &[
            "animate", "--frames", "2", "--size", "32x18", "-o", "frames",
        ],
    );
    assert!(folder.status.success(), "{}", stderr(&folder));
    assert_eq!(
        files_in(&dir.path().join("frames")),
        ["frame_0000.png", "frame_0001.png"]
    );
}

#[test]
fn presets_and_info_and_the_plain_command() {
    let dir = tempfile::tempdir().expect("tempdir");
    let list = cumulo(dir.path(), &["presets"]);
    let text = String::from_utf8_lossy(&list.stdout);
    for name in cumulo::presets::NAMES {
        assert!(text.contains(name), "{name} missing from: {text}");
    }
    let info = cumulo(dir.path(), &["info"]);
    assert!(info.status.success(), "{}", stderr(&info));
    assert!(String::from_utf8_lossy(&info.stdout).contains("max_texture_dimension_3d"));
    let plain = cumulo(dir.path(), &[]);
    assert!(plain.status.success(), "{}", stderr(&plain));
    assert!(String::from_utf8_lossy(&plain.stdout).contains("clouds.png"));
    assert!(dir.path().join("clouds.png").exists());
    for command in ["render", "animate", "presets", "info"] {
        let help = cumulo(dir.path(), &[command, "--help"]);
        assert!(help.status.success(), "{command} --help");
    }
}

/// wgpu's GL backend (Mesa llvmpipe here) renders the same image as Vulkan: the volume is
/// written through storage buffers, so GL's slice-0-only 3D storage textures do not matter.
/// With temporal reuse of 16 phases (`render` then draws 16 frames, the converged still),
/// both backends give that image too: the layer's two targets, the resolve and the upsample.
#[test]
fn gl_backend_renders_what_vulkan_renders() {
    let dir = tempfile::tempdir().expect("tempdir");
    let render = |backend: &str, phases: &str, output: &str| {
        let run = cumulo(
            dir.path(),
            &[
                "--backend",
                backend,
                "render",
                "--size",
                "80x45",
                "--temporal-phases",
                phases,
                "-o",
                output,
            ],
        );
        assert!(run.status.success(), "{}", stderr(&run));
        image::open(dir.path().join(output))
            .expect("png")
            .to_rgba8()
    };
    // Over the cloud's pixels (in either image, those more than 4/255 from the constant sky
    // of the corner), the mean and the worst 16x16 window: the cloud is 8% of the frame, so a
    // whole-frame mean would hide a difference twelve times its size.
    let over_the_cloud = |a: &image::RgbaImage, b: &image::RgbaImage| -> (f64, f64, usize) {
        let sky = a.get_pixel(0, 0).0;
        let cloud = |p: &image::Rgba<u8>| (0..3).any(|c| p.0[c].abs_diff(sky[c]) > 4);
        let (width, height) = a.dimensions();
        let at = |x: u32, y: u32| {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            let difference = (0..3)
                .map(|c| f64::from(p.0[c].abs_diff(q.0[c])))
                .sum::<f64>();
            (cloud(p) || cloud(q)).then_some(difference / 3.0)
        };
        let mean_over = |xs: std::ops::Range<u32>, ys: std::ops::Range<u32>| {
            let values: Vec<f64> = ys
                .flat_map(|y| xs.clone().filter_map(move |x| at(x, y)))
                .collect();
            (
                values.iter().sum::<f64>() / values.len().max(1) as f64,
                values.len(),
            )
        };
        let (mean, pixels) = mean_over(0..width, 0..height);
        let mut worst_window: f64 = 0.0;
        for y in (0..=height - 16).step_by(8) {
            for x in (0..=width - 16).step_by(8) {
                let (window, count) = mean_over(x..x + 16, y..y + 16);
                if count >= 64 {
                    worst_window = worst_window.max(window);
                }
            }
        }
        (mean, worst_window, pixels)
    };
    let check = |what: &str, a: &image::RgbaImage, b: &image::RgbaImage, bounds: (f64, f64)| {
        let (mean, window, pixels) = over_the_cloud(a, b);
        eprintln!(
            "{what}: over {pixels} cloud pixels, mean {mean:.3}/255, worst window {window:.3}/255"
        );
        assert!(pixels > 200, "{what}: {pixels} cloud pixels");
        assert!(
            mean < bounds.0 && window < bounds.1,
            "{what}: {mean:.3}/255 over the cloud (allowed {}), worst window {window:.3}/255 \
             (allowed {})",
            bounds.0,
            bounds.1
        );
    };
    let vulkan = render("vulkan", "1", "vk.png");
    let temporal = render("vulkan", "16", "vk-temporal.png");
    for (phases, output, on_vulkan) in [
        ("1", "gl.png", &vulkan),
        ("16", "gl-temporal.png", &temporal),
    ] {
        let gl = render("gl", phases, output);
        let what = format!("GL against Vulkan, {phases} phases");
        check(&what, on_vulkan, &gl, BACKENDS);
    }
    check(
        "16 phases against the full-resolution frame (Vulkan)",
        &vulkan,
        &temporal,
        CONVERGED,
    );
}

/// GL against Vulkan over the cloud's pixels, (mean, worst window) in 1/255 steps: measured
/// at most 0.011 and 0.017 (either reuse), the bound six times that and more: another driver's
/// rounding stays under a tenth of a step, a real difference in a pass does not.
const BACKENDS: (f64, f64) = (0.1, 0.25);
/// The converged 16-phase frame against the full-resolution one (the layer's front-to-back
/// blending against the back-to-front default, docs/PERFORMANCE.md): measured 1.171 and 1.325;
/// the margin (+0.3, +0.7) covers a GL or Vulkan driver's rounding of the same blend.
const CONVERGED: (f64, f64) = (1.5, 2.0);

/// The benchmark runs, prints its table and writes JSON that parses, with a timing for every
/// pass on an adapter with timestamp queries (lavapipe has them), the side-by-side comparison
/// with the first implementation, and a plot per sweep. No timing is asserted.
#[test]
fn bench_runs_and_its_json_parses() {
    let dir = tempfile::tempdir().expect("tempdir");
    let output = cumulo(
        dir.path(),
        &[
            "bench",
            "--size",
            "64x36",
            "--frames",
            "3",
            "--warmup",
            "1",
            "--orbit",
            "--sweep",
            "billboards=5,20",
            "--json",
            "bench.json",
            "--compare",
            "--plots",
            "plots",
        ],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let table = String::from_utf8_lossy(&output.stdout);
    assert!(
        table.contains("adapter:") && table.contains("billboards=20") && table.contains("speedup"),
        "{table}"
    );
    let text = std::fs::read_to_string(dir.path().join("bench.json")).expect("json");
    let report: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    let measurements = report["measurements"].as_array().expect("measurements");
    assert_eq!(measurements.len(), 3);
    assert_eq!(measurements[1]["billboards"], 5);
    for m in measurements {
        let passes = cumulo::timing::TIMED_PASSES.len();
        assert_eq!(
            m["gpu_passes"].as_array().map(Vec::len),
            Some(passes),
            "{m}"
        );
        assert!(m["wall_frame"]["median_ms"]
            .as_f64()
            .is_some_and(|ms| ms > 0.0));
    }
    let firsts = report["first_implementation"].as_array().expect("first");
    assert_eq!(firsts.len(), 3);
    let comparisons = report["comparisons"].as_array().expect("comparisons");
    assert_eq!(comparisons.len(), 3);
    for c in comparisons {
        assert!(c["speedup"].as_f64().is_some_and(|x| x > 0.0), "{c}");
        // Same scene, same size: the images agree within the golden-image tolerance.
        assert!(
            c["image_mean_difference"]
                .as_f64()
                .is_some_and(|d| d <= 1.0),
            "{c}"
        );
    }
    let plot = image::open(dir.path().join("plots/sweep-billboards.png"))
        .expect("the billboards plot is a PNG")
        .to_rgb8();
    assert_eq!(plot.dimensions(), (900, 560));
    let inked = plot.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(inked > 5_000, "the plot has only {inked} non-white pixels");
    let replot = cumulo(
        dir.path(),
        &["bench", "--replot", "bench.json", "--plots", "again"],
    );
    assert!(replot.status.success(), "{}", stderr(&replot));
    let again = std::fs::read(dir.path().join("again/sweep-billboards.png")).expect("replot");
    let first = std::fs::read(dir.path().join("plots/sweep-billboards.png")).expect("plot");
    assert!(
        again == first,
        "the replot of the saved run differs from the plot"
    );
    let no_sweep = cumulo(dir.path(), &["bench", "--plots", "p"]);
    assert_fails_with(&no_sweep, &["--plots", "--sweep"]);
    let bad = cumulo(dir.path(), &["bench", "--sweep", "volume=48"]);
    assert_fails_with(&bad, &["volume.resolution", "power of two"]);
}

/// No adapter for the chosen backend: a message that says what was looked for and how to fix
/// it, and a non-zero exit.
#[test]
fn no_adapter_says_how_to_fix_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    for command in [
        &["--backend", "metal", "info"][..],
        &["--backend", "dx12", "render", "-o", "x.png"],
    ] {
        let output = cumulo(dir.path(), command);
        assert_fails_with(
            &output,
            &["no GPU adapter", "mesa-vulkan-drivers", "WGPU_BACKEND"],
        );
    }
    assert!(!dir.path().join("x.png").exists());
}

/// `export-density` writes the extinction grid (f32, dims³ values, non-negative, not empty)
/// and a sidecar that parses and names the dims, the box, the camera, the sun and the medium;
/// a paper preset is exported as its physical-lighting version; a sky is exported as the sum
/// of the grids of the clouds its view prepares, over the union of their boxes (each listed in
/// the sidecar); a wrong extension and a sky whose view holds no cloud are refused and nothing
/// is written.
#[test]
fn export_density_writes_the_grid_and_its_sidecar() {
    let dir = tempfile::tempdir().expect("tempdir");
    let output = cumulo(
        dir.path(),
        &[
            "export-density",
            "--preset",
            "cumulus-physical",
            "-o",
            "cloud.f32",
        ],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let sidecar: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("cloud.json")).expect("sidecar"),
    )
    .expect("valid JSON");
    let dims: Vec<u64> = sidecar["dims"]
        .as_array()
        .expect("dims")
        .iter()
        .filter_map(serde_json::Value::as_u64)
        .collect();
    assert_eq!(dims, [64, 64, 64]);
    for key in ["bounds_min", "bounds_max", "camera", "sun", "sky", "medium"] {
        assert!(!sidecar[key].is_null(), "sidecar lacks {key}: {sidecar}");
    }
    assert_eq!(sidecar["medium"]["albedo"].as_f64(), Some(0.99f32.into()));
    let bytes = std::fs::read(dir.path().join("cloud.f32")).expect("grid");
    assert_eq!(bytes.len(), 64 * 64 * 64 * 4);
    let values: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert!(values.iter().all(|v| v.is_finite() && *v >= 0.0));
    let filled = values.iter().filter(|v| **v > 0.1).count();
    assert!(
        filled > 1000 && filled < values.len(),
        "{filled} of {} grid points hold cloud",
        values.len()
    );
    let paper = cumulo(
        dir.path(),
        &["export-density", "--preset", "paper-fig9", "-o", "fig9.f32"],
    );
    assert!(paper.status.success(), "{}", stderr(&paper));
    let wrong = cumulo(
        dir.path(),
        &["export-density", "--preset", "default", "-o", "grid.raw"],
    );
    assert_fails_with(&wrong, &["grid.raw", ".f32"]);
    assert!(!dir.path().join("grid.raw").exists());
    // A sky: every cloud its view prepares, in one grid over their boxes (it wrote the phantom
    // single cloud's 64³ zeros before).
    let sky = cumulo(
        dir.path(),
        &[
            "export-density",
            "--preset",
            "scattered-cumulus",
            "-o",
            "sky.f32",
        ],
    );
    assert!(sky.status.success(), "{}", stderr(&sky));
    let sidecar: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("sky.json")).expect("sidecar"),
    )
    .expect("valid JSON");
    let clouds = sidecar["clouds"].as_array().expect("the clouds' boxes");
    assert!(clouds.len() > 10, "{} clouds", clouds.len());
    let dims: Vec<u64> = sidecar["dims"]
        .as_array()
        .expect("dims")
        .iter()
        .filter_map(serde_json::Value::as_u64)
        .collect();
    let cells: u64 = dims.iter().product();
    let bytes = std::fs::read(dir.path().join("sky.f32")).expect("grid");
    assert_eq!(bytes.len() as u64, cells * 4, "{dims:?}");
    let values: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert!(values.iter().all(|v| v.is_finite() && *v >= 0.0));
    assert!(values.iter().any(|v| *v > 0.1), "an empty sky grid");
    // Every cloud's box lies in the grid's.
    let corner = |v: &serde_json::Value, k: &str| -> Vec<f64> {
        v[k].as_array()
            .expect(k)
            .iter()
            .filter_map(serde_json::Value::as_f64)
            .collect()
    };
    let (low, high) = (
        corner(&sidecar, "bounds_min"),
        corner(&sidecar, "bounds_max"),
    );
    for cloud in clouds {
        let (a, b) = (corner(cloud, "bounds_min"), corner(cloud, "bounds_max"));
        assert!(
            (0..3).all(|i| a[i] >= low[i] - 1e-3 && b[i] <= high[i] + 1e-3),
            "{cloud}"
        );
    }
    // A sky whose view holds no cloud: refused, nothing written.
    std::fs::write(
        dir.path().join("clear.toml"),
        "[field]\nenabled = true\ncoverage = 0.0\n",
    )
    .expect("settings");
    let clear = cumulo(
        dir.path(),
        &[
            "export-density",
            "--settings",
            "clear.toml",
            "-o",
            "clear.f32",
        ],
    );
    assert_fails_with(&clear, &["draws no cloud", "nothing to export"]);
    assert!(!dir.path().join("clear.f32").exists());
    assert!(!dir.path().join("clear.json").exists());
}

/// A weather map is read from the file a settings file names (relative to it) and from
/// `--weather-map`: a map of no coverage draws the sky of `field.coverage = 0` exactly, one of
/// full coverage clouds; a file that is not an image and a missing one are refused naming the
/// file, nothing written.
#[test]
fn a_weather_map_file_is_read_and_bad_ones_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir(dir.path().join("maps")).expect("mkdir");
    for (name, value) in [("none.png", 0u8), ("full.png", 255)] {
        image::GrayImage::from_pixel(16, 16, image::Luma([value]))
            .save(dir.path().join("maps").join(name))
            .expect("a map");
    }
    std::fs::write(dir.path().join("maps/notes.png"), "not an image").expect("write");
    let sky = "extends = \"scattered-cumulus\"\nlighting = \"paper\"\n";
    let write = |file: &str, extra: &str| {
        std::fs::write(dir.path().join(file), format!("{sky}{extra}")).expect("settings");
    };
    write("clear.toml", "[field]\ncoverage = 0.0\n");
    write("none.toml", "[field.weather]\nfile = \"maps/none.png\"\n");
    write("plain.toml", "");
    let render = |settings: &str, extra: &[&str], out: &str| {
        render_settings(dir.path(), settings, extra, out)
    };
    let read = |out: &str| image::open(dir.path().join(out)).expect("png").to_rgba8();
    for (settings, extra, out) in [
        ("clear.toml", &[][..], "clear.png"),
        ("none.toml", &[][..], "none.png"),
        (
            "plain.toml",
            &["--weather-map", "maps/full.png"][..],
            "full.png",
        ),
    ] {
        let done = render(settings, extra, out);
        assert!(done.status.success(), "{settings}: {}", stderr(&done));
    }
    assert_eq!(
        read("none.png"),
        read("clear.png"),
        "a map of no coverage draws no cloud"
    );
    assert_ne!(
        read("full.png"),
        read("clear.png"),
        "a map of full coverage draws clouds"
    );
    let bad = render(
        "plain.toml",
        &["--weather-map", "maps/notes.png"],
        "bad.png",
    );
    assert_fails_with(&bad, &["maps/notes.png", "PNG or EXR"]);
    let missing = render(
        "plain.toml",
        &["--weather-map", "maps/gone.png"],
        "gone.png",
    );
    assert_fails_with(&missing, &["cannot read weather map", "maps/gone.png"]);
    assert!(!dir.path().join("bad.png").exists() && !dir.path().join("gone.png").exists());
}

#[test]
fn non_finite_times_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    for time in ["--time=nan", "--time=inf", "--time=-inf"] {
        let output = cumulo(
            dir.path(),
            &["render", "--size", "32x18", time, "-o", "t.png"],
        );
        assert_fails_with(&output, &["time", "finite"]);
    }
    let output = cumulo(
        dir.path(),
        &[
            "animate",
            "--frames",
            "2",
            "--size",
            "32x18",
            "--start-time",
            "nan",
            "-o",
            "a.gif",
        ],
    );
    assert_fails_with(&output, &["finite"]);
    assert!(
        files_in(dir.path()).is_empty(),
        "{:?}",
        files_in(dir.path())
    );
}

#[test]
fn settings_files_extend_presets_and_each_other() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir(dir.path().join("bases")).expect("mkdir");
    std::fs::write(
        dir.path().join("bases/thin.toml"),
        "extends = \"paper-fig9\"\n[noise]\nopacity = 0.5\n",
    )
    .expect("write");
    std::fs::write(
        dir.path().join("mine.toml"),
        "extends = \"bases/thin.toml\"\n[billboards]\ncount = 20\n",
    )
    .expect("write");
    let output = cumulo(
        dir.path(),
        &[
            "render",
            "--settings",
            "mine.toml",
            "--size",
            "32x18",
            "-o",
            "m.png",
        ],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    // The chain resolves to fig9 with the base's opacity and the file's count: the same image
    // as those settings written out in full.
    let shown = cumulo(dir.path(), &["presets", "show", "paper-fig9"]);
    let full = String::from_utf8_lossy(&shown.stdout)
        .replace("opacity = 3.03", "opacity = 0.5")
        .replace("count = 400", "count = 20");
    assert!(
        full.contains("opacity = 0.5") && full.contains("count = 20"),
        "{full}"
    );
    std::fs::write(dir.path().join("full.toml"), full).expect("write");
    let output = cumulo(
        dir.path(),
        &[
            "render",
            "--settings",
            "full.toml",
            "--size",
            "32x18",
            "-o",
            "f.png",
        ],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let read = |name: &str| std::fs::read(dir.path().join(name)).expect("read png");
    assert_eq!(read("m.png"), read("f.png"));
    std::fs::write(dir.path().join("a.toml"), "extends = \"b.toml\"\n").expect("write");
    std::fs::write(dir.path().join("b.toml"), "extends = \"a.toml\"\n").expect("write");
    let render =
        |file: &str, out: &str| cumulo(dir.path(), &["render", "--settings", file, "-o", out]);
    assert_fails_with(&render("a.toml", "c.png"), &["cycle", "a.toml", "b.toml"]);
    std::fs::write(dir.path().join("u.toml"), "extends = \"paper-fig99\"\n").expect("write");
    assert_fails_with(
        &render("u.toml", "u.png"),
        &["paper-fig99", "names no preset and no settings file"],
    );
    assert!(!dir.path().join("c.png").exists() && !dir.path().join("u.png").exists());
}

/// A command that succeeds prints no error, also where no desktop session is there (no
/// XDG_RUNTIME_DIR), which once made Mesa's device-select layer print one twice.
#[test]
fn a_successful_headless_command_prints_no_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let output = cumulo_command(dir.path(), &["render", "--size", "32x18", "-o", "q.png"])
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .output()
        .expect("run cumulo");
    assert!(output.status.success(), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        !message.to_lowercase().contains("error"),
        "stderr: {message}"
    );
}

/// The figure presets come within the goals of issue 10 of the paper's figures 8, 9, 10 and
/// 12 at 640x360 (docs/FIDELITY.md): opacity-weighted grey within 15, mean opacity within 0.10.
#[test]
fn figure_presets_look_like_the_papers_figures() {
    let dir = tempfile::tempdir().expect("tempdir");
    let output = cumulo(dir.path(), &["fidelity", "--check", "--out", "renders"]);
    let table = String::from_utf8_lossy(&output.stdout);
    eprintln!("{table}");
    assert!(output.status.success(), "{table}\n{}", stderr(&output));
    assert_eq!(table.matches(" met").count(), 4, "{table}");
    assert_eq!(files_in(&dir.path().join("renders")).len(), 5);
}

/// `cumulo presets show default | head -1`: the reader closes the pipe before the command
/// writes; the command must not panic on the broken pipe.
#[test]
fn a_closed_standard_output_is_not_a_panic() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_cumulo"))
        .args(["presets", "show", "default"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("cumulo runs");
    drop(child.stdout.take());
    let output = child.wait_with_output().expect("cumulo exits");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(output.status.success(), "{:?}: {stderr}", output.status);
}

/// `--lighting paper` draws a physical sky preset as a settings file that says
/// `lighting = "paper"` does; a model that does not exist is refused naming the ones that do.
#[test]
fn the_lighting_flag_replaces_the_settings_lighting() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("paper.toml"),
        "extends = \"scattered-cumulus\"\nlighting = \"paper\"\n",
    )
    .expect("settings");
    let flag = cumulo(
        dir.path(),
        &[
            "render",
            "--preset",
            "scattered-cumulus",
            "--lighting",
            "paper",
            "--size",
            "64x36",
            "-o",
            "flag.png",
        ],
    );
    assert!(flag.status.success(), "{}", stderr(&flag));
    let file = cumulo(
        dir.path(),
        &[
            "render",
            "--settings",
            "paper.toml",
            "--size",
            "64x36",
            "-o",
            "file.png",
        ],
    );
    assert!(file.status.success(), "{}", stderr(&file));
    let read = |out: &str| image::open(dir.path().join(out)).expect("png").to_rgba8();
    assert_eq!(read("flag.png"), read("file.png"));
    let bad = cumulo(
        dir.path(),
        &["render", "--lighting", "sunny", "-o", "bad.png"],
    );
    assert_fails_with(&bad, &["paper", "physical"]);
    assert!(!dir.path().join("bad.png").exists());
}

/// A sphere list (CSV or JSON, docs/DATA.md) read from `--spheres` or the file a settings file
/// names (relative to it) becomes the one cloud: the same spheres draw the same image from
/// either format and either place, spheres moved to one side draw the cloud to that side of
/// the one of spheres around the centre; a file that is not a list, a bad line, a missing file and a
/// list given to a sky are refused naming the file and what is allowed, nothing written.
#[test]
fn a_sphere_list_is_read_as_the_cloud_and_bad_ones_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir(dir.path().join("lists")).expect("mkdir");
    let write = |file: &str, text: &str| {
        std::fs::write(dir.path().join(file), text).expect("write");
    };
    // Three lists of the same five spheres: around the centre, and moved 4 units across the
    // view each way (the default camera looks down +x, so +z is to its right).
    let spheres = [
        ([0.0f32, 0.0, 0.0], 2.4f32),
        ([1.2, 0.4, 1.8], 1.7),
        ([-1.1, 0.2, -1.8], 1.8),
        ([0.3, 1.4, 0.2], 1.5),
        ([-0.2, -0.9, 0.9], 1.4),
    ];
    let csv = |dz: f32| {
        let mut text = String::from("# five spheres\nx,y,z,radius\n");
        for ([x, y, z], r) in spheres {
            text.push_str(&format!("{x},{y},{},{r}\n", z + dz));
        }
        text
    };
    write("lists/centre.csv", &csv(0.0));
    write("lists/left.csv", &csv(-4.0));
    write("lists/right.csv", &csv(4.0));
    let json: Vec<String> = spheres
        .iter()
        .map(|([x, y, z], r)| format!("{{\"centre\": [{x}, {y}, {z}], \"radius\": {r}}}"))
        .collect();
    write(
        "lists/centre.json",
        &format!("{{\"spheres\": [{}]}}", json.join(", ")),
    );
    write("named.toml", "[source]\nspheres = \"lists/centre.csv\"\n");
    write("clear.toml", "[billboards]\ncount = 0\n");
    std::fs::write(
        dir.path().join("lists/binary.csv"),
        [0x89, 0xff, 0xfe, 0x00],
    )
    .expect("write");
    write("lists/short.csv", "x,y,z,radius\n1,2,3,1\n4,5,6\n");
    let render = |args: &[&str], out: &str| {
        let mut all = vec!["render", "--size", "96x54", "-o", out];
        all.extend_from_slice(args);
        cumulo(dir.path(), &all)
    };
    for (args, out) in [
        (&["--spheres", "lists/centre.csv"][..], "csv.png"),
        (&["--spheres", "lists/centre.json"][..], "json.png"),
        (&["--settings", "named.toml"][..], "named.png"),
        (&["--spheres", "lists/left.csv"][..], "left.png"),
        (&["--spheres", "lists/right.csv"][..], "right.png"),
        (&["--settings", "clear.toml"][..], "clear.png"),
    ] {
        let done = render(args, out);
        assert!(done.status.success(), "{args:?}: {}", stderr(&done));
    }
    let read = |out: &str| image::open(dir.path().join(out)).expect("png").to_rgba8();
    assert_eq!(read("csv.png"), read("json.png"), "CSV and JSON differ");
    assert_eq!(
        read("csv.png"),
        read("named.png"),
        "--spheres and [source] differ"
    );
    // The mean column of the pixels that differ from the cloudless frame.
    let clear = read("clear.png");
    let centroid = |out: &str| {
        let image = read(out);
        let (mut sum, mut count) = (0.0f64, 0u32);
        for (x, y, p) in image.enumerate_pixels() {
            let q = clear.get_pixel(x, y);
            if p.0.iter().zip(q.0).any(|(a, b)| a.abs_diff(b) > 8) {
                sum += f64::from(x);
                count += 1;
            }
        }
        assert!(count > 20, "{out}: {count} cloud pixels");
        sum / f64::from(count)
    };
    let (left, centre, right) = (
        centroid("left.png"),
        centroid("csv.png"),
        centroid("right.png"),
    );
    eprintln!("cloud centroids: left {left:.1}, centre {centre:.1}, right {right:.1} px");
    assert!(
        left < centre - 5.0 && right > centre + 5.0,
        "the cloud did not move with its spheres: {left:.1}, {centre:.1}, {right:.1}"
    );
    for (args, needles, out) in [
        (
            &["--spheres", "lists/binary.csv"][..],
            &["lists/binary.csv", "CSV", "JSON"][..],
            "binary.png",
        ),
        (
            &["--spheres", "lists/short.csv"],
            &["lists/short.csv", "line 3", "four numbers"],
            "short.png",
        ),
        (
            &["--spheres", "lists/gone.csv"],
            &["cannot read sphere list", "lists/gone.csv"],
            "gone.png",
        ),
        (
            &[
                "--preset",
                "scattered-cumulus",
                "--spheres",
                "lists/centre.csv",
            ],
            &["lists/centre.csv", "field.enabled"],
            "sky.png",
        ),
    ] {
        let refused = render(args, out);
        assert_fails_with(&refused, needles);
        assert!(!dir.path().join(out).exists(), "{out} written");
    }
}

/// An OpenVDB file (OpenVDB 10's, `crates/cumulo/tests/vdb/`) is read by `--vdb` or
/// `[source] vdb` as the one cloud in physical lighting: both draw the same image, the cloud
/// where no cloud was, and with `vdb_centred = false` the grid's own place (its index box from
/// 0 up: the cloud higher and to the right); a vector grid, a missing grid (listing the file's),
/// negative and NaN densities, a file that is not VDB, one cut short, a missing file and a
/// sky are refused naming the file and what is allowed, nothing written. `--lighting paper`
/// draws the grid's billboards in the physical cloud's place (centroids within 3 px).
#[test]
fn a_vdb_grid_is_read_as_the_cloud_and_bad_ones_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir(dir.path().join("grids")).expect("mkdir");
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../cumulo/tests/vdb/");
    for file in ["sphere.vdb", "two-grids.vdb", "neg-nan.vdb"] {
        std::fs::copy(format!("{data}{file}"), dir.path().join("grids").join(file)).expect("copy");
    }
    let sphere = std::fs::read(format!("{data}sphere.vdb")).expect("read");
    let write = |file: &str, bytes: &[u8]| {
        std::fs::write(dir.path().join(file), bytes).expect("write");
    };
    write("grids/cut.vdb", &sphere[..sphere.len() / 2]);
    write("grids/text.vdb", b"x,y,z,radius\n0,0,0,1\n");
    write("named.toml", b"[source]\nvdb = \"grids/sphere.vdb\"\n");
    write(
        "placed.toml",
        b"[source]\nvdb = \"grids/sphere.vdb\"\nvdb_centred = false\n",
    );
    write(
        "clear.toml",
        b"lighting = \"physical\"\n[billboards]\ncount = 0\n",
    );
    write("clear-paper.toml", b"[billboards]\ncount = 0\n");
    let render = |args: &[&str], out: &str| {
        let mut all = vec!["render", "--size", "96x54", "-o", out];
        all.extend_from_slice(args);
        cumulo(dir.path(), &all)
    };
    for (args, out) in [
        (&["--vdb", "grids/sphere.vdb"][..], "flag.png"),
        (&["--settings", "named.toml"][..], "named.png"),
        (&["--settings", "placed.toml"][..], "placed.png"),
        (&["--settings", "clear.toml"][..], "clear.png"),
        (
            &["--vdb", "grids/sphere.vdb", "--lighting", "paper"][..],
            "paper.png",
        ),
        (&["--settings", "clear-paper.toml"][..], "clear-paper.png"),
    ] {
        let done = render(args, out);
        assert!(done.status.success(), "{args:?}: {}", stderr(&done));
    }
    let read = |out: &str| image::open(dir.path().join(out)).expect("png").to_rgba8();
    assert_eq!(
        read("flag.png"),
        read("named.png"),
        "--vdb and [source] differ"
    );
    // The mean pixel of those that differ from the cloudless frame.
    let centroid_over = |out: &str, clear: &str| {
        let (image, clear) = (read(out), read(clear));
        let (mut sum, mut count) = ([0.0f64; 2], 0u32);
        for (x, y, p) in image.enumerate_pixels() {
            let q = clear.get_pixel(x, y);
            if p.0.iter().zip(q.0).any(|(a, b)| a.abs_diff(b) > 8) {
                sum[0] += f64::from(x);
                sum[1] += f64::from(y);
                count += 1;
            }
        }
        assert!(count > 40, "{out}: {count} cloud pixels");
        sum.map(|s| s / f64::from(count))
    };
    let centroid = |out: &str| centroid_over(out, "clear.png");
    let (centred, placed) = (centroid("flag.png"), centroid("placed.png"));
    // Paper lighting draws the grid's billboards where the physical grid is.
    let paper = centroid_over("paper.png", "clear-paper.png");
    eprintln!("paper lighting's cloud centroid {paper:.1?} px");
    assert!(
        (0..2).all(|a| (paper[a] - centred[a]).abs() < 3.0),
        "paper lighting's cloud at {paper:.1?}, the physical one at {centred:.1?}"
    );
    eprintln!("cloud centroids: centred {centred:.1?}, in the file's place {placed:.1?} px");
    assert!(
        placed[0] > centred[0] + 3.0 && placed[1] < centred[1] - 3.0,
        "the grid was not drawn in its place: {centred:.1?} then {placed:.1?}"
    );
    for (args, needles, out) in [
        (
            &["--vdb", "grids/two-grids.vdb", "--vdb-grid", "v"][..],
            &["grids/two-grids.vdb", "a grid of vectors", "allowed"][..],
            "vectors.png",
        ),
        (
            &["--vdb", "grids/two-grids.vdb", "--vdb-grid", "smoke"],
            &[
                "no grid \"smoke\"",
                "\"density\" (Tree_float_5_4_3)",
                "\"v\"",
            ],
            "missing.png",
        ),
        (
            &["--vdb", "grids/neg-nan.vdb"],
            &["grids/neg-nan.vdb", "negative or not finite", "densities"],
            "neg-nan.png",
        ),
        (
            &["--vdb", "grids/text.vdb"],
            &["grids/text.vdb", "not an OpenVDB file"],
            "text.png",
        ),
        (
            &["--vdb", "grids/cut.vdb"],
            &["grids/cut.vdb", "truncated"],
            "cut.png",
        ),
        (
            &["--vdb", "grids/gone.vdb"],
            &["cannot read VDB file", "grids/gone.vdb"],
            "gone.png",
        ),
        (
            &["--preset", "scattered-cumulus", "--vdb", "grids/sphere.vdb"],
            &["grids/sphere.vdb", "field.enabled"],
            "sky.png",
        ),
    ] {
        let refused = render(args, out);
        assert_fails_with(&refused, needles);
        assert!(!dir.path().join(out).exists(), "{out} written");
    }
}

/// A NetCDF weather file (netCDF4-python's, `crates/cumulo/tests/weather/`) is read by
/// `--weather` as the sky's weather map: its front draws clouds where the even preset's frame
/// differs; a variable the file lacks (named in the settings) is refused listing those it has,
/// and a file cut short is refused naming it, nothing written.
#[test]
fn a_netcdf_weather_file_is_read_and_bad_ones_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cumulo/tests/weather/front-nc4.nc"
    );
    let bytes = std::fs::read(data).expect("the test file");
    std::fs::write(dir.path().join("front.nc"), &bytes).expect("write");
    std::fs::write(dir.path().join("cut.nc"), &bytes[..bytes.len() / 2]).expect("write");
    let sky = "extends = \"scattered-cumulus\"\nlighting = \"paper\"\n";
    std::fs::write(dir.path().join("sky.toml"), sky).expect("settings");
    std::fs::write(
        dir.path().join("tcc.toml"),
        format!("{sky}[field.weather.netcdf]\ncloud_fraction = \"tcc\"\n"),
    )
    .expect("settings");
    let render = |settings: &str, extra: &[&str], out: &str| {
        render_settings(dir.path(), settings, extra, out)
    };
    let plain = render("sky.toml", &[], "plain.png");
    assert!(plain.status.success(), "{}", stderr(&plain));
    let front = render("sky.toml", &["--weather", "front.nc"], "front.png");
    assert!(front.status.success(), "{}", stderr(&front));
    let read = |out: &str| image::open(dir.path().join(out)).expect("png").to_rgba8();
    assert_ne!(
        read("front.png"),
        read("plain.png"),
        "the front moved no cloud"
    );
    let missing = render("tcc.toml", &["--weather", "front.nc"], "tcc.png");
    assert_fails_with(
        &missing,
        &["front.nc", "\"tcc\"", "latitude, longitude, level, cc"],
    );
    let cut = render("sky.toml", &["--weather", "cut.nc"], "cut.png");
    assert_fails_with(&cut, &["cut.nc", "NetCDF"]);
    assert!(!dir.path().join("tcc.png").exists() && !dir.path().join("cut.png").exists());
}
