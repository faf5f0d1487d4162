//! One frame of a Bevy scene with cumulo's clouds, rendered without a window and written to a
//! PNG: `cargo run --example headless -- [PRESET] [OUT.png]` (default `scattered-cumulus`,
//! `cumulo-bevy-headless.png`). A green ground plane and a few boxes under the sky, lit by a
//! directional light that cumulo's sun follows, all drawn with `CloudShadowMaterial`. A sky
//! preset keeps its own camera; for a one-cloud preset (`cumulus-physical`, `paper-fig9`, ...)
//! the sun comes from the preset, and the camera stands beside the cloud and its shadow.

use std::sync::{Arc, Mutex};

use bevy::camera::RenderTarget;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use cumulo_bevy::{
    CloudShadowExtension, CloudShadowMaterial, CumuloClouds, CumuloPlugin, DepthPrepass,
};

const WIDTH: u32 = 1280;
const HEIGHT: u32 = 720;

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let preset = args.next().unwrap_or_else(|| "scattered-cumulus".into());
    let out = args
        .next()
        .unwrap_or_else(|| "cumulo-bevy-headless.png".into());
    let settings = cumulo::presets::preset(&preset).map_err(|e| e.to_string())?;
    let pixels: Arc<Mutex<Option<Vec<u8>>>> = Arc::default();
    let sink = Arc::clone(&pixels);
    let mut app = App::new();
    app.add_plugins(cumulo_bevy::headless_plugins())
        .add_plugins(CumuloPlugin)
        .insert_resource(ClearColor(Color::srgb(0.45, 0.6, 0.85)))
        // The sky's light, in the sunlight exposure: what lights the ground in a cloud's shadow.
        .insert_resource(bevy::light::GlobalAmbientLight {
            color: Color::srgb(0.6, 0.75, 1.0),
            brightness: 12_000.0,
            ..default()
        })
        .add_systems(
            Startup,
            move |mut commands: Commands,
                  mut images: ResMut<Assets<Image>>,
                  mut meshes: ResMut<Assets<Mesh>>,
                  mut materials: ResMut<Assets<CloudShadowMaterial>>| {
                let handle = cumulo_bevy::readable_target(&mut images, WIDTH, HEIGHT);
                let view = View::of(&settings);
                commands.spawn((
                    Camera3d::default(),
                    RenderTarget::Image(handle.clone().into()),
                    Tonemapping::None,
                    // Exposed for the 100000 lux of direct sunlight.
                    bevy::camera::Exposure::SUNLIGHT,
                    Msaa::Off,
                    DepthPrepass,
                    Projection::Perspective(PerspectiveProjection {
                        fov: settings.camera.fov_y_degrees.to_radians(),
                        near: settings.camera.near,
                        ..default()
                    }),
                    Transform::from_translation(view.eye).looking_at(view.target, Vec3::Y),
                    CumuloClouds {
                        fixed_time: Some(60.0),
                        ..CumuloClouds::new(settings.clone())
                    },
                ));
                commands.spawn((
                    DirectionalLight {
                        illuminance: 100_000.0,
                        // Bevy applies a material's cloud shadow where it applies its own.
                        shadow_maps_enabled: true,
                        ..default()
                    },
                    Transform::default().looking_to(-view.toward_sun, Vec3::Y),
                ));
                let mut material = |color: Color| {
                    MeshMaterial3d(materials.add(CloudShadowMaterial {
                        base: StandardMaterial::from(color),
                        extension: CloudShadowExtension::default(),
                    }))
                };
                commands.spawn((
                    Mesh3d(meshes.add(Plane3d::default().mesh().size(2000.0, 2000.0))),
                    material(Color::srgb(0.25, 0.45, 0.2)),
                    Transform::from_translation(view.ground),
                ));
                for i in 0..6 {
                    let at = view.boxes + Vec3::new(-8.0 + 3.5 * i as f32, 1.0, -2.0 * i as f32);
                    commands.spawn((
                        Mesh3d(meshes.add(Cuboid::new(1.5, 2.0 + i as f32, 1.5))),
                        material(Color::srgb(0.7, 0.65, 0.6)),
                        Transform::from_translation(at),
                    ));
                }
                cumulo_bevy::read_back_into(&mut commands, handle, Arc::clone(&sink));
            },
        );
    app.finish();
    app.cleanup();
    for _ in 0..8 {
        app.update();
    }
    let frame = pixels
        .lock()
        .map_err(|e| e.to_string())?
        .take()
        .ok_or("no frame was read back")?;
    image::save_buffer(&out, &frame, WIDTH, HEIGHT, image::ColorType::Rgba8)
        .map_err(|e| format!("writing {out}: {e}"))?;
    println!("wrote {out} ({WIDTH}x{HEIGHT}, preset {preset})");
    Ok(())
}

/// Where the example looks from, and where its ground, boxes and sun are.
struct View {
    eye: Vec3,
    target: Vec3,
    /// A point of the ground plane.
    ground: Vec3,
    /// Where the row of boxes starts.
    boxes: Vec3,
    toward_sun: Vec3,
}

impl View {
    fn of(settings: &cumulo::Settings) -> Self {
        let eye = Vec3::from(settings.camera.position);
        if settings.field.enabled {
            // A sky: its own camera, the ground below it.
            return Self {
                eye,
                target: Vec3::from(settings.camera.target),
                ground: eye - Vec3::Y * 2.0,
                boxes: eye + Vec3::new(0.0, -3.0, -14.0),
                toward_sun: Vec3::new(0.3, 0.6, 0.7).normalize(),
            };
        }
        // One cloud: the ground under it, the sun where the preset puts it, the camera beside
        // the cloud and its shadow.
        let centre = Vec3::from(settings.volume.position);
        let toward_sun = (Vec3::from(settings.sun.position) - centre).normalize_or(Vec3::Y);
        let ground = centre + Vec3::Y * (settings.volume.bounds_min[1] - 4.0);
        let shadow = centre - toward_sun * (centre.y - ground.y) / toward_sun.y.max(0.2);
        let middle = (centre + shadow) / 2.0;
        let across = toward_sun.cross(Vec3::Y).normalize_or(Vec3::X);
        let size = Vec3::from(settings.volume.bounds_max) - Vec3::from(settings.volume.bounds_min);
        Self {
            eye: Vec3::new(middle.x, ground.y + size.y * 0.8, middle.z)
                + across * size.max_element() * 2.2,
            target: middle,
            ground,
            boxes: shadow,
            toward_sun,
        }
    }
}
