//! Rendering without a window: a device of its own, an offscreen target and a readback of
//! the pixels. The CLI, the tests and tools use it; an engine brings its own device instead.
//! Every wgpu validation error on the device is recorded, so callers can fail on any.

use std::sync::{mpsc, Arc, Mutex};

use crate::error::Error;
use crate::limits::check_target_size;
use crate::renderer::Renderer;
use crate::scene::Camera;
use crate::view::{Background, CameraMatrices, FrameInputs, Target};

/// A device, its queue and a record of every uncaptured wgpu error.
pub struct GpuContext {
    /// The adapter the device came from.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    errors: Arc<Mutex<Vec<String>>>,
}

impl GpuContext {
    /// Opens the first adapter of `backends` that can run cumulo (a software one only when no
    /// hardware one is there), with that adapter's own limits.
    pub async fn new(backends: wgpu::Backends) -> Result<Self, Error> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
        });
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                ..Default::default()
            })
            .await
            .map_err(|e| Error::NoAdapter {
                backends: format!("{backends:?}"),
                reason: e.to_string(),
            })?;
        Renderer::check_adapter(&adapter)?;
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("cumulo::device"),
                // Timestamps give per-pass GPU times where the adapter has them.
                required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
                required_limits: Renderer::required_limits(&adapter),
                ..Default::default()
            })
            .await
            .map_err(|e| Error::Unsupported {
                what: format!("the device could not be created: {e}"),
            })?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&errors);
        device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
            if let Ok(mut errors) = sink.lock() {
                errors.push(error.to_string());
            }
        }));
        Ok(Self {
            adapter,
            device,
            queue,
            errors,
        })
    }

    /// The wgpu errors recorded since the last call.
    pub fn take_errors(&self) -> Vec<String> {
        self.errors
            .lock()
            .map(|mut errors| std::mem::take(&mut *errors))
            .unwrap_or_default()
    }

    /// One line naming the adapter, its backend and driver.
    pub fn adapter_summary(&self) -> String {
        let info = self.adapter.get_info();
        format!(
            "{} ({:?}, {:?}; driver {} {})",
            info.name, info.backend, info.device_type, info.driver, info.driver_info
        )
    }

    /// Reads one mip level of a texture back to the CPU; see [`read_texture`].
    pub fn read_texture(&self, texture: &wgpu::Texture, mip_level: u32) -> Vec<u8> {
        read_texture(&self.device, &self.queue, texture, mip_level)
    }
}

/// An offscreen texture the renderer draws into and the CPU reads back.
pub struct OffscreenTarget {
    /// The texture.
    pub texture: wgpu::Texture,
    /// Its view.
    pub view: wgpu::TextureView,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl OffscreenTarget {
    /// A `width` x `height` target of `format`, refused if the device cannot hold it.
    pub fn new(
        device: &wgpu::Device,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
    ) -> Result<Self, Error> {
        check_target_size(device, width, height)?;
        let texture = crate::gpu::texture_2d(
            device,
            "Headless::target",
            (width, height),
            format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let view = texture.create_view(&Default::default());
        Ok(Self {
            texture,
            view,
            width,
            height,
        })
    }

    /// The target as the renderer takes it.
    pub fn target(&self) -> Target<'_> {
        Target {
            view: &self.view,
            width: self.width,
            height: self.height,
        }
    }
}

/// Records and submits one frame of `renderer` into `target`, and reads its pixels back
/// (in the target's format, rows top to bottom).
pub fn render_and_read(
    context: &GpuContext,
    renderer: &mut Renderer,
    target: &OffscreenTarget,
    camera: &Camera,
    time: f32,
) -> Result<Vec<u8>, Error> {
    let mut encoder = context.device.create_command_encoder(&Default::default());
    renderer.render(
        &context.device,
        &context.queue,
        &mut encoder,
        &target.target(),
        camera,
        time,
    )?;
    context.queue.submit([encoder.finish()]);
    renderer.after_submit();
    Ok(context.read_texture(&target.texture, 0))
}

/// Records and submits one frame of `camera`'s matrices at `time` into `target` over
/// `background`, without a scene depth ([`Renderer::render_frame`]), and reads its pixels back
/// (in the target's format, rows top to bottom).
pub fn render_frame_and_read(
    context: &GpuContext,
    renderer: &mut Renderer,
    target: &OffscreenTarget,
    camera: CameraMatrices,
    time: f32,
    background: Background,
) -> Result<Vec<u8>, Error> {
    let mut encoder = context.device.create_command_encoder(&Default::default());
    renderer.render_frame(
        &context.device,
        &context.queue,
        &mut encoder,
        &FrameInputs {
            target: target.target(),
            camera,
            time,
            scene_depth: None,
            background,
        },
    )?;
    context.queue.submit([encoder.finish()]);
    renderer.after_submit();
    Ok(context.read_texture(&target.texture, 0))
}

/// Reads one mip level of a 2D or 3D texture back to the CPU, rows unpadded (empty if the
/// mapping fails). Waits for the GPU.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    mip_level: u32,
) -> Vec<u8> {
    let size = texture
        .size()
        .mip_level_size(mip_level, texture.dimension());
    let block = texture
        .format()
        .block_copy_size(Some(wgpu::TextureAspect::All))
        .unwrap_or(4);
    let row = size.width * block;
    let padded_row =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let layers = size.depth_or_array_layers;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("Headless::readback"),
        size: u64::from(padded_row * size.height * layers),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: Some(size.height),
            },
        },
        size,
    );
    queue.submit([encoder.finish()]);
    let (sender, receiver) = mpsc::channel();
    buffer
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |result| {
            let _ = sender.send(result);
        });
    let _ = device.poll(wgpu::PollType::wait_indefinitely());
    let mut pixels = Vec::with_capacity((row * size.height * layers) as usize);
    if let (Ok(Ok(())), Ok(mapped)) = (receiver.recv(), buffer.slice(..).get_mapped_range()) {
        for chunk in mapped.chunks(padded_row as usize) {
            pixels.extend_from_slice(&chunk[..row as usize]);
        }
    }
    pixels
}
