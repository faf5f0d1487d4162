//! cumulo's clouds in Bevy 0.20.
//!
//! Add [`CumuloPlugin`] and put a [`CumuloClouds`] on a 3D camera with a [`DepthPrepass`] and
//! `Msaa::Off`: the clouds of its `cumulo::Settings` are drawn into that camera's view after
//! the opaque pass (before the transparent one), hidden and cut by the scene's depth (Bevy's
//! reverse-Z, infinite far plane), with Bevy's own camera matrices, and lit by the scene's
//! first directional light (its direction moves cumulo's sun; with `lighting = "physical"` its
//! colour and illuminance set the sun's irradiance). Editing the component changes the clouds
//! the next frame. Both lighting modes and cloudscapes (`[field]`) work.
//!
//! Meshes drawn with a [`CloudShadowMaterial`] (a `StandardMaterial` extension) are shadowed
//! by the clouds: the directional light reaching them is scaled by cumulo's shadow map of the
//! same frame (module [`shadow`]), and seen through cumulo's air where the clouds have an
//! atmosphere (module [`aerial`]). Settings can also come from a TOML file loaded as an asset
//! and hot-reloaded ([`CloudSettings`], [`CloudSettingsHandle`]).
//!
//! Each frame, per camera: `cumulo::Renderer::prepare` (voxelization, grids, shadow map) before
//! the opaque pass, and `cumulo::Renderer::render_frame` after it, both recorded into Bevy's
//! command encoder: the library draws into the view target Bevy hands it, as into any host's.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy::core_pipeline::prepass::DepthPrepass;
//! use cumulo_bevy::{CumuloClouds, CumuloPlugin};
//!
//! fn setup(mut commands: Commands) {
//!     let settings = cumulo::presets::preset("scattered-cumulus").expect("preset");
//!     commands.spawn((
//!         Camera3d::default(),
//!         DepthPrepass,
//!         Msaa::Off,
//!         CumuloClouds::new(settings),
//!         Transform::from_xyz(0.0, 2.0, 0.0).looking_at(Vec3::new(-30.0, 14.0, -50.0), Vec3::Y),
//!     ));
//!     commands.spawn((DirectionalLight::default(), Transform::default().looking_to(-Vec3::ONE, Vec3::Y)));
//! }
//!
//! App::new().add_plugins((DefaultPlugins, CumuloPlugin)).add_systems(Startup, setup).run();
//! ```

pub mod aerial;
mod render;
pub mod settings_asset;
pub mod shadow;

use bevy::prelude::*;
use bevy::render::extract_component::{ExtractComponent, ExtractComponentPlugin};
use bevy::render::extract_resource::ExtractResourcePlugin;
use bevy::transform::TransformSystems;

pub use aerial::CloudAerialPerspective;
pub use bevy::core_pipeline::prepass::DepthPrepass;
pub use render::CloudRenderers;
pub use settings_asset::{CloudSettings, CloudSettingsHandle, CloudSettingsLoader};
pub use shadow::{CloudShadowExtension, CloudShadowMap, CloudShadowMaterial};

/// The clouds a camera draws: cumulo's settings and how the scene drives them.
#[derive(Component, Clone)]
pub struct CumuloClouds {
    /// The clouds, as the cumulo viewer and its TOML files set them.
    pub settings: cumulo::Settings,
    /// Drive cumulo's sun from the scene's first directional light (on by default).
    pub follow_light: bool,
    /// The clouds' animation time in seconds; [`CumuloPlugin`] sets it from Bevy's `Time`
    /// each frame unless `fixed_time` is set.
    pub time: f32,
    /// Hold the clouds at this time instead of Bevy's clock.
    pub fixed_time: Option<f32>,
}

impl CumuloClouds {
    /// Clouds of `settings`, lit by the scene's light, animated by Bevy's clock.
    pub fn new(settings: cumulo::Settings) -> Self {
        Self {
            settings,
            follow_light: true,
            time: 0.0,
            fixed_time: None,
        }
    }
}

/// What a camera's clouds are drawn with this frame: its [`CumuloClouds`] settings lit by the
/// scene's light, and the time. [`CumuloPlugin`] keeps it on every camera with clouds and
/// hands it to the render world; read it, don't write it.
#[derive(Component, Clone, PartialEq, ExtractComponent)]
#[extract_app(bevy::render::RenderApp)]
pub struct CloudFrame {
    /// The settings drawn (the sun moved to the scene's light where `follow_light` is set).
    pub settings: cumulo::Settings,
    /// The animation time, in seconds.
    pub time: f32,
}

/// Draws the clouds of every camera with a [`CumuloClouds`], casts their shadows on meshes
/// with a [`CloudShadowMaterial`], and loads `.toml` files as [`CloudSettings`].
pub struct CumuloPlugin;

