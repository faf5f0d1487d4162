//! Physical lighting, step 1 (docs/PHYSICAL.md): the extinction grid σt(x), the voxelized body
//! eroded by the noise, rebuilt every frame in a compute pass after the mips. It is what the
//! view march and the sun march integrate and what `cumulo export-density` writes.

use super::{
    compose, pipeline_layout, shader_module, storage_buffer_entry, texture_entry, COMMON_WGSL,
    NOISE_OCTAVES_WGSL,
};
use crate::volume::GridTexture;

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        NOISE_OCTAVES_WGSL,
        include_str!("physical_density.wgsl"),
    ])
}

/// The format of the extinction grid: σt per world unit.
pub const DENSITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;

const WORKGROUP_SIZE: u32 = 4;

/// The extinction grid of `resolution³` points.
pub fn grid(device: &wgpu::Device, resolution: u32) -> GridTexture {
    GridTexture::new(device, "PhysicalDensity", resolution, DENSITY_FORMAT)
}

/// The pass's pipeline and layout.
pub struct PhysicalDensity {
    pipeline: wgpu::ComputePipeline,
    inputs_layout: wgpu::BindGroupLayout,
    volume_sampler: wgpu::Sampler,
    noise_sampler: wgpu::Sampler,
}

impl PhysicalDensity {
    /// Creates the pipeline.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let compute = wgpu::ShaderStages::COMPUTE;
        let float = wgpu::TextureSampleType::Float { filterable: true };
        let sampler_entry = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: compute,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        };
        let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("PhysicalDensity::inputs_layout"),
            entries: &[
                texture_entry(0, compute, wgpu::TextureViewDimension::D3, float),
                sampler_entry(1),
                texture_entry(2, compute, wgpu::TextureViewDimension::D3, float),
                sampler_entry(3),
                storage_buffer_entry(4, compute),
            ],
        });
        let layout = pipeline_layout(
            device,
            "PhysicalDensity::pipeline_layout",
            &[frame_layout, &inputs_layout],
        );
        let module = shader_module(device, "PhysicalDensity::shader", source());
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("PhysicalDensity::pipeline"),
            layout: Some(&layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self {
            pipeline,
            inputs_layout,
            volume_sampler: super::cloud::volume_sampler(device),
            noise_sampler: super::cloud::noise_sampler(device),
        }
    }

    /// Binds the volume, the noise and the grid's buffer.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        volume: &wgpu::TextureView,
        noise: &wgpu::TextureView,
        density: &GridTexture,
    ) -> wgpu::BindGroup {
        let view = |binding, view| wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(view),
        };
        let sampler = |binding, sampler| wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::Sampler(sampler),
        };
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalDensity::inputs_bind_group"),
            layout: &self.inputs_layout,
            entries: &[
                view(0, volume),
                sampler(1, &self.volume_sampler),
                view(2, noise),
                sampler(3, &self.noise_sampler),
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: density.buffer.as_entire_binding(),
                },
            ],
        })
    }

    /// Fills the grid's buffer (two points per invocation); the frame copies it after the pass.
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        density: &GridTexture,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        let dim = density.resolution;
        let groups = dim.div_ceil(WORKGROUP_SIZE);
        pass.dispatch_workgroups((dim / 2).div_ceil(WORKGROUP_SIZE), groups, groups);
    }
}
