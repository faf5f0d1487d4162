//! Physical lighting, step 1 (docs/PHYSICAL.md): the extinction grid σt(x), the voxelized body
//! eroded by the noise, rebuilt every frame in a compute pass after the mips. It is what the
//! view march and the sun march integrate and what `cumulo export-density` writes.

use super::{
    compose, compute_pipeline, dispatch, sampler_binding, sampler_entry, storage_buffer_entry,
    texture_binding, texture_entry, COMMON_WGSL, FILTERABLE, NOISE_OCTAVES_WGSL,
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
        let d3 = wgpu::TextureViewDimension::D3;
        let entries = [
            texture_entry(0, compute, d3, FILTERABLE),
            sampler_entry(1, compute),
            texture_entry(2, compute, d3, FILTERABLE),
            sampler_entry(3, compute),
            storage_buffer_entry(4, compute),
        ];
        let (pipeline, inputs_layout) =
            compute_pipeline(device, "PhysicalDensity", frame_layout, &entries, source());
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
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalDensity::inputs_bind_group"),
            layout: &self.inputs_layout,
            entries: &[
                texture_binding(0, volume),
                sampler_binding(1, &self.volume_sampler),
                texture_binding(2, noise),
                sampler_binding(3, &self.noise_sampler),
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
        let dim = density.resolution;
        let groups = dim.div_ceil(WORKGROUP_SIZE);
        let pairs = (dim / 2).div_ceil(WORKGROUP_SIZE);
        dispatch(pass, &self.pipeline, frame, inputs, [pairs, groups, groups]);
    }
}
