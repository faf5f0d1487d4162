//! The fog volume (`performance.fog_volume`): the noise octaves of SPEC.md §3, "Fog", summed
//! once per frame on a grid over the volume's box, in a compute pass. A fog sample that falls
//! inside the grid then reads the sum with one trilinear lookup instead of one lookup per
//! octave (4 for the paper's figures); one outside it sums the octaves itself.
//!
//! The grid has up to four points per texel of the finest octave, as many as fit in
//! [`MAX_RESOLUTION`] points per axis and at least two, so the second interpolation keeps the noise's detail
//! (the golden images stay within tolerance). Where even two need more, there is no fog
//! volume.

use super::{compose, dispatch, grid_pipeline, COMMON_WGSL, FOG_VOLUME_FORMAT, NOISE_OCTAVES_WGSL};
use crate::settings::Settings;
use crate::volume::GridTexture;

pub(crate) fn source() -> String {
    compose(&[
        COMMON_WGSL,
        NOISE_OCTAVES_WGSL,
        include_str!("fog_volume.wgsl"),
    ])
}

const WORKGROUP_SIZE: u32 = 4;

/// Grid points per texel of the finest octave: the grid has up to the first, as many as
/// [`MAX_RESOLUTION`] allows, and at least the second. On the paper's figures this keeps the
/// mean image difference to the octaves summed per sample at 0.73/255 or less; two points a
/// texel everywhere let paper-fig12 move by 3.1/255.
const POINTS_PER_TEXEL: (f32, f32) = (4.0, 2.0);

/// The most grid points per axis of a fog volume: 128³ `rgba16float` is 16 MiB, and summing
/// 2 million points' octaves must stay cheap next to the fragments it saves.
pub const MAX_RESOLUTION: u32 = 128;

/// Grid points per axis of the fog volume of `settings`, or `None` where there is none: the
/// fog or `performance.fog_volume` is off, or even two points per texel of the finest octave
/// need more than [`MAX_RESOLUTION`] points.
pub fn resolution(settings: &Settings) -> Option<u32> {
    let noise = &settings.noise;
    if !settings.performance.fog_volume || !noise.enabled {
        return None;
    }
    let finest_frequency = (0..noise.octaves as i32)
        .map(|k| noise.frequency.powi(k))
        .fold(0.0f32, f32::max);
    let texel_world = noise.scale / (noise.resolution as f32 * finest_frequency);
    let extent = (glam::Vec3::from(settings.volume.bounds_max)
        - glam::Vec3::from(settings.volume.bounds_min))
    .max_element();
    let points = |per_texel: f32| (per_texel * extent / texel_world).ceil();
    let (wanted, fewest) = (points(POINTS_PER_TEXEL.0), points(POINTS_PER_TEXEL.1));
    if !(fewest.is_finite() && fewest <= MAX_RESOLUTION as f32) {
        return None;
    }
    Some(
        (wanted.min(MAX_RESOLUTION as f32) as u32)
            .max(8)
            .next_multiple_of(4),
    )
}

/// The fog volume of `settings`, or a 1³ stand-in for the bind group where it has none.
pub fn grid(device: &wgpu::Device, settings: &Settings) -> GridTexture {
    GridTexture::new(
        device,
        "FogVolume",
        resolution(settings).unwrap_or(1),
        FOG_VOLUME_FORMAT,
    )
}

/// The pass's pipeline and layout.
pub struct FogVolume {
    pipeline: wgpu::ComputePipeline,
    inputs_layout: wgpu::BindGroupLayout,
    noise_sampler: wgpu::Sampler,
}

impl FogVolume {
    /// Creates the pipeline.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let (pipeline, inputs_layout) = grid_pipeline(device, "FogVolume", frame_layout, source());
        Self {
            pipeline,
            inputs_layout,
            noise_sampler: super::cloud::noise_sampler(device),
        }
    }

    /// Binds the noise texture and the fog volume's buffer.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        noise: &wgpu::TextureView,
        fog: &GridTexture,
    ) -> wgpu::BindGroup {
        super::bind_grid_inputs(device, &self.inputs_layout, noise, &self.noise_sampler, fog)
    }

    /// Sums the octaves at every grid point into `fog`'s buffer (the texture is copied after
    /// the pass).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &wgpu::BindGroup,
        fog: &GridTexture,
    ) {
        let groups = fog.resolution.div_ceil(WORKGROUP_SIZE);
        dispatch(pass, &self.pipeline, frame, inputs, [groups; 3]);
    }
}
