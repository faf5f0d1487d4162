//! Physical lighting, step 2b (docs/PHYSICAL.md): with `physical.multiple = "photons"`, the
//! orders of scattering above the first computed rather than fitted. A compute pass traces
//! `physical.photons` photons from the sun and the sky through the extinction grid of step 1
//! and sums their track lengths into a fluence grid (fixed-point atomics); a second pass turns
//! the sums into the in-scattered radiance and the net flux at every lighting-grid point, in
//! place of the octaves' terms (the optical depth toward the sun is kept).

use super::{
    compose, compute_pipeline, dispatch, sampler_binding, sampler_entry, storage_buffer_entry,
    texture_binding, texture_entry, COMMON_WGSL, FILTERABLE,
};
use crate::volume::GridTexture;

/// Photons a workgroup traces (physical_photons.wgsl).
const PHOTONS_PER_GROUP: u32 = 64;
/// Workgroups along x of a dispatch; the rest along y.
const GROUPS_PER_ROW: u32 = 4096;
/// The sums each fluence cell keeps (i32).
const SUMS_PER_CELL: u64 = 8;

pub(crate) fn trace_source() -> String {
    compose(&[
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        include_str!("physical_photons.wgsl"),
    ])
}

pub(crate) fn resolve_source() -> String {
    compose(&[
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        include_str!("physical_photons_resolve.wgsl"),
    ])
}

/// Cells per axis of the fluence grid for a density grid of `density_resolution` points: half
/// as many (the fluence is smooth where the medium is not), at least 8.
pub fn resolution(density_resolution: u32) -> u32 {
    (density_resolution / 2).max(8)
}

/// The fluence grid's sums for a density grid of `density_resolution` points.
pub fn fluence_buffer(device: &wgpu::Device, density_resolution: u32) -> wgpu::Buffer {
    let cells = u64::from(resolution(density_resolution)).pow(3);
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("PhysicalPhotons::fluence"),
        size: cells * SUMS_PER_CELL * 4,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The two passes' pipelines and layouts.
pub struct PhysicalPhotons {
    trace: wgpu::ComputePipeline,
    trace_layout: wgpu::BindGroupLayout,
    resolve: wgpu::ComputePipeline,
    resolve_layout: wgpu::BindGroupLayout,
    grid_sampler: wgpu::Sampler,
}

/// One cloud's bind groups of the two passes.
pub struct PhotonInputs {
    trace: wgpu::BindGroup,
    resolve: wgpu::BindGroup,
}

impl PhysicalPhotons {
    /// Creates the pipelines.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let compute = wgpu::ShaderStages::COMPUTE;
        let (trace, trace_layout) = compute_pipeline(
            device,
            "PhysicalPhotons::trace",
            frame_layout,
            &[
                texture_entry(0, compute, wgpu::TextureViewDimension::D3, FILTERABLE),
                sampler_entry(1, compute),
                storage_buffer_entry(2, compute),
            ],
            trace_source(),
        );
        let (resolve, resolve_layout) = compute_pipeline(
            device,
            "PhysicalPhotons::resolve",
            frame_layout,
            &[
                storage_buffer_entry(0, compute),
                storage_buffer_entry(1, compute),
            ],
            resolve_source(),
        );
        Self {
            trace,
            trace_layout,
            resolve,
            resolve_layout,
            grid_sampler: super::cloud::volume_sampler(device),
        }
    }

    /// Binds the extinction grid, the fluence sums and the lighting grid's buffer.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        density: &GridTexture,
        fluence: &wgpu::Buffer,
        lighting: &GridTexture,
    ) -> PhotonInputs {
        let trace = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalPhotons::trace_inputs"),
            layout: &self.trace_layout,
            entries: &[
                texture_binding(0, &density.view),
                sampler_binding(1, &self.grid_sampler),
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: fluence.as_entire_binding(),
                },
            ],
        });
        let resolve = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalPhotons::resolve_inputs"),
            layout: &self.resolve_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: fluence.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: lighting.buffer.as_entire_binding(),
                },
            ],
        });
        PhotonInputs { trace, resolve }
    }

    /// Traces `photons` photons into the (cleared) fluence sums, then writes the lighting
    /// grid's buffer from them (after step 2 has written it).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &wgpu::BindGroup,
        inputs: &PhotonInputs,
        photons: u32,
        lighting: &GridTexture,
    ) {
        let groups = photons.div_ceil(PHOTONS_PER_GROUP);
        let rows = groups.div_ceil(GROUPS_PER_ROW);
        dispatch(
            pass,
            &self.trace,
            frame,
            &inputs.trace,
            [groups.min(GROUPS_PER_ROW), rows, 1],
        );
        let cells = lighting.resolution.div_ceil(4);
        dispatch(pass, &self.resolve, frame, &inputs.resolve, [cells; 3]);
    }
}
