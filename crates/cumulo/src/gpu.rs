//! Small GPU helpers shared by the frame's rooms: polling an error scope, counting a
//! texture's bytes, making a 2D image, and the color attachments of a render pass.

use std::future::Future;
use std::pin::pin;
use std::task::{Context, Poll, Waker};

/// Polls a future once: wgpu's native error scopes resolve at once.
pub(crate) fn ready_now<F: Future>(future: F) -> Option<F::Output> {
    let mut future = pin!(future);
    match future
        .as_mut()
        .poll(&mut Context::from_waker(Waker::noop()))
    {
        Poll::Ready(output) => Some(output),
        Poll::Pending => None,
    }
}

/// Bytes of every mip level of a texture.
pub(crate) fn texture_bytes(texture: &wgpu::Texture) -> u64 {
    let block = u64::from(
        texture
            .format()
            .block_copy_size(Some(wgpu::TextureAspect::All))
            .or_else(|| {
                texture
                    .format()
                    .block_copy_size(Some(wgpu::TextureAspect::DepthOnly))
            })
            .unwrap_or(4),
    );
    (0..texture.mip_level_count())
        .map(|level| {
            let size = texture.size().mip_level_size(level, texture.dimension());
            u64::from(size.width) * u64::from(size.height) * u64::from(size.depth_or_array_layers)
        })
        .sum::<u64>()
        * block
}

/// A 2D texture of one mip level and one sample.
pub(crate) fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// A color attachment of `view` that clears it to `clear` or keeps what it holds.
pub(crate) fn color_attachment(
    view: &wgpu::TextureView,
    clear: Option<wgpu::Color>,
) -> Option<wgpu::RenderPassColorAttachment<'_>> {
    Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load: clear.map_or(wgpu::LoadOp::Load, wgpu::LoadOp::Clear),
            store: wgpu::StoreOp::Store,
        },
    })
}

/// The color attachments of a pass without the trailing `None`s (an optional last
/// attachment, absent, must not appear as an empty slot the pipeline does not have).
pub(crate) fn present<'a, 'v>(
    attachments: &'a [Option<wgpu::RenderPassColorAttachment<'v>>],
) -> &'a [Option<wgpu::RenderPassColorAttachment<'v>>] {
    let used = attachments
        .iter()
        .rposition(Option::is_some)
        .map_or(0, |last| last + 1);
    &attachments[..used]
}

/// The linear value of an sRGB-encoded channel.
pub(crate) fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
