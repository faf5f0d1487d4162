//! Clouds in a host's world (issue 11, docs/INTEGRATION.md): the host draws a wall with its
//! own depth buffer, then cumulo draws the clouds over it with `Background::Keep` and the
//! wall's depth. The wall covers the left half of the image at a known view depth: in front
//! of the whole cloud, behind it, or through its middle. Paper lighting is compared with the
//! CPU reference of the depth-limited fog pixel by pixel; physical lighting with what the
//! march must give (the wall untouched in front, the cloud laid over the wall behind, less
//! cloud and no more where the wall cuts it). Standard and reverse-Z depth, perspective and
//! orthographic cameras, depth buffers and linear view depth.

mod common;

use common::{assert_no_wgpu_errors, gpu, masked_mean, read_volume_levels};
use cumulo::headless::GpuContext;
use cumulo::reference::{view_ray_ndc, ReferenceFrame, NO_SCENE};
use cumulo::uniforms::FrameUniforms;
use cumulo::{
    AlphaMode, Background, Camera, CameraMatrices, DepthEncoding, Error, FrameInputs, Lighting,
    Renderer, SceneDepth, Settings, Target,
};
use glam::{Mat4, Vec2, Vec3, Vec4};
use wgpu::util::DeviceExt;

const WIDTH: u32 = 96;
const HEIGHT: u32 = 54;
const SKY: [u8; 3] = [51, 77, 128];
const WALL: [u8; 3] = [200, 40, 30];

/// A small cloud as in gpu_passes.rs, its sun out of view.
fn small_cloud() -> Settings {
    let mut settings = Settings::default();
    settings.volume.position = [0.0; 3];
    settings.volume.bounds_min = [-10.0; 3];
    settings.volume.bounds_max = [10.0; 3];
    settings.billboards.offset_min = [-3.0; 3];
    settings.billboards.offset_max = [3.0; 3];
    settings.billboards.count = 24;
    settings.billboards.seed = 11;
    settings.billboards.radius_min = 2.0;
    settings.billboards.radius_max = 4.0;
    settings.volume.resolution = 32;
    settings.volume.light_map_resolution = 128;
    settings.sun.position = [10.0, 18.0, -12.0];
    settings.sun.visible = false;
    settings.camera.position = [16.0, 4.0, 6.0];
    settings.camera.target = [0.0, 0.0, 0.0];
    settings
}

