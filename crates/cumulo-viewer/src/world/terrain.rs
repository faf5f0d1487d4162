//! The demo world's terrain: a seeded height field (value-noise octaves shaped into a valley
//! between hills) as a mesh, drawn with its own depth buffer before the clouds, lit by cumulo's
//! sun and shadowed through cumulo's shipped WGSL (`cumulo::shadow::WGSL`).

use cumulo::atmosphere::AerialPerspective;
use cumulo::scene::LightCamera;
use cumulo::shadow::CloudShadow;
use cumulo::{CameraMatrices, Lighting, Settings, TerrainSettings};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

/// The depth format the terrain writes and the clouds read.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A hash of a lattice point and the seed, in [0, 1).
fn lattice(seed: u64, x: i64, z: i64) -> f32 {
    let mut rng = cumulo::scene::SeededRng::new(
        seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (z as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    );
    rng.next_unit()
}

/// Smooth value noise in [0, 1] at (x, z), lattice spacing 1.
fn value_noise(seed: u64, x: f32, z: f32) -> f32 {
    let (x0, z0) = (x.floor(), z.floor());
    let (fx, fz) = (x - x0, z - z0);
    let fade = |t: f32| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let (u, v) = (fade(fx), fade(fz));
    let (ix, iz) = (x0 as i64, z0 as i64);
    let a = lattice(seed, ix, iz);
    let b = lattice(seed, ix + 1, iz);
    let c = lattice(seed, ix, iz + 1);
    let d = lattice(seed, ix + 1, iz + 1);
    let top = a + (b - a) * u;
    let bottom = c + (d - c) * u;
    top + (bottom - top) * v
}

/// Five octaves of value noise, in [0, 1].
fn octaves(seed: u64, x: f32, z: f32) -> f32 {
    let (mut sum, mut amplitude, mut frequency, mut total) = (0.0, 1.0, 1.0, 0.0);
    for octave in 0..5u64 {
        sum += amplitude * value_noise(seed.wrapping_add(octave), x * frequency, z * frequency);
        total += amplitude;
        amplitude *= 0.5;
        frequency *= 2.03;
    }
    sum / total
}

/// The terrain's height at world (x, z): the valley floor along z, hills rising on either side.
pub fn height_at(terrain: &TerrainSettings, x: f32, z: f32) -> f32 {
    let half = terrain.size * 0.5;
    let (cx, cz) = (terrain.center[0], terrain.center[2]);
    // Noise features about a tenth of the terrain across.
    let scale = 8.0 / terrain.size;
    let (nx, nz) = ((x - cx) * scale, (z - cz) * scale);
    let across = ((x - cx) / half).abs();
    let floor_half = terrain.valley_width * 0.5;
    let t = ((across - floor_half) / 0.45).clamp(0.0, 1.0);
    let slope = t * t * (3.0 - 2.0 * t);
    let hills = slope * (0.35 + 0.65 * octaves(terrain.seed, nx, nz));
    let bumps = 0.04 * octaves(terrain.seed ^ 0x5151, nx * 2.0, nz * 2.0);
    terrain.center[1] + terrain.height * (hills + bumps)
}

/// The height field as vertices (position, normal) and triangle indices.
pub fn mesh(terrain: &TerrainSettings) -> (Vec<[f32; 6]>, Vec<u32>) {
    let n = terrain.resolution;
    let step = terrain.size / (n - 1) as f32;
    let origin = (
        terrain.center[0] - terrain.size * 0.5,
        terrain.center[2] - terrain.size * 0.5,
    );
    let at = |i: u32, j: u32| (origin.0 + i as f32 * step, origin.1 + j as f32 * step);
    let mut vertices = Vec::with_capacity((n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let (x, z) = at(i, j);
            let y = height_at(terrain, x, z);
            let e = step * 0.5;
            let dx = height_at(terrain, x + e, z) - height_at(terrain, x - e, z);
            let dz = height_at(terrain, x, z + e) - height_at(terrain, x, z - e);
            let normal = Vec3::new(-dx, 2.0 * e, -dz).normalize();
            vertices.push([x, y, z, normal.x, normal.y, normal.z]);
        }
    }
    let mut indices = Vec::with_capacity(((n - 1) * (n - 1) * 6) as usize);
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = j * n + i;
            let (b, c, d) = (a + 1, a + n, a + n + 1);
            indices.extend([a, c, b, b, c, d]);
        }
    }
    (vertices, indices)
}

/// The uniform block of terrain.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TerrainUniforms {
    clip_from_world: [[f32; 4]; 4],
    map_from_world: [[f32; 4]; 4],
    to_sun: [f32; 4],
    sun: [f32; 4],
    ambient: [f32; 4],
    low: [f32; 4],
    high: [f32; 4],
    /// The eye (xyz) and the atmosphere's km per world unit (w; 0: no aerial perspective).
    aerial: [f32; 4],
    flags: [u32; 4],
}

