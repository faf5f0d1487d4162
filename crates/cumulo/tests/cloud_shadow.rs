//! The cloud shadow (shadow.rs, docs/INTEGRATION.md): on a ground plane under the cloud, the
//! transmittance that a host's shader reads through the shipped WGSL function matches a CPU
//! march of the medium toward the sun (paper lighting: the volume's soft body; physical: the
//! extinction grid), and moving the sun moves the shadow as far as the geometry says; for one
//! cloud, and for a sky of one cloud in its place (the sky's shadow map, sky_shadow.rs).

mod common;

use common::{assert_no_wgpu_errors, gpu, render, renderer};
use cumulo::grid::ExtinctionGrid;
use cumulo::headless::GpuContext;
use cumulo::reference::{sun_transmittance, trilinear};
use cumulo::scene::LightCamera;
use cumulo::uniforms::FrameUniforms;
use cumulo::{shadow, Camera, Lighting, Renderer, Settings};
use glam::{Vec2, Vec3};
use wgpu::util::DeviceExt;

const GROUND: usize = 80;

/// A cloud over a ground plane 3 units under its box.
fn scene(lighting: Lighting) -> Settings {
    let mut settings = Settings {
        lighting,
        ..Settings::default()
    };
    settings.physical.density_resolution = 32;
    common::octaves(settings)
}

/// Points of the ground plane around the cloud (64 units square: the shadow of a low sun is long), `GROUND`² of them.
fn ground(settings: &Settings) -> Vec<Vec3> {
    let center = Vec3::from(settings.volume.position);
    let y = center.y + settings.volume.bounds_min[1] - 3.0;
    (0..GROUND * GROUND)
        .map(|i| {
            let (ix, iz) = ((i % GROUND) as f32, (i / GROUND) as f32);
            let step = 64.0 / (GROUND - 1) as f32;
            Vec3::new(center.x - 32.0 + ix * step, y, center.z - 32.0 + iz * step)
        })
        .collect()
}

/// The shadow map read back, and the transmittance at `points` read through shadow.wgsl on the
/// GPU.
fn gpu_lookup(gpu: &GpuContext, renderer: &Renderer, points: &[Vec3]) -> (Vec<[f32; 4]>, Vec<f32>) {
    let device = &gpu.device;
    let shadow = renderer.cloud_shadow().expect("shadows are on by default");
    let texels: Vec<[f32; 4]> =
        bytemuck::cast_slice::<u8, f32>(&gpu.read_texture(shadow.texture, 0))
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
    let source = format!(
        "{}
        @group(0) @binding(0) var map: texture_2d<f32>;
        @group(0) @binding(1) var<uniform> map_from_world: mat4x4f;
        @group(0) @binding(2) var<storage, read> points: array<vec4f>;
        @group(0) @binding(3) var<storage, read_write> result: array<f32>;
        @compute @workgroup_size(64)
        fn main(@builtin(global_invocation_id) id: vec3u) {{
            if id.x < arrayLength(&result) {{
                result[id.x] = cumulo_cloud_transmittance(map, map_from_world, points[id.x].xyz);
            }}
        }}",
        shadow::WGSL
    );
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("host lookup"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let compute = wgpu::ShaderStages::COMPUTE;
    let buffer_entry = |binding, ty| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: compute,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("host lookup"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: compute,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            buffer_entry(1, wgpu::BufferBindingType::Uniform),
            buffer_entry(2, wgpu::BufferBindingType::Storage { read_only: true }),
            buffer_entry(3, wgpu::BufferBindingType::Storage { read_only: false }),
        ],
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("host lookup"),
        layout: Some(
            &device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            }),
        ),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let init = |contents: &[u8], usage| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents,
            usage,
        })
    };
    let matrix = init(
        bytemuck::bytes_of(&shadow.map_from_world.to_cols_array()),
        wgpu::BufferUsages::UNIFORM,
    );
    let point_data: Vec<[f32; 4]> = points.iter().map(|p| p.extend(1.0).to_array()).collect();
    let point_buffer = init(
        bytemuck::cast_slice(&point_data),
        wgpu::BufferUsages::STORAGE,
    );
    let size = (points.len() * 4) as u64;
    let result = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(shadow.view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: matrix.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: point_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: result.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups((points.len() as u32).div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(&result, 0, &readback, 0, size);
    gpu.queue.submit([encoder.finish()]);
    let (sender, receiver) = std::sync::mpsc::channel();
    readback
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |r| sender.send(r).unwrap_or(()));
    let _ = device.poll(wgpu::PollType::wait_indefinitely());
    receiver.recv().expect("mapped").expect("mapped");
    let mapped = readback.slice(..).get_mapped_range().expect("mapped range");
    let values: Vec<f32> = mapped
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    drop(mapped);
    assert_no_wgpu_errors(gpu);
    (texels, values)
}

