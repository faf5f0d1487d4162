//! The real viewer, run as a user would, in a virtual X display (Xvfb) on the suite's GPU
//! (lavapipe without one): it must open on a preset, render frames, and save a screenshot that
//! shows both the cloud and the panels, not a blank or black window.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn xvfb_run() -> &'static str {
    let path = "/usr/bin/xvfb-run";
    assert!(
        Path::new(path).exists(),
        "this test needs a virtual display: apt-get install xvfb (CI's .ci/run does)"
    );
    path
}

/// `xvfb-run -a` picks a free display number racily: the viewer tests take turns.
static ONE_DISPLAY_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// `cumulo --backend vulkan view ARGS…` in a 1024x700 virtual display.
fn viewer(args: &[&str]) -> Command {
    let mut command = Command::new(xvfb_run());
    command
        .args(["-a", "-s", "-screen 0 1024x700x24"])
        .arg(env!("CARGO_BIN_EXE_cumulo"))
        .args(["--backend", "vulkan", "view", "--no-vsync"])
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir());
    command
}

#[test]
fn viewer_opens_renders_and_shows_the_cloud_and_the_panels() {
    let _turn = ONE_DISPLAY_AT_A_TIME
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().expect("tempdir");
    let shot = dir.path().join("viewer.png");
    let mut child = viewer(&["--preset", "default", "--show-quads"])
        // Small and few: lavapipe renders this cloud in about a second a frame. The window
        // starts at 900x600 and is resized at the second frame.
        .args(["--window-size", "900x600", "--resize-to", "960x640"])
        .args(["--exit-after-frames", "5", "--screenshot"])
        .arg(&shot)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start xvfb-run");
    let started = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if started.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            panic!("the viewer did not close within 300 s");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let output = child.wait_with_output().expect("output");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "viewer failed: {stderr}");
    assert!(
        !stderr.contains("wgpu error"),
        "wgpu reported errors: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");

    let image = image::open(&shot).expect("screenshot").to_rgba8();
    let (width, height) = image.dimensions();
    // The window was resized from 900x600 at the second frame.
    assert_eq!((width, height), (960, 640), "the resize did not take");
    // The settings panel on the left: egui's dark panel color with lighter text on it.
    let panel = (10..300).flat_map(|x| (120..height - 20).map(move |y| (x, y)));
    let (mut dark, mut text) = (0, 0);
    for (x, y) in panel {
        let [r, g, b, _] = image.get_pixel(x, y).0;
        if r.abs_diff(g) < 6 && g.abs_diff(b) < 6 {
            if r < 60 {
                dark += 1;
            } else if r > 140 {
                text += 1;
            }
        }
    }
    assert!(
        dark > 20_000,
        "no dark UI panel on the left ({dark} pixels)"
    );
    assert!(text > 500, "no text in the panel ({text} pixels)");
    // The view: the paper's sky and a bright cloud.
    let view = (450..width - 20)
        .step_by(2)
        .flat_map(|x| (150..height - 50).step_by(2).map(move |y| (x, y)));
    let (mut sky, mut cloud, mut total) = (0, 0, 0);
    for (x, y) in view {
        total += 1;
        let [r, g, b, _] = image.get_pixel(x, y).0;
        if r.abs_diff(51) <= 3 && g.abs_diff(77) <= 3 && b.abs_diff(128) <= 3 {
            sky += 1;
        }
        if r > 150 && g > 150 && b > 150 {
            cloud += 1;
        }
    }
    assert!(
        sky * 10 > total,
        "too little sky in the view: {sky} of {total}"
    );
    // The start-up cloud is small from the origin (about a tenth of the view's height across).
    assert!(
        cloud * 100 > total,
        "no bright cloud in the view: {cloud} of {total}"
    );
    // The billboard quads (the paper's Figure 1a) are outlined in red over the view.
    let red = image
        .pixels()
        .filter(|p| p.0[0] > 200 && p.0[1] < 140 && p.0[2] < 140)
        .count();
    assert!(red > 200, "no billboard quad outlines: {red} red pixels");
}

/// A GPU device lost while the viewer runs (destroyed at frame 2 by the fault-injection
/// option): the viewer closes with a message and exit status 1, no panic report.
#[test]
fn viewer_exits_cleanly_when_the_device_is_lost() {
    let _turn = ONE_DISPLAY_AT_A_TIME
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    let output = viewer(&["--preset", "default", "--window-size", "640x400"])
        .args(["--lose-device-after", "2", "--exit-after-frames", "60"])
        .output()
        .expect("run the viewer");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("the GPU device was lost"), "{stderr}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("internal error"),
        "{stderr}"
    );
}
