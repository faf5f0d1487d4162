//! The GPU passes of one frame, one module each, with their WGSL beside them.
//!
//! Bind-group plan (fixed binding numbers):
//!
//! | group | binding | what | passes |
//! |---|---|---|---|
//! | 0 | 0 | `Frame` uniforms (`common.wgsl`, `uniforms.rs`) | all but mips |
//! | 0 | 1 | scene distance along the view rays (`scene_depth.wgsl`), or a placeholder | cloud, physical |
//! | 1 | 0 or 1 | the host's depth (projected or view depth) | scene depth |
//! | 1 | 0..2 | volume or extinction grid + sampler, shadow map (storage) | cloud shadow |
//! | 1 | 0 | the clouds' smaller image (`render_scale`) | upsample |
//! | 1 | 0..4 | layer, layer's cloud depth, history, sampler, temporal uniforms | temporal |
//! | 1 | 0 | volume level 0 as `array<atomic<u32>>` | voxelize, highlight |
//! | 1 | 1 | position map | highlight |
//! | 1 | 0..4 | volume texture + sampler, noise texture + sampler, light volume | cloud |
//! | 2 | 0 | opacity snapshot (front to back only) | cloud |
//! | 1 | 0..2 | volume texture + sampler, light buffer | light volume |
//! | 1 | 0..2 | noise texture + sampler, fog buffer | fog volume |
//! | 0 | 0 | accumulation image | composite |
//! | 1 | 0..4 | volume + sampler, noise + sampler, extinction buffer | physical density |
//! | 1 | 0..2 | extinction grid + sampler, lighting buffer | physical light |
//! | 1 | 0..2 | extinction grid, lighting grid, sampler | physical (view march) |
//! | 1 | 0, 2..4 | position map, volume, noise, params | debug |
//! | 1 | 0..1 | volume, params | voxels |
//! | 0 | 0..1 | level buffer, level uniforms | mips |

pub mod atmosphere;
pub mod cloud;
pub mod cloud_shadow;
pub mod composite;
pub mod debug;
pub mod fog_volume;
pub mod highlight;
pub mod light_volume;
pub mod mips;
pub mod physical;
pub mod physical_density;
pub mod physical_light;
pub mod physical_photons;
pub mod scene_depth;
pub mod shadow_splat;
pub mod sky;
pub mod temporal;
pub mod upsample;
pub mod voxelize;
pub mod voxels;

/// Frame uniforms and helpers shared by every pass.
pub(crate) const COMMON_WGSL: &str = include_str!("common.wgsl");
/// The voxel cone trace, shared by the cloud and light-volume passes.
pub(crate) const CONE_TRACE_WGSL: &str = include_str!("cone_trace.wgsl");
/// The noise octaves, shared by the cloud and fog-volume passes.
pub(crate) const NOISE_OCTAVES_WGSL: &str = include_str!("noise_octaves.wgsl");
/// Physical lighting's shared helpers (the box, the grid's coordinates), also used by the
/// cloud shadow.
pub(crate) const PHYSICAL_COMMON_WGSL: &str = include_str!("physical_common.wgsl");
/// Physical lighting's output over the background (the view march, the upsample); after
/// [`PHYSICAL_COMMON_WGSL`] and the atmosphere's sky.
pub(crate) const PHYSICAL_OUTPUT_WGSL: &str = include_str!("physical_output.wgsl");
/// A sum of splatted shadow columns (the splats, their resolve, the light between clouds).
pub(crate) const SHADOW_SUM_WGSL: &str = include_str!("shadow_sum.wgsl");
/// The optical depth of the other clouds toward the sun, read from a cloud's entry image (the
/// passes that light a cloud); after [`COMMON_WGSL`], the host's shadow.wgsl and
/// [`SHADOW_SUM_WGSL`].
pub(crate) const BETWEEN_CLOUDS_WGSL: &str = include_str!("between_clouds.wgsl");
/// The atomic view of the volume's level 0, for the passes that mark voxels.
pub(crate) const VOXEL_STORE_WGSL: &str = include_str!("voxel_store.wgsl");

/// The format of the light's position map (pass 1's color target): positions relative to the
/// volume center, alpha 1 where a sphere was drawn. (`rgba32float` is not renderable on GL.)
pub const POSITION_MAP_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// The format of the light's depth buffer.
pub const LIGHT_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The format of the light volume: the cone trace of each voxel.
pub const LIGHT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;
/// The format of the fog volume: the octaves' summed gradient y and density.
pub const FOG_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// The format of the front-to-back accumulation image of `performance.early_termination`.
pub const ACCUMULATION_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
pub use crate::volume::VOLUME_FORMAT;