/// The three cameras: standard depth, reverse-Z with an infinite far plane, orthographic.
fn cameras(settings: &Settings) -> [(&'static str, CameraMatrices); 3] {
    let camera = Camera::from(&settings.camera);
    let aspect = WIDTH as f32 / HEIGHT as f32;
    let view_from_world = camera.view_from_world();
    let fov = camera.fov_y_radians;
    [
        (
            "standard",
            CameraMatrices {
                view_from_world,
                clip_from_view: Mat4::perspective_rh(fov, aspect, 0.1, 100.0),
            },
        ),
        (
            "reverse-z",
            CameraMatrices {
                view_from_world,
                clip_from_view: Mat4::perspective_infinite_reverse_rh(fov, aspect, 0.1),
            },
        ),
        (
            "orthographic",
            CameraMatrices {
                view_from_world,
                clip_from_view: Mat4::orthographic_rh(
                    -6.0 * aspect,
                    6.0 * aspect,
                    -6.0,
                    6.0,
                    0.1,
                    100.0,
                ),
            },
        ),
    ]
}

/// View depths of a wall before every sphere, through the cloud's front part, and behind it, the
/// first and last 2.5 units clear of the spheres (physical lighting's soft body reaches a little beyond them).
fn wall_depths(renderer: &Renderer, camera: &CameraMatrices) -> [(&'static str, f32); 3] {
    let depth = |c: Vec3| -camera.view_from_world.transform_point3(c).z;
    let nearest = renderer
        .spheres()
        .iter()
        .map(|s| depth(s.center) - s.radius)
        .fold(f32::INFINITY, f32::min);
    let farthest = renderer
        .spheres()
        .iter()
        .map(|s| depth(s.center) + s.radius)
        .fold(f32::NEG_INFINITY, f32::max);
    assert!(nearest > 3.0, "the test cloud must lie ahead of the camera");
    [
        ("front", nearest - 2.5),
        ("inside", nearest + 0.3 * (farthest - nearest)),
        ("behind", farthest + 2.5),
    ]
}

/// The host: a target of `format` cleared to the sky with a wall drawn into its left half at
/// view depth `wall_depth`, and its depth buffer.
struct Host {
    target: wgpu::Texture,
    view: wgpu::TextureView,
    depth: wgpu::Texture,
}

impl Host {
    fn draw(
        gpu: &GpuContext,
        format: wgpu::TextureFormat,
        camera: &CameraMatrices,
        wall_depth: Option<f32>,
        colors: ([f64; 3], [f64; 3]),
    ) -> Self {
        let device = &gpu.device;
        let texture = |format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some("Host::texture"),
                size: wgpu::Extent3d {
                    width: WIDTH,
                    height: HEIGHT,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
                view_formats: &[],
            })
        };
        let target = texture(format, wgpu::TextureUsages::COPY_SRC);
        let depth = texture(
            wgpu::TextureFormat::Depth32Float,
            wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let view = target.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());
        let reverse = camera.is_reverse_z();
        let clip_from_world = camera.clip_from_world();
        let (sky, wall) = colors;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("Host::wall"),
            source: wgpu::ShaderSource::Wgsl(
                "struct Wall { clip_from_world: mat4x4f, color: vec4f }
                 @group(0) @binding(0) var<uniform> wall: Wall;
                 @vertex fn vs(@location(0) p: vec3f) -> @builtin(position) vec4f {
                     return wall.clip_from_world * vec4f(p, 1.0);
                 }
                 @fragment fn fs() -> @location(0) vec4f { return wall.color; }"
                    .into(),
            ),
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("Host::wall"),
            layout: None,
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 12,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3],
                })],
            },
            primitive: Default::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(if reverse {
                    wgpu::CompareFunction::Greater
                } else {
                    wgpu::CompareFunction::Less
                }),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let mut uniforms = clip_from_world.to_cols_array().to_vec();
        uniforms.extend([wall[0] as f32, wall[1] as f32, wall[2] as f32, 1.0]);
        let uniform_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("Host::uniforms"),
            contents: bytemuck::cast_slice(&uniforms),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("Host::bind_group"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform_buffer.as_entire_binding(),
            }],
        });
        // The wall: the plane at the view depth, over NDC x in [-1.5, 0], y in [-1.5, 1.5].
        let corners: Vec<[f32; 3]> = wall_depth.map_or_else(Vec::new, |d| {
            let p = camera.clip_from_view * Vec4::new(0.0, 0.0, -d, 1.0);
            let z = p.z / p.w;
            let world_from_clip = clip_from_world.inverse();
            let at = |x: f32, y: f32| {
                world_from_clip
                    .project_point3(Vec3::new(x, y, z))
                    .to_array()
            };
            let (a, b, c, e) = (at(-1.5, -1.5), at(0.0, -1.5), at(0.0, 1.5), at(-1.5, 1.5));
            vec![a, b, c, a, c, e]
        });
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("Host::wall_vertices"),
            contents: bytemuck::cast_slice(&corners.concat()),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("Host::pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: sky[0],
                            g: sky[1],
                            b: sky[2],
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(if reverse { 0.0 } else { 1.0 }),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if !corners.is_empty() {
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bind_group, &[]);
                pass.set_vertex_buffer(0, vertices.slice(..));
                pass.draw(0..6, 0..1);
            }
        }
        gpu.queue.submit([encoder.finish()]);
        Self {
            target,
            view,
            depth,
        }
    }

    fn target(&self) -> Target<'_> {
        Target {
            view: &self.view,
            width: WIDTH,
            height: HEIGHT,
        }
    }
}

/// Renders one frame into the host's target and reads it back.
fn render_into(
    gpu: &GpuContext,
    renderer: &mut Renderer,
    host: &Host,
    camera: &CameraMatrices,
    scene_depth: Option<SceneDepth<'_>>,
    background: Background,
) -> Vec<u8> {
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    renderer
        .render_frame(
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &FrameInputs {
                target: host.target(),
                camera: *camera,
                time: 0.0,
                scene_depth,
                background,
            },
        )
        .expect("frame");
    gpu.queue.submit([encoder.finish()]);
    gpu.read_texture(&host.target, 0)
}

fn unit(c: [u8; 3]) -> [f64; 3] {
    c.map(|v| f64::from(v) / 255.0)
}

/// Whether pixel column `x` is covered by the wall (its center left of NDC x = 0).
fn on_wall(x: u32) -> bool {
    x < WIDTH / 2
}

