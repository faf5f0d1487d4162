//! The app's demo world (`--scene valley`, `[terrain]`): what a host does with cumulo, in the
//! order docs/INTEGRATION.md gives. Per frame: `Renderer::prepare` (voxelization, grids and
//! this frame's cloud shadow map), the terrain with its own depth buffer, shadowed by the
//! clouds, then `Renderer::render_frame` with that depth, cumulo's sky drawn behind the
//! terrain.

pub mod terrain;

use cumulo::{
    Background, Camera, CameraMatrices, DepthEncoding, FrameInputs, Renderer, SceneDepth,
};
use cumulo::{Settings, Target};
use glam::Vec3;

use terrain::{Terrain, DEPTH_FORMAT};

/// The terrain (where the settings turn it on) and its depth buffer, sized to the target.
pub struct World {
    format: wgpu::TextureFormat,
    terrain: Option<Terrain>,
    depth: Option<(wgpu::Texture, wgpu::TextureView)>,
}

impl World {
    /// The world of `settings` for targets of `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat, settings: &Settings) -> Self {
        let mut world = Self {
            format,
            terrain: None,
            depth: None,
        };
        world.set_settings(device, settings);
        world
    }

    /// Rebuilds the terrain where its settings changed.
    pub fn set_settings(&mut self, device: &wgpu::Device, settings: &Settings) {
        let wanted = settings.terrain.enabled.then_some(&settings.terrain);
        match (wanted, &self.terrain) {
            (None, _) => self.terrain = None,
            (Some(t), Some(current)) if current.settings() == t => {}
            (Some(t), _) => self.terrain = Some(Terrain::new(device, self.format, t)),
        }
    }

    /// Records one frame into `target`: without a terrain, the renderer's own frame; with one,
    /// the terrain and then the clouds over it.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        renderer: &mut Renderer,
        target: &Target<'_>,
        camera: &Camera,
        time: f32,
    ) -> Result<(), cumulo::Error> {
        let Some(terrain) = &self.terrain else {
            renderer.render(device, queue, encoder, target, camera, time)?;
            return Ok(());
        };
        camera.check()?;
        let size = (target.width, target.height);
        if self.depth.as_ref().map(|(t, _)| (t.width(), t.height())) != Some(size) {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("World::depth"),
                size: wgpu::Extent3d {
                    width: size.0,
                    height: size.1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            self.depth = Some((texture, view));
        }
        let Some((depth, depth_view)) = &self.depth else {
            return Ok(());
        };
        let matrices =
            CameraMatrices::from_camera(camera, target.width as f32 / target.height as f32);
        // The clouds this view draws prepared first, so that the terrain reads this frame's
        // shadow map (a sky's depends on the view).
        renderer.prepare_view(
            device,
            queue,
            encoder,
            &matrices,
            (target.width, target.height),
            time,
        )?;
        terrain.draw(
            device,
            queue,
            encoder,
            target.view,
            depth_view,
            &matrices,
            renderer.effective_settings(),
            (renderer.cloud_shadow(), renderer.aerial_perspective()),
        );
        renderer.render_frame(
            device,
            queue,
            encoder,
            &FrameInputs {
                target: *target,
                camera: matrices,
                time,
                scene_depth: Some(SceneDepth {
                    texture: depth,
                    encoding: DepthEncoding::Projected,
                }),
                background: Background::Sky,
            },
        )?;
        Ok(())
    }
}

/// The camera of the valley's flight at `s` in [0, 1]: along the valley toward the cloud, from
/// two units over the ground, climbing into the cloud's box as it passes under its center and
/// out above it, looking ahead.
pub fn flight(settings: &Settings, s: f32) -> Camera {
    let mut camera = Camera::from(&settings.camera);
    let center = Vec3::from(settings.volume.position);
    let extent = settings.volume.bounds_max[2] - settings.volume.bounds_min[2];
    let z = center.z - 1.25 * extent + 2.0 * extent * s;
    let low = terrain::height_at(&settings.terrain, center.x, z) + 2.0;
    let high = center.y + settings.volume.bounds_max[1] + 4.0;
    let t = ((s - 0.1) / 0.9).clamp(0.0, 1.0);
    let climb = t * t * (3.0 - 2.0 * t);
    camera.position = Vec3::new(center.x, low.max(low + (high - low) * climb), z);
    camera.target = camera.position + Vec3::new(0.0, -0.1 * climb, 1.0) * 10.0;
    camera
}