/// The WGSL source of a pass: the shared parts, then its own file.
pub(crate) fn compose(parts: &[&str]) -> String {
    parts.concat()
}

/// Every composed shader, by name, for validation.
pub fn shader_sources() -> Vec<(&'static str, String)> {
    vec![
        (
            "atmosphere_transmittance",
            atmosphere::transmittance_source(),
        ),
        ("atmosphere_multiple", atmosphere::multiple_source()),
        ("atmosphere_sky_view", atmosphere::sky_view_source()),
        ("atmosphere_ambient", atmosphere::ambient_source()),
        ("atmosphere_aerial", atmosphere::aerial_source()),
        ("voxelize", voxelize::source()),
        ("highlight", highlight::source()),
        ("mips", mips::source()),
        ("sky", sky::source()),
        ("sky_fill", sky::fill_source()),
        ("cloud", cloud::source()),
        ("light_volume", light_volume::source()),
        ("composite", composite::source()),
        ("fog_volume", fog_volume::source()),
        ("physical_density", physical_density::source()),
        ("physical_light", physical_light::source()),
        ("physical_photons", physical_photons::trace_source()),
        ("physical_photons_blend", physical_photons::blend_source()),
        (
            "physical_photons_resolve",
            physical_photons::resolve_source(),
        ),
        ("physical", physical::source()),
        ("physical_joint", physical::joint_source()),
        ("scene_depth", scene_depth::source()),
        ("cloud_shadow", cloud_shadow::source()),
        ("shadow_splat", shadow_splat::source()),
        ("upsample", upsample::source()),
        ("temporal", temporal::source()),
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

/// Billboard instances: a `vec4f` each, sphere center (world) and radius, then its density.
pub(crate) const SPHERE_INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32];

/// The bytes of one billboard instance ([`SPHERE_INSTANCE_ATTRIBUTES`]).
pub(crate) const SPHERE_INSTANCE_BYTES: u64 = 20;

pub(crate) fn sphere_instance_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: SPHERE_INSTANCE_BYTES,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &SPHERE_INSTANCE_ATTRIBUTES,
    }
}

/// A uniform buffer's layout entry.
pub(crate) fn uniform_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The group-0 layout of the frame uniforms.
pub(crate) fn frame_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("Frame::bind_group_layout"),
        entries: &[
            uniform_entry(
                0,
                wgpu::ShaderStages::VERTEX_FRAGMENT | wgpu::ShaderStages::COMPUTE,
            ),
            texture_entry(
                1,
                wgpu::ShaderStages::FRAGMENT,
                wgpu::TextureViewDimension::D2,
                wgpu::TextureSampleType::Float { filterable: false },
            ),
        ],
    })
}

pub(crate) fn storage_buffer_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    storage_entry(binding, visibility, false)
}

/// A storage buffer's layout entry, read only.
pub(crate) fn read_only_storage_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    storage_entry(binding, visibility, true)
}

fn storage_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    read_only: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A write-only 2D storage texture's layout entry.
pub(crate) fn storage_texture_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    format: wgpu::TextureFormat,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format,
            view_dimension: wgpu::TextureViewDimension::D2,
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

/// A compute pipeline (entry point `main`) with the frame uniforms in group 0 and `entries`
/// in group 1; returns the pipeline and the group-1 layout.
pub(crate) fn compute_pipeline(
    device: &wgpu::Device,
    label: &str,
    frame_layout: &wgpu::BindGroupLayout,
    entries: &[wgpu::BindGroupLayoutEntry],
    source: String,
) -> (wgpu::ComputePipeline, wgpu::BindGroupLayout) {
    let inputs_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(&format!("{label}::inputs_layout")),
        entries,
    });
    let layout = pipeline_layout(
        device,
        &format!("{label}::pipeline_layout"),
        &[frame_layout, &inputs_layout],
    );
    let module = shader_module(device, &format!("{label}::shader"), source);
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&format!("{label}::pipeline")),
        layout: Some(&layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    (pipeline, inputs_layout)
}

