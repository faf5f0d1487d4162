//! A valley under a sky of cumulo's clouds, in a window: `cargo run --example valley
//! [-- PRESET]` (default `valley-sky`; the crate's default `window` feature). Fly with W A S D, Q and E (down and
//! up), the arrow keys to turn; C cycles the sky's coverage and L switches the lighting at run
//! time (a system editing the `CumuloClouds` component). `-- PRESET --screenshot OUT.png`
//! saves the window after a few frames and closes. The valley's ground is a
//! `CloudShadowMaterial`: with a one-cloud preset (`valley`), the cloud's shadow lies on it.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use cumulo_bevy::{
    CloudShadowExtension, CloudShadowMaterial, CumuloClouds, CumuloPlugin, DepthPrepass,
};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let screenshot = args
        .iter()
        .position(|a| a == "--screenshot")
        .and_then(|i| args.get(i + 1).cloned());
    let preset = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .cloned()
        .unwrap_or_else(|| "valley-sky".into());
    let settings = match cumulo::presets::preset(&preset) {
        Ok(settings) => settings,
        Err(error) => {
            eprintln!("{error}");
            std::process::exit(2);
        }
    };
    let mut app = App::new();
    app.add_plugins((DefaultPlugins, CumuloPlugin))
        .insert_resource(ClearColor(Color::srgb(0.45, 0.6, 0.85)))
        .insert_resource(Preset(settings))
        .add_systems(Startup, setup)
        .add_systems(Update, (fly, edit_clouds));
    if let Some(path) = screenshot {
        app.insert_resource(ScreenshotTo { path, frame: 0 })
            .add_systems(Update, take_screenshot);
    }
    app.run();
}

/// `--screenshot PATH`: the window saved at the 5th frame, then closed at the 9th.
#[derive(Resource)]
struct ScreenshotTo {
    path: String,
    frame: u32,
}

fn take_screenshot(
    mut commands: Commands,
    mut to: ResMut<ScreenshotTo>,
    mut exit: MessageWriter<AppExit>,
) {
    use bevy::render::view::screenshot::{Screenshot, save_to_disk};
    to.frame += 1;
    if to.frame == 5 {
        commands
            .spawn(Screenshot::primary_window())
            .observe(save_to_disk(to.path.clone()));
    }
    if to.frame == 9 {
        exit.write(AppExit::Success);
    }
}

#[derive(Resource)]
struct Preset(cumulo::Settings);

/// Height of the valley's ground at (x, z): hills on both sides of a floor along z.
fn height(x: f32, z: f32) -> f32 {
    let across = (x / 60.0).powi(2).min(1.0);
    let hills = 30.0 * across + 4.0 * (x * 0.05).sin() * (z * 0.04).cos();
    hills - 14.0
}

fn valley_mesh() -> Mesh {
    let n = 128usize;
    let size = 300.0f32;
    let at = |i: usize| (i as f32 / (n - 1) as f32 - 0.5) * size;
    let mut positions = Vec::with_capacity(n * n);
    let mut normals = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let (x, z) = (at(i), at(j));
            positions.push([x, height(x, z), z]);
            let e = 0.5;
            let dx = height(x + e, z) - height(x - e, z);
            let dz = height(x, z + e) - height(x, z - e);
            normals.push(Vec3::new(-dx, 2.0 * e, -dz).normalize().to_array());
        }
    }
    let mut indices = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = (j * n + i) as u32;
            let (b, c, d) = (a + 1, a + n as u32, a + n as u32 + 1);
            indices.extend_from_slice(&[a, c, b, b, c, d]);
        }
    }
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
    .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
    .with_inserted_indices(Indices::U32(indices))
}

fn setup(
    mut commands: Commands,
    preset: Res<Preset>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<CloudShadowMaterial>>,
) {
    let settings = &preset.0;
    // A sky keeps this sun; one cloud is lit from where its preset puts the sun.
    let light_direction = if settings.field.enabled {
        Vec3::new(0.3, -0.7, 0.6)
    } else {
        Vec3::from(settings.volume.position) - Vec3::from(settings.sun.position)
    };
    commands.spawn((
        Camera3d::default(),
        Msaa::Off,
        DepthPrepass,
        // Exposed for the 100000 lux of direct sunlight.
        bevy::camera::Exposure::SUNLIGHT,
        Projection::Perspective(PerspectiveProjection {
            fov: settings.camera.fov_y_degrees.to_radians(),
            ..default()
        }),
        Transform::from_translation(Vec3::from(settings.camera.position))
            .looking_at(Vec3::from(settings.camera.target), Vec3::Y),
        CumuloClouds::new(settings.clone()),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 100_000.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::default().looking_to(light_direction, Vec3::Y),
    ));
    commands.spawn((
        Mesh3d(meshes.add(valley_mesh())),
        MeshMaterial3d(materials.add(CloudShadowMaterial {
            base: StandardMaterial {
                base_color: Color::srgb(0.25, 0.42, 0.18),
                perceptual_roughness: 0.95,
                ..default()
            },
            extension: CloudShadowExtension::default(),
        })),
    ));
}

/// W A S D to move, Q and E down and up, the arrow keys to turn.
fn fly(
    keys: Res<ButtonInput<KeyCode>>,
    time: Res<Time>,
    mut cameras: Query<&mut Transform, With<Camera3d>>,
) {
    let dt = time.delta_secs();
    for mut transform in &mut cameras {
        let speed = if keys.pressed(KeyCode::ShiftLeft) {
            60.0
        } else {
            15.0
        };
        let mut step = Vec3::ZERO;
        let (forward, right) = (transform.forward().as_vec3(), transform.right().as_vec3());
        for (key, direction) in [
            (KeyCode::KeyW, forward),
            (KeyCode::KeyS, -forward),
            (KeyCode::KeyD, right),
            (KeyCode::KeyA, -right),
            (KeyCode::KeyE, Vec3::Y),
            (KeyCode::KeyQ, -Vec3::Y),
        ] {
            if keys.pressed(key) {
                step += direction;
            }
        }
        transform.translation += step * speed * dt;
        let mut yaw = 0.0;
        let mut pitch = 0.0;
        if keys.pressed(KeyCode::ArrowLeft) {
            yaw += dt;
        }
        if keys.pressed(KeyCode::ArrowRight) {
            yaw -= dt;
        }
        if keys.pressed(KeyCode::ArrowUp) {
            pitch += dt;
        }
        if keys.pressed(KeyCode::ArrowDown) {
            pitch -= dt;
        }
        transform.rotate_y(yaw);
        transform.rotate_local_x(pitch);
    }
}

/// C: the next coverage of the sky; L: the other lighting. The change shows the next frame.
fn edit_clouds(keys: Res<ButtonInput<KeyCode>>, mut clouds: Query<&mut CumuloClouds>) {
    for mut cloud in &mut clouds {
        if keys.just_pressed(KeyCode::KeyC) {
            let field = &mut cloud.settings.field;
            field.coverage = if field.coverage >= 0.85 {
                0.1
            } else {
                field.coverage + 0.2
            };
            info!("coverage {:.1}", field.coverage);
        }
        if keys.just_pressed(KeyCode::KeyL) {
            let settings = &mut cloud.settings;
            settings.lighting = match settings.lighting {
                cumulo::Lighting::Paper => cumulo::Lighting::Physical,
                cumulo::Lighting::Physical => cumulo::Lighting::Paper,
            };
            info!("lighting {:?}", settings.lighting);
        }
    }
}
