//! Cloud shadows on Bevy's meshes.
//!
//! [`CloudShadowMaterial`] is a `StandardMaterial` with [`CloudShadowExtension`]: its
//! directional light is scaled by the clouds' transmittance toward the sun, read from cumulo's
//! shadow map of the same frame (`cumulo::shadow`, docs/INTEGRATION.md), and, where the clouds
//! have `[atmosphere]`, its lit colour is seen through cumulo's air (module [`crate::aerial`]). The plugin copies the
//! map of the first camera with clouds (lowest `Camera::order`, then the first spawned) into
//! [`CloudShadowMap`]'s image before the opaque pass and keeps every such material's binding
//! and matrix current.
//!
//! Bevy applies the factor where it applies its own shadows: the light needs
//! `shadow_maps_enabled`, the mesh must receive shadows, and the forward renderer draws it
//! (the deferred renderer would drop it).
//!
//! Your own material can read the same lookup: `import
//! cumulo_bevy::cumulo_shadow::cumulo_cloud_transmittance;` in its WESL, and bind
//! [`CloudShadowMap::image`] (`texture_2d<f32>`, unfilterable) and
//! [`CloudShadowMap::map_from_world`].

use bevy::asset::{RenderAssetUsages, uuid_handle};
use bevy::pbr::{ExtendedMaterial, MaterialExtension};
use bevy::prelude::*;
use bevy::render::extract_resource::ExtractResource;
use bevy::render::render_resource::{AsBindGroup, Extent3d, TextureDimension, TextureFormat};
use bevy::shader::ShaderRef;

use crate::{CloudFrame, bevy_mat4};

/// cumulo's shadow lookup (`cumulo::shadow::WGSL`) as a WESL module,
/// `cumulo_bevy::cumulo_shadow`.
pub const CUMULO_SHADOW_SHADER: Handle<Shader> =
    uuid_handle!("6f1c3b2e-8a41-4d7e-9c55-2b7e0f4a9d13");
/// cumulo's aerial perspective lookup (`cumulo::atmosphere::AERIAL_WGSL`) as a WESL module,
/// `cumulo_bevy::cumulo_aerial`.
pub const CUMULO_AERIAL_SHADER: Handle<Shader> =
    uuid_handle!("0d4e8f6a-3b27-4c91-a5e2-7f18c6d09b34");
/// The fragment shader of [`CloudShadowExtension`].
pub const CLOUD_SHADOW_MATERIAL_SHADER: Handle<Shader> =
    uuid_handle!("a3d95e70-1f62-4b8c-8e07-5c4f2d9b7a61");

/// A `StandardMaterial` shadowed by the clouds.
pub type CloudShadowMaterial = ExtendedMaterial<StandardMaterial, CloudShadowExtension>;

/// The extension of [`CloudShadowMaterial`]. Make it with `CloudShadowExtension::default()`:
/// the plugin binds the shadow map and sets its matrix each frame.
#[derive(Asset, AsBindGroup, Reflect, Debug, Clone)]
pub struct CloudShadowExtension {
    #[uniform(100)]
    map_from_world: Mat4,
    /// How much of the clouds' shadow applies, 0 to 1 (1, the default: all of it, as the
    /// light through the cloud says).
    #[uniform(100)]
    pub strength: f32,
    #[uniform(100)]
    active: f32,
    /// cumulo's air (module [`crate::aerial`]): kilometres per world unit, 1 where the plugin
    /// gave it a volume, the clouds' exposure.
    #[uniform(100)]
    air: Vec4,
    #[texture(101, sample_type = "float", filterable = false)]
    map: Handle<Image>,
    #[texture(102, dimension = "3d")]
    #[sampler(103)]
    air_volume: Handle<Image>,
}

impl Default for CloudShadowExtension {
    fn default() -> Self {
        Self {
            map_from_world: Mat4::ZERO,
            strength: 1.0,
            active: 0.0,
            air: Vec4::ZERO,
            map: Handle::default(),
            air_volume: Handle::default(),
        }
    }
}

impl CloudShadowExtension {
    /// Whether the plugin gave it a shadow map (a camera with clouds and shadows exists).
    pub fn is_active(&self) -> bool {
        self.active > 0.0
    }

    /// Whether the plugin gave it cumulo's air (a camera with clouds, the atmosphere and its
    /// aerial perspective on exists).
    pub fn sees_the_air(&self) -> bool {
        self.air.y > 0.0
    }

    pub(crate) fn sees_air(&self, volume: &Handle<Image>, params: Vec4) -> bool {
        &self.air_volume == volume && self.air == params
    }

    pub(crate) fn set_air(&mut self, volume: Handle<Image>, params: Vec4) {
        self.air_volume = volume;
        self.air = params;
    }

    /// The same material with `strength`.
    pub fn with_strength(mut self, strength: f32) -> Self {
        self.strength = strength;
        self
    }
}

impl MaterialExtension for CloudShadowExtension {
    fn fragment_shader() -> ShaderRef {
        ShaderRef::Handle(CLOUD_SHADOW_MATERIAL_SHADER)
    }
}