/// The pipeline of a compute pass that fills a [`GridTexture`](crate::volume::GridTexture)
/// from a 3D texture, and its group-1 layout: the texture (0), a filtering sampler (1) and
/// the grid's buffer (2); group 0 holds the frame uniforms.
pub(crate) fn grid_pipeline(
    device: &wgpu::Device,
    label: &str,
    frame_layout: &wgpu::BindGroupLayout,
    source: String,
) -> (wgpu::ComputePipeline, wgpu::BindGroupLayout) {
    let compute = wgpu::ShaderStages::COMPUTE;
    let entries = [
        texture_entry(0, compute, wgpu::TextureViewDimension::D3, FILTERABLE),
        sampler_entry(1, compute),
        storage_buffer_entry(2, compute),
    ];
    compute_pipeline(device, label, frame_layout, &entries, source)
}

/// The group-1 bind group of a [`grid_pipeline`].
pub(crate) fn bind_grid_inputs(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    texture: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
    grid: &crate::volume::GridTexture,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("grid_inputs_bind_group"),
        layout,
        entries: &[
            texture_binding(0, texture),
            sampler_binding(1, sampler),
            wgpu::BindGroupEntry {
                binding: 2,
                resource: grid.buffer.as_entire_binding(),
            },
        ],
    })
}

/// Runs `pipeline` with the frame (group 0) and `inputs` (group 1) over `groups` workgroups.
pub(crate) fn dispatch(
    pass: &mut wgpu::ComputePass<'_>,
    pipeline: &wgpu::ComputePipeline,
    frame: &wgpu::BindGroup,
    inputs: &wgpu::BindGroup,
    groups: [u32; 3],
) {
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, frame, &[]);
    pass.set_bind_group(1, inputs, &[]);
    pass.dispatch_workgroups(groups[0], groups[1], groups[2]);
}

/// A filterable float texture's sample type.
pub(crate) const FILTERABLE: wgpu::TextureSampleType =
    wgpu::TextureSampleType::Float { filterable: true };

/// An unfilterable float texture's sample type (`rgba32float`, read with `textureLoad`).
pub(crate) const UNFILTERABLE: wgpu::TextureSampleType =
    wgpu::TextureSampleType::Float { filterable: false };

/// A filtering sampler's layout entry.
pub(crate) fn sampler_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

/// A texture view bound at `binding`.
pub(crate) fn texture_binding(binding: u32, view: &wgpu::TextureView) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::TextureView(view),
    }
}

/// A sampler bound at `binding`.
pub(crate) fn sampler_binding(binding: u32, sampler: &wgpu::Sampler) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::Sampler(sampler),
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
    pub fragment_entry: &'a str,
    pub vertex_buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    pub format: wgpu::TextureFormat,
    pub blend: Option<wgpu::BlendState>,
    pub depth: Option<wgpu::DepthStencilState>,
}

/// The format of temporal reuse's cloud depth image, the second target of the passes that
/// draw its layer: depth times coverage, and coverage.
pub const CLOUD_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

impl QuadPipeline<'_> {
    pub fn build(self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        self.build_targets(device, false)
    }

    /// The pipeline with a second target, the cloud depth image of temporal reuse, blended
    /// like the first.
    pub fn build_with_cloud_depth(self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        self.build_targets(device, true)
    }

    fn build_targets(self, device: &wgpu::Device, cloud_depth: bool) -> wgpu::RenderPipeline {
        let color = Some(wgpu::ColorTargetState {
            format: self.format,
            blend: self.blend,
            write_mask: wgpu::ColorWrites::ALL,
        });
        let depth = Some(wgpu::ColorTargetState {
            format: CLOUD_DEPTH_FORMAT,
            blend: self.blend,
            write_mask: wgpu::ColorWrites::ALL,
        });
        let targets = [color, depth];
        let targets = if cloud_depth {
            &targets[..]
        } else {
            &targets[..1]
        };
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
                entry_point: Some(self.fragment_entry),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        })
    }
}

#[cfg(test)]
mod tests {
    /// Every shader parses and validates with naga; needs no GPU. The one capability beyond
    /// the base is `pack2x16float` (the light and fog volumes), which every backend wgpu
    /// supports has (`DownlevelFlags::SHADER_F16_IN_F32`, checked at start-up).
    #[test]
    fn every_wgsl_shader_validates_with_naga() {
        for (name, source) in super::shader_sources() {
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&source)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::SHADER_FLOAT16_IN_FLOAT32,
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&source)));
        }
    }
}
