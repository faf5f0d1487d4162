//! The images of one view, the third of the frame's three owners: the front-to-back
//! accumulation, physical lighting's radiance image, temporal reuse's history and its state,
//! and the scene distance. They are sized to the view's target (or to `render_scale`'s
//! smaller image) and belong to the view, never to a cloud.

use glam::Vec3;

use crate::cloud_resources::uniform_buffer;
use crate::gpu::{texture_2d, texture_bytes};
use crate::history::{self, FrameHistory, TemporalState};
use crate::passes::atmosphere::AtmosphereTables;
use crate::passes::scene_depth::{self, SceneDistanceImage};
use crate::passes::temporal::{Temporal, HISTORY_FORMAT};
use crate::passes::{ACCUMULATION_FORMAT, CLOUD_DEPTH_FORMAT};
use crate::pipelines::{Pipelines, RADIANCE_FORMAT};
use crate::view::{CameraMatrices, FrameInputs};

/// The smaller image's size for a target of `width` x `height` at `scale`
/// (`performance.render_scale`).
pub fn scaled_size(width: u32, height: u32, scale: f32) -> (u32, u32) {
    let side = |n: u32| ((n as f32 * scale).ceil() as u32).clamp(1, n.max(1));
    (side(width), side(height))
}

/// A view's images, its temporal state, and the uniforms of the passes that draw the view as a
/// whole (the background, the resolve, the upsample, the scene depth).
pub(crate) struct ViewTargets {
    /// The uniforms of the view's own passes: the camera, the target, the background's sky and
    /// sun (the cloud's settings where one cloud is drawn).
    pub(crate) uniforms: wgpu::Buffer,
    /// `uniforms` with the placeholder scene distance.
    pub(crate) frame_group: wgpu::BindGroup,
    /// The uniforms of the resolve, which draws the history image.
    pub(crate) history_uniforms: wgpu::Buffer,
    /// The front-to-back image, made for the first frame that needs it.
    pub(crate) accumulation: Option<Accumulation>,
    /// Physical lighting's smaller image, made for the first frame that needs it.
    pub(crate) radiance: Option<RadianceImage>,
    /// This frame's smaller image's size, where `render_scale` or temporal reuse makes one.
    pub(crate) scaled: Option<(u32, u32)>,
    /// Temporal reuse: what it remembers between frames, this frame's use of the history, its
    /// images and the resolve's uniforms.
    pub(crate) temporal: TemporalState,
    pub(crate) reuse: Option<FrameHistory>,
    pub(crate) history: Option<HistoryImages>,
    pub(crate) resolve_uniforms: wgpu::Buffer,
    /// The scene distance image of the last frame that had a scene depth.
    pub(crate) scene_distance: Option<SceneDistanceImage>,
    /// Whether this frame's cloud passes read `scene_distance`.
    pub(crate) scene_depth_on: bool,
    /// The atmosphere's tables, seen from this view's eye (`passes/atmosphere.rs`).
    pub(crate) atmosphere: AtmosphereTables,
    /// The eye the atmosphere's sky was last seen from (a preparation ahead of a frame keeps
    /// it).
    pub(crate) atmosphere_eye: Vec3,
    /// Whether the aerial perspective volume has been built for a view yet, and whether this
    /// frame's `prepare_view` built it for its camera.
    pub(crate) aerial_built: bool,
    pub(crate) aerial_prepared: bool,
}

impl ViewTargets {
    /// A view with no images yet: each is made by the first frame that needs it.
    pub(crate) fn new(device: &wgpu::Device, pipelines: &Pipelines) -> Self {
        let uniforms = uniform_buffer(device, "View::uniforms");
        Self {
            frame_group: scene_depth::frame_bind_group(
                device,
                &pipelines.frame_layout,
                &uniforms,
                &pipelines.placeholder_distance,
            ),
            uniforms,
            history_uniforms: uniform_buffer(device, "View::history_uniforms"),
            accumulation: None,
            radiance: None,
            scaled: None,
            temporal: TemporalState::default(),
            reuse: None,
            history: None,
            resolve_uniforms: Temporal::uniform_buffer(device),
            scene_distance: None,
            scene_depth_on: false,
            atmosphere: AtmosphereTables::new(device, &pipelines.atmosphere),
            atmosphere_eye: Vec3::ZERO,
            aerial_built: false,
            aerial_prepared: false,
        }
    }

