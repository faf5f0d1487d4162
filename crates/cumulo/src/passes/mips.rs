//! The volume's mip chain (SPEC.md §1, "Mips"), rebuilt every frame: a dispatch that marks
//! level 0's body voxels (inside, not lit), one compute dispatch per further level, a 2x2x2 box
//! filter in the level buffer, then every level copied into the sampled texture. Coarser levels
//! turn the binary lit shell into fractional density, which is what the cone trace's wider
//! samples read. The chain has `volume.mip_levels` levels (the reference's 4 by default).

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::{compose, pipeline_layout, shader_module, storage_buffer_entry, uniform_entry};
use crate::volume::{LevelLayout, Volume};

pub(crate) fn source() -> String {
    compose(&[include_str!("mips.wgsl")])
}

const WORKGROUP_SIZE: u32 = 4;

/// One level's uniforms. Keep in sync with `MipLevel` in `mips.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct MipLevelUniforms {
    source_offset: u32,
    source_dim: u32,
    source_row_stride: u32,
    destination_offset: u32,
    destination_dim: u32,
    destination_row_stride: u32,
    padding: [u32; 2],
}

const _: () = assert!(std::mem::size_of::<MipLevelUniforms>() == 32);

/// The pass's pipelines and layout.
pub struct Mips {
    mark_body: wgpu::ComputePipeline,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

/// The bind groups of one volume: level 0's for marking the body, then one per level after
/// level 0, each with the texels per axis it writes.
pub struct MipChain {
    body: (wgpu::BindGroup, u32),
    levels: Vec<(wgpu::BindGroup, u32)>,
}

impl Mips {
    /// Creates the pipeline.
    pub fn new(device: &wgpu::Device) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Mips::layout"),
            entries: &[
                storage_buffer_entry(0, wgpu::ShaderStages::COMPUTE),
                uniform_entry(1, wgpu::ShaderStages::COMPUTE),
            ],
        });
        let pipeline_layout = pipeline_layout(device, "Mips::pipeline_layout", &[&layout]);
        let module = shader_module(device, "Mips::shader", source());
        let entry = |label, entry_point| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some(entry_point),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Self {
            mark_body: entry("Mips::mark_body", "mark_body"),
            pipeline: entry("Mips::pipeline", "main"),
            layout,
        }
    }

    /// One dispatch's bind group: read `source`, write `destination`.
    fn bind_level(
        &self,
        device: &wgpu::Device,
        volume: &Volume,
        source: LevelLayout,
        destination: LevelLayout,
    ) -> (wgpu::BindGroup, u32) {
        let uniforms = MipLevelUniforms {
            source_offset: source.offset_words,
            source_dim: source.dim,
            source_row_stride: source.row_stride,
            destination_offset: destination.offset_words,
            destination_dim: destination.dim,
            destination_row_stride: destination.row_stride,
            padding: [0; 2],
        };
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("Mips::level_uniforms"),
            contents: bytemuck::bytes_of(&uniforms),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Mips::level_bind_group"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: volume.levels.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: buffer.as_entire_binding(),
                },
            ],
        });
        (bind_group, destination.dim)
    }

    /// The per-level bind groups of `volume`.
    pub fn chain(&self, device: &wgpu::Device, volume: &Volume) -> MipChain {
        let level0 = volume.layouts[0];
        MipChain {
            body: self.bind_level(device, volume, level0, level0),
            levels: volume
                .layouts
                .windows(2)
                .map(|pair| self.bind_level(device, volume, pair[0], pair[1]))
                .collect(),
        }
    }

    /// Builds every level from level 0 and copies them all into the volume's texture.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        chain: &MipChain,
        volume: &Volume,
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) {
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("Mips::pass"),
                timestamp_writes,
            });
            let groups = |dim: u32| dim.div_ceil(WORKGROUP_SIZE);
            pass.set_pipeline(&self.mark_body);
            let (bind_group, dim) = &chain.body;
            pass.set_bind_group(0, bind_group, &[]);
            pass.dispatch_workgroups(groups(*dim), groups(*dim), groups(*dim));
            pass.set_pipeline(&self.pipeline);
            for (bind_group, dim) in &chain.levels {
                pass.set_bind_group(0, bind_group, &[]);
                pass.dispatch_workgroups(groups(*dim), groups(*dim), groups(*dim));
            }
        }
        volume.copy_levels_to_texture(encoder);
    }
}
