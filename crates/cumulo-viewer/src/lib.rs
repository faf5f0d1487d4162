//! cumulo's interactive viewer (eframe/egui on wgpu), as a library: every field of `Settings`
//! has a control, the camera orbits or flies, time plays, scrubs and changes speed, and the
//! paper's debug views show the pipeline's intermediate images. The cloud is drawn by the
//! library's `Renderer` into a texture the UI shows, the same path as the CLI and the tests.
//!
//! The viewer owns no window and no file system. A shell runs [`ViewerApp`] in eframe and
//! hands it a [`Platform`]: the `cumulo view` command runs it in a native window and keeps
//! files on disk; `cumulo-web` runs it on a WebGPU canvas with downloads and the browser's
//! file picker.

mod app;
mod camera;
mod editor;
mod panels;
mod readback;
pub mod world;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

use anyhow::Context;
use cumulo::Settings;
use eframe::wgpu;

pub use app::ViewerApp;
pub use camera::{CameraController, CameraMode, FlyInput};
pub use editor::{Clock, SettingsEditor};
pub use readback::{Pixels, Readback};

/// How the viewer starts.
#[derive(Clone, Debug, Default)]
pub struct ViewerOptions {
    /// The settings shown first.
    pub settings: Settings,
    /// Ask the shell to close after this many frames (for automation).
    pub exit_after_frames: Option<u32>,
    /// With `exit_after_frames`: save a screenshot of the window under this name first.
    pub screenshot: Option<String>,
    /// Start with vsync on (the checkbox in the top bar; the browser always paces frames).
    pub vsync: bool,
    /// Resize the window to this size at the second frame (exercises resizing in scripts).
    pub resize_to: Option<(u32, u32)>,
    /// Start with the billboard quads drawn (the paper's Figure 1a).
    pub show_quads: bool,
    /// Fault injection: destroy the GPU device at this frame (tests the device-lost path).
    pub lose_device_after: Option<u32>,
    /// Draw the cloud at this many pixels, whatever the view's size (shown stretched over the
    /// view); `None`: at the view's size.
    pub cloud_size: Option<(u32, u32)>,
    /// Start paused at this animation time in seconds; `None`: playing from 0.
    pub time: Option<f32>,
}

/// What the viewer needs from where it runs: where files go and where they come from, and
/// (for tests and reports) who wants to see the frames.
pub trait Platform {
    /// Keeps `bytes` as a file called `name`: natively the file at that path, written
    /// atomically; in the browser a download. Returns what was done, for the status line, or
    /// why it failed.
    fn save(&mut self, name: &str, bytes: &[u8]) -> Result<String, String>;

    /// Asks for a settings file: natively the file at the path `name`; in the browser the file
    /// picker. It arrives through [`Platform::take_settings_file`], perhaps frames later.
    fn open_settings_file(&mut self, name: &str);

    /// A settings file that has arrived: what it is called, and its settings or why they were
    /// refused.
    fn take_settings_file(&mut self) -> Option<(String, Result<Settings, String>)>;

    /// A sphere list that has arrived (a Load of a `.csv` or `.json` name, docs/DATA.md): what
    /// it is called, and the list or why it was refused. The viewer makes it the cloud's
    /// billboards, or keeps its cloud and shows the reason.
    fn take_sphere_list(
        &mut self,
    ) -> Option<(String, Result<cumulo::spheres::SphereList, String>)> {
        None
    }

    /// An OpenVDB file that has arrived (a Load of a `.vdb` name, docs/DATA.md): what it is
    /// called, and its bytes or why they could not be read. The viewer reads its grid
    /// (`source.vdb_grid`) as the cloud, or keeps its cloud and shows the reason.
    fn take_vdb_file(&mut self) -> Option<(String, Result<Vec<u8>, String>)> {
        None
    }

