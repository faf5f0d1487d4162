//! Embedding cumulo in your own wgpu program (docs/INTEGRATION.md): the program draws its own
//! world, a ground and a tower reaching into the cloud, with its own depth buffer, lit by the
//! sun in physical lighting's units, shadowed by the cloud and seen through cumulo's air (its
//! aerial perspective, light shafts included); then cumulo adds the cloud, hidden by the tower
//! where the tower is in front, and its sky behind everything. Headless; writes a PNG.
//!
//! ```sh
//! cargo run --release -p cumulo --example embed -- embed.png
//! ```

use cumulo::{Background, CameraMatrices, DepthEncoding, FrameInputs, SceneDepth, Target};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

const WIDTH: u32 = 960;
const HEIGHT: u32 = 540;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The world's shader: cumulo's shadow lookup (`cumulo::shadow::WGSL`) and aerial perspective
/// (`cumulo::atmosphere::AERIAL_WGSL`) are included before it.
const WORLD_WGSL: &str = "
struct World {
    clip_from_world: mat4x4f,
    map_from_world: mat4x4f,
    // Toward the sun (xyz); the exposure (w).
    to_sun: vec4f,
    // The sun's irradiance (rgb) and the sky's mean radiance (physical lighting's units).
    sun: vec4f,
    sky: vec4f,
    // The eye (xyz) and the atmosphere's kilometres per world unit (w).
    eye: vec4f,
}
@group(0) @binding(0) var<uniform> world: World;
@group(0) @binding(1) var cloud_shadow_map: texture_2d<f32>;
@group(0) @binding(2) var aerial_volume: texture_3d<f32>;
@group(0) @binding(3) var aerial_sampler: sampler;

struct Out { @builtin(position) clip: vec4f, @location(0) position: vec3f,
             @location(1) normal: vec3f, @location(2) color: vec3f }

@vertex fn vs(@location(0) p: vec3f, @location(1) n: vec3f, @location(2) c: vec3f) -> Out {
    return Out(world.clip_from_world * vec4f(p, 1.0), p, n, c);
}

@fragment fn fs(in: Out) -> @location(0) vec4f {
    // How much sunlight reaches this point through the clouds: cumulo's shadow map.
    let sunlight = cumulo_cloud_transmittance(cloud_shadow_map, world.map_from_world, in.position);
    let direct = max(dot(normalize(in.normal), world.to_sun.xyz), 0.0) * sunlight;
    // A Lambertian surface's radiance, seen through the air between the eye and it.
    var radiance = in.color * (world.sun.rgb * direct / 3.14159265 + world.sky.rgb);
    let air = cumulo_aerial_perspective(aerial_volume, aerial_sampler, world.clip_from_world,
                                        world.eye.xyz, world.eye.w, in.position);
    radiance = radiance * air.a + air.rgb;
    // The exposure and the tone map cumulo's physical lighting uses (ACES, fitted).
    let x = radiance * world.to_sun.w;
    return vec4f(saturate((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)), 1.0);
}";

