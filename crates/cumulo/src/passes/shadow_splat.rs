//! The light between clouds and the sky's shadow map (`sky_shadow.rs`): splats that lay one
//! cloud's shadow columns (its `cloud_shadow` map) over another square seen from the sun,
//! added up in an `rgba16float` image, and the resolve of the sky's sum into the
//! `rgba32float` columns a host reads (shadow.wgsl), a compute pass.

use super::{
    cloud_shadow::SHADOW_MAP_FORMAT, compose, pipeline_layout, shader_module,
    storage_texture_entry, texture_binding, texture_entry, uniform_entry,
};

pub(crate) fn source() -> String {
    compose(&[super::SHADOW_SUM_WGSL, include_str!("shadow_splat.wgsl")])
}

/// The format of the splats' sums: a cloud's entry image, and the sky's map before its
/// resolve.
pub const SPLAT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// One splat, an instance of six vertices: the receiver's texels it covers (uv x0, y0, x1, y1),
/// the caster's uv as receiver uv times `map[0]` plus `map[1..3]`, and the depth offset from
/// the caster's square to the receiver's and the receiver's half width (shadow_sum.wgsl scales
/// the depths by it).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SplatInstance {
    /// The receiver's texels covered: uv x0, y0, x1, y1.
    pub rect: [f32; 4],
    /// Caster uv = receiver uv times `map[0]` plus `map[1..3]`; `map[3]` unused.
    pub map: [f32; 4],
    /// The depth offset from the caster's square to the receiver's, and the receiver's half
    /// width.
    pub depth: [f32; 4],
}

const SPLAT_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4];

/// The splat and resolve pipelines and their layouts.
pub struct ShadowSplat {
    splat: wgpu::RenderPipeline,
    resolve: wgpu::ComputePipeline,
    columns_layout: wgpu::BindGroupLayout,
    summed_layout: wgpu::BindGroupLayout,
}

fn unfilterable_2d(binding: u32) -> wgpu::BindGroupLayoutEntry {
    texture_entry(
        binding,
        wgpu::ShaderStages::FRAGMENT,
        wgpu::TextureViewDimension::D2,
        wgpu::TextureSampleType::Float { filterable: false },
    )
}

impl ShadowSplat {
    /// Creates the pipelines.
    pub fn new(device: &wgpu::Device) -> Self {
        let columns_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ShadowSplat::columns_layout"),
            entries: &[unfilterable_2d(0)],
        });
        let compute = wgpu::ShaderStages::COMPUTE;
        let summed_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ShadowSplat::summed_layout"),
            entries: &[
                texture_entry(
                    1,
                    compute,
                    wgpu::TextureViewDimension::D2,
                    wgpu::TextureSampleType::Float { filterable: false },
                ),
                storage_texture_entry(2, compute, SHADOW_MAP_FORMAT),
                uniform_entry(3, compute),
            ],
        });
        let module = shader_module(device, "ShadowSplat::shader", source());
        let build = |label: &str,
                     layout: &wgpu::BindGroupLayout,
                     entry: (&str, &str),
                     buffer: wgpu::VertexBufferLayout<'_>,
                     format: wgpu::TextureFormat,
                     blend: Option<wgpu::BlendState>| {
            let layout = pipeline_layout(device, label, &[layout]);
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(entry.0),
                    compilation_options: Default::default(),
                    buffers: &[Some(buffer)],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(entry.1),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let splat = build(
            "ShadowSplat::splat",
            &columns_layout,
            ("vs_splat", "fs_splat"),
            wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<SplatInstance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &SPLAT_ATTRIBUTES,
            },
            SPLAT_FORMAT,
            Some(wgpu::BlendState {
                color: add,
                alpha: add,
            }),
        );
        let resolve_layout = pipeline_layout(device, "ShadowSplat::resolve", &[&summed_layout]);
        let resolve = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("ShadowSplat::resolve"),
            layout: Some(&resolve_layout),
            module: &module,
            entry_point: Some("resolve"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self {
            splat,
            resolve,
            columns_layout,
            summed_layout,
        }
    }

    /// Binds a caster's shadow map.
    pub fn bind_columns(&self, device: &wgpu::Device, map: &wgpu::TextureView) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ShadowSplat::columns"),
            layout: &self.columns_layout,
            entries: &[texture_binding(0, map)],
        })
    }

    /// Binds the sky's sum, its map and its half width (a uniform `vec4f`, x) for the resolve.
    pub fn bind_summed(
        &self,
        device: &wgpu::Device,
        sum: &wgpu::TextureView,
        map: &wgpu::TextureView,
        half_width: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ShadowSplat::summed"),
            layout: &self.summed_layout,
            entries: &[
                texture_binding(1, sum),
                texture_binding(2, map),
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: half_width.as_entire_binding(),
                },
            ],
        })
    }

    /// Draws the splat `instance` of `instances` (a buffer of [`SplatInstance`]) from the
    /// caster bound in `columns`.
    pub fn splat(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        columns: &wgpu::BindGroup,
        instances: &wgpu::Buffer,
        instance: u32,
    ) {
        pass.set_pipeline(&self.splat);
        pass.set_bind_group(0, columns, &[]);
        pass.set_vertex_buffer(0, instances.slice(..));
        pass.draw(0..6, instance..instance + 1);
    }

    /// Resolves the sky's sum into its map of `resolution`² texels (both bound in `summed`).
    pub fn resolve(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        summed: &wgpu::BindGroup,
        resolution: u32,
    ) {
        let groups = resolution.div_ceil(8);
        pass.set_pipeline(&self.resolve);
        pass.set_bind_group(0, summed, &[]);
        pass.dispatch_workgroups(groups, groups, 1);
    }
}