    /// Decides this frame's image sizes for `frame`'s target: the smaller image of
    /// `render_scale` (at full size too where `always_image`: a sky's physical clouds, blended
    /// in linear radiance), and with `phases > 1` the history images (made anew, and the history
    /// forgotten, where their size changed) and the jittered layer.
    pub(crate) fn begin_frame(
        &mut self,
        device: &wgpu::Device,
        frame: &FrameInputs<'_>,
        render_scale: f32,
        phases: u32,
        cloud_centre: Vec3,
        always_image: bool,
    ) {
        let size = (frame.target.width, frame.target.height);
        let scaled = scaled_size(size.0, size.1, render_scale);
        self.scaled = (scaled != size || always_image).then_some(scaled);
        self.reuse = None;
        if phases > 1 {
            let layer = history::layer_size(scaled, history::block_side(phases));
            if self
                .history
                .as_ref()
                .map(|images| (images.size, images.layer_size))
                != Some((scaled, layer))
            {
                // New images hold no earlier frame.
                self.history = Some(HistoryImages::new(device, scaled, layer));
                self.temporal.reset();
            }
            self.reuse = Some(self.temporal.begin_frame(
                &frame.camera,
                frame.time,
                scaled,
                phases,
                frame.scene_depth.is_some(),
                cloud_centre,
            ));
            self.scaled = Some(layer);
        } else {
            // Reuse switched off: its images are freed.
            self.history = None;
        }
    }

    /// Makes this frame's history the next frame's, and remembers its camera.
    pub(crate) fn end_frame(&mut self, camera: &CameraMatrices, phases: u32, scene_depth: bool) {
        if let (Some(images), Some(_)) = (&mut self.history, self.reuse) {
            images.swap();
            self.temporal
                .end_frame(camera, images.size, phases, scene_depth);
        }
    }

    /// The history images, where this frame reuses them.
    pub(crate) fn reused_history(&self) -> Option<&HistoryImages> {
        self.history.as_ref().filter(|_| self.reuse.is_some())
    }

    /// Temporal reuse's cloud depth image, where this frame reuses the history.
    pub(crate) fn cloud_depth(&self) -> Option<&wgpu::TextureView> {
        self.reused_history().map(|images| &images.cloud_depth)
    }

    /// The accumulation image of `size`, made anew where its size changed.
    pub(crate) fn ensure_accumulation(
        &mut self,
        device: &wgpu::Device,
        pipelines: &Pipelines,
        size: (u32, u32),
    ) {
        if self.accumulation.as_ref().map(|a| a.size) != Some(size) {
            self.accumulation = Some(Accumulation::new(device, pipelines, size.0, size.1));
        }
    }

    /// The radiance image of `size`, made anew where its size changed.
    pub(crate) fn ensure_radiance(&mut self, device: &wgpu::Device, size: (u32, u32)) {
        if self.radiance.as_ref().map(|r| r.size) != Some(size) {
            self.radiance = Some(RadianceImage::new(device, size));
        }
    }

    /// Bytes of GPU memory of the view's images.
    pub(crate) fn gpu_bytes(&self) -> u64 {
        let mut bytes = self.atmosphere.gpu_bytes();
        if let Some(a) = &self.accumulation {
            bytes += texture_bytes(&a.image) + texture_bytes(&a.snapshot);
        }
        if let Some(image) = &self.radiance {
            bytes += texture_bytes(image.view.texture());
        }
        if let Some(images) = &self.history {
            bytes += images.gpu_bytes();
        }
        if let Some(image) = &self.scene_distance {
            bytes += texture_bytes(image.view.texture());
        }
        bytes
    }
}

/// Physical lighting's radiance image (linear, premultiplied), where `render_scale` or temporal
/// reuse draws the march into an image smaller than the target.
pub(crate) struct RadianceImage {
    pub(crate) size: (u32, u32),
    pub(crate) view: wgpu::TextureView,
}

