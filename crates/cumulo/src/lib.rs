//! # cumulo
//!
//! Real-time volumetric clouds on wgpu, after "Real-Time Volumetric Cloud Rendering"
//! (J. Sheriff, 2018): a cloud is a 3D texture plus a set of spherical billboards,
//! re-voxelized from the light every frame, shaded by voxel cone tracing toward the sun
//! through the mipmapped volume, and made wispy and animated by soft-particle 3D noise.
//!
//! The library owns no window and touches no file system: it renders into the texture view
//! it is handed, with the caller's device, queue and encoder, so a game engine, the `cumulo`
//! viewer and CLI, and the tests all use one path.
//!
//! ```no_run
//! # async fn example(device: &wgpu::Device, queue: &wgpu::Queue, view: &wgpu::TextureView)
//! # -> Result<(), cumulo::Error> {
//! let settings = cumulo::presets::preset("paper-fig9")?;
//! let mut renderer =
//!     cumulo::Renderer::new(device, queue, wgpu::TextureFormat::Rgba8Unorm, &settings)?;
//! let camera = cumulo::Camera::from(&settings.camera);
//! let mut encoder = device.create_command_encoder(&Default::default());
//! let target = cumulo::Target { view, width: 1280, height: 720 };
//! renderer.render(device, queue, &mut encoder, &target, &camera, 0.0)?;
//! queue.submit([encoder.finish()]);
//! # Ok(())
//! # }
//! ```
//!
//! To draw the clouds into a world the host already drew (its camera matrices, its depth
//! buffer, its sky, cloud shadows on its surfaces), use [`Renderer::prepare`],
//! [`Renderer::render_frame`] with [`FrameInputs`], and [`shadow`] (docs/INTEGRATION.md,
//! `examples/embed.rs`).
//!
//! Crate layout: [`settings`] (what users edit), [`scene`] (billboards, cameras), [`view`]
//! (what a host hands a frame), [`shadow`] (the cloud shadow and its WGSL),
//! [`noise`] (the noise texture), [`volume`] (the 3D texture and its mips), [`passes`] (one
//! module and WGSL file per GPU pass), [`billboard_order`] (paper lighting's billboards in one
//! order across clouds), [`renderer`] (the frame) and what it draws with, one
//! owner each: [`pipelines`] (shared, per target format), [`cloud_resources`] (per cloud),
//! [`targets`] (per view: its images and history); [`limits`] (what the device and the inputs
//! allow), [`reference`] (CPU ports of the passes, in shader-like Rust, that the tests compare
//! the GPU against).

pub mod atmosphere;
pub mod billboard_order;
mod cloud_light;
pub mod cloud_resources;
pub mod cloudscape;
pub mod daylight;
pub mod error;
pub mod field;
mod gpu;
pub mod grid;
#[cfg(not(target_arch = "wasm32"))]
pub mod headless;
pub mod history;
pub mod limits;
pub mod march_order;
pub mod netcdf;
pub mod noise;
pub mod passes;
pub mod pipelines;
pub mod plan;
pub mod presets;
pub mod reference;
pub mod renderer;
pub mod scene;
pub mod settings;
pub mod shadow;
pub mod shape;
pub mod sky_shadow;
pub mod spheres;
pub mod targets;
pub mod timing;
pub mod uniforms;
pub mod vdb;
pub mod view;
pub mod volume;
pub mod weather;

pub use cloudscape::{Cloudscape, CloudscapeStats};
pub use error::{Error, SettingsError};
pub use field::FieldParams;
/// The glam cumulo's matrices and vectors are made of (a host on another glam converts through
/// arrays, as `cumulo-bevy` does).
pub use glam;
pub use passes::debug::DebugView;
pub use passes::voxels::VoxelViewOptions;
pub use pipelines::Pipelines;
pub use renderer::Renderer;
pub use scene::Camera;
pub use settings::{
    DaylightSettings, Lighting, MultipleScattering, PerformanceSettings, PhysicalSettings,
    Settings, ShadowSettings, TerrainSettings, ToneMap,
};
pub use view::{
    AlphaMode, Background, CameraMatrices, DepthEncoding, FrameInputs, SceneDepth, Target,
};