    /// A weather file that has arrived (a Load of a NetCDF name, `.nc`, docs/DATA.md): what it
    /// is called, and its bytes or why they could not be read. The viewer makes it the sky's
    /// weather map, or keeps its sky and shows the reason.
    fn take_weather_file(&mut self) -> Option<(String, Result<Vec<u8>, String>)> {
        None
    }

    /// What became of a settings file: applied, or refused with the reason (the viewer keeps
    /// its settings then).
    fn settings_file_outcome(&mut self, _name: &str, _outcome: Result<(), &str>) {}

    /// Called once a frame, after frame `frame` (counted from 0) of the cloud is recorded;
    /// `true` has its image read back and handed to [`Platform::cloud_frame`].
    fn frame_drawn(&mut self, _frame: u32) -> bool {
        false
    }

    /// A cloud image asked for by [`Platform::frame_drawn`]: RGBA8 rows, top to bottom, as the
    /// view shows them (sRGB-encoded).
    fn cloud_frame(&mut self, _pixels: &Pixels) {}

    /// The GPU device was lost: the viewer stops drawing (natively it also closes its window).
    fn device_lost(&mut self, _reason: &str) {}

    /// A WebGPU/wgpu error the device reported (a validation error, out of memory); the
    /// viewer goes on, logs it and counts it in Stats.
    fn gpu_error(&mut self, _message: &str) {}

    /// The label of the file-name field beside Load and Save.
    fn file_field_hint(&self) -> &'static str {
        "the settings file's path"
    }
}

/// Whether Load and Save treat `name` as a sphere list (`.csv` or `.json`, docs/DATA.md) rather
/// than a settings file.
pub fn is_sphere_list(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    lower.ends_with(".csv") || lower.ends_with(".json")
}

/// Whether Load treats `name` as an OpenVDB file (`.vdb`, docs/DATA.md).
pub fn is_vdb_file(name: &str) -> bool {
    name.to_ascii_lowercase().ends_with(".vdb")
}

/// Whether Load treats `name` as a weather model's NetCDF file (`.nc`, `.nc4`, `.cdf` or
/// `.netcdf`, docs/DATA.md): the sky's weather map.
pub fn is_weather_file(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    [".nc", ".nc4", ".cdf", ".netcdf"]
        .iter()
        .any(|end| lower.ends_with(end))
}

/// The device the viewer asks for: the adapter's own limits (big volumes and light maps) and
/// timestamp queries where there are any.
pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    wgpu::DeviceDescriptor {
        label: Some("cumulo::viewer_device"),
        required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
        required_limits: cumulo::Renderer::required_limits(adapter),
        ..Default::default()
    }
}

/// The surface's present mode for vsync on or off (natively; the browser paces its frames).
pub fn surface_config(vsync: bool) -> eframe::egui_wgpu::SurfaceConfig {
    eframe::egui_wgpu::SurfaceConfig {
        present_mode: if vsync {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::AutoNoVsync
        },
        desired_maximum_frame_latency: None,
    }
}

/// Set when the viewer's GPU device is lost.
static DEVICE_LOST: AtomicBool = AtomicBool::new(false);

/// The viewer's device, kept to ask it after a crash whether it was lost.
static VIEWER_DEVICE: OnceLock<wgpu::Device> = OnceLock::new();

/// Whether the viewer's device has been lost (polling it delivers a pending loss). A shell
/// asks this when eframe stops on an error: egui-wgpu panics when it paints on a lost device.
pub fn device_was_lost() -> bool {
    if let Some(device) = VIEWER_DEVICE.get() {
        let _ = device.poll(wgpu::PollType::Poll);
    }
    DEVICE_LOST.load(Ordering::SeqCst)
}

/// RGBA8 pixels encoded as a PNG file's bytes.
pub fn png_bytes(width: u32, height: u32, rgba: &[u8]) -> anyhow::Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(rgba, width, height, image::ExtendedColorType::Rgba8)
        .context("encoding the PNG")?;
    Ok(bytes)
}
