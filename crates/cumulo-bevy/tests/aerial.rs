//! cumulo's air on a Bevy mesh. A headless app draws a long level ground under cumulo's
//! clouds' atmosphere (hazy air, one world unit for 100 m), seen from 100 m up looking toward
//! the horizon, with `CloudShadowMaterial`: without `atmosphere.aerial_perspective`, with it,
//! and with it over a black ground. The material must see the ground through the air the
//! library's volume holds: its transmittance at each distance as the CPU integrates the same
//! air, its light blue.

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

/// The frame of a ground of colour `ground`, read back (RGBA8 sRGB rows), and whether the
/// materials saw the air.
fn frame(aerial_perspective: bool, ground: Color) -> (Vec<u8>, bool) {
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
                Transform::from_xyz(0.0, 1.0, 0.0)
                    .looking_to(Vec3::new(0.0, -PITCH, -1.0), Vec3::Y),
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
                base_color: ground,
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

/// The camera's pitch: looking `PITCH` down the level (its `looking_to`), 45° high (Bevy's
/// default), from 1 unit (100 m) up.
const PITCH: f32 = 0.12;

/// The distance (world units) to the ground along the ray through the centre of row `y`, in
/// the middle of the picture's width.
fn ground_distance(y: u32) -> f32 {
    let half = (std::f32::consts::FRAC_PI_4 / 2.0).tan();
    let ndc = 1.0 - (y as f32 + 0.5) / HEIGHT as f32 * 2.0;
    let forward = Vec3::new(0.0, -PITCH, -1.0).normalize();
    let up = Vec3::X.cross(forward).normalize();
    let ray = (forward + up * ndc * half).normalize();
    1.0 / -ray.y
}

fn linear(srgb: u8) -> f32 {
    let c = f32::from(srgb) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The green channel (linear) of row `y`, averaged over the middle columns.
fn green(frame: &[u8], y: u32) -> f32 {
    let columns = WIDTH / 2 - 4..WIDTH / 2 + 4;
    let n = columns.len() as f32;
    columns
        .map(|x| linear(frame[((y * WIDTH + x) * 4 + 1) as usize]))
        .sum::<f32>()
        / n
}

/// The air's transmittance (the mean of the channels', as the volume keeps it) from the eye
/// 100 m up to the ground `distance` world units away along the ray, by the midpoint rule over
/// `cumulo::atmosphere::AtmosphereSettings::extinction` (one unit for 100 m).
fn expected_transmittance(air: &cumulo::atmosphere::AtmosphereSettings, distance: f32) -> f32 {
    let km = distance * air.meters_per_unit * 1e-3;
    let eye = air.altitude_km(1.0);
    let steps = 400;
    let mut depth = cumulo::glam::Vec3::ZERO;
    for i in 0..steps {
        let share = (i as f32 + 0.5) / steps as f32;
        depth += air.extinction(eye * (1.0 - share)) * km / steps as f32;
    }
    let t = (-depth).exp();
    (t.x + t.y + t.z) / 3.0
}

/// The ground through the air: three frames, a green ground without aerial perspective, the
/// same ground with it, and a black ground with it, give at each row the air's transmittance
/// `T = (hazy - black) / plain` (the material's `colour T + S exposure`, linear light) and its
/// light `S exposure` (the black ground's). Over the ground rows from 1 to 5 km away, `T`
/// against the CPU's quadrature of the same air along the same ray: within 5% each (the
/// volume's slices interpolated, 8-bit steps); the air's light bluer than it is green, and
/// rising with the distance.
#[test]
fn the_ground_is_seen_through_the_clouds_air() {
    let green_ground = Color::srgb(0.25, 0.4, 0.15);
    let (plain, plain_sees) = frame(false, green_ground);
    let (hazy, hazy_sees) = frame(true, green_ground);
    let (black, _) = frame(true, Color::BLACK);
    if let Ok(dir) = std::env::var("CUMULO_BEVY_FRAMES") {
        for (name, frame) in [("plain", &plain), ("hazy", &hazy), ("black", &black)] {
            let path = format!("{dir}/aerial-{name}.png");
            image::save_buffer(&path, frame, WIDTH, HEIGHT, image::ColorType::Rgba8).expect("png");
        }
    }
    assert!(
        !plain_sees,
        "without aerial perspective the material reads no air"
    );
    assert!(hazy_sees, "with it the material reads the camera's air");
    let air = settings(true).atmosphere;
    let (mut worst, mut rows, mut last_light) = (0.0f32, 0, 0.0f32);
    for y in (0..HEIGHT).rev() {
        let distance = ground_distance(y);
        let km = distance * air.meters_per_unit * 1e-3;
        if !(1.0..=5.0).contains(&km) {
            continue;
        }
        let light = green(&black, y);
        let t = (green(&hazy, y) - light) / green(&plain, y).max(1e-4);
        let expected = expected_transmittance(&air, distance);
        let error = (t / expected - 1.0).abs();
        println!(
            "row {y}: {km:.2} km, T {t:.4} against {expected:.4} ({error:.4}), light {light:.4}"
        );
        worst = worst.max(error);
        assert!(
            light >= last_light - 2e-3,
            "the air's light falls at row {y}"
        );
        last_light = light;
        rows += 1;
    }
    let i = ((HEIGHT / 2 * WIDTH + WIDTH / 2) * 4) as usize;
    let haze = [0, 1, 2].map(|c| linear(black[i + c]));
    println!("{rows} rows, worst {worst:.4}; the air's light at the middle {haze:?}");
    assert!(rows >= 6, "{rows} ground rows 1 to 5 km away");
    // Measured 2.9% at worst (4.4 km). Farther, at the horizon's row (10 km), 8.3%: there the
    // transmittance changes by a fifth from one row to the next, which the volume's 32 rows
    // over the picture's 64 interpolate.
    assert!(worst < 0.05, "the transmittance off by {worst:.4}");
    assert!(
        haze[2] > haze[1],
        "the air's light is bluer than green: {haze:?}"
    );
}
