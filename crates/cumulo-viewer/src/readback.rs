//! Reading the cloud's image back to the CPU without blocking: a copy into a buffer, mapped
//! when the GPU is done with it. The browser cannot wait for the GPU inside a frame, so the
//! viewer starts a read in one frame and collects it in a later one, natively as in the page.

use std::sync::{Arc, Mutex};

use eframe::wgpu;

/// A texture's pixels on their way to the CPU.
pub struct Readback {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    padded_row: u32,
    /// Set by the map callback: whether the buffer could be mapped.
    mapped: Arc<Mutex<Option<Result<(), wgpu::BufferAsyncError>>>>,
}

/// What a finished read holds: tightly packed rows, top to bottom, 4 bytes a pixel.
pub struct Pixels {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels.
    pub rgba: Vec<u8>,
}

impl Readback {
    /// Starts reading mip 0 of `texture` (a 4-byte-a-pixel 2D texture with `COPY_SRC`).
    pub fn start(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Self {
        let (width, height) = (texture.width(), texture.height());
        let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("Viewer::readback"),
            size: u64::from(padded_row) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(height),
                },
            },
            texture.size(),
        );
        queue.submit([encoder.finish()]);
        let mapped = Arc::new(Mutex::new(None));
        let slot = Arc::clone(&mapped);
        buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |result| {
                if let Ok(mut slot) = slot.lock() {
                    *slot = Some(result);
                }
            });
        Self {
            buffer,
            width,
            height,
            padded_row,
            mapped,
        }
    }

    /// The pixels once the GPU has delivered them; `None` while it has not. Natively this
    /// polls the device; in the browser the page's event loop delivers the mapping.
    pub fn try_finish(&self, device: &wgpu::Device) -> Option<Result<Pixels, String>> {
        let _ = device.poll(wgpu::PollType::Poll);
        let outcome = self.mapped.lock().ok()?.take()?;
        Some(match outcome {
            Ok(()) => {
                let row = (self.width * 4) as usize;
                let data = match self.buffer.slice(..).get_mapped_range() {
                    Ok(data) => data,
                    Err(e) => return Some(Err(format!("reading the image back failed: {e}"))),
                };
                let rgba = data
                    .chunks_exact(self.padded_row as usize)
                    .flat_map(|padded| &padded[..row])
                    .copied()
                    .collect();
                drop(data);
                self.buffer.unmap();
                Ok(Pixels {
                    width: self.width,
                    height: self.height,
                    rgba,
                })
            }
            Err(e) => Err(format!("reading the image back failed: {e}")),
        })
    }
}