/// The distance along pixel (x, y)'s view ray to the plane at view depth `d`.
fn ray_distance(uniforms: &FrameUniforms, camera: &CameraMatrices, x: u32, y: u32, d: f32) -> f32 {
    let ndc = Vec2::new(
        (x as f32 + 0.5) / WIDTH as f32 * 2.0 - 1.0,
        1.0 - (y as f32 + 0.5) / HEIGHT as f32 * 2.0,
    );
    let (_, direction) = view_ray_ndc(uniforms, ndc);
    if camera.is_orthographic() {
        d
    } else {
        d / direction.dot(camera.forward())
    }
}

/// Paper lighting: every wall depth and camera against the CPU reference. Tolerance as in
/// gpu_passes.rs (texture filtering precision, 8-bit blending after every billboard): mean
/// under 1/255, at most 3% of pixels over 3/255. In front of the cloud the wall is exact.
#[test]
fn paper_clouds_are_hidden_and_cut_by_the_scene_as_the_cpu_reference() {
    let settings = small_cloud();
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let mut images = Vec::new();
    for (camera_name, camera) in cameras(&settings) {
        for (wall_name, d) in wall_depths(&renderer, &camera) {
            let host = Host::draw(&gpu, format, &camera, Some(d), (unit(SKY), unit(WALL)));
            let depth = SceneDepth {
                texture: &host.depth,
                encoding: DepthEncoding::Projected,
            };
            let pixels = render_into(
                &gpu,
                &mut renderer,
                &host,
                &camera,
                Some(depth),
                Background::Keep,
            );
            let levels = read_volume_levels(&gpu, &renderer);
            assert_no_wgpu_errors(&gpu);
            let frame = ReferenceFrame::with_camera(
                &settings,
                &levels,
                renderer.noise().expect("one cloud"),
                [WIDTH, HEIGHT],
                0.0,
                &camera,
            );
            let (mut total, mut count, mut over, mut wall_changed) = (0.0, 0usize, 0usize, 0);
            for y in (0..HEIGHT).step_by(2) {
                for x in (0..WIDTH).step_by(2) {
                    let i = ((y * WIDTH + x) * 4) as usize;
                    let gpu_rgb = [pixels[i], pixels[i + 1], pixels[i + 2]];
                    let (background, scene) = if on_wall(x) {
                        (WALL, ray_distance(&frame.uniforms, &camera, x, y, d))
                    } else {
                        (SKY, NO_SCENE)
                    };
                    let cpu_rgb = frame.pixel_over(x, y, background, scene);
                    if wall_name == "front" && on_wall(x) && gpu_rgb != WALL {
                        wall_changed += 1;
                    }
                    if cpu_rgb == background && gpu_rgb == background {
                        continue;
                    }
                    count += 1;
                    let worst = (0..3).map(|c| gpu_rgb[c].abs_diff(cpu_rgb[c])).max();
                    total += (0..3)
                        .map(|c| f64::from(gpu_rgb[c].abs_diff(cpu_rgb[c])))
                        .sum::<f64>();
                    over += usize::from(worst > Some(3));
                }
            }
            let mean = total / (3 * count.max(1)) as f64;
            let share = over as f64 / count.max(1) as f64;
            eprintln!(
                "paper, {camera_name}, wall {wall_name} (view depth {d:.2}): {count} pixels, \
                 mean |diff| {mean:.3}/255, {:.2}% over 3/255",
                share * 100.0
            );
            assert!(
                count > 100,
                "{camera_name} {wall_name}: too few cloud pixels"
            );
            assert!(
                mean <= 1.0 && share <= 0.03,
                "{camera_name} {wall_name}: mean {mean}, share {share}"
            );
            assert_eq!(
                wall_changed, 0,
                "{camera_name}: the cloud drew over a wall in front of it"
            );
            images.push(pixels);
        }
    }
    // Standard and reverse-Z depth give the same picture (same perspective).
    for wall in 0..3 {
        let (a, b) = (&images[wall], &images[3 + wall]);
        let diff: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| f64::from(x.abs_diff(*y)))
            .sum::<f64>()
            / a.len() as f64;
        assert!(diff < 0.5, "standard and reverse-Z differ by {diff}/255");
    }
}

