//! The voxel view (the paper's Figure 3): the volume's level 0 drawn as cubes from the camera,
//! lit voxels white and inside voxels black, on the GPU from the volume texture (no readback).

use std::sync::Mutex;

use bytemuck::{Pod, Zeroable};

use super::{
    compose, pipeline_layout, shader_module, texture_entry, uniform_entry, QuadPipeline,
    COMMON_WGSL, LIGHT_DEPTH_FORMAT,
};

pub(crate) fn source() -> String {
    compose(&[COMMON_WGSL, include_str!("voxels.wgsl")])
}

/// How the voxel view looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoxelViewOptions {
    /// Draw the cubes' edges.
    pub outlines: bool,
    /// Opacity of the cubes, in (0, 1].
    pub alpha: f32,
}

impl Default for VoxelViewOptions {
    fn default() -> Self {
        Self {
            outlines: true,
            alpha: 1.0,
        }
    }
}

/// Keep in sync with `VoxelParams` in `voxels.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct VoxelParamsUniforms {
    alpha: f32,
    outlines: u32,
    padding: [u32; 2],
}

const _: () = assert!(std::mem::size_of::<VoxelParamsUniforms>() == 16);

/// The voxel view's pipelines (opaque, and blended without depth writes) and its depth buffer.
pub struct Voxels {
    opaque: wgpu::RenderPipeline,
    translucent: wgpu::RenderPipeline,
    inputs_layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    /// The depth buffer of the last size drawn (behind a lock: the pipelines are shared).
    depth: Mutex<Option<(wgpu::TextureView, [u32; 2])>>,
}

impl Voxels {
    /// Creates the pipelines for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        format: wgpu::TextureFormat,
    ) -> Self {
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Voxels::inputs_layout"),
            entries: &[
                texture_entry(
                    0,
                    wgpu::ShaderStages::VERTEX,
                    wgpu::TextureViewDimension::D3,
                    wgpu::TextureSampleType::Float { filterable: false },
                ),
                uniform_entry(1, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let layout = pipeline_layout(
            device,
            "Voxels::pipeline_layout",
            &[frame_layout, &inputs_layout],
        );
        let module = shader_module(device, "Voxels::shader", source());
        let pipeline = |label, depth_write, blend| {
            QuadPipeline {
                label,
                layout: &layout,
                module: &module,
                fragment_entry: "fs_main",
                vertex_buffers: &[],
                format,
                blend,
                depth: Some(wgpu::DepthStencilState {
                    format: LIGHT_DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
            }
            .build(device)
        };
        Self {
            opaque: pipeline("Voxels::opaque_pipeline", true, None),
            translucent: pipeline(
                "Voxels::translucent_pipeline",
                false,
                Some(wgpu::BlendState::ALPHA_BLENDING),
            ),
            params: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("Voxels::params"),
                size: std::mem::size_of::<VoxelParamsUniforms>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            inputs_layout,
            depth: Mutex::new(None),
        }
    }

    /// Binds the volume.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        volume: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Voxels::inputs_bind_group"),
            layout: &self.inputs_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(volume),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.params.as_entire_binding(),
                },
            ],
        })
    }

    fn depth_view(&self, device: &wgpu::Device, size: [u32; 2]) -> wgpu::TextureView {
        let mut depth = self
            .depth
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some((view, depth_size)) = &*depth {
            if *depth_size == size {
                return view.clone();
            }
        }
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("Voxels::depth"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: LIGHT_DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        *depth = Some((view.clone(), size));
        view
    }

    /// Draws every non-empty voxel of a `resolution³` volume over the sky-colored target.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &crate::view::Target<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        clear: wgpu::Color,
        resolution: u32,
        options: VoxelViewOptions,
    ) {
        let params = VoxelParamsUniforms {
            alpha: options.alpha.clamp(0.01, 1.0),
            outlines: u32::from(options.outlines),
            padding: [0; 2],
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        let depth = self.depth_view(device, [target.width, target.height]);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("Voxels::pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target.view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(clear),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let pipeline = if params.alpha >= 1.0 {
            &self.opaque
        } else {
            &self.translucent
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        pass.draw(0..36, 0..resolution * resolution * resolution);
    }
}