impl Plugin for CumuloPlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins((
            ExtractComponentPlugin::<CloudFrame>::default(),
            ExtractResourcePlugin::<CloudShadowMap>::default(),
            ExtractResourcePlugin::<CloudAerialPerspective>::default(),
            MaterialPlugin::<CloudShadowMaterial>::default(),
            settings_asset::SettingsAssetPlugin,
        ))
        .init_resource::<CloudShadowMap>()
        .init_resource::<CloudAerialPerspective>()
        .add_systems(
            PostUpdate,
            (
                advance_time,
                frame_clouds,
                shadow::update_cloud_shadow,
                aerial::update_aerial_perspective,
            )
                .chain()
                .after(TransformSystems::Propagate),
        );
        shadow::load_shaders(app);
        render::build(app);
    }
}

fn advance_time(time: Res<Time>, mut clouds: Query<&mut CumuloClouds>) {
    for mut cloud in &mut clouds {
        let now = cloud.fixed_time.unwrap_or(time.elapsed_secs());
        if cloud.time != now {
            cloud.time = now;
        }
    }
}

/// Keeps each camera's [`CloudFrame`]: its settings lit by the scene's first directional light
/// (the one spawned first), and its time.
fn frame_clouds(
    mut commands: Commands,
    cameras: Query<(Entity, &CumuloClouds, Option<&CloudFrame>)>,
    lights: Query<(Entity, &DirectionalLight, &GlobalTransform)>,
    stale: Query<Entity, (With<CloudFrame>, Without<CumuloClouds>)>,
) {
    let light = lights.iter().min_by_key(|(entity, ..)| *entity);
    for (entity, clouds, frame) in &cameras {
        let settings = match light {
            Some((_, light, transform)) if clouds.follow_light => lit_by(
                &clouds.settings,
                -transform.forward().as_vec3(),
                light.color.to_linear(),
                light.illuminance,
            ),
            _ => clouds.settings.clone(),
        };
        let next = CloudFrame {
            settings,
            time: clouds.time,
        };
        if frame != Some(&next) {
            commands.entity(entity).insert(next);
        }
    }
    for entity in &stale {
        commands.entity(entity).remove::<CloudFrame>();
    }
}

/// The settings with a directional light as cumulo's sun: its direction (`toward_sun`, the sun
/// placed at the settings' distance from the volume that way), and for physical lighting its
/// colour and illuminance (100000 lux, direct sunlight, is cumulo's default irradiance).
pub fn lit_by(
    settings: &cumulo::Settings,
    toward_sun: Vec3,
    color: LinearRgba,
    illuminance: f32,
) -> cumulo::Settings {
    let mut lit = settings.clone();
    let centre = Vec3::from(settings.volume.position);
    let distance = (Vec3::from(settings.sun.position) - centre)
        .length()
        .max(1.0);
    lit.sun.position = (centre + toward_sun.normalize_or(Vec3::Y) * distance).to_array();
    lit.daylight.enabled = false;
    let default_irradiance = cumulo::settings::PhysicalSettings::default().sun_irradiance;
    let scale = illuminance / 100_000.0;
    lit.physical.sun_irradiance = [
        default_irradiance[0] * color.red * scale,
        default_irradiance[1] * color.green * scale,
        default_irradiance[2] * color.blue * scale,
    ];
    lit
}

/// Bevy's `DefaultPlugins` for an app without a window (offline renders, tests, servers): no
/// primary window, no exit when there is none, and no windowing event loop (the `window`
/// feature's winit needs a display). Drive it with `app.update()` and render into images.
pub fn headless_plugins() -> bevy::app::PluginGroupBuilder {
    let plugins = DefaultPlugins.set(WindowPlugin {
        primary_window: None,
        exit_condition: bevy::window::ExitCondition::DontExit,
        ..default()
    });
    #[cfg(feature = "window")]
    let plugins = plugins.disable::<bevy::winit::WinitPlugin>();
    plugins
}

/// An sRGB image of `width` x `height` a camera can render into and the CPU can read back
/// (for headless apps: give it to the camera as `RenderTarget::Image`).
pub fn readable_target(images: &mut Assets<Image>, width: u32, height: u32) -> Handle<Image> {
    use bevy::render::render_resource::{TextureFormat, TextureUsages};
    let mut image = Image::new_target_texture(width, height, TextureFormat::Rgba8UnormSrgb, None);
    image.texture_descriptor.usage |= TextureUsages::COPY_SRC;
    images.add(image)
}

