//! The light volume (`performance.light_volume`): the voxel cone trace of SPEC.md §2 run once
//! per voxel and per frame in a compute pass, right after the mips, instead of once per
//! billboard fragment. The cloud pass then lights each fragment with one trilinear lookup at
//! its surface point. A voxel's trace costs what a fragment's did, and a 32³ volume has 32768
//! voxels where paper-fig9 at 1280x720 shades millions of fragments.
//!
//! The pass writes two `f16` texels a word into a [`GridTexture`]'s buffer.

use super::{compose, dispatch, grid_pipeline, COMMON_WGSL, CONE_TRACE_WGSL, LIGHT_VOLUME_FORMAT};
use crate::volume::GridTexture;

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        CONE_TRACE_WGSL,
        include_str!("light_volume.wgsl"),
    ])
}

const WORKGROUP_SIZE: u32 = 4;

/// The light volume of a `resolution³` cloud volume.
pub fn grid(device: &wgpu::Device, resolution: u32) -> GridTexture {
    GridTexture::new(device, "LightVolume", resolution, LIGHT_VOLUME_FORMAT)
}

/// The pass's pipeline and layout.
pub struct LightVolume {
    pipeline: wgpu::ComputePipeline,
    inputs_layout: wgpu::BindGroupLayout,
    volume_sampler: wgpu::Sampler,
}

impl LightVolume {
    /// Creates the pipeline.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let (pipeline, inputs_layout) =
            grid_pipeline(device, "LightVolume", frame_layout, source());
        Self {
            pipeline,
            inputs_layout,
            volume_sampler: super::cloud::volume_sampler(device),
        }
    }

    /// Binds the volume's texture and the light volume's buffer.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        volume: &wgpu::TextureView,
        light: &GridTexture,
    ) -> wgpu::BindGroup {
        super::bind_grid_inputs(
            device,
            &self.inputs_layout,
            volume,
            &self.volume_sampler,
            light,
        )
    }

    /// Traces every voxel's cone into `light`'s buffer (the texture is copied after the pass).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        light: &GridTexture,
    ) {
        let dim = light.resolution;
        let groups = dim.div_ceil(WORKGROUP_SIZE);
        let pairs = (dim / 2).div_ceil(WORKGROUP_SIZE);
        dispatch(pass, &self.pipeline, frame, inputs, [pairs, groups, groups]);
    }
}
