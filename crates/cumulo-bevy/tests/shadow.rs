//! Cloud shadows on a Bevy mesh. A headless app draws a ground plane under cumulo's start-up
//! cloud, seen from straight above by an orthographic camera below the cloud, once with
//! `CloudShadowMaterial` and once with the same `StandardMaterial`. With no ambient light the
//! ground's light is the directional light's alone, so the ratio of the two frames (in linear
//! light) is the clouds' transmittance toward the sun. It must equal cumulo's CPU lookup
//! (`cumulo::shadow::transmittance`) of the library's own shadow map of the same settings at
//! each pixel's ground point: for one cloud, and for a sky of one cloud in its place (the sky's
//! map around the camera, the cloud behind the camera casting into its view).

use std::sync::{Arc, Mutex};

use bevy::camera::{RenderTarget, ScalingMode};
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::light::GlobalAmbientLight;
use bevy::prelude::*;
use cumulo::headless::GpuContext;
use cumulo_bevy::{
    CloudShadowExtension, CloudShadowMap, CloudShadowMaterial, CumuloClouds, CumuloPlugin,
    DepthPrepass,
};

const SIZE: u32 = 128;
/// The ground seen, in world units a side.
const SPAN: f32 = 40.0;

/// The start-up cloud with the sun up and to the side: its shadow falls beside it.
fn settings(lighting: cumulo::Lighting) -> cumulo::Settings {
    let mut settings = cumulo::Settings {
        lighting,
        ..cumulo::Settings::default()
    };
    settings.physical.density_resolution = 32;
    // Bevy draws a few frames before the one read back, the library one: the default photons
    // would differ between them by the batches blended in since (the shadows do not depend on
    // them, the cloud's light does).
    settings.physical.multiple = cumulo::MultipleScattering::Octaves;
    let centre = Vec3::from(settings.volume.position);
    settings.sun.position = (centre + Vec3::new(0.35, 1.0, 0.2).normalize() * 30.0).to_array();
    settings
}

fn toward_sun(settings: &cumulo::Settings) -> Vec3 {
    (Vec3::from(settings.sun.position) - Vec3::from(settings.volume.position)).normalize()
}

fn ground_height(settings: &cumulo::Settings) -> f32 {
    settings.volume.position[1] + settings.volume.bounds_min[1] - 3.0
}

/// Where the cloud's centre casts its shadow on the ground: the middle of the picture.
fn shadow_centre(settings: &cumulo::Settings) -> Vec3 {
    let centre = Vec3::from(settings.volume.position);
    let sun = toward_sun(settings);
    let ground = ground_height(settings);
    centre - sun * (centre.y - ground) / sun.y
}

/// The ground point at the centre of pixel (`x`, `y`) of the camera looking straight down
/// (right is +x, up the picture is -z).
fn ground_point(settings: &cumulo::Settings, x: u32, y: u32) -> Vec3 {
    let centre = shadow_centre(settings);
    let step = SPAN / SIZE as f32;
    Vec3::new(
        centre.x - SPAN / 2.0 + (x as f32 + 0.5) * step,
        ground_height(settings),
        centre.z - SPAN / 2.0 + (y as f32 + 0.5) * step,
    )
}

/// The ground's frame, read back: with the clouds' shadow (`shadowed`) or plain.
fn ground_frame(settings: &cumulo::Settings, shadowed: bool) -> (Vec<u8>, bool) {
    let pixels: Arc<Mutex<Option<Vec<u8>>>> = Arc::default();
    let sink = Arc::clone(&pixels);
    let mut app = App::new();
    app.add_plugins(cumulo_bevy::headless_plugins().disable::<bevy::log::LogPlugin>())
        .add_plugins(CumuloPlugin)
        .insert_resource(GlobalAmbientLight {
            brightness: 0.0,
            ..default()
        })
        .insert_resource(ClearColor(Color::BLACK));
    let settings = settings.clone();
    app.add_systems(
        Startup,
        move |mut commands: Commands,
              mut images: ResMut<Assets<Image>>,
              mut meshes: ResMut<Assets<Mesh>>,
              mut plain: ResMut<Assets<StandardMaterial>>,
              mut clouded: ResMut<Assets<CloudShadowMaterial>>| {
            let handle = cumulo_bevy::readable_target(&mut images, SIZE, SIZE);
            let centre = shadow_centre(&settings);
            // Below the cloud, so the clouds it draws are behind it: only the ground is seen.
            let eye = centre + Vec3::Y * 2.0;
            commands.spawn((
                Camera3d::default(),
                RenderTarget::Image(handle.clone().into()),
                Tonemapping::None,
                Msaa::Off,
                DepthPrepass,
                Projection::Orthographic(OrthographicProjection {
                    scaling_mode: ScalingMode::Fixed {
                        width: SPAN,
                        height: SPAN,
                    },
                    near: 0.1,
                    far: 10.0,
                    ..OrthographicProjection::default_3d()
                }),
                Transform::from_translation(eye).looking_to(-Vec3::Y, -Vec3::Z),
                CumuloClouds {
                    follow_light: false,
                    fixed_time: Some(1.0),
                    ..CumuloClouds::new(settings.clone())
                },
            ));
            commands.spawn((
                DirectionalLight {
                    illuminance: 4000.0,
                    shadow_maps_enabled: true,
                    ..default()
                },
                Transform::default().looking_to(-toward_sun(&settings), Vec3::Y),
            ));
            let base = StandardMaterial {
                base_color: Color::srgb(0.8, 0.8, 0.8),
                perceptual_roughness: 1.0,
                reflectance: 0.0,
                ..default()
            };
            let mesh = Mesh3d(meshes.add(Plane3d::default().mesh().size(SPAN * 2.0, SPAN * 2.0)));
            let place = Transform::from_xyz(centre.x, ground_height(&settings), centre.z);
            if shadowed {
                commands.spawn((
                    mesh,
                    MeshMaterial3d(clouded.add(CloudShadowMaterial {
                        base,
                        extension: CloudShadowExtension::default(),
                    })),
                    place,
                ));
            } else {
                commands.spawn((mesh, MeshMaterial3d(plain.add(base)), place));
            }
            cumulo_bevy::read_back_into(&mut commands, handle, Arc::clone(&sink));
        },
    );
    app.finish();
    app.cleanup();
    for _ in 0..12 {
        app.update();
    }
    let active = app
        .world()
        .resource::<Assets<CloudShadowMaterial>>()
        .iter()
        .all(|(_, material)| material.extension.is_active())
        && app.world().resource::<CloudShadowMap>().source.is_some();
    let frame = pixels
        .lock()
        .expect("lock")
        .take()
        .expect("a frame was read back");
    (frame, active)
}

