//! The render world: one `cumulo::Renderer` per camera, prepared before the opaque pass (its
//! shadow map copied for the meshes' materials) and drawn after it.

use std::collections::HashMap;

use bevy::core_pipeline::core_3d::{main_opaque_pass_3d, main_transparent_pass_3d};
use bevy::core_pipeline::prepass::ViewPrepassTextures;
use bevy::core_pipeline::schedule::Core3d;
use bevy::prelude::*;
use bevy::render::render_asset::RenderAssets;
use bevy::render::renderer::{RenderContext, RenderQueue, ViewQuery};
use bevy::render::sync_world::MainEntity;
use bevy::render::texture::GpuImage;
use bevy::render::view::{ExtractedView, ViewTarget};
use bevy::render::{Render, RenderApp, RenderSystems};

use crate::{CloudAerialPerspective, CloudFrame, CloudShadowMap, camera_matrices};

pub(crate) fn build(app: &mut App) {
    let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
        return;
    };
    render_app
        .init_resource::<CloudRenderers>()
        .add_systems(Render, forget_cameras.in_set(RenderSystems::Cleanup))
        .add_systems(
            Core3d,
            (
                prepare_clouds.before(main_opaque_pass_3d),
                draw_clouds
                    .after(main_opaque_pass_3d)
                    .before(main_transparent_pass_3d),
            ),
        );
}

/// One camera's renderer, for its target format, and what it was last given.
struct CameraClouds {
    renderer: cumulo::Renderer,
    format: wgpu::TextureFormat,
    settings: cumulo::Settings,
    /// The last error, logged once.
    error: Option<String>,
    /// Prepared this frame, so its clouds are drawn.
    prepared: bool,
}

impl CameraClouds {
    /// Logs `message` unless it is the error logged last.
    fn report(&mut self, what: &str, message: String) {
        if self.error.as_ref() != Some(&message) {
            error!("cumulo: {what}: {message}");
            self.error = Some(message);
        }
    }
}

/// Every camera's renderer (render world).
#[derive(Resource, Default)]
pub struct CloudRenderers {
    cameras: HashMap<Entity, CameraClouds>,
    /// Errors of cameras whose renderer could not be made, logged once.
    refused: HashMap<Entity, String>,
}

impl CloudRenderers {
    /// The renderer of a camera (render-world entity), for tests and tools.
    pub fn renderer(&self, camera: Entity) -> Option<&cumulo::Renderer> {
        self.cameras.get(&camera).map(|c| &c.renderer)
    }

    /// Cameras drawn with clouds in the last frame.
    pub fn cameras(&self) -> impl Iterator<Item = Entity> + '_ {
        self.cameras.keys().copied()
    }

    /// The renderer of `entity` for targets of `format` with `settings`, made or updated.
    fn camera(
        &mut self,
        entity: Entity,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        format: wgpu::TextureFormat,
        settings: &cumulo::Settings,
    ) -> Option<&mut CameraClouds> {
        let fresh = !matches!(self.cameras.get(&entity), Some(camera) if camera.format == format);
        if fresh {
            match cumulo::Renderer::new(device, queue, format, settings) {
                Ok(renderer) => {
                    self.refused.remove(&entity);
                    self.cameras.insert(
                        entity,
                        CameraClouds {
                            renderer,
                            format,
                            settings: settings.clone(),
                            error: None,
                            prepared: false,
                        },
                    );
                }
                Err(error) => {
                    let message = error.to_string();
                    if self.refused.get(&entity) != Some(&message) {
                        error!("cumulo: the clouds of camera {entity} cannot be drawn: {message}");
                        self.refused.insert(entity, message);
                    }
                    self.cameras.remove(&entity);
                    return None;
                }
            }
        }
        let camera = self.cameras.get_mut(&entity)?;
        if &camera.settings != settings {
            match camera.renderer.set_settings(device, queue, settings) {
                Ok(()) => camera.error = None,
                Err(error) => camera.report(
                    "the new settings were refused, the old ones kept",
                    error.to_string(),
                ),
            }
            camera.settings = settings.clone();
        }
        Some(camera)
    }
}

/// Frees the renderers of cameras that drew no clouds this frame.
fn forget_cameras(mut renderers: ResMut<CloudRenderers>) {
    renderers
        .cameras
        .retain(|_, camera| std::mem::take(&mut camera.prepared));
}