/// A fragment shader's float texture at `binding`.
fn texture_entry(
    binding: u32,
    view_dimension: wgpu::TextureViewDimension,
    filterable: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension,
            multisampled: false,
        },
        count: None,
    }
}

/// A texture of one texel, bound where there is nothing to read.
fn one_texel(
    device: &wgpu::Device,
    label: &str,
    dimension: wgpu::TextureDimension,
    format: wgpu::TextureFormat,
) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

/// The terrain's mesh, pipeline and uniforms.
pub struct Terrain {
    settings: TerrainSettings,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    pipeline: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    /// Bound where the settings make no shadow map.
    no_shadow: wgpu::TextureView,
    /// Bound where there is no aerial perspective, and the sampler of the volume.
    no_aerial: wgpu::TextureView,
    aerial_sampler: wgpu::Sampler,
    format: wgpu::TextureFormat,
}

impl Terrain {
    /// The terrain of `settings` for targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        settings: &TerrainSettings,
    ) -> Self {
        let (vertices, indices) = mesh(settings);
        let source = format!(
            "{}\n{}\n{}",
            cumulo::shadow::WGSL,
            cumulo::atmosphere::AERIAL_WGSL,
            include_str!("terrain.wgsl")
        );
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("Terrain::shader"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("Terrain::layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                texture_entry(1, wgpu::TextureViewDimension::D2, false),
                texture_entry(2, wgpu::TextureViewDimension::D3, true),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("Terrain::pipeline_layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("Terrain::pipeline"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 24,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
                })],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let no_shadow = one_texel(
            device,
            "Terrain::no_shadow",
            wgpu::TextureDimension::D2,
            wgpu::TextureFormat::Rgba32Float,
        );
        let no_aerial = one_texel(
            device,
            "Terrain::no_aerial",
            wgpu::TextureDimension::D3,
            wgpu::TextureFormat::Rgba16Float,
        );
        let aerial_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("Terrain::aerial_sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self {
            settings: settings.clone(),
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("Terrain::vertices"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            index_count: indices.len() as u32,
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("Terrain::indices"),
                contents: bytemuck::cast_slice(&indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            pipeline,
            uniforms: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("Terrain::uniforms"),
                size: std::mem::size_of::<TerrainUniforms>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            no_shadow,
            no_aerial,
            aerial_sampler,
            format,
        }
    }

    /// The terrain settings it was built from.
    pub fn settings(&self) -> &TerrainSettings {
        &self.settings
    }

    /// Clears `target` and `depth`, and draws the terrain seen by `camera`, lit by the sun of
    /// `settings`, shadowed by `shadow` (this frame's, from `Renderer::prepare`) and seen
    /// through the air of `aerial` (`Renderer::aerial_perspective`; paper lighting's display
    /// colours faded toward the haze's).
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        camera: &CameraMatrices,
        settings: &Settings,
        (shadow, aerial): (Option<CloudShadow<'_>>, Option<AerialPerspective<'_>>),
    ) {
        let light = LightCamera::new(settings);
        let physical = settings.lighting == Lighting::Physical;
        let hdr = self.format == wgpu::TextureFormat::Rgba16Float;
        let p = &settings.physical;
        let (sun, ambient) = if physical {
            let sky = (Vec3::from(p.sky_top) + Vec3::from(p.sky_bottom)) * 0.5;
            let mode = if hdr { 2.0 } else { 1.0 };
            (
                Vec3::from(p.sun_irradiance).extend(p.exposure),
                sky.extend(mode),
            )
        } else {
            (
                Vec3::from(settings.sun.inner_color).extend(p.exposure),
                Vec3::splat(0.3).extend(0.0),
            )
        };
        let t = &self.settings;
        let uniforms = TerrainUniforms {
            clip_from_world: camera.clip_from_world().to_cols_array_2d(),
            map_from_world: shadow
                .map_or(Mat4::IDENTITY, |s| s.map_from_world)
                .to_cols_array_2d(),
            to_sun: (-light.direction)
                .extend(f32::from(u8::from(shadow.is_some())))
                .to_array(),
            sun: sun.to_array(),
            ambient: ambient.to_array(),
            low: Vec3::from(t.low_color).extend(t.center[1]).to_array(),
            high: Vec3::from(t.high_color).extend(t.height).to_array(),
            aerial: camera
                .position()
                .extend(aerial.map_or(0.0, |a| a.km_per_unit))
                .to_array(),
            flags: [u32::from(!hdr && !self.format.is_srgb()), 0, 0, 0],
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Terrain::bind_group"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(
                        shadow.map_or(&self.no_shadow, |s| s.view),
                    ),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(
                        aerial.map_or(&self.no_aerial, |a| a.view),
                    ),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(&self.aerial_sampler),
                },
            ],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("Terrain::pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }
}