impl RadianceImage {
    fn new(device: &wgpu::Device, size: (u32, u32)) -> Self {
        let view = texture_2d(
            device,
            "Physical::radiance",
            size,
            RADIANCE_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .create_view(&Default::default());
        Self { size, view }
    }
}

/// The front-to-back accumulation image of `performance.early_termination` and the snapshot
/// of its opacity that each batch reads, sized to the target.
pub(crate) struct Accumulation {
    pub(crate) size: (u32, u32),
    pub(crate) image: wgpu::Texture,
    pub(crate) image_view: wgpu::TextureView,
    pub(crate) snapshot: wgpu::Texture,
    pub(crate) snapshot_view: wgpu::TextureView,
    pub(crate) snapshot_inputs: wgpu::BindGroup,
    pub(crate) composite_inputs: wgpu::BindGroup,
}

impl Accumulation {
    fn new(device: &wgpu::Device, pipelines: &Pipelines, width: u32, height: u32) -> Self {
        let texture = |label, usage| {
            texture_2d(
                device,
                label,
                (width, height),
                ACCUMULATION_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | usage,
            )
        };
        let image = texture("Accumulation::image", wgpu::TextureUsages::COPY_SRC);
        let snapshot = texture("Accumulation::snapshot", wgpu::TextureUsages::COPY_DST);
        let image_view = image.create_view(&Default::default());
        let snapshot_view = snapshot.create_view(&Default::default());
        Self {
            size: (width, height),
            snapshot_inputs: pipelines.cloud.bind_snapshot(device, &snapshot_view),
            composite_inputs: pipelines.composite.bind(device, &image_view),
            image,
            image_view,
            snapshot,
            snapshot_view,
        }
    }
}

/// The images of temporal reuse: the layer's cloud depth and the two history images, each
/// written by one frame and read by the next.
pub(crate) struct HistoryImages {
    /// The history images' size (the target's, or `render_scale`'s).
    pub size: (u32, u32),
    /// The layer's size.
    pub layer_size: (u32, u32),
    /// The layer's cloud depth (`passes::CLOUD_DEPTH_FORMAT`).
    pub cloud_depth: wgpu::TextureView,
    images: [wgpu::TextureView; 2],
    /// The image the last frame wrote.
    latest: usize,
}

impl HistoryImages {
    /// Bytes of GPU memory of the history images and the cloud depth.
    pub fn gpu_bytes(&self) -> u64 {
        [&self.cloud_depth, &self.images[0], &self.images[1]]
            .into_iter()
            .map(|view| texture_bytes(view.texture()))
            .sum()
    }

    /// History images of `size` and a cloud depth of `layer_size`.
    pub fn new(device: &wgpu::Device, size: (u32, u32), layer_size: (u32, u32)) -> Self {
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        let image = |label| {
            texture_2d(device, label, size, HISTORY_FORMAT, usage).create_view(&Default::default())
        };
        Self {
            size,
            layer_size,
            cloud_depth: texture_2d(
                device,
                "Temporal::cloud_depth",
                layer_size,
                CLOUD_DEPTH_FORMAT,
                usage,
            )
            .create_view(&Default::default()),
            images: [image("Temporal::history_a"), image("Temporal::history_b")],
            latest: 0,
        }
    }

    /// The history the last frame wrote.
    pub fn previous(&self) -> &wgpu::TextureView {
        &self.images[self.latest]
    }

    /// The history this frame writes.
    pub fn next(&self) -> &wgpu::TextureView {
        &self.images[1 - self.latest]
    }

    /// Makes this frame's history the one the next frame reads.
    pub fn swap(&mut self) {
        self.latest = 1 - self.latest;
    }
}

/// The GPU memory, in bytes, that the clouds' images beyond the target cost at a target of
/// `width` x `height`: the smaller image of `render_scale` (paper lighting: its accumulation
/// and opacity snapshot; physical: its layer), and with temporal reuse the layer, its cloud
/// depth and the two history images; every image 8 bytes a pixel (`Rgba16Float`). Paper
/// lighting's full-size accumulation of `early_termination` (without either) is not counted.
pub fn extra_image_bytes(
    width: u32,
    height: u32,
    render_scale: f32,
    temporal_phases: u32,
    physical: bool,
) -> u64 {
    let pixels = |(w, h): (u32, u32)| u64::from(w) * u64::from(h);
    let scaled = scaled_size(width, height, render_scale);
    let layer_images = if physical { 1 } else { 2 };
    if temporal_phases > 1 {
        let layer = history::layer_size(scaled, history::block_side(temporal_phases));
        8 * (2 * pixels(scaled) + (layer_images + 1) * pixels(layer))
    } else if scaled != (width, height) {
        8 * layer_images * pixels(scaled)
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extra_memory_counts_every_image() {
        let (w, h) = (1920u64, 1080u64);
        // Render scale alone: paper's accumulation and snapshot, physical's layer.
        assert_eq!(
            extra_image_bytes(1920, 1080, 0.5, 1, false),
            8 * 2 * (w / 2) * (h / 2)
        );
        assert_eq!(
            extra_image_bytes(1920, 1080, 0.5, 1, true),
            8 * (w / 2) * (h / 2)
        );
        assert_eq!(extra_image_bytes(1920, 1080, 1.0, 1, true), 0);
        // Temporal reuse: two histories at full size, the layer's images and its depth.
        let layer = (w / 2) * (h / 2);
        assert_eq!(
            extra_image_bytes(1920, 1080, 1.0, 4, false),
            8 * (2 * w * h + 3 * layer)
        );
        assert_eq!(
            extra_image_bytes(1920, 1080, 1.0, 16, true),
            8 * (2 * w * h + 2 * (w / 4) * (h / 4))
        );
    }
}
