//! A headless Bevy app on the suite's GPU (lavapipe without one) draws `paper-fig9` with a red
//! cube between the camera and part of the cloud, and reads the frame back. The cube's pixels
//! are the cube's (the frame without clouds there), the cloud is there elsewhere, and those
//! pixels match the library's own frame of the same camera, settings and time.

use std::sync::{Arc, Mutex};

use bevy::camera::{CameraProjection, RenderTarget};
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use cumulo::headless::GpuContext;
use cumulo_bevy::{CumuloClouds, CumuloPlugin, DepthPrepass};

const WIDTH: u32 = 256;
const HEIGHT: u32 = 144;
const TIME: f32 = 1.0;
/// The sky behind, in sRGB.
const CLEAR: [f32; 3] = [0.2, 0.3, 0.5];

fn settings() -> cumulo::Settings {
    preset("paper-fig9")
}

fn preset(name: &str) -> cumulo::Settings {
    let mut settings = cumulo::presets::preset(name).expect("preset");
    settings.sun.visible = false;
    settings
}

fn camera_transform(settings: &cumulo::Settings) -> Transform {
    let eye = Vec3::from(settings.camera.position);
    Transform::from_translation(eye).looking_at(Vec3::from(settings.camera.target), Vec3::Y)
}

fn projection(settings: &cumulo::Settings) -> PerspectiveProjection {
    PerspectiveProjection {
        fov: settings.camera.fov_y_degrees.to_radians(),
        near: settings.camera.near,
        aspect_ratio: WIDTH as f32 / HEIGHT as f32,
        ..default()
    }
}

/// Renders the scene (with or without the clouds) and returns the last frame read back.
fn bevy_frame(clouds: bool) -> Vec<u8> {
    bevy_frames(clouds.then(settings), None).0
}

/// Renders the scene with the clouds of `clouds` (or none) and returns the last frame read
/// back; then, where `edit` is given, sets the camera's settings to it from the main world (as
/// a game's system would) and returns the frame after that too.
fn bevy_frames(
    clouds: Option<cumulo::Settings>,
    edit: Option<cumulo::Settings>,
) -> (Vec<u8>, Option<Vec<u8>>) {
    let pixels: Arc<Mutex<Option<Vec<u8>>>> = Arc::default();
    let sink = Arc::clone(&pixels);
    let mut app = App::new();
    app.add_plugins(cumulo_bevy::headless_plugins().disable::<bevy::log::LogPlugin>())
        .add_plugins(CumuloPlugin)
        .insert_resource(ClearColor(Color::srgb(CLEAR[0], CLEAR[1], CLEAR[2])))
        .add_systems(
            Startup,
            move |mut commands: Commands,
                  mut images: ResMut<Assets<Image>>,
                  mut meshes: ResMut<Assets<Mesh>>,
                  mut materials: ResMut<Assets<StandardMaterial>>| {
                let settings = clouds.clone().unwrap_or_else(settings);
                let handle = cumulo_bevy::readable_target(&mut images, WIDTH, HEIGHT);
                let transform = camera_transform(&settings);
                let mut camera = commands.spawn((
                    Camera3d::default(),
                    RenderTarget::Image(handle.clone().into()),
                    Tonemapping::None,
                    Msaa::Off,
                    DepthPrepass,
                    Projection::Perspective(projection(&settings)),
                    transform,
                ));
                if clouds.is_some() {
                    camera.insert(CumuloClouds {
                        follow_light: false,
                        fixed_time: Some(TIME),
                        ..CumuloClouds::new(settings.clone())
                    });
                }
                // A red cube a third of the way to the cloud, right of the centre.
                let forward = transform.forward().as_vec3();
                let right = transform.right().as_vec3();
                let eye = transform.translation;
                let distance = eye.distance(Vec3::from(settings.volume.position));
                commands.spawn((
                    Mesh3d(meshes.add(Cuboid::new(1.0, 1.0, 1.0))),
                    MeshMaterial3d(materials.add(StandardMaterial {
                        base_color: Color::srgb(0.9, 0.1, 0.1),
                        unlit: true,
                        ..default()
                    })),
                    Transform::from_translation(
                        eye + forward * distance * 0.3 + right * distance * 0.06,
                    )
                    .with_scale(Vec3::splat(distance * 0.08)),
                ));
                cumulo_bevy::read_back_into(&mut commands, handle, Arc::clone(&sink));
            },
        );
    app.finish();
    app.cleanup();
    for _ in 0..12 {
        app.update();
    }
    let first = pixels
        .lock()
        .expect("lock")
        .take()
        .expect("a frame was read back");
    let edited = edit.map(|edit| {
        let world = app.world_mut();
        let mut cameras = world.query::<&mut CumuloClouds>();
        for mut clouds in cameras.iter_mut(world) {
            clouds.settings = edit.clone();
        }
        for _ in 0..6 {
            app.update();
        }
        pixels
            .lock()
            .expect("lock")
            .take()
            .expect("a frame was read back")
    });
    (first, edited)
}

