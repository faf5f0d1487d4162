//! Physical lighting, step 2 (docs/PHYSICAL.md): at every point of the extinction grid, the
//! sun's optical depth and the sky's in-scattered radiance, in a compute pass that reads the
//! grid of step 1. This is the paper's per-voxel light (SPEC.md §2) made physical: optical
//! depth toward the sun instead of a count of lit voxels.

use super::{
    compose, compute_pipeline, dispatch, sampler_binding, sampler_entry, storage_buffer_entry,
    texture_binding, texture_entry, COMMON_WGSL, FILTERABLE,
};
use crate::volume::GridTexture;

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        crate::shadow::WGSL,
        super::SHADOW_SUM_WGSL,
        super::BETWEEN_CLOUDS_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        include_str!("physical_light.wgsl"),
    ])
}

/// The format of the lighting grids: (τ toward the sun, how embedded the point is, the sky's
/// multiple-scattered transmittance along +z and -z), then (along +x, -x, +y, -y).
pub const LIGHTING_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

const WORKGROUP_SIZE: u32 = 4;

/// The lighting grids of `resolution³` points, stacked along z: the sun's optical depth, how
/// embedded each point is and the sky's transmittance along ±z, then along ±x and ±y.
pub fn grid(device: &wgpu::Device, resolution: u32) -> GridTexture {
    GridTexture::stacked(device, "PhysicalLight", resolution, 2, LIGHTING_FORMAT)
}

/// The pass's pipeline and layout.
pub struct PhysicalLight {
    pipeline: wgpu::ComputePipeline,
    inputs_layout: wgpu::BindGroupLayout,
    grid_sampler: wgpu::Sampler,
}

impl PhysicalLight {
    /// Creates the pipeline.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let compute = wgpu::ShaderStages::COMPUTE;
        let entries = [
            texture_entry(0, compute, wgpu::TextureViewDimension::D3, FILTERABLE),
            sampler_entry(1, compute),
            storage_buffer_entry(2, compute),
            texture_entry(3, compute, wgpu::TextureViewDimension::D2, FILTERABLE),
        ];
        let (pipeline, inputs_layout) =
            compute_pipeline(device, "PhysicalLight", frame_layout, &entries, source());
        Self {
            pipeline,
            inputs_layout,
            grid_sampler: super::cloud::volume_sampler(device),
        }
    }

    /// Binds the extinction grid's texture, the lighting grid's buffer and the cloud's entry
    /// image (the other clouds' optical depth toward the sun, sky_shadow.rs).
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        density: &GridTexture,
        lighting: &GridTexture,
        entry_light: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalLight::inputs"),
            layout: &self.inputs_layout,
            entries: &[
                texture_binding(0, &density.view),
                sampler_binding(1, &self.grid_sampler),
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: lighting.buffer.as_entire_binding(),
                },
                texture_binding(3, entry_light),
            ],
        })
    }

    /// Fills the lighting grid's buffer; the frame copies it after the pass.
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        lighting: &GridTexture,
    ) {
        let groups = lighting.resolution.div_ceil(WORKGROUP_SIZE);
        dispatch(pass, &self.pipeline, frame, inputs, [groups; 3]);
    }
}
