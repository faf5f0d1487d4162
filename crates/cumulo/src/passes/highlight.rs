//! Pass 2 of the voxelization (SPEC.md §1, "Pass 2 — highlight the voxels nearest the light"):
//! a compute pass over the position map that marks the voxel of every stored sphere point
//! "lit", with the reference implementation's diagonal dilation.

use super::{
    compose, pipeline_layout, shader_module, storage_buffer_entry, texture_entry, COMMON_WGSL,
    VOXEL_STORE_WGSL,
};
use crate::passes::voxelize::LightTargets;

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        VOXEL_STORE_WGSL,
        include_str!("highlight.wgsl"),
    ])
}

const WORKGROUP_SIZE: u32 = 8;

/// The pass's pipeline and layout.
pub struct Highlight {
    pipeline: wgpu::ComputePipeline,
    inputs_layout: wgpu::BindGroupLayout,
}

impl Highlight {
    /// Creates the pipeline.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Highlight::inputs_layout"),
            entries: &[
                storage_buffer_entry(0, wgpu::ShaderStages::COMPUTE),
                texture_entry(
                    1,
                    wgpu::ShaderStages::COMPUTE,
                    wgpu::TextureViewDimension::D2,
                    wgpu::TextureSampleType::Float { filterable: false },
                ),
            ],
        });
        let layout = pipeline_layout(
            device,
            "Highlight::pipeline_layout",
            &[frame_layout, &inputs_layout],
        );
        let module = shader_module(device, "Highlight::shader", source());
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("Highlight::pipeline"),
            layout: Some(&layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self {
            pipeline,
            inputs_layout,
        }
    }

    /// Binds the volume's level buffer and the position map.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        levels: &wgpu::Buffer,
        targets: &LightTargets,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Highlight::inputs_bind_group"),
            layout: &self.inputs_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: levels.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&targets.position_view),
                },
            ],
        })
    }

    /// Marks the lit voxels of the position map of `light_map_resolution²` texels.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        light_map_resolution: u32,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("Highlight::pass"),
            timestamp_writes,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        let groups = light_map_resolution.div_ceil(WORKGROUP_SIZE);
        pass.dispatch_workgroups(groups, groups, 1);
    }
}
