//! The cloud's shadow map (`shadows`, shadow.rs): a compute pass after the voxelization (paper
//! lighting) or after the extinction grid (physical lighting), one column per texel toward the
//! sun, into an `rgba32float` texture that a host reads with the shipped WGSL function.

use super::{
    compose, compute_pipeline, sampler_binding, sampler_entry, storage_texture_entry,
    texture_binding, texture_entry, COMMON_WGSL, FILTERABLE, PHYSICAL_COMMON_WGSL,
};

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        PHYSICAL_COMMON_WGSL,
        include_str!("cloud_shadow.wgsl"),
    ])
}

/// The shadow map's format: optical depth, first and last light depth of the medium, 1.
pub const SHADOW_MAP_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

const WORKGROUP_SIZE: u32 = 8;

/// The shadow map of `resolution`² texels.
pub fn shadow_map(device: &wgpu::Device, resolution: u32) -> wgpu::Texture {
    crate::gpu::texture_2d(
        device,
        "CloudShadow::map",
        (resolution, resolution),
        SHADOW_MAP_FORMAT,
        wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
    )
}

/// The pass's pipeline and layout.
pub struct CloudShadowPass {
    pipeline: wgpu::ComputePipeline,
    inputs_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl CloudShadowPass {
    /// Creates the pipeline.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let compute = wgpu::ShaderStages::COMPUTE;
        let entries = [
            texture_entry(0, compute, wgpu::TextureViewDimension::D3, FILTERABLE),
            sampler_entry(1, compute),
            storage_texture_entry(2, compute, SHADOW_MAP_FORMAT),
        ];
        let (pipeline, inputs_layout) =
            compute_pipeline(device, "CloudShadow", frame_layout, &entries, source());
        Self {
            pipeline,
            inputs_layout,
            sampler: super::cloud::volume_sampler(device),
        }
    }

    /// Binds the medium (the volume in paper lighting, the extinction grid in physical) and
    /// the map.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        medium: &wgpu::TextureView,
        map: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("CloudShadow::inputs"),
            layout: &self.inputs_layout,
            entries: &[
                texture_binding(0, medium),
                sampler_binding(1, &self.sampler),
                texture_binding(2, map),
            ],
        })
    }

    /// Fills the map of `resolution`² texels.
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        resolution: u32,
    ) {
        let groups = resolution.div_ceil(WORKGROUP_SIZE);
        super::dispatch(pass, &self.pipeline, frame, inputs, [groups, groups, 1]);
    }
}
