//! `cumulo view`: the interactive viewer (eframe/egui on wgpu). Every field of `Settings` has a
//! control, the camera orbits or flies, time plays, scrubs and changes speed, and the paper's
//! debug views show the pipeline's intermediate images. The cloud is drawn by the library's
//! `Renderer::render` into a texture the UI shows, the same path as the CLI and the tests.

mod app;
mod camera;
mod editor;
mod panels;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{anyhow, Result};
use cumulo::Settings;
use eframe::{egui, egui_wgpu, wgpu};

/// How the viewer starts.
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    /// The GPU backends to look for an adapter in.
    pub backends: wgpu::Backends,
    /// The settings shown first.
    pub settings: Settings,
    /// Close the window after this many frames (for automation).
    pub exit_after_frames: Option<u32>,
    /// With `exit_after_frames`: save a screenshot of the window there first.
    pub screenshot: Option<PathBuf>,
    /// Wait for the display's refresh (vsync).
    pub vsync: bool,
    /// Window size in points.
    pub window_size: (u32, u32),
    /// Resize the window to this size at the second frame (exercises resizing in scripts).
    pub resize_to: Option<(u32, u32)>,
    /// Start with the billboard quads drawn (the paper's Figure 1a).
    pub show_quads: bool,
    /// Fault injection: destroy the GPU device at this frame (tests the device-lost path).
    pub lose_device_after: Option<u32>,
}

/// Set when the viewer closed because the GPU device was lost.
pub(crate) static DEVICE_LOST: AtomicBool = AtomicBool::new(false);

/// The viewer's device, kept to ask it after a crash whether it was lost.
pub(crate) static VIEWER_DEVICE: std::sync::OnceLock<wgpu::Device> = std::sync::OnceLock::new();

/// Whether the viewer's device has been lost (polling it delivers a pending loss).
fn device_was_lost() -> bool {
    if let Some(device) = VIEWER_DEVICE.get() {
        let _ = device.poll(wgpu::PollType::Poll);
    }
    DEVICE_LOST.load(Ordering::SeqCst)
}

/// Whether a window can be opened here: an X11 or Wayland display is named.
pub fn display_available() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|name| std::env::var_os(name).is_some_and(|v| !v.is_empty()))
}

pub(crate) fn surface_config(vsync: bool) -> egui_wgpu::SurfaceConfig {
    egui_wgpu::SurfaceConfig {
        present_mode: if vsync {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::AutoNoVsync
        },
        desired_maximum_frame_latency: None,
    }
}

/// Opens the viewer and returns when its window closes.
pub fn run(options: ViewerOptions) -> Result<()> {
    let setup = egui_wgpu::WgpuSetupCreateNew {
        // The renderer wants the adapter's own limits (big volumes and light maps).
        device_descriptor: Arc::new(|adapter: &wgpu::Adapter| wgpu::DeviceDescriptor {
            label: Some("cumulo::viewer_device"),
            required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
            required_limits: adapter.limits(),
            ..Default::default()
        }),
        instance_descriptor: wgpu::InstanceDescriptor {
            backends: options.backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
        },
        ..egui_wgpu::WgpuSetupCreateNew::without_display_handle()
    };
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("cumulo")
            .with_inner_size([options.window_size.0 as f32, options.window_size.1 as f32]),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: egui_wgpu::WgpuConfiguration {
            surface: surface_config(options.vsync),
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
            ..Default::default()
        },
        ..Default::default()
    };
    // egui-wgpu panics when it paints on a lost device; catch that, and say what happened.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        if !device_was_lost() {
            eprintln!("cumulo: internal error in the viewer: {info}");
        }
    }));
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        eframe::run_native(
            "cumulo",
            native,
            Box::new(move |cc| {
                let app = app::ViewerApp::new(cc, options).map_err(|e| format!("{e:#}"))?;
                Ok(Box::new(app))
            }),
        )
    }));
    std::panic::set_hook(default_hook);
    if device_was_lost() {
        return Err(anyhow!(
            "the GPU device was lost (driver reset, GPU removed or out of memory); the viewer closed"
        ));
    }
    match outcome {
        Ok(result) => result.map_err(|e| anyhow!("the viewer could not run: {e}")),
        Err(_) => Err(anyhow!(
            "the viewer stopped on an internal error (see above)"
        )),
    }
}