/// Linear view depth in a colour texture gives the picture of the depth buffer, for one cloud
/// and for a sky of one cloud in its place.
#[test]
fn linear_view_depth_gives_the_picture_of_the_depth_buffer() {
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let single = small_cloud();
    let (_, camera) = cameras(&single)[0];
    let one = Renderer::new(&gpu.device, &gpu.queue, format, &single).expect("renderer");
    let d = wall_depths(&one, &camera)[1].1;
    // The one cloud, and a sky of one cloud in its place.
    for settings in [single.clone(), common::as_sky(&single)] {
        let mut renderer =
            Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
        let host = Host::draw(&gpu, format, &camera, Some(d), (unit(SKY), unit(WALL)));
        let projected = render_into(
            &gpu,
            &mut renderer,
            &host,
            &camera,
            Some(SceneDepth {
                texture: &host.depth,
                encoding: DepthEncoding::Projected,
            }),
            Background::Keep,
        );
        let linear = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("linear depth"),
            size: wgpu::Extent3d {
                width: WIDTH,
                height: HEIGHT,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let values: Vec<f32> = (0..HEIGHT)
            .flat_map(|_| (0..WIDTH).map(|x| if on_wall(x) { d } else { 0.0 }))
            .collect();
        gpu.queue.write_texture(
            linear.as_image_copy(),
            bytemuck::cast_slice(&values),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(WIDTH * 4),
                rows_per_image: None,
            },
            linear.size(),
        );
        let host = Host::draw(&gpu, format, &camera, Some(d), (unit(SKY), unit(WALL)));
        let from_linear = render_into(
            &gpu,
            &mut renderer,
            &host,
            &camera,
            Some(SceneDepth {
                texture: &linear,
                encoding: DepthEncoding::ViewDepth,
            }),
            Background::Keep,
        );
        assert_no_wgpu_errors(&gpu);
        let worst = projected
            .iter()
            .zip(&from_linear)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap_or(0);
        let mean = projected
            .iter()
            .zip(&from_linear)
            .map(|(a, b)| f64::from(a.abs_diff(*b)))
            .sum::<f64>()
            / projected.len() as f64;
        let case = if settings.field.enabled {
            "sky"
        } else {
            "one cloud"
        };
        eprintln!("{case}: view depth against depth buffer: mean {mean:.4}/255, worst {worst}/255");
        // A fog sample right at the wall may fall on either side of it.
        assert!(
        mean < 0.1 && worst <= 12,
        "{case}: view depth and depth buffer differ by {mean}/255 on average, {worst}/255 at worst"
    );
    }
}

/// Reads an `Rgba16Float` image as linear RGBA, an 8-bit one as RGBA in [0, 1].
fn pixels_of(bytes: &[u8], format: wgpu::TextureFormat) -> Vec<[f32; 4]> {
    if format == wgpu::TextureFormat::Rgba16Float {
        common::linear_pixels(bytes)
    } else {
        bytes
            .chunks_exact(4)
            .map(|p| [0, 1, 2, 3].map(|c| f32::from(p[c]) / 255.0))
            .collect()
    }
}

/// The share of the wall's side's coverage that the wall through the cloud hides, as
/// measured (lavapipe, 2026-12-20): the one cloud and the sky, perspective (standard and
/// reverse-Z alike) and orthographic.
///
/// The sky's orthographic case was 0.304 before issue 28 gave a sky's cumulus a flat base (its
/// cloud is shaped by its kind, the one cloud is not): 0.213 since.
const CUT_RECORDED: [[f64; 2]; 2] = [[0.135, 0.324], [0.106, 0.213]];

/// How far the hidden share may move from its record, both ways: 2 points. A camera moved by
/// a thousandth of a unit moved it by 0.01 points, while the scene's distance read 2% long (a
/// cut in the wrong place) hides 10.1% instead of 13.5%, which the old one-sided bound (at
/// least 10%) passed.
const CUT_MARGIN: f64 = 0.02;

