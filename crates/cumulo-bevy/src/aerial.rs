//! cumulo's air on Bevy's meshes: its aerial perspective (docs/SKY.md, "The atmosphere").
//!
//! Where a camera's clouds have `[atmosphere]` with `aerial_perspective` on, the plugin copies
//! that camera's aerial perspective volume (`cumulo::Renderer::aerial_perspective`, built by
//! `prepare_view` for the camera, after the frame's shadow maps, so with its light shafts)
//! into [`CloudAerialPerspective`]'s image before the opaque pass. A [`CloudShadowMaterial`]
//! (crate::CloudShadowMaterial) then sees its lit colour through the same air as the clouds:
//! `colour · T + S · exposure`, the air's transmittance `T` and light `S` between the eye and
//! the fragment, `S` in cumulo's physical units scaled by the clouds' `physical.exposure`, the
//! exposed units cumulo draws its clouds into the view in.
//!
//! Your own material can do the same: `import cumulo_bevy::cumulo_aerial::cumulo_aerial_perspective;`
//! (cumulo's `cumulo::atmosphere::AERIAL_WGSL`), with [`CloudAerialPerspective::image`] bound
//! as a filterable `texture_3d<f32>` and its sampler.

use bevy::asset::RenderAssetUsages;
use bevy::image::ImageSampler;
use bevy::prelude::*;
use bevy::render::extract_resource::ExtractResource;
use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat};

use crate::CloudFrame;
use crate::shadow::CloudShadowMaterial;

/// The meshes' aerial perspective volume: a copy of cumulo's (`rgba16float`, 32 slices of
/// distance; the air's light toward the eye and its transmittance) made each frame from
/// [`CloudAerialPerspective::source`]'s clouds.
#[derive(Resource, Clone, ExtractResource)]
#[extract_app(bevy::render::RenderApp)]
pub struct CloudAerialPerspective {
    /// The volume (`texture_3d<f32>`, filterable; sampled linearly).
    pub image: Handle<Image>,
    /// Its columns and rows (`cumulo::passes::atmosphere::aerial_columns` of the source's
    /// settings and target).
    pub columns: (u32, u32),
    /// The atmosphere's kilometres per world unit.
    pub km_per_unit: f32,
    /// The clouds' exposure (`physical.exposure`): the air's light is scaled by it.
    pub exposure: f32,
    /// The camera whose view it is; `None` where no camera has clouds with the atmosphere and
    /// its aerial perspective on.
    pub source: Option<Entity>,
}

impl FromWorld for CloudAerialPerspective {
    fn from_world(world: &mut World) -> Self {
        let columns = (AERIAL_SLICES, AERIAL_SLICES);
        let image = world
            .resource_mut::<Assets<Image>>()
            .add(clear_air(columns));
        Self {
            image,
            columns,
            km_per_unit: 0.0,
            exposure: 1.0,
            source: None,
        }
    }
}

/// The volume's slices (`cumulo::passes::atmosphere::AERIAL_SIZE`).
const AERIAL_SLICES: u32 = cumulo::passes::atmosphere::AERIAL_SIZE;

/// A volume of `columns` and 32 slices of no air: no light, transmittance 1.
fn clear_air(columns: (u32, u32)) -> Image {
    // Half floats: 0, 0, 0, 1.
    let texel = [0, 0, 0, 0, 0, 0, 0x00, 0x3c];
    let mut image = Image::new_fill(
        Extent3d {
            width: columns.0,
            height: columns.1,
            depth_or_array_layers: AERIAL_SLICES,
        },
        TextureDimension::D3,
        &texel,
        TextureFormat::Rgba16Float,
        RenderAssetUsages::RENDER_WORLD,
    );
    image.sampler = ImageSampler::linear();
    image
}

/// Picks the camera whose air the meshes are seen through (the first with clouds whose
/// atmosphere and aerial perspective are on: lowest `Camera::order`, then the first spawned),
/// sizes the volume for its target, and brings every [`CloudShadowMaterial`] up to date.
pub(crate) fn update_aerial_perspective(
    mut air: ResMut<CloudAerialPerspective>,
    mut images: ResMut<Assets<Image>>,
    mut materials: ResMut<Assets<CloudShadowMaterial>>,
    cameras: Query<(Entity, &CloudFrame, Option<&Camera>)>,
) {
    let source = cameras
        .iter()
        .filter(|(_, frame, camera)| {
            let atmosphere = &frame.settings.atmosphere;
            atmosphere.enabled
                && atmosphere.aerial_perspective
                && camera.is_none_or(|camera| camera.is_active)
        })
        .min_by_key(|(entity, _, camera)| (camera.map_or(0, |camera| camera.order), *entity));
    let (entity, columns, km_per_unit, exposure) = match source {
        Some((entity, frame, camera)) => {
            let size = camera
                .and_then(Camera::physical_target_size)
                .map_or((1, 1), |size| (size.x.max(1), size.y.max(1)));
            let atmosphere = &frame.settings.atmosphere;
            let columns = cumulo::passes::atmosphere::aerial_columns(atmosphere, size, 2048);
            (
                Some(entity),
                columns,
                atmosphere.meters_per_unit * 1e-3,
                frame.settings.physical.exposure,
            )
        }
        None => (None, air.columns, 0.0, 1.0),
    };
    if columns != air.columns {
        if let Err(error) = images.insert(air.image.id(), clear_air(columns)) {
            error!("cumulo: the aerial perspective volume was not resized: {error}");
        } else {
            air.columns = columns;
        }
    }
    if air.source != entity {
        air.source = entity;
    }
    if air.km_per_unit != km_per_unit {
        air.km_per_unit = km_per_unit;
    }
    if air.exposure != exposure {
        air.exposure = exposure;
    }
    let active = if entity.is_some() { 1.0 } else { 0.0 };
    let params = Vec4::new(km_per_unit, active, exposure, 0.0);
    let image = air.image.clone();
    let stale: Vec<_> = materials
        .iter()
        .filter(|(_, material)| !material.extension.sees_air(&image, params))
        .map(|(id, _)| id)
        .collect();
    for id in stale {
        if let Some(mut material) = materials.get_mut(id) {
            material.extension.set_air(image.clone(), params);
        }
    }
}
