//! Pass 1 of the voxelization (SPEC.md §1, "Pass 1 — spherical billboards from the light"):
//! light-facing billboards fill their spheres' chords with "inside" voxels and write the
//! sphere surface nearest the light into the position map, depth-tested on the sphere's own
//! depth.

use super::{
    compose, pipeline_layout, shader_module, sphere_instance_layout, storage_buffer_entry,
    QuadPipeline, COMMON_WGSL, LIGHT_DEPTH_FORMAT, POSITION_MAP_FORMAT, VOXEL_STORE_WGSL,
};

pub(crate) fn source() -> String {
    compose(&[COMMON_WGSL, VOXEL_STORE_WGSL, include_str!("voxelize.wgsl")])
}

/// The light's render targets: the position map and its depth buffer.
pub struct LightTargets {
    /// Texels per side.
    pub resolution: u32,
    /// Sphere points nearest the light, relative to the volume center; alpha 1 = valid.
    pub position_map: wgpu::Texture,
    /// View of `position_map`.
    pub position_view: wgpu::TextureView,
    /// Depth of those points in the light's view.
    pub depth: wgpu::Texture,
    /// View of `depth`.
    pub depth_view: wgpu::TextureView,
}

impl LightTargets {
    /// Creates the targets, `resolution` texels per side.
    pub fn new(device: &wgpu::Device, resolution: u32) -> Self {
        let create = |label, format| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: resolution,
                    height: resolution,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        };
        let position_map = create("Voxelize::position_map", POSITION_MAP_FORMAT);
        let depth = create("Voxelize::depth", LIGHT_DEPTH_FORMAT);
        Self {
            resolution,
            position_view: position_map.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            position_map,
            depth,
        }
    }
}

/// The pass's pipeline and layout.
pub struct Voxelize {
    pipeline: wgpu::RenderPipeline,
    /// Group 1: the volume's level 0 as atomics.
    pub volume_layout: wgpu::BindGroupLayout,
}

impl Voxelize {
    /// Creates the pipeline.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let volume_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Voxelize::volume_layout"),
            entries: &[storage_buffer_entry(0, wgpu::ShaderStages::FRAGMENT)],
        });
        let layout = pipeline_layout(
            device,
            "Voxelize::pipeline_layout",
            &[frame_layout, &volume_layout],
        );
        let module = shader_module(device, "Voxelize::shader", source());
        let pipeline = QuadPipeline {
            label: "Voxelize::pipeline",
            layout: &layout,
            module: &module,
            fragment_entry: "fs_main",
            vertex_buffers: &[Some(sphere_instance_layout())],
            format: POSITION_MAP_FORMAT,
            blend: None,
            depth: Some(wgpu::DepthStencilState {
                format: LIGHT_DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
        }
        .build(device);
        Self {
            pipeline,
            volume_layout,
        }
    }

    /// Binds the volume's level buffer for this pass.
    pub fn bind_volume(&self, device: &wgpu::Device, levels: &wgpu::Buffer) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Voxelize::volume_bind_group"),
            layout: &self.volume_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: levels.as_entire_binding(),
            }],
        })
    }

    /// Clears the light targets and draws `count` light-facing billboards into them.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        targets: &LightTargets,
        frame: &wgpu::BindGroup,
        volume: &wgpu::BindGroup,
        spheres: &wgpu::Buffer,
        count: u32,
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("Voxelize::pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.position_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, volume, &[]);
        pass.set_vertex_buffer(0, spheres.slice(..));
        pass.draw(0..6, 0..count);
    }
}