/// Physical lighting into an HDR target, each camera: a wall in front is left exactly as the
/// host drew it; a wall behind the cloud shows through it as the transparent layer of the
/// same frame composited over it (`L + (1 - a) wall`, within f16 rounding); a wall through
/// the middle leaves less cloud, never more, only where it is, and hides the share of the
/// coverage it hid when recorded ([`CUT_RECORDED`], within [`CUT_MARGIN`]). For the one cloud
/// and for a sky of one cloud in its place.
#[test]
fn physical_clouds_are_hidden_and_cut_by_the_scene() {
    let mut single = common::octaves(small_cloud());
    single.lighting = Lighting::Physical;
    single.physical.density_resolution = 32;
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba16Float;
    // The one cloud, and a sky of one cloud in its place.
    for settings in [single.clone(), common::as_sky(&single)] {
        let case = if settings.field.enabled {
            "sky"
        } else {
            "one cloud"
        };
        let mut renderer =
            Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
        let colors = ([0.0; 3], [0.8, 0.15, 0.1]);
        for (camera_name, camera) in cameras(&settings) {
            let host = Host::draw(&gpu, format, &camera, None, colors);
            let layer = common::linear_pixels(&render_into(
                &gpu,
                &mut renderer,
                &host,
                &camera,
                None,
                Background::Transparent(AlphaMode::Premultiplied),
            ));
            let covered = layer.iter().filter(|p| p[3] > 0.2).count();
            assert!(
                covered > 300,
                "{case}, {camera_name}: the cloud covers {covered} pixels"
            );
            for (wall_name, d) in wall_depths(&renderer, &camera) {
                let host = Host::draw(&gpu, format, &camera, Some(d), colors);
                let drawn = common::linear_pixels(&gpu.read_texture(&host.target, 0));
                let depth = SceneDepth {
                    texture: &host.depth,
                    encoding: DepthEncoding::Projected,
                };
                let kept = common::linear_pixels(&render_into(
                    &gpu,
                    &mut renderer,
                    &host,
                    &camera,
                    Some(depth),
                    Background::Keep,
                ));
                let host = Host::draw(&gpu, format, &camera, Some(d), colors);
                let cut = common::linear_pixels(&render_into(
                    &gpu,
                    &mut renderer,
                    &host,
                    &camera,
                    Some(SceneDepth {
                        texture: &host.depth,
                        encoding: DepthEncoding::Projected,
                    }),
                    Background::Transparent(AlphaMode::Premultiplied),
                ));
                assert_no_wgpu_errors(&gpu);
                let (mut worst_composite, mut more_cloud, mut lost, mut there) =
                    (0.0f32, 0usize, 0.0f64, 0.0f64);
                for (i, ((k, l), c)) in kept.iter().zip(&layer).zip(&cut).enumerate() {
                    let wall = drawn[i];
                    let x = i as u32 % WIDTH;
                    if !on_wall(x) {
                        // Off the wall the cloud is the cloud of the frame without a scene.
                        worst_composite = worst_composite.max((c[3] - l[3]).abs());
                        continue;
                    }
                    match wall_name {
                        "front" => assert_eq!(
                            k[..3],
                            wall[..3],
                            "{case}, {camera_name}: the cloud drew over a wall in front of it at \
                         pixel {i}"
                        ),
                        "behind" => {
                            for ch in 0..3 {
                                let expected = l[ch] + (1.0 - l[3]) * wall[ch];
                                let error = (k[ch] - expected).abs() / expected.max(0.05);
                                worst_composite = worst_composite.max(error);
                            }
                        }
                        _ => {
                            more_cloud += usize::from(c[3] > l[3] + 0.01);
                            lost += f64::from(l[3] - c[3]);
                            there += f64::from(l[3]);
                        }
                    }
                }
                eprintln!(
                    "physical, {case}, {camera_name}, wall {wall_name}: worst difference \
                 {worst_composite:.4}, coverage lost {lost:.1} of {there:.1}"
                );
                assert!(
                    worst_composite < 0.01,
                    "{case}, {camera_name} {wall_name}: {worst_composite}"
                );
                if wall_name == "inside" {
                    assert_eq!(more_cloud, 0, "{case}, {camera_name}: the wall added cloud");
                    let share = lost / there;
                    let recorded = CUT_RECORDED[usize::from(settings.field.enabled)]
                        [usize::from(camera.is_orthographic())];
                    assert!(
                        (share - recorded).abs() <= CUT_MARGIN,
                        "{case}, {camera_name}: a wall through the cloud hid {:.1}% of its \
                         coverage, recorded {:.1}% (± {:.0} points)",
                        100.0 * share,
                        100.0 * recorded,
                        100.0 * CUT_MARGIN
                    );
                }
            }
        }
    }
}

