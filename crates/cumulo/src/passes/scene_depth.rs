//! The host scene's depth (view.rs, [`SceneDepth`]) turned into the distance along each
//! pixel's view ray, the one quantity the cloud passes compare with: a full-screen pass into
//! an `r32float` image of the target's size. A depth buffer is unprojected with the frame's
//! own matrices, so standard and reverse-Z, finite and infinite far planes, perspective and
//! orthographic cameras all come out the same.

use super::{
    compose, pipeline_layout, shader_module, texture_binding, texture_entry, QuadPipeline,
};
use crate::view::{DepthEncoding, SceneDepth};

/// The format of the scene distance image.
pub const SCENE_DISTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

pub(crate) fn source() -> String {
    compose(&[super::COMMON_WGSL, include_str!("scene_depth.wgsl")])
}

/// One pipeline per depth encoding.
pub struct SceneDepthPass {
    projected: (wgpu::RenderPipeline, wgpu::BindGroupLayout),
    view_depth: (wgpu::RenderPipeline, wgpu::BindGroupLayout),
}

impl SceneDepthPass {
    /// Creates the pipelines.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let module = shader_module(device, "SceneDepth::shader", source());
        let make = |label: &str, binding, sample_type, entry: &str| {
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &[texture_entry(
                    binding,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::TextureViewDimension::D2,
                    sample_type,
                )],
            });
            let pipeline_layout = pipeline_layout(
                device,
                "SceneDepth::pipeline_layout",
                &[frame_layout, &layout],
            );
            let pipeline = QuadPipeline {
                label,
                layout: &pipeline_layout,
                module: &module,
                fragment_entry: entry,
                vertex_buffers: &[],
                format: SCENE_DISTANCE_FORMAT,
                blend: None,
                depth: None,
            }
            .build(device);
            (pipeline, layout)
        };
        Self {
            projected: make(
                "SceneDepth::projected",
                0,
                wgpu::TextureSampleType::Depth,
                "fs_projected",
            ),
            view_depth: make(
                "SceneDepth::view_depth",
                1,
                wgpu::TextureSampleType::Float { filterable: false },
                "fs_view_depth",
            ),
        }
    }

    /// Writes the distance image of `depth` into `distance` (cleared first). `frame` must be
    /// a frame bind group that does not hold `distance` itself.
    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        depth: &SceneDepth<'_>,
        distance: &wgpu::TextureView,
    ) {
        let (binding, (pipeline, layout)) = match depth.encoding {
            DepthEncoding::Projected => (0, &self.projected),
            DepthEncoding::ViewDepth => (1, &self.view_depth),
        };
        let aspect = if depth.texture.format().is_depth_stencil_format() {
            wgpu::TextureAspect::DepthOnly
        } else {
            wgpu::TextureAspect::All
        };
        let view = depth.texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("SceneDepth::input"),
            aspect,
            ..Default::default()
        });
        let inputs = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("SceneDepth::inputs"),
            layout,
            entries: &[texture_binding(binding, &view)],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("SceneDepth::pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: distance,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, &inputs, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// The scene distance image of one target size, and the frame bind group that holds it.
pub struct SceneDistanceImage {
    /// Its size.
    pub size: (u32, u32),
    /// The render target of [`SceneDepthPass::encode`].
    pub view: wgpu::TextureView,
    /// The frame's uniforms with this image at binding 1, for the cloud passes.
    pub frame_group: wgpu::BindGroup,
}

impl SceneDistanceImage {
    /// An image of `width` x `height` and its frame bind group.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        uniforms: &wgpu::Buffer,
        width: u32,
        height: u32,
    ) -> Self {
        let view = distance_texture(device, width, height).create_view(&Default::default());
        Self {
            size: (width, height),
            frame_group: frame_bind_group(device, frame_layout, uniforms, &view),
            view,
        }
    }
}

/// An `r32float` texture that the scene depth pass renders and the cloud passes read.
pub fn distance_texture(device: &wgpu::Device, width: u32, height: u32) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("SceneDepth::distance"),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: SCENE_DISTANCE_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    })
}

/// The frame bind group: the uniforms and a scene distance image (or the placeholder).
pub fn frame_bind_group(
    device: &wgpu::Device,
    frame_layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    distance: &wgpu::TextureView,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("Frame::bind_group"),
        layout: frame_layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            texture_binding(1, distance),
        ],
    })
}