/// Before the opaque pass: the camera's renderer made or updated, its voxelization, grids,
/// shadow map and aerial perspective recorded, and, for the camera that casts the meshes'
/// cloud shadows, the shadow map copied into [`CloudShadowMap`]'s image (for the camera whose
/// air they are seen through, the volume into [`CloudAerialPerspective`]'s).
#[allow(clippy::type_complexity)]
fn prepare_clouds(
    view: ViewQuery<(&ViewTarget, &ExtractedView, &CloudFrame, &MainEntity)>,
    queue: Res<RenderQueue>,
    shadow_map: Option<Res<CloudShadowMap>>,
    air: Option<Res<CloudAerialPerspective>>,
    images: Res<RenderAssets<GpuImage>>,
    mut renderers: ResMut<CloudRenderers>,
    mut ctx: RenderContext,
) {
    let entity = view.entity();
    let (target, extracted, frame, main_entity) = view.into_inner();
    let device = ctx.render_device().wgpu_device().clone();
    let queue: &wgpu::Queue = &queue;
    let format = target.main_texture_format();
    let Some(camera) = renderers.camera(entity, &device, queue, format, &frame.settings) else {
        return;
    };
    camera.prepared = true;
    let encoder = ctx.command_encoder();
    // A sky's clouds are chosen by the view: prepared for it, its shadow map this frame's.
    let size = target.main_texture().size();
    let prepared = camera.renderer.prepare_view(
        &device,
        queue,
        encoder,
        &camera_matrices(extracted),
        (size.width, size.height),
        frame.time,
    );
    if let Err(error) = prepared {
        camera.report("the clouds were not prepared", error.to_string());
        return;
    }
    // The camera whose air the meshes are seen through: its aerial perspective volume.
    let volume = air
        .filter(|air| air.source == Some(main_entity.id()))
        .and_then(|air| images.get(air.image.id()))
        .zip(camera.renderer.aerial_perspective());
    if let Some((image, source)) = volume {
        // Remade at a new size in the main world; until then it keeps the last volume.
        if source.texture.size() == image.texture.size()
            && source.texture.format() == image.texture.format()
        {
            encoder.copy_texture_to_texture(
                source.texture.as_image_copy(),
                image.texture.as_image_copy(),
                source.texture.size(),
            );
        }
    }
    let Some(shadow_map) = shadow_map else {
        return;
    };
    if shadow_map.source != Some(main_entity.id()) {
        return;
    }
    let (Some(source), Some(image)) = (
        camera.renderer.cloud_shadow(),
        images.get(shadow_map.image.id()),
    ) else {
        return;
    };
    if source.texture.size() != image.texture.size()
        || source.texture.format() != image.texture.format()
    {
        // The image is remade at the new resolution in the main world; until then it keeps
        // the last map.
        return;
    }
    encoder.copy_texture_to_texture(
        source.texture.as_image_copy(),
        image.texture.as_image_copy(),
        source.texture.size(),
    );
}

/// The clouds pass of one camera: after the opaque pass, into its view target, with its depth
/// prepass as the scene depth.
#[allow(clippy::type_complexity)]
fn draw_clouds(
    view: ViewQuery<(
        &ViewTarget,
        &ExtractedView,
        &CloudFrame,
        Option<&ViewPrepassTextures>,
    )>,
    queue: Res<RenderQueue>,
    mut renderers: ResMut<CloudRenderers>,
    mut ctx: RenderContext,
) {
    let entity = view.entity();
    let (target, extracted, frame, prepass) = view.into_inner();
    let device = ctx.render_device().wgpu_device().clone();
    let queue: &wgpu::Queue = &queue;
    let Some(camera) = renderers.cameras.get_mut(&entity) else {
        return;
    };
    if camera.format != target.main_texture_format() {
        return;
    }
    let size = target.main_texture().size();
    let depth_texture = prepass
        .and_then(|textures| textures.depth.as_ref())
        .map(|depth| &depth.texture.texture);
    let scene_depth = depth_texture
        .filter(|texture| texture.size() == size && texture.sample_count() == 1)
        .map(|texture| cumulo::view::SceneDepth {
            texture,
            encoding: cumulo::view::DepthEncoding::Projected,
        });
    let inputs = cumulo::view::FrameInputs {
        target: cumulo::Target {
            view: target.main_texture_view(),
            width: size.width,
            height: size.height,
        },
        camera: camera_matrices(extracted),
        time: frame.time,
        scene_depth,
        background: cumulo::view::Background::Keep,
    };
    let encoder = ctx.command_encoder();
    if let Err(error) = camera
        .renderer
        .render_frame(&device, queue, encoder, &inputs)
    {
        camera.report("a frame was not drawn", error.to_string());
    }
}