/// σt at normalized coordinates of the box, from what the GPU holds: paper lighting's volume
/// at mip level 1 ("inside" times `shadows.paper_extinction`), or physical lighting's
/// extinction grid.
fn medium(gpu: &GpuContext, renderer: &Renderer, settings: &Settings) -> Box<dyn Fn(Vec3) -> f32> {
    if settings.lighting == Lighting::Physical {
        let grid = renderer.density_texture().expect("physical grid");
        let dim = grid.width();
        let values = common::read_f16_texture(gpu, grid);
        Box::new(move |uvw| {
            trilinear(dim, uvw, |[x, y, z]| {
                values[((z * dim + y) * dim + x) as usize]
            })
        })
    } else {
        let texture = renderer.volume_texture().expect("one cloud");
        let dim = texture.width() >> 1;
        let texels = gpu.read_texture(texture, 1);
        let k = settings.shadows.paper_extinction;
        Box::new(move |uvw| {
            k * trilinear(dim, uvw, |[x, y, z]| {
                f32::from(texels[(((z * dim + y) * dim + x) * 4 + 1) as usize]) / 255.0
            })
        })
    }
}

/// The shadow's centre on the ground: the (1 - T)-weighted mean of the points.
fn centroid(points: &[Vec3], transmittance: &[f32]) -> Vec2 {
    let mut sum = Vec2::ZERO;
    let mut weight = 0.0;
    for (p, t) in points.iter().zip(transmittance) {
        sum += Vec2::new(p.x, p.z) * (1.0 - t);
        weight += 1.0 - t;
    }
    sum / weight.max(1e-6)
}

/// The sun's transmittance at world points through every cloud a sky's last frame prepared,
/// marched on the CPU through their grids as the GPU holds them (paper lighting: the volume's
/// soft body at mip level 1 times `shadows.paper_extinction`; physical: the extinction grid).
fn sky_march(gpu: &GpuContext, renderer: &Renderer) -> Box<dyn Fn(Vec3) -> f32> {
    let settings = renderer.effective_settings();
    let grids: Vec<ExtinctionGrid> = renderer
        .prepared_clouds()
        .iter()
        .map(|cloud| match cloud.density {
            Some(density) => ExtinctionGrid::from_r16_bytes(
                density.width(),
                cloud.bounds_min,
                cloud.bounds_max,
                &gpu.read_texture(density, 0),
            ),
            None => ExtinctionGrid::from_rgba8_channel(
                cloud.volume.width() >> 1,
                cloud.bounds_min,
                cloud.bounds_max,
                &gpu.read_texture(cloud.volume, 1),
                1,
                settings.shadows.paper_extinction,
            ),
        })
        .collect::<Result<_, _>>()
        .expect("grids");
    let toward_sun = -LightCamera::new(settings).direction;
    Box::new(move |p| {
        let tau: f32 = grids
            .iter()
            .map(|g| g.optical_depth_along(p, toward_sun, 0.05))
            .sum();
        (-tau).exp()
    })
}