/// `settings` as a sky of one placed cumulus where the one cloud stands (as the library's
/// tests' `as_sky`).
fn as_sky(settings: &cumulo::Settings) -> cumulo::Settings {
    let mut sky = settings.clone();
    sky.field.enabled = true;
    sky.field.coverage = 0.0;
    sky.field.billboards = 48;
    sky.field.lod = false;
    sky.field.placed = vec![cumulo::field::PlacedCloud {
        centre: settings.volume.position,
        half_extent: [5.0, 4.0, 5.0],
        kind: cumulo::field::CloudType::Cumulus,
        seed: 4,
    }];
    sky
}

/// The library's shadow map of `settings` on its own device, looked up on the CPU at each
/// pixel's ground point (a sky's prepared for the test camera's eye).
fn library_transmittance(settings: &cumulo::Settings) -> Vec<f32> {
    let gpu = pollster::block_on(GpuContext::new(
        wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN),
    ))
    .expect("device");
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let mut renderer =
        cumulo::Renderer::new(&gpu.device, &gpu.queue, format, settings).expect("renderer");
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    let eye = shadow_centre(settings) + Vec3::Y * 2.0;
    let camera = cumulo::view::CameraMatrices {
        view_from_world: cumulo::glam::Mat4::look_to_rh(
            cumulo::glam::Vec3::from_array(eye.to_array()),
            cumulo::glam::Vec3::NEG_Y,
            cumulo::glam::Vec3::NEG_Z,
        ),
        clip_from_view: cumulo::glam::Mat4::orthographic_rh(
            -SPAN / 2.0,
            SPAN / 2.0,
            -SPAN / 2.0,
            SPAN / 2.0,
            0.1,
            10.0,
        ),
    };
    renderer
        .prepare_view(
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &camera,
            (SIZE, SIZE),
            1.0,
        )
        .expect("prepare");
    gpu.queue.submit([encoder.finish()]);
    let shadow = renderer.cloud_shadow().expect("shadows are on by default");
    let texels: Vec<[f32; 4]> = gpu
        .read_texture(shadow.texture, 0)
        .chunks_exact(16)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8), f(12)]
        })
        .collect();
    assert!(gpu.take_errors().is_empty());
    let size = shadow.texture.width();
    (0..SIZE * SIZE)
        .map(|i| {
            let point = ground_point(settings, i % SIZE, i / SIZE);
            cumulo::shadow::transmittance(
                &texels,
                size,
                shadow.map_from_world,
                cumulo::glam::Vec3::from_array(point.to_array()),
            )
        })
        .collect()
}

fn linear(srgb: u8) -> f32 {
    let c = f32::from(srgb) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn check(lighting: cumulo::Lighting, sky: bool) {
    let settings = if sky {
        as_sky(&settings(lighting))
    } else {
        settings(lighting)
    };
    let (shadowed, active) = ground_frame(&settings, true);
    let (plain, _) = ground_frame(&settings, false);
    assert!(active, "the materials were given the shadow map");
    let expected = library_transmittance(&settings);
    let (mut sum, mut worst, mut count, mut dark) = (0.0f32, 0.0f32, 0, 0);
    for i in 0..(SIZE * SIZE) as usize {
        let lit = linear(plain[i * 4]);
        assert!(
            (0.1..0.9).contains(&lit),
            "the plain ground is lit, unclipped: {lit} at pixel {i}"
        );
        let ratio = linear(shadowed[i * 4]) / lit;
        let error = (ratio - expected[i]).abs();
        sum += error;
        worst = worst.max(error);
        count += 1;
        if expected[i] < 0.5 {
            dark += 1;
        }
    }
    let mean = sum / count as f32;
    println!(
        "{lighting:?} (sky {sky}): shadowed/plain against the library's transmittance: mean {mean:.4}, worst {worst:.4}; {dark} of {count} pixels below 0.5"
    );
    assert!(
        dark > 500,
        "the cloud's shadow is in the picture ({dark} px)"
    );
    assert!(mean < 0.005, "mean error {mean}");
    assert!(worst < 0.03, "worst error {worst}");
}

#[test]
fn paper_cloud_shadow_on_a_bevy_mesh_matches_the_library() {
    check(cumulo::Lighting::Paper, false);
}

#[test]
fn physical_cloud_shadow_on_a_bevy_mesh_matches_the_library() {
    check(cumulo::Lighting::Physical, false);
}

#[test]
fn paper_sky_shadow_on_a_bevy_mesh_matches_the_library() {
    check(cumulo::Lighting::Paper, true);
}

#[test]
fn physical_sky_shadow_on_a_bevy_mesh_matches_the_library() {
    check(cumulo::Lighting::Physical, true);
}