/// A box's 36 vertices (position, normal, color) from `min` to `max`.
fn cuboid(min: Vec3, max: Vec3, color: Vec3) -> Vec<[f32; 9]> {
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (-Vec3::X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (-Vec3::Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (-Vec3::Z, Vec3::Y, Vec3::X),
    ];
    let center = (min + max) * 0.5;
    let half = (max - min) * 0.5;
    let mut vertices = Vec::new();
    for (normal, u, v) in faces {
        let corner = |a: f32, b: f32| center + (normal + u * a + v * b) * half;
        let quad = [
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
        ];
        for i in [0, 1, 2, 0, 2, 3] {
            let p = quad[i];
            vertices.push([
                p.x, p.y, p.z, normal.x, normal.y, normal.z, color.x, color.y, color.z,
            ]);
        }
    }
    vertices
}

fn texture(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: WIDTH,
            height: HEIGHT,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let output = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "embed.png".into());

    // 1. Your device: cumulo says what the adapter must have and which limits to ask for.
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY),
        ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
    });
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))?;
    cumulo::Renderer::check_adapter(&adapter)?;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: cumulo::Renderer::required_limits(&adapter),
        ..Default::default()
    }))?;

    // 2. cumulo's renderer, for your target's format, and its settings (a preset here): the
    //    sun from the time of day, the sky and the haze from the atmosphere (one world unit
    //    for 100 m, the ground at y = -12).
    let mut settings = cumulo::presets::preset("cumulus-physical")?;
    settings.daylight.enabled = true;
    settings.daylight.azimuth_degrees = 320.0;
    settings.daylight.elevation_degrees = 50.0;
    settings.atmosphere.enabled = true;
    settings.atmosphere.ground_height = -12.0;
    settings.atmosphere.mie_scattering = 0.01;
    let mut clouds = cumulo::Renderer::new(&device, &queue, FORMAT, &settings)?;

    // 3. Your world: a ground under the cloud and a tower reaching into it.
    let mut vertices = cuboid(
        Vec3::new(-40.0, -13.0, -60.0),
        Vec3::new(90.0, -12.0, 60.0),
        Vec3::new(0.25, 0.4, 0.2),
    );
    vertices.extend(cuboid(
        Vec3::new(20.0, -12.0, -4.0),
        Vec3::new(24.0, 6.0, 0.0),
        Vec3::new(0.6, 0.55, 0.5),
    ));
    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("world vertices"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("world"),
        source: wgpu::ShaderSource::Wgsl(
            format!(
                "{}{}{WORLD_WGSL}",
                cumulo::shadow::WGSL,
                cumulo::atmosphere::AERIAL_WGSL
            )
            .into(),
        ),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("world"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 36,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3],
            })],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    });

    // Your target and depth buffer. The depth needs TEXTURE_BINDING for cumulo to read it.
    let target = texture(
        &device,
        FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let depth = texture(
        &device,
        DEPTH,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
    );
    let target_view = target.create_view(&Default::default());
    let depth_view = depth.create_view(&Default::default());

    // Your camera, as matrices (any projection: reverse-Z and orthographic work too).
    let eye = Vec3::new(2.0, -8.0, -24.0);
    let camera = CameraMatrices {
        view_from_world: Mat4::look_at_rh(eye, Vec3::new(25.0, -1.0, 0.0), Vec3::Y),
        clip_from_view: Mat4::perspective_rh(
            55f32.to_radians(),
            WIDTH as f32 / HEIGHT as f32,
            0.1,
            500.0,
        ),
    };
    let time = 0.0;

    // 4. One frame: cumulo's preparation for your camera (voxelization, this frame's shadow
    //    map, the aerial perspective volume), your world reading them, then the clouds with
    //    your depth.
    let mut encoder = device.create_command_encoder(&Default::default());
    clouds.prepare_view(
        &device,
        &queue,
        &mut encoder,
        &camera,
        (WIDTH, HEIGHT),
        time,
    )?;
    let shadow = clouds.cloud_shadow().ok_or("shadows are on by default")?;
    let air = clouds.aerial_perspective().ok_or("the atmosphere is on")?;
    // The light as cumulo lights the cloud (the time of day applied).
    let lit = clouds.effective_settings();
    let to_sun = cumulo::daylight::direction(
        settings.daylight.azimuth_degrees,
        settings.daylight.elevation_degrees,
    );
    let sky = (Vec3::from(lit.physical.sky_top) + Vec3::from(lit.physical.sky_bottom)) * 0.5;
    let mut uniforms = camera.clip_from_world().to_cols_array().to_vec();
    uniforms.extend(shadow.map_from_world.to_cols_array());
    uniforms.extend(to_sun.extend(lit.physical.exposure).to_array());
    uniforms.extend(
        Vec3::from(lit.physical.sun_irradiance)
            .extend(0.0)
            .to_array(),
    );
    uniforms.extend(sky.extend(0.0).to_array());
    uniforms.extend(camera.position().extend(air.km_per_unit).to_array());
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let uniform_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("world uniforms"),
        contents: bytemuck::cast_slice(&uniforms),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("world"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(shadow.view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(air.view),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ],
    });
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("world"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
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
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.set_vertex_buffer(0, vertex_buffer.slice(..));
        pass.draw(0..vertices.len() as u32, 0..1);
    }
    clouds.render_frame(
        &device,
        &queue,
        &mut encoder,
        &FrameInputs {
            target: Target {
                view: &target_view,
                width: WIDTH,
                height: HEIGHT,
            },
            camera,
            time,
            scene_depth: Some(SceneDepth {
                texture: &depth,
                encoding: DepthEncoding::Projected,
            }),
            // cumulo's sky where your world has no geometry; Background::Keep keeps your own.
            background: Background::Sky,
        },
    )?;
    queue.submit([encoder.finish()]);

    // 5. Read the picture back and save it (a windowed program presents its surface instead).
    let pixels = cumulo::headless::read_texture(&device, &queue, &target, 0);
    image::save_buffer(&output, &pixels, WIDTH, HEIGHT, image::ColorType::Rgba8)?;
    println!("wrote {output} ({WIDTH}x{HEIGHT})");
    Ok(())
}