/// What a frame refuses, by name, without a wgpu error: a depth of another size, a format that
/// cannot hold depth, a depth without TEXTURE_BINDING, singular or non-finite matrices.
#[test]
fn bad_scene_inputs_are_refused_by_name() {
    let settings = small_cloud();
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let (_, camera) = cameras(&settings)[0];
    let host = Host::draw(&gpu, format, &camera, None, (unit(SKY), unit(WALL)));
    let texture = |width, format, usage| {
        gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("bad depth"),
            size: wgpu::Extent3d {
                width,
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
    };
    let binding = wgpu::TextureUsages::TEXTURE_BINDING;
    let depth32 = wgpu::TextureFormat::Depth32Float;
    let small = texture(WIDTH / 2, depth32, binding);
    let colour = texture(WIDTH, wgpu::TextureFormat::Rgba8Unorm, binding);
    let unbound = texture(WIDTH, depth32, wgpu::TextureUsages::RENDER_ATTACHMENT);
    let cases: [(&wgpu::Texture, DepthEncoding, &str); 4] = [
        (&small, DepthEncoding::Projected, "same size"),
        (&colour, DepthEncoding::Projected, "Rgba8Unorm"),
        (&host.depth, DepthEncoding::ViewDepth, "R32Float"),
        (&unbound, DepthEncoding::Projected, "TEXTURE_BINDING"),
    ];
    let frame = |scene_depth, camera| FrameInputs {
        target: host.target(),
        camera,
        time: 0.0,
        scene_depth,
        background: Background::Keep,
    };
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    for (texture, encoding, expected) in cases {
        let depth = SceneDepth { texture, encoding };
        let error = renderer
            .render_frame(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &frame(Some(depth), camera),
            )
            .expect_err("refused");
        assert!(matches!(error, Error::InvalidSceneDepth { .. }), "{error}");
        assert!(error.to_string().contains(expected), "{error}");
    }
    for bad in [
        CameraMatrices {
            clip_from_view: Mat4::ZERO,
            ..camera
        },
        CameraMatrices {
            view_from_world: Mat4::from_translation(Vec3::splat(f32::INFINITY)),
            ..camera
        },
    ] {
        let error = renderer
            .render_frame(&gpu.device, &gpu.queue, &mut encoder, &frame(None, bad))
            .expect_err("refused");
        assert!(matches!(error, Error::InvalidCamera { .. }), "{error}");
    }
    gpu.queue.submit([encoder.finish()]);
    assert_no_wgpu_errors(&gpu);
}

/// The transparent layers hold the clouds alone: the premultiplied layer laid over the host's
/// color is the clouds drawn over it (`Background::Keep`), and the straight layer times its
/// coverage is the premultiplied one. Paper lighting into 8 bits, physical lighting into 8 bits
/// and into `Rgba16Float`, over the pixels the cloud touches (not the whole frame, mostly
/// empty) and in the worst 16x16 window: mean relative difference under 3% (8-bit rounding),
/// 0.2% (float).
#[test]
fn transparent_layers_composite_to_the_kept_frame() {
    let host_color = [0.3f64, 0.5, 0.2];
    let (unorm, float) = (
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureFormat::Rgba16Float,
    );
    let cases = [
        (Lighting::Paper, unorm),
        (Lighting::Physical, float),
        (Lighting::Physical, unorm),
    ];
    // Each with the one cloud, and with a sky of one cloud in its place.
    for ((lighting, format), sky) in cases.into_iter().flat_map(|c| [(c, false), (c, true)]) {
        let mut settings = common::octaves(small_cloud());
        settings.lighting = lighting;
        settings.physical.density_resolution = 32;
        if sky {
            settings = common::as_sky(&settings);
        }
        let gpu = gpu();
        let mut renderer =
            Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
        let (_, camera) = cameras(&settings)[0];
        let read = |bytes: Vec<u8>| pixels_of(&bytes, format);
        let mut frame = |background| {
            let host = Host::draw(&gpu, format, &camera, None, (host_color, host_color));
            read(render_into(
                &gpu,
                &mut renderer,
                &host,
                &camera,
                None,
                background,
            ))
        };
        let kept = frame(Background::Keep);
        let premultiplied = frame(Background::Transparent(AlphaMode::Premultiplied));
        let straight = frame(Background::Transparent(AlphaMode::Straight));
        assert_no_wgpu_errors(&gpu);
        // Per pixel, the mean relative difference over its three channels; compared over the
        // pixels the cloud covers at all (alpha above 1/255), where the layers hold something.
        let relative = |a: f32, b: f32| f64::from((a - b).abs() / b.max(0.05));
        let per_pixel = |f: &dyn Fn(usize, usize) -> f64| -> Vec<f64> {
            (0..kept.len())
                .map(|i| (0..3).map(|c| f(i, c)).sum::<f64>() / 3.0)
                .collect()
        };
        let composite = per_pixel(&|i, c| {
            let p = premultiplied[i];
            relative(p[c] + (1.0 - p[3]) * host_color[c] as f32, kept[i][c])
        });
        let unpremultiplied =
            per_pixel(&|i, c| relative(straight[i][c] * straight[i][3], premultiplied[i][c]));
        let touched: Vec<bool> = premultiplied.iter().map(|p| p[3] > 1.0 / 255.0).collect();
        let covered = premultiplied.iter().filter(|p| p[3] > 0.2).count();
        // The whole frame's mean, as this test measured before issue 26: printed to compare.
        let whole = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let whole_frame = (whole(&composite), whole(&unpremultiplied));
        let composite = masked_mean(&composite, WIDTH, &touched);
        let unpremultiplied = masked_mean(&unpremultiplied, WIDTH, &touched);
        let (composite_error, straight_error) = (composite.mean, unpremultiplied.mean);
        eprintln!(
            "{lighting:?}{} into {format:?}: {covered} covered pixels, {} touched; layer over \
             the host vs kept: mean relative difference {composite_error:.4} (worst window \
             {:.4}); straight x alpha vs premultiplied: {straight_error:.4} (worst window {:.4})",
            if sky { " (sky)" } else { "" },
            composite.pixels,
            composite.worst_window,
            unpremultiplied.worst_window,
        );
        eprintln!(
            "  the whole frame: {:.4} and {:.4}",
            whole_frame.0, whole_frame.1
        );
        assert!(
            covered > 300,
            "{lighting:?} (sky {sky}): the cloud covers {covered} pixels"
        );
        // Over the touched pixels, measured (lavapipe): 8-bit at most 0.0083 laid over and
        // 0.0218 straight x alpha (paper, sky), windows 0.0105 and 0.0433; float 0.0003 and
        // 0.0004, windows 0.0004 and 0.0005. The bounds add about a third for 8 bits (a
        // step's rounding at the low coverages of the edge, where a straight colour carries
        // 1/alpha of a step) and four times for `Rgba16Float` (its rounding, 1/2048).
        let (bound, window_bound) = if format == float {
            (0.002, 0.003)
        } else {
            (0.03, 0.06)
        };
        assert!(
            composite_error < bound && straight_error < bound,
            "{lighting:?} (sky {sky}): mean over the cloud {composite_error}, {straight_error} \
             (allowed {bound})"
        );
        assert!(
            composite.worst_window < window_bound && unpremultiplied.worst_window < window_bound,
            "{lighting:?} (sky {sky}): worst window {}, {} (allowed {window_bound})",
            composite.worst_window,
            unpremultiplied.worst_window
        );
    }
}

/// The cases of [`render_scale_keeps_the_scene_edges`]: render scale, temporal phases, frames.
const SCALE_CASES: [(f32, u32, usize); 8] = [
    (1.0, 1, 1),
    (0.5, 1, 1),
    (0.25, 1, 1),
    (1.0, 4, 1),
    (1.0, 4, 8),
    (1.0, 16, 1),
    (1.0, 16, 8),
    (0.5, 4, 8),
];

/// The mean difference from full resolution off the wall that each case of [`SCALE_CASES`]
/// measured (lavapipe, 2026-12-20): paper, paper's sky, physical, physical's sky. The two
/// skies' rows were measured again on 2026-12-23, when issue 28 gave their cumulus a flat base
/// and a kind's outline (paper's sky came down, e.g. 0.0369 → 0.0278 at 1/4; physical's rose,
/// 0.0770 → 0.0825 at 1/4, 0.0632 → 0.0744 with 16 phases).
const SCALE_RECORDED: [[f64; 8]; 4] = [
    [0.0, 0.0164, 0.0265, 0.0123, 0.0025, 0.0220, 0.0130, 0.0164],
    [0.0, 0.0145, 0.0278, 0.0117, 0.0025, 0.0212, 0.0122, 0.0145],
    [0.0, 0.0183, 0.0423, 0.0126, 0.0020, 0.0386, 0.0209, 0.0184],
    [0.0, 0.0382, 0.0825, 0.0292, 0.0016, 0.0744, 0.0388, 0.0377],
];

/// How far a case may rise over its record: one 8-bit step (1/255). Moving the camera by a
/// thousandth of a unit (a harmless change of every rounding) moved the cases by 0.0001 at most,
/// so this is forty times that spread, and 5% to 25% of the lower-resolution cases' own error:
/// a rise of that size is the upsample or the history getting worse, not noise.
const SCALE_MARGIN: f64 = 0.004;

/// Render scale (`performance.render_scale` 1/2 and 1/4): with the wall in front of the left
/// half of the cloud, no cloud color reaches a wall pixel (the upsample keeps the depth edge),
/// and off the wall the picture stays near the full-resolution one: each case within
/// [`SCALE_MARGIN`] of its recorded difference, and under 0.04 (8-bit units of 1) / 0.09
/// (linear) whatever the record. Paper lighting into 8 bits, physical into `Rgba16Float`; the
/// one cloud, and a sky of one cloud in its place.
#[test]
fn render_scale_keeps_the_scene_edges() {
    let (unorm, float) = (
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureFormat::Rgba16Float,
    );
    let cases = [(Lighting::Paper, unorm), (Lighting::Physical, float)];
    let runs = cases.into_iter().flat_map(|c| [(c, false), (c, true)]);
    for (((lighting, format), sky), recorded) in runs.zip(SCALE_RECORDED) {
        let mut settings = common::octaves(small_cloud());
        settings.lighting = lighting;
        settings.physical.density_resolution = 32;
        let gpu = gpu();
        let (_, camera) = cameras(&settings)[0];
        // The wall's depth from the one cloud; the sky's one cloud stands where it does.
        let single = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
        let d = wall_depths(&single, &camera)[0].1;
        if sky {
            settings = common::as_sky(&settings);
        }
        let read = |bytes: Vec<u8>| pixels_of(&bytes, format);
        let colors = ([0.2, 0.3, 0.5], [0.8, 0.15, 0.1]);
        let mut full_resolution = Vec::new();
        // Render scale, then temporal reuse (its frames 1 and 8: the layer alone, then the
        // history), and both at once.
        for ((scale, phases, frames), recorded) in SCALE_CASES.into_iter().zip(recorded) {
            settings.performance.render_scale = scale;
            settings.performance.temporal_phases = phases;
            let mut renderer =
                Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
            let host = Host::draw(&gpu, format, &camera, Some(d), colors);
            let drawn = read(gpu.read_texture(&host.target, 0));
            let image = (0..frames)
                .map(|_| {
                    // Each frame over a fresh copy of the host's image.
                    let host = Host::draw(&gpu, format, &camera, Some(d), colors);
                    read(render_into(
                        &gpu,
                        &mut renderer,
                        &host,
                        &camera,
                        Some(SceneDepth {
                            texture: &host.depth,
                            encoding: DepthEncoding::Projected,
                        }),
                        Background::Keep,
                    ))
                })
                .last()
                .expect("a frame");
            assert_no_wgpu_errors(&gpu);
            let leaked = (0..image.len())
                .filter(|&i| on_wall(i as u32 % WIDTH) && image[i][..3] != drawn[i][..3])
                .count();
            if (scale, phases) == (1.0, 1) {
                full_resolution = image.clone();
            }
            let (mut error, mut cloud) = (0.0f64, 0usize);
            for (i, (a, b)) in image.iter().zip(&full_resolution).enumerate() {
                if on_wall(i as u32 % WIDTH) {
                    continue;
                }
                let changed = (0..3).any(|c| (b[c] - drawn[i][c]).abs() > 0.02);
                if changed {
                    cloud += 1;
                    error += (0..3).map(|c| f64::from((a[c] - b[c]).abs())).sum::<f64>() / 3.0;
                }
            }
            let mean = error / cloud.max(1) as f64;
            eprintln!(
                "{lighting:?}{} at render scale {scale}, {phases} phases, frame {frames}: \
                 {leaked} wall pixels changed; off the wall, {cloud} cloud pixels differ from \
                 full resolution by {mean:.4} on average",
                if sky { " (sky)" } else { "" }
            );
            assert_eq!(
                leaked, 0,
                "{lighting:?} at {scale}, {phases} phases: cloud leaked onto the wall"
            );
            assert!(cloud > 200, "{lighting:?}: too few cloud pixels");
            // Linear: 0.09 since the sky's cloud has a flat base (issue 28), whose sharp edge a
            // quarter of the resolution blurs most (0.0825; 0.0770 before).
            let bound = if format == float { 0.09 } else { 0.04 };
            assert!(
                mean < bound,
                "{lighting:?} at {scale}: mean difference {mean}"
            );
            assert!(
                mean <= recorded + SCALE_MARGIN,
                "{lighting:?} (sky {sky}) at {scale}, {phases} phases, frame {frames}: mean \
                 difference {mean:.4} rose over its record {recorded:.4} by more than \
                 {SCALE_MARGIN}"
            );
        }
    }
}