/// Reads `image` back every frame into `sink`: the latest frame's RGBA8 rows, top to bottom.
pub fn read_back_into(
    commands: &mut Commands,
    image: Handle<Image>,
    sink: std::sync::Arc<std::sync::Mutex<Option<Vec<u8>>>>,
) {
    use bevy::render::gpu_readback::{Readback, ReadbackComplete};
    commands
        .spawn(Readback::texture(image))
        .observe(move |event: On<ReadbackComplete>| {
            if let Ok(mut pixels) = sink.lock() {
                *pixels = Some(event.data.clone());
            }
        });
}

/// Bevy's view as cumulo's camera matrices.
pub fn camera_matrices(view: &bevy::render::view::ExtractedView) -> cumulo::view::CameraMatrices {
    let view_from_world = view.world_from_view.to_matrix().inverse();
    cumulo::view::CameraMatrices {
        view_from_world: cumulo_mat4(view_from_world),
        clip_from_view: cumulo_mat4(view.clip_from_view),
    }
}

/// A Bevy matrix as cumulo's (the same glam type, another version of the crate).
pub fn cumulo_mat4(m: Mat4) -> cumulo::glam::Mat4 {
    cumulo::glam::Mat4::from_cols_array(&m.to_cols_array())
}

/// cumulo's matrix as Bevy's.
pub fn bevy_mat4(m: cumulo::glam::Mat4) -> Mat4 {
    Mat4::from_cols_array(&m.to_cols_array())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An app with the system that lights each camera's clouds, a directional light shining
    /// from `toward_sun` at `illuminance` lux, and `clouds`, after one update.
    fn lit_app(clouds: CumuloClouds, toward_sun: Vec3, illuminance: f32) -> App {
        let mut app = App::new();
        app.add_plugins((MinimalPlugins, bevy::transform::TransformPlugin));
        app.add_systems(PostUpdate, frame_clouds.after(TransformSystems::Propagate));
        app.world_mut().spawn((
            DirectionalLight {
                illuminance,
                ..default()
            },
            Transform::default().looking_to(-toward_sun, Vec3::Y),
        ));
        app.world_mut().spawn(clouds);
        app.update();
        app
    }

    /// The frame's settings: its sun's direction from the volume, and its irradiance.
    fn frame_sun(app: &mut App) -> (cumulo::Settings, Vec3) {
        let world = app.world_mut();
        let frame = world
            .query::<&CloudFrame>()
            .single(world)
            .expect("one camera's frame")
            .clone();
        let settings = frame.settings;
        let sun = Vec3::from(settings.sun.position) - Vec3::from(settings.volume.position);
        (settings, sun.normalize())
    }

    /// The default (`CumuloClouds::new`): cumulo's sun follows the scene's directional light,
    /// where it points, when it turns and how bright it is; with `follow_light` off the
    /// settings are drawn as they are.
    #[test]
    fn the_sun_follows_the_directional_light_by_default() {
        let settings = cumulo::presets::preset("cumulus-physical").expect("preset");
        let own_sun =
            (Vec3::from(settings.sun.position) - Vec3::from(settings.volume.position)).normalize();
        let toward_sun = Vec3::new(-0.6, 0.3, 0.2).normalize();
        assert!(
            own_sun.dot(toward_sun) < 0.9,
            "the test's light must differ from the preset's sun"
        );
        let clouds = CumuloClouds::new(settings.clone());
        assert!(clouds.follow_light, "following the light is the default");
        let mut app = lit_app(clouds.clone(), toward_sun, 50_000.0);
        let (lit, sun) = frame_sun(&mut app);
        assert!(
            sun.distance(toward_sun) < 1e-4,
            "the sun at {sun}, the light from {toward_sun}"
        );
        assert!(
            !lit.daylight.enabled,
            "the light, not the calendar, places the sun"
        );
        let default = cumulo::settings::PhysicalSettings::default().sun_irradiance;
        for (got, full) in lit.physical.sun_irradiance.iter().zip(default) {
            assert!(
                (got - 0.5 * full).abs() < 1e-3 * full,
                "50000 lux is half the default: {got}"
            );
        }
        // The light turns; the sun follows.
        let turned = Vec3::new(0.5, 0.6, -0.4).normalize();
        let world = app.world_mut();
        let mut light = world.query_filtered::<&mut Transform, With<DirectionalLight>>();
        *light.single_mut(world).expect("the light") =
            Transform::default().looking_to(-turned, Vec3::Y);
        app.update();
        let (_, sun) = frame_sun(&mut app);
        assert!(
            sun.distance(turned) < 1e-4,
            "after the turn the sun at {sun}, the light from {turned}"
        );
        // Off: the settings' own sun.
        let mut fixed = clouds;
        fixed.follow_light = false;
        let mut app = lit_app(fixed, toward_sun, 50_000.0);
        let (drawn, sun) = frame_sun(&mut app);
        assert!(
            drawn == settings,
            "with follow_light off the settings are drawn unchanged"
        );
        assert!(sun.distance(own_sun) < 1e-6);
    }
}