/// The meshes' cloud shadow map: a copy of cumulo's (`rgba32float` columns toward the sun)
/// made each frame from [`CloudShadowMap::source`]'s clouds.
#[derive(Resource, Clone, ExtractResource)]
#[extract_app(bevy::render::RenderApp)]
pub struct CloudShadowMap {
    /// The map (`texture_2d<f32>`, unfilterable: read it with `textureLoad`).
    pub image: Handle<Image>,
    /// World to map space (`cumulo::shadow::map_from_world` of the source's settings; for a
    /// cloudscape `cumulo::sky_shadow::map_from_world` of its settings and eye).
    pub map_from_world: Mat4,
    /// The camera whose clouds cast it; `None` where no camera has clouds with shadows.
    pub source: Option<Entity>,
    /// The map's size in texels, a side.
    pub resolution: u32,
}

impl FromWorld for CloudShadowMap {
    fn from_world(world: &mut World) -> Self {
        let image = world.resource_mut::<Assets<Image>>().add(blank_map(1));
        Self {
            image,
            map_from_world: Mat4::ZERO,
            source: None,
            resolution: 1,
        }
    }
}

/// A map of `resolution`² columns with no cloud in them (transmittance 1 everywhere).
fn blank_map(resolution: u32) -> Image {
    Image::new_fill(
        Extent3d {
            width: resolution,
            height: resolution,
            depth_or_array_layers: 1,
        },
        TextureDimension::D2,
        &[0; 16],
        TextureFormat::Rgba32Float,
        RenderAssetUsages::RENDER_WORLD,
    )
}

/// Registers the three shaders.
pub(crate) fn load_shaders(app: &mut App) {
    let mut shaders = app.world_mut().resource_mut::<Assets<Shader>>();
    let lookup = Shader::from_wesl(
        cumulo::shadow::WGSL,
        "embedded://cumulo_bevy/cumulo_shadow.wesl",
    );
    let aerial = Shader::from_wesl(
        cumulo::atmosphere::AERIAL_WGSL,
        "embedded://cumulo_bevy/cumulo_aerial.wesl",
    );
    let material = Shader::from_wesl(
        include_str!("cloud_shadow_material.wesl"),
        "embedded://cumulo_bevy/cloud_shadow_material.wesl",
    );
    for (handle, shader) in [
        (CUMULO_SHADOW_SHADER, lookup),
        (CUMULO_AERIAL_SHADER, aerial),
        (CLOUD_SHADOW_MATERIAL_SHADER, material),
    ] {
        if let Err(error) = shaders.insert(handle.id(), shader) {
            error!("cumulo: a shader was not registered: {error}");
        }
    }
}

/// Picks the camera that casts the meshes' shadows, sizes the map for it, and brings every
/// [`CloudShadowMaterial`] up to date (only those that changed are touched).
pub(crate) fn update_cloud_shadow(
    mut map: ResMut<CloudShadowMap>,
    mut images: ResMut<Assets<Image>>,
    mut materials: ResMut<Assets<CloudShadowMaterial>>,
    cameras: Query<(
        Entity,
        &CloudFrame,
        Option<&Camera>,
        Option<&GlobalTransform>,
    )>,
) {
    let source = cameras
        .iter()
        .filter(|(_, frame, camera, _)| {
            frame.settings.shadows.enabled && camera.is_none_or(|camera| camera.is_active)
        })
        .min_by_key(|(entity, _, camera, _)| (camera.map_or(0, |camera| camera.order), *entity));
    let (source, map_from_world, resolution) = match source {
        // A sky's map follows the camera's eye (snapped to its texels).
        Some((entity, frame, _, transform)) if frame.settings.field.enabled => {
            let eye = transform.map_or(Vec3::ZERO, GlobalTransform::translation);
            let eye = cumulo::glam::Vec3::from_array(eye.to_array());
            (
                Some(entity),
                bevy_mat4(cumulo::sky_shadow::map_from_world(&frame.settings, eye)),
                frame.settings.field.shadow_resolution.max(1),
            )
        }
        Some((entity, frame, _, _)) => (
            Some(entity),
            bevy_mat4(cumulo::shadow::map_from_world(&frame.settings)),
            frame.settings.shadows.resolution.max(1),
        ),
        None => (None, Mat4::ZERO, map.resolution),
    };
    if resolution != map.resolution {
        if let Err(error) = images.insert(map.image.id(), blank_map(resolution)) {
            error!("cumulo: the cloud shadow map was not resized: {error}");
        } else {
            map.resolution = resolution;
        }
    }
    if map.source != source {
        map.source = source;
    }
    if map.map_from_world != map_from_world {
        map.map_from_world = map_from_world;
    }
    let active = if source.is_some() { 1.0 } else { 0.0 };
    let image = map.image.clone();
    let stale: Vec<_> = materials
        .iter()
        .filter(|(_, material)| {
            let extension = &material.extension;
            extension.map != image
                || extension.map_from_world != map_from_world
                || extension.active != active
        })
        .map(|(id, _)| id)
        .collect();
    for id in stale {
        if let Some(mut material) = materials.get_mut(id) {
            material.extension.map = image.clone();
            material.extension.map_from_world = map_from_world;
            material.extension.active = active;
        }
    }
}