/// The library's own frame of the same camera (Bevy's matrices: reverse-Z, infinite far),
/// settings and time, over the same clear colour, on its own device.
fn library_frame(settings: &cumulo::Settings) -> Vec<u8> {
    let gpu = pollster::block_on(GpuContext::new(
        wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN),
    ))
    .expect("device");
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let target =
        cumulo::headless::OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, format).expect("target");
    let mut renderer =
        cumulo::Renderer::new(&gpu.device, &gpu.queue, format, settings).expect("renderer");
    let transform = camera_transform(settings);
    let view_from_world = transform.to_matrix().inverse();
    let clip_from_view = projection(settings).get_clip_from_view();
    let camera = cumulo::view::CameraMatrices {
        view_from_world: cumulo::glam::Mat4::from_cols_array(&view_from_world.to_cols_array()),
        clip_from_view: cumulo::glam::Mat4::from_cols_array(&clip_from_view.to_cols_array()),
    };
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    let linear = CLEAR.map(|c| f64::from(Color::srgb(c, c, c).to_linear().red));
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("clear"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: &target.view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color {
                    r: linear[0],
                    g: linear[1],
                    b: linear[2],
                    a: 1.0,
                }),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    renderer
        .render_frame(
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &cumulo::view::FrameInputs {
                target: target.target(),
                camera,
                time: TIME,
                scene_depth: None,
                background: cumulo::view::Background::Keep,
            },
        )
        .expect("frame");
    gpu.queue.submit([encoder.finish()]);
    let pixels = gpu.read_texture(&target.texture, 0);
    assert!(gpu.take_errors().is_empty());
    pixels
}

#[test]
fn the_cube_hides_the_cloud_and_the_cloud_matches_the_library() {
    let with_clouds = bevy_frame(true);
    let without = bevy_frame(false);
    let library = library_frame(&settings());
    assert_eq!(with_clouds.len(), (WIDTH * HEIGHT * 4) as usize);
    let clear: Vec<u8> = without[..4].to_vec();
    let differs = |a: &[u8], b: &[u8], by: u8| (0..3).any(|c| a[c].abs_diff(b[c]) > by);
    let (mut cube, mut cube_changed, mut cloud, mut sum, mut far) = (0, 0, 0, 0.0, 0);
    for ((p, q), r) in with_clouds
        .chunks_exact(4)
        .zip(without.chunks_exact(4))
        .zip(library.chunks_exact(4))
    {
        if differs(q, &clear, 2) {
            // The cube.
            cube += 1;
            cube_changed += usize::from(differs(p, q, 0));
            continue;
        }
        if differs(p, &clear, 4) {
            cloud += 1;
        }
        let d: f64 = (0..3).map(|c| f64::from(p[c].abs_diff(r[c]))).sum::<f64>() / 3.0;
        sum += d;
        far += usize::from(d > 8.0);
    }
    let rest = (WIDTH * HEIGHT) as usize - cube;
    let mean = sum / rest as f64;
    eprintln!(
        "cube {cube} pixels ({cube_changed} changed by the clouds); cloud {cloud} pixels; \
         against the library: mean {mean:.3}/255, {far} pixels over 8/255"
    );
    assert!(cube > 200, "the cube is missing: {cube} pixels");
    assert_eq!(cube_changed, 0, "the clouds drew over the cube");
    assert!(cloud > 1000, "the cloud is missing: {cloud} pixels");
    assert!(
        mean < 1.0,
        "the cloud differs from the library's by {mean:.3}/255"
    );
    assert!(
        (far as f64) < 0.005 * rest as f64,
        "{far} pixels differ by more than 8/255"
    );
}

/// Mean absolute difference (1/255) of two RGBA8 frames, and the share of pixels more than
/// 8/255 apart.
fn difference(a: &[u8], b: &[u8]) -> (f64, f64) {
    let (mut sum, mut far) = (0.0, 0usize);
    for (p, q) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        let d: f64 = (0..3).map(|c| f64::from(p[c].abs_diff(q[c]))).sum::<f64>() / 3.0;
        sum += d;
        far += usize::from(d > 8.0);
    }
    let n = (a.len() / 4) as f64;
    (sum / n, far as f64 / n)
}

/// Physical lighting in Bevy matches the library's frame; settings edited by a main-world
/// system are drawn in a later frame, as the library draws them.
#[test]
fn physical_clouds_and_settings_edited_at_run_time_match_the_library() {
    let mut physical = preset("paper-fig9-physical");
    // The default photons blend a batch into their estimate each frame, and Bevy draws a few
    // frames before the one read back while the library's is its first: the octaves keep the
    // two comparable pixel for pixel. The photons' passes are the library's own, checked in its
    // tests (tests/physical.rs, tests/gpu_passes.rs).
    physical.physical.multiple = cumulo::MultipleScattering::Octaves;
    let mut edited = physical.clone();
    edited.physical.extinction *= 0.4;
    edited.sun.position = [-20.0, 30.0, 10.0];
    let (first, after) = bevy_frames(Some(physical.clone()), Some(edited.clone()));
    let after = after.expect("edited frame");
    let cube = bevy_frame(false);
    let clear = cube[..4].to_vec();
    // Pixels off the cube, where the frame without clouds is the clear colour.
    let off_cube = |frame: &[u8]| -> Vec<u8> {
        frame
            .chunks_exact(4)
            .zip(cube.chunks_exact(4))
            .flat_map(|(p, q)| {
                if (0..3).any(|c| q[c].abs_diff(clear[c]) > 2) {
                    [0, 0, 0, 0]
                } else {
                    [p[0], p[1], p[2], p[3]]
                }
            })
            .collect()
    };
    let (physical_mean, physical_far) =
        difference(&off_cube(&first), &off_cube(&library_frame(&physical)));
    let (edited_mean, edited_far) =
        difference(&off_cube(&after), &off_cube(&library_frame(&edited)));
    let (change, _) = difference(&first, &after);
    eprintln!(
        "physical vs library: mean {physical_mean:.3}/255, {:.2}% over 8; after the edit: \
         {edited_mean:.3}/255, {:.2}% over 8; the edit changed the frame by {change:.2}/255",
        physical_far * 100.0,
        edited_far * 100.0
    );
    assert!(physical_mean < 1.0 && physical_far < 0.005);
    assert!(edited_mean < 1.0 && edited_far < 0.005);
    assert!(change > 1.0, "the edit did not show: {change:.3}/255");
}