/// Tolerance: the map's columns are texels of the light's square and its depth is a linear
/// ramp through the cloud, the reference a fine march; measured on lavapipe (printed). With
/// `sky`, a sky of one cloud in the cloud's place, its map `field.shadow_resolution` (512)
/// texels over the sky's square.
fn check(lighting: Lighting, sky: bool) {
    let mut settings = scene(lighting);
    if sky {
        settings = common::as_sky(&settings);
    }
    let gpu = gpu();
    let mut renderer = renderer(&gpu, &settings);
    render(&gpu, &mut renderer, &settings, 32, 18, 0.0);
    let points = ground(&settings);
    let (texels, on_gpu) = gpu_lookup(&gpu, &renderer, &points);
    let map_from_world = renderer.cloud_shadow().expect("shadow").map_from_world;
    let size = renderer.cloud_shadow().expect("shadow").texture.width();
    let march: Box<dyn Fn(Vec3) -> f32> = if sky {
        sky_march(&gpu, &renderer)
    } else {
        let sigma = medium(&gpu, &renderer, &settings);
        let uniforms =
            FrameUniforms::new(&settings, &Camera::from(&settings.camera), 1.0, 0.0, false);
        Box::new(move |p| sun_transmittance(&uniforms, p, 0.05, &sigma))
    };
    let (mut worst_port, mut total, mut worst, mut shadowed) = (0.0f32, 0.0f32, 0.0f32, 0);
    // The mean over the points in either shadow (transmittance below 0.99).
    let (mut in_shadow, mut shadow_total) = (0usize, 0.0f32);
    for (p, g) in points.iter().zip(&on_gpu) {
        let cpu = shadow::transmittance(&texels, size, map_from_world, *p);
        worst_port = worst_port.max((cpu - g).abs());
        let marched = march(*p);
        let d = (marched - g).abs();
        total += d;
        worst = worst.max(d);
        shadowed += usize::from(marched < 0.9);
        if marched.min(*g) < 0.99 {
            in_shadow += 1;
            shadow_total += d;
        }
    }
    let mean = total / points.len() as f32;
    let shadow_mean = shadow_total / in_shadow.max(1) as f32;
    let marched: Vec<f32> = points.iter().map(|p| march(*p)).collect();
    let offset = centroid(&points, &on_gpu) - centroid(&points, &marched);
    eprintln!(
        "{lighting:?} (sky {sky}): {shadowed} of {} ground points shadowed; WGSL vs CPU lookup \
         worst {worst_port:.2e}; vs the march mean {mean:.4} ({shadow_mean:.4} over the {in_shadow} \
         points in either shadow), worst {worst:.3}; the shadow's centre {offset} from the \
         march's",
        points.len()
    );
    assert!(
        shadowed > 40,
        "{lighting:?}: the cloud shadows {shadowed} points"
    );
    assert!(
        worst_port < 1e-4,
        "the WGSL and CPU lookups differ by {worst_port}"
    );
    if sky {
        // The sky's columns are 0.55 units apart (a square of field.area / √2 half width in
        // 512 texels): its shadow's edge is that much softer than the march's (measured over
        // the points in either shadow: 0.042 paper, 0.070 physical; worst 0.35 and 0.70 at
        // the edge), and its centre where the march's (0.04 units, a fourteenth of a texel).
        assert!(
            shadow_mean < 0.09 && worst < 0.8,
            "{lighting:?}: mean {shadow_mean} in the shadows, worst {worst}"
        );
    } else {
        // At the shadow's edge a ground point falls between columns 0.14 units apart.
        assert!(
            mean < 0.02 && worst < 0.3,
            "{lighting:?}: mean {mean}, worst {worst}"
        );
    }
    assert!(
        offset.length() < 0.1,
        "{lighting:?}: the shadow's centre is {offset} from the march's"
    );

    // Moving the sun moves the shadow by the cloud's height over the ground times the
    // light's horizontal slope.
    let mut moved = settings.clone();
    moved.sun.position[0] -= 15.0;
    renderer
        .set_settings(&gpu.device, &gpu.queue, &moved)
        .expect("settings");
    render(&gpu, &mut renderer, &moved, 32, 18, 0.0);
    let (_, after) = gpu_lookup(&gpu, &renderer, &points);
    let shift = centroid(&points, &after) - centroid(&points, &on_gpu);
    let height = settings.volume.position[1] - points[0].y;
    let slope = |s: &Settings| {
        let d = (Vec3::from(s.volume.position) - Vec3::from(s.sun.position)).normalize();
        Vec2::new(d.x, d.z) / -d.y
    };
    let expected = (slope(&moved) - slope(&settings)) * height;
    eprintln!("{lighting:?}: the shadow moved by {shift}, the geometry says {expected}");
    assert!(
        (shift - expected).length() < 0.1 * expected.length(),
        "{lighting:?}: shadow moved by {shift}, expected about {expected}"
    );
}

#[test]
fn paper_cloud_shadow_matches_a_cpu_march_and_follows_the_sun() {
    check(Lighting::Paper, false);
}

#[test]
fn physical_cloud_shadow_matches_a_cpu_march_and_follows_the_sun() {
    check(Lighting::Physical, false);
}

#[test]
fn paper_sky_shadow_matches_a_cpu_march_and_follows_the_sun() {
    check(Lighting::Paper, true);
}

#[test]
fn physical_sky_shadow_matches_a_cpu_march_and_follows_the_sun() {
    check(Lighting::Physical, true);
}
