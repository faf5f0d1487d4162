//! cumulo's air on a Bevy mesh. A headless app draws a long level ground under a clear sky,
//! seen from 100 m up looking toward the horizon, with `CloudShadowMaterial`, the clouds'
//! atmosphere on (hazy air), once with `atmosphere.aerial_perspective` and once without. With
//! the air, the far ground (near the horizon, kilometres away) must fade toward the haze's
//! colour (its blue up, by more than its green), and the near ground (a few hundred metres
//! away) hardly change.

use std::sync::{Arc, Mutex};

use bevy::camera::RenderTarget;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use cumulo_bevy::{
    CloudAerialPerspective, CloudShadowExtension, CloudShadowMaterial, CumuloClouds, CumuloPlugin,
    DepthPrepass,
};

// 128 pixels a row: 512 bytes, the readback's row alignment (no padding).
const WIDTH: u32 = 128;
const HEIGHT: u32 = 64;

/// A cloud far behind the eye, the atmosphere on with hazy air (one world unit for 100 m, the
/// ground at y = 0), physical lighting.
fn settings(aerial_perspective: bool) -> cumulo::Settings {
    let mut settings = cumulo::presets::preset("cumulus-physical").expect("preset");
    settings.physical.density_resolution = 32;
    settings.physical.multiple = cumulo::MultipleScattering::Octaves;
    settings.volume.position = [0.0, 20.0, 90.0];
    // The sun high over the view's left (not in the air toward the horizon ahead).
    let sun = Vec3::new(-0.3, 0.8, -0.4).normalize() * 60.0;
    settings.sun.position = (Vec3::from(settings.volume.position) + sun).to_array();
    settings.atmosphere.enabled = true;
    settings.atmosphere.mie_scattering = 0.02;
    settings.atmosphere.aerial_perspective = aerial_perspective;
    settings
}

/// The frame, read back (RGBA8 sRGB rows), and whether the materials saw the air.
fn frame(aerial_perspective: bool) -> (Vec<u8>, bool) {
    let pixels: Arc<Mutex<Option<Vec<u8>>>> = Arc::default();
    let sink = Arc::clone(&pixels);
    let mut app = App::new();
    app.add_plugins(cumulo_bevy::headless_plugins().disable::<bevy::log::LogPlugin>())
        .add_plugins(CumuloPlugin)
        .insert_resource(ClearColor(Color::BLACK));
    let settings = settings(aerial_perspective);
    app.add_systems(
        Startup,
        move |mut commands: Commands,
              mut images: ResMut<Assets<Image>>,
              mut meshes: ResMut<Assets<Mesh>>,
              mut materials: ResMut<Assets<CloudShadowMaterial>>| {
            let handle = cumulo_bevy::readable_target(&mut images, WIDTH, HEIGHT);
            commands.spawn((
                Camera3d::default(),
                RenderTarget::Image(handle.clone().into()),
                Tonemapping::None,
                Msaa::Off,
                DepthPrepass,
                Transform::from_xyz(0.0, 1.0, 0.0).looking_to(Vec3::new(0.0, -0.12, -1.0), Vec3::Y),
                CumuloClouds {
                    follow_light: false,
                    fixed_time: Some(1.0),
                    ..CumuloClouds::new(settings.clone())
                },
            ));
            commands.spawn((
                DirectionalLight {
                    illuminance: 3000.0,
                    ..default()
                },
                Transform::default().looking_to(Vec3::new(0.3, -0.8, 0.4), Vec3::Y),
            ));
            let base = StandardMaterial {
                base_color: Color::srgb(0.25, 0.4, 0.15),
                perceptual_roughness: 1.0,
                reflectance: 0.0,
                ..default()
            };
            commands.spawn((
                Mesh3d(meshes.add(Plane3d::default().mesh().size(1000.0, 1000.0))),
                MeshMaterial3d(materials.add(CloudShadowMaterial {
                    base,
                    extension: CloudShadowExtension::default(),
                })),
                Transform::from_xyz(0.0, 0.0, -490.0),
            ));
            cumulo_bevy::read_back_into(&mut commands, handle, Arc::clone(&sink));
        },
    );
    app.finish();
    app.cleanup();
    for _ in 0..12 {
        app.update();
    }
    let sees = app
        .world()
        .resource::<Assets<CloudShadowMaterial>>()
        .iter()
        .all(|(_, material)| material.extension.sees_the_air())
        && app
            .world()
            .resource::<CloudAerialPerspective>()
            .source
            .is_some();
    let frame = pixels
        .lock()
        .expect("lock")
        .take()
        .expect("a frame was read back");
    (frame, sees)
}

/// The mean colour (0 to 255) of rows `rows` over the middle half of the picture's width.
fn mean(frame: &[u8], rows: std::ops::Range<u32>) -> Vec3 {
    let mut sum = Vec3::ZERO;
    let mut n = 0.0;
    for y in rows {
        for x in WIDTH / 4..3 * WIDTH / 4 {
            let i = ((y * WIDTH + x) * 4) as usize;
            sum += Vec3::new(frame[i].into(), frame[i + 1].into(), frame[i + 2].into());
            n += 1.0;
        }
    }
    sum / n
}

#[test]
fn the_ground_fades_into_the_same_haze_as_the_clouds() {
    let (plain, plain_sees) = frame(false);
    let (hazy, hazy_sees) = frame(true);
    if let Ok(dir) = std::env::var("CUMULO_BEVY_FRAMES") {
        for (name, frame) in [("plain", &plain), ("hazy", &hazy)] {
            let path = format!("{dir}/aerial-{name}.png");
            image::save_buffer(&path, frame, WIDTH, HEIGHT, image::ColorType::Rgba8).expect("png");
        }
    }
    assert!(
        !plain_sees,
        "without aerial perspective the material reads no air"
    );
    assert!(hazy_sees, "with it the material reads the camera's air");
    // The horizon: the first row from the top with ground (the plugin draws no sky over
    // Bevy's clear colour, black here).
    let horizon = (0..HEIGHT)
        .find(|&y| mean(&plain, y..y + 1).element_sum() > 10.0)
        .expect("the ground is in view");
    assert!(horizon + 8 < HEIGHT, "the horizon at row {horizon}");
    let far = horizon + 1..horizon + 4;
    let near = HEIGHT - 4..HEIGHT;
    let (far_plain, far_hazy) = (mean(&plain, far.clone()), mean(&hazy, far));
    let (near_plain, near_hazy) = (mean(&plain, near.clone()), mean(&hazy, near));
    println!(
        "horizon at row {horizon}; far ground {far_plain} -> {far_hazy}, near {near_plain} -> \
         {near_hazy}"
    );
    // The haze is blue-white: the far ground's blue rises, and by more than its green (the
    // ground's own colour, dimmed by the air).
    let bluer = far_hazy.z - far_plain.z;
    let greener = far_hazy.y - far_plain.y;
    let near_change = near_hazy.distance(near_plain);
    // Measured (lavapipe): blue up 51.1/255, green 9.7; the near ground changed by 5.8 against
    // the far ground's 53.2. The bounds: half the measured rises, about three times the near
    // ground's share.
    assert!(bluer > 25.0, "the far ground {bluer:.1}/255 bluer");
    assert!(
        bluer > greener + 20.0,
        "blue up {bluer:.1}, green {greener:.1}"
    );
    assert!(
        near_change < 0.3 * far_hazy.distance(far_plain),
        "the near ground changed by {near_change:.1}/255"
    );
}
