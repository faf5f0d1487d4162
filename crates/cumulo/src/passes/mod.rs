//! The GPU passes of one frame, one module each, with their WGSL beside them.
//!
//! Bind-group plan (fixed binding numbers):
//!
//! | group | binding | what | passes |
//! |---|---|---|---|
//! | 0 | 0 | `Frame` uniforms (`common.wgsl`, `uniforms.rs`) | all but mips |
//! | 1 | 0 | volume level 0 as `array<atomic<u32>>` | voxelize, highlight |
//! | 1 | 1 | position map | highlight |
//! | 1 | 0..3 | volume texture + sampler, noise texture + sampler | cloud |
//! | 1 | 0, 2..4 | position map, volume, noise, params | debug |
//! | 1 | 0..1 | volume, params | voxels |
//! | 0 | 0..1 | level buffer, level uniforms | mips |

pub mod cloud;
pub mod debug;
pub mod highlight;
pub mod mips;
pub mod sky;
pub mod voxelize;
pub mod voxels;

/// Frame uniforms and helpers shared by every pass.
pub(crate) const COMMON_WGSL: &str = include_str!("common.wgsl");
/// The atomic view of the volume's level 0, for the passes that mark voxels.
pub(crate) const VOXEL_STORE_WGSL: &str = include_str!("voxel_store.wgsl");

/// The format of the light's position map (pass 1's color target): positions relative to the
/// volume center, alpha 1 where a sphere was drawn. (`rgba32float` is not renderable on GL.)
pub const POSITION_MAP_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// The format of the light's depth buffer.
pub const LIGHT_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The format of the volume's 3D texture: red = lit, green = inside (fractions in the mips).
pub const VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The WGSL source of a pass: the shared parts, then its own file.
pub(crate) fn compose(parts: &[&str]) -> String {
    parts.concat()
}

/// Every composed shader, by name, for validation.
pub fn shader_sources() -> Vec<(&'static str, String)> {
    vec![
        ("voxelize", voxelize::source()),
        ("highlight", highlight::source()),
        ("mips", mips::source()),
        ("sky", sky::source()),
        ("cloud", cloud::source()),
        ("debug", debug::source()),
        ("voxels", voxels::source()),
    ]
}

pub(crate) fn shader_module(
    device: &wgpu::Device,
    label: &str,
    source: String,
) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

/// Billboard instances: one `vec4f` each, sphere center (world) and radius.
pub(crate) const SPHERE_INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 1] =
    wgpu::vertex_attr_array![0 => Float32x4];

pub(crate) fn sphere_instance_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: 16,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &SPHERE_INSTANCE_ATTRIBUTES,
    }
}

/// The group-0 layout of the frame uniforms.
pub(crate) fn frame_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("Frame::bind_group_layout"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT | wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    })
}

pub(crate) fn storage_buffer_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: false },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub(crate) fn texture_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    dimension: wgpu::TextureViewDimension,
    sample_type: wgpu::TextureSampleType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type,
            view_dimension: dimension,
            multisampled: false,
        },
        count: None,
    }
}

pub(crate) fn pipeline_layout(
    device: &wgpu::Device,
    label: &str,
    groups: &[&wgpu::BindGroupLayout],
) -> wgpu::PipelineLayout {
    let groups: Vec<Option<&wgpu::BindGroupLayout>> = groups.iter().copied().map(Some).collect();
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &groups,
        immediate_size: 0,
    })
}

/// A render pipeline drawing `6` vertices per instance of `vertex_buffers`, into one color
/// target of `format` with optional blending and depth.
pub(crate) struct QuadPipeline<'a> {
    pub label: &'a str,
    pub layout: &'a wgpu::PipelineLayout,
    pub module: &'a wgpu::ShaderModule,
    pub vertex_buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    pub format: wgpu::TextureFormat,
    pub blend: Option<wgpu::BlendState>,
    pub depth: Option<wgpu::DepthStencilState>,
}

impl QuadPipeline<'_> {
    pub fn build(self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(self.label),
            layout: Some(self.layout),
            vertex: wgpu::VertexState {
                module: self.module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: self.vertex_buffers,
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: self.depth,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: self.module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: self.format,
                    blend: self.blend,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    }
}

#[cfg(test)]
mod tests {
    /// Every shader parses and validates with naga; needs no GPU.
    #[test]
    fn every_wgsl_shader_validates_with_naga() {
        for (name, source) in super::shader_sources() {
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&source)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::empty(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&source)));
        }
    }
}
