//! The renderer: the frame and its public API. A frame is a short list of stages over the
//! clouds it draws (SPEC.md §1-§4; [`Renderer::render_frame`] lists them): a single cloud is a
//! sky of one cloud, drawn by the same stages. What a frame draws with has three owners, each
//! in its own module: the shared pipelines (`pipelines.rs`), the clouds' resources in a pool
//! (`cloud_resources.rs`) and the view's images and history (`targets.rs`); which clouds a sky
//! draws is chosen on the CPU (`cloudscape.rs`); the checks of what the device and the inputs
//! allow are in `limits.rs`.

use std::sync::Arc;

use glam::Vec3;

use crate::atmosphere::AtmosphereUniforms;
use crate::billboard_order::{self, CloudKeys, Run};
use crate::cloud_light::{CloudLight, Neighbour};
use crate::cloud_resources::{in_turn, span_of, CloudPool, CloudResources, SINGLE_CLOUD};
use crate::cloudscape::{Cloudscape, CloudscapeStats};
use crate::daylight;
use crate::error::Error;
use crate::gpu::{self, color_attachment, present, srgb_to_linear};
use crate::history::{self, FrameHistory};
use crate::limits::{check_frame_inputs, check_target_and_time};
use crate::march_order::MAX_JOINT;
use crate::march_order::{self, MarchCloud, Viewpoint};
use crate::noise::NoiseVolume;
use crate::passes::cloud::Blending;
use crate::passes::debug::DebugView;
use crate::passes::physical::MarchGroups;
use crate::passes::physical::{JointAtlas, JointMember, JointMembers, JOINT_ATLAS_RESOLUTION};
use crate::passes::physical_photons;
use crate::passes::scene_depth::{self, SceneDistanceImage};
use crate::passes::temporal::{ResolveInputs, TemporalUniforms};
use crate::passes::voxels::VoxelViewOptions;
use crate::pipelines::Pipelines;
use crate::plan::{estimated_fragments_for, plan, FramePlan};
use crate::scene::{Camera, LightCamera, Sphere};
use crate::settings::{Lighting, PerformanceSettings, Settings};
use crate::shadow::CloudShadow;
use crate::sky_shadow::{
    plan_splats, Receiver, ShadowCloud, SkyShadowMap, SplatBuffer, SplatPlan, SunSquare,
};
use crate::targets::ViewTargets;
use crate::timing::{self, GpuTimer, PassTimings, Span, CLOUDS};
use crate::uniforms::FrameUniforms;
use crate::view::{AlphaMode, Background, CameraMatrices, FrameInputs};

pub use crate::limits::{check_limits, check_target_size};
pub use crate::pipelines::SUPPORTED_TARGET_FORMATS;
pub use crate::view::Target;

/// Renders clouds into a target it is handed: the one cloud of its settings, or the sky of
/// their `[field]`. One per target format and view; create it once, then call
/// [`Renderer::render`] every frame.
pub struct Renderer {
    /// The settings as the caller set them.
    requested: Settings,
    /// `requested` with `[daylight]` applied (`daylight::apply`).
    effective: Settings,
    /// The settings of this frame's background (the sky's colours, the sun's disc, the tone
    /// map): `effective`, or for a sky the same sun seen from the eye.
    drawn: Settings,
    /// The pipelines, shared with every renderer of the same target format.
    pipelines: Arc<Pipelines>,
    output_srgb: bool,
    /// Whether the target keeps linear HDR values (`Rgba16Float`).
    output_hdr: bool,
    /// The clouds' resources: the one cloud's slot, or a sky's pool.
    pool: CloudPool,
    /// The light a sky's clouds scatter onto each other (physical lighting's photons), one
    /// record a slot of the pool.
    cloud_light: CloudLight,
    /// This frame's clouds, far to near.
    drawn_clouds: Vec<DrawnCloud>,
    /// Paper lighting's billboards of every drawn cloud, back to front across clouds.
    billboard_runs: Vec<Run>,
    /// Physical lighting's marches, back to front (`march_order.rs`): each of one drawn cloud
    /// (indices into `drawn_clouds`) or of clouds whose boxes meet, marched jointly.
    marches: Vec<Vec<usize>>,
    /// The uniforms of this frame's joint marches, in the order of `marches` (grown, kept).
    joint_uniforms: Vec<wgpu::Buffer>,
    /// The atlases each joint march copies its members' grids into (made for the largest grid
    /// a joint march has had, kept).
    joint_atlas: Option<JointAtlas>,
    /// The slots of this frame's clouds out of view that cast shadows into it: prepared, not
    /// drawn.
    casters: Vec<usize>,
    /// The frame's shadows: the splats onto the clouds' entry images and the sky's map
    /// (`sky_shadow.rs`), their instances, and the sky's shadow map where `shadows.enabled`.
    splat_plan: SplatPlan,
    splats: Option<SplatBuffer>,
    sky_shadow: Option<SkyShadowMap>,
    /// The view's images and temporal history.
    view: ViewTargets,
    /// This frame's background.
    background: Background,
    /// The time (its bits) and the clouds' slots of a frame that [`Renderer::prepare`] or
    /// [`Renderer::prepare_view`] recorded and no frame drew yet.
    prepared: Option<(u32, Vec<usize>)>,
    /// Per-pass GPU timestamps, where the device has them.
    timer: Option<GpuTimer>,
    /// Where `field.enabled`: the sky whose clouds the frames draw instead of the one cloud.
    cloudscape: Option<Box<Cloudscape>>,
    /// What this frame's selection of the sky counted.
    sky_stats: Option<CloudscapeStats>,
    /// Frames recorded.
    frame: u64,
    /// Voxelizations and physical extinction grids recorded since the last frame ended.
    voxelized_since_frame: u32,
    grids_since_frame: u32,
    lighting_since_frame: u32,
    /// Frames whose physical grids were planned ([`Renderer::grids_due`]).
    grid_frames: u64,
}

/// One stage of the clouds' preparation (a pass of each cloud's), recorded for every cloud in
/// turn: the cloud, the pipelines, the encoder, the timer and the cloud's part of the stage's
/// timed entry.
type CloudStage = fn(
    &mut CloudResources,
    &Pipelines,
    &mut wgpu::CommandEncoder,
    Option<&mut GpuTimer>,
    Option<Span>,
);

/// A cloud this frame draws: its slot of the pool, the target pixels its box covers (`None`:
/// all), and its centre.
#[derive(Clone, Copy, Debug)]
struct DrawnCloud {
    slot: usize,
    rect: Option<[u32; 4]>,
    centre: Vec3,
}

/// One cloud the last frame prepared ([`Renderer::prepared_clouds`]).
#[derive(Clone, Copy, Debug)]
pub struct PreparedCloud<'a> {
    /// Its volume (`rgba8unorm`, with its mips; SPEC.md §1) as the last voxelization left it.
    pub volume: &'a wgpu::Texture,
    /// Physical lighting's extinction grid (`r16float` σt per world unit, x fastest), or
    /// `None` in paper lighting.
    pub density: Option<&'a wgpu::Texture>,
    /// Physical lighting's lighting grids (`rgba16float`, the sun's `resolution³` then the
    /// sky's, stacked along z; physical_light.wgsl), or `None` in paper lighting.
    pub lighting: Option<&'a wgpu::Texture>,
    /// The cloud's box in world units.
    pub bounds_min: Vec3,
    /// The cloud's box in world units.
    pub bounds_max: Vec3,
    /// Whether the frame drew it (else it only cast shadows into the view).
    pub drawn: bool,
    /// The settings it is drawn with: the sky's, moved to the cloud, sized for its level of
    /// detail, with its billboards (`cloudscape::cloud_settings`).
    pub settings: &'a Settings,
}

/// What the uniforms of one frame's passes are made from.
struct UniformContext<'a> {
    frame: &'a FrameInputs<'a>,
    output_srgb: bool,
    output_hdr: bool,
    /// The smaller image's size, where the clouds are drawn into one.
    scaled: Option<(u32, u32)>,
    reuse: Option<FrameHistory>,
    history_size: Option<(u32, u32)>,
    /// Whether physical lighting's march is jittered frame to frame.
    march_jitter: bool,
}

impl UniformContext<'_> {
    /// The uniforms of the passes drawing `settings` into the target.
    fn full(&self, settings: &Settings, plan: &FramePlan) -> FrameUniforms {
        let frame = self.frame;
        let mut uniforms =
            FrameUniforms::with_matrices(settings, &frame.camera, frame.time, self.output_srgb);
        uniforms.physical_flags[3] = u32::from(self.output_hdr);
        uniforms.set_viewport(frame.target.width, frame.target.height);
        uniforms.scene_flags = [
            u32::from(frame.scene_depth.is_some()),
            u32::from(frame.camera.is_orthographic()),
            match frame.background {
                Background::Sky => 0,
                Background::Keep => 1,
                Background::Transparent(AlphaMode::Premultiplied) => 2,
                Background::Transparent(AlphaMode::Straight) => 3,
            },
            u32::from(frame.camera.is_reverse_z()),
        ];
        uniforms.apply(plan);
        uniforms
    }

    /// The uniforms of an image the clouds are drawn into before the upsample: its own size,
    /// full-resolution pixels per pixel, and for physical lighting a transparent layer of
    /// linear radiance.
    fn image(
        &self,
        settings: &Settings,
        plan: &FramePlan,
        full: &FrameUniforms,
        camera: &CameraMatrices,
        (width, height): (u32, u32),
    ) -> FrameUniforms {
        let mut image =
            FrameUniforms::with_matrices(settings, camera, self.frame.time, self.output_srgb);
        image.scene_flags = full.scene_flags;
        image.apply(plan);
        image.set_viewport(width, height);
        image.camera_near[1] = self.frame.target.width as f32 / width as f32;
        if settings.lighting == Lighting::Physical {
            image.scene_flags[2] = 2;
            image.physical_flags[3] = 1;
        }
        image
    }

    /// The uniforms of the passes drawing `settings` into the smaller image, where there is
    /// one: with temporal reuse, the camera jittered onto this frame's phase, its pixels offset
    /// to it.
    fn layer(
        &self,
        settings: &Settings,
        plan: &FramePlan,
        full: &FrameUniforms,
    ) -> Option<FrameUniforms> {
        let size = self.scaled?;
        let camera = &self.frame.camera;
        let (Some(reuse), Some(history)) = (self.reuse, self.history_size) else {
            return Some(self.image(settings, plan, full, camera, size));
        };
        let jittered = history::jittered(camera, history, reuse.side, reuse.offset);
        let mut layer = self.image(settings, plan, full, &jittered, size);
        let per_history_pixel = self.frame.target.width as f32 / history.0 as f32;
        let k = reuse.side as f32;
        layer.camera_near[1] = per_history_pixel * k;
        layer.camera_near[2] = per_history_pixel * (reuse.offset.0 as f32 + 0.5 - 0.5 * k);
        layer.camera_near[3] = per_history_pixel * (reuse.offset.1 as f32 + 0.5 - 0.5 * k);
        // The golden ratio's fraction spreads the frames' jitter evenly over [0, 1).
        let seed = (reuse.age as f64 * 0.618_033_988_749_895).fract() as f32;
        layer.temporal = [f32::from(u8::from(self.march_jitter)), seed, 0.0, 0.0];
        Some(layer)
    }
}

/// The settings of a sky's background (the view's uniforms: the sky's colours, the sun's disc,
/// the tone map): the drawn settings (`effective`) with the sun in its direction from the
/// volume, but seen from `eye` and as far from it as the settings put it from their camera (so
/// the disc is the size they give it).
/// The frame's cloud shadow map ([`Renderer::cloud_shadow`]): for a sky (`sky`), the sky's map
/// around the eye; else the one cloud's.
fn frame_shadow<'a>(
    sky: bool,
    sky_shadow: Option<&'a SkyShadowMap>,
    pool: &'a CloudPool,
) -> Option<CloudShadow<'a>> {
    if sky {
        let map = sky_shadow?;
        return Some(CloudShadow {
            texture: &map.map,
            view: &map.map_view,
            map_from_world: map.square.map_from_world(),
        });
    }
    pool.slots().first()?.cloud.cloud_shadow()
}

fn background_settings(effective: &Settings, requested: &Settings, eye: Vec3) -> Settings {
    let sun = Vec3::from(effective.sun.position);
    let direction = (sun - Vec3::from(effective.volume.position)).normalize_or(Vec3::Y);
    let distance = sun.distance(Vec3::from(requested.camera.position)).max(1.0);
    let mut settings = effective.clone();
    settings.sun.position = (eye + direction * distance).into();
    settings
}

/// `rect` (target pixels) in the pixels of an image of `image` over a target of `target`,
/// grown by a pixel on each side for the filters.
fn scale_rect(rect: [u32; 4], target: (u32, u32), image: (u32, u32)) -> [u32; 4] {
    let [x, y, width, height] = rect;
    let (sx, sy) = (
        image.0 as f32 / target.0 as f32,
        image.1 as f32 / target.1 as f32,
    );
    let x0 = ((x as f32 * sx).floor() as u32).saturating_sub(1);
    let y0 = ((y as f32 * sy).floor() as u32).saturating_sub(1);
    let x1 = (((x + width) as f32 * sx).ceil() as u32 + 1).min(image.0);
    let y1 = (((y + height) as f32 * sy).ceil() as u32 + 1).min(image.1);
    [
        x0,
        y0,
        x1.saturating_sub(x0).max(1),
        y1.saturating_sub(y0).max(1),
    ]
}

impl Renderer {
    /// Checks that an adapter can run every pass. Call before requesting the device: the
    /// voxelization writes storage buffers from fragment shaders and runs compute passes.
    pub fn check_adapter(adapter: &wgpu::Adapter) -> Result<(), Error> {
        crate::limits::check_adapter(adapter)
    }

    /// The limits to request a device with: the adapter's own, so the largest volumes, light
    /// maps and clouds it can hold are allowed; [`Renderer::new`] checks the settings against
    /// the device's limits and names the one a setting exceeds.
    pub fn required_limits(adapter: &wgpu::Adapter) -> wgpu::Limits {
        adapter.limits()
    }

    /// Creates the pipelines and the resources of `settings` for targets of `target_format`.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target_format: wgpu::TextureFormat,
        settings: &Settings,
    ) -> Result<Self, Error> {
        if !SUPPORTED_TARGET_FORMATS.contains(&target_format) {
            return Err(Error::UnsupportedTargetFormat(target_format));
        }
        settings.validate()?;
        settings.source.check_loaded(settings)?;
        check_limits(device, settings)?;
        let pipelines = Pipelines::new(device, target_format)?;
        Self::with_checked(device, queue, &pipelines, settings)
    }

    /// A renderer of `settings` drawing with `pipelines` ([`Pipelines::new`]), which it shares
    /// with every other renderer made with them: a host drawing several views of the same
    /// target format compiles the pipelines once.
    pub fn with_pipelines(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &Arc<Pipelines>,
        settings: &Settings,
    ) -> Result<Self, Error> {
        settings.validate()?;
        settings.source.check_loaded(settings)?;
        check_limits(device, settings)?;
        Self::with_checked(device, queue, pipelines, settings)
    }

    /// [`Renderer::with_pipelines`] for settings already checked.
    fn with_checked(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &Arc<Pipelines>,
        settings: &Settings,
    ) -> Result<Self, Error> {
        let target_format = pipelines.target_format;
        let cloudscape = match settings.field.enabled {
            true => Some(Box::new(Cloudscape::checked(settings)?)),
            false => None,
        };
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let view = ViewTargets::new(device, pipelines);
        let mut pool = CloudPool::default();
        if cloudscape.is_none() {
            pool.assign(device, queue, pipelines, &[(SINGLE_CLOUD, 0, settings)], 0);
        }
        if let Some(Some(error)) = gpu::ready_now(scope.pop()) {
            return Err(Error::Unsupported {
                what: format!("creating the renderer's resources failed: {error}"),
            });
        }
        let effective = daylight::apply(settings);
        Ok(Self {
            requested: settings.clone(),
            drawn: effective.clone(),
            effective,
            cloud_light: CloudLight::new(device, &pipelines.physical_photons, 1),
            pipelines: Arc::clone(pipelines),
            output_srgb: target_format.is_srgb(),
            output_hdr: target_format == wgpu::TextureFormat::Rgba16Float,
            pool,
            drawn_clouds: Vec::new(),
            billboard_runs: Vec::new(),
            marches: Vec::new(),
            joint_uniforms: Vec::new(),
            joint_atlas: None,
            casters: Vec::new(),
            splat_plan: SplatPlan::default(),
            splats: None,
            sky_shadow: None,
            view,
            background: Background::Sky,
            prepared: None,
            timer: GpuTimer::new(device, queue),
            cloudscape,
            sky_stats: None,
            frame: 0,
            voxelized_since_frame: 0,
            grids_since_frame: 0,
            lighting_since_frame: 0,
            grid_frames: 0,
        })
    }

    /// The pipelines this renderer draws with, to share with another renderer of the same
    /// target format ([`Renderer::with_pipelines`]).
    pub fn pipelines(&self) -> &Arc<Pipelines> {
        &self.pipelines
    }

    /// The sky (`field.enabled`) and what its last frame drew, else `None`.
    pub fn cloudscape(&self) -> Option<&Cloudscape> {
        self.cloudscape.as_deref()
    }

    /// The settings being rendered, as they were set.
    pub fn settings(&self) -> &Settings {
        &self.requested
    }

    /// The settings as drawn: with `[daylight]` enabled, its sun and sky replace the settings'
    /// own (`daylight::apply`); a host lighting its scene by cumulo's sun reads them here.
    pub fn effective_settings(&self) -> &Settings {
        &self.effective
    }

    /// The cloud the views of one cloud show: the settings' one cloud, or the nearest cloud a
    /// sky's last frame drew (`None` before a sky drew any).
    fn focus(&self) -> Option<&CloudResources> {
        let slot = match &self.cloudscape {
            None => 0,
            Some(_) => self.drawn_clouds.last()?.slot,
        };
        self.pool.slots().get(slot).map(|s| &s.cloud)
    }

    /// The grids the last frame used for the cloud of [`Renderer::spheres`] (`performance`
    /// allows them; `plan.rs` decides).
    pub fn frame_plan(&self) -> FramePlan {
        self.focus().map(|cloud| cloud.plan).unwrap_or_default()
    }

    /// The cloud's spheres in world space, in draw order of the light pass: the settings' one
    /// cloud, or the nearest cloud a sky's last frame drew (none before it drew one).
    pub fn spheres(&self) -> &[Sphere] {
        self.focus().map_or(&[], |cloud| &cloud.spheres)
    }

    /// Replaces the settings. Resources are rebuilt only where a size or seed changed; on an
    /// error the previous settings stay in force.
    pub fn set_settings(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &Settings,
    ) -> Result<(), Error> {
        settings.validate()?;
        settings.source.check_loaded(settings)?;
        check_limits(device, settings)?;
        match (&mut self.cloudscape, settings.field.enabled) {
            (Some(sky), true) => sky.set_settings(settings)?,
            (sky, true) => {
                *sky = Some(Box::new(Cloudscape::checked(settings)?));
                self.pool.clear();
            }
            (sky, false) => {
                if sky.take().is_some() {
                    self.pool.clear();
                }
            }
        }
        // The last frame's clouds and shadows name slots that may be gone.
        self.casters.clear();
        self.splat_plan = SplatPlan::default();
        self.prepared = None;
        if *settings != self.requested {
            if !physical_photons::lights_alike(settings, &self.requested) {
                self.pool.forget_photons();
            }
            // The time of day alone relights the same clouds: the history stays, clamped.
            let mut same_clouds = settings.clone();
            same_clouds.daylight = self.requested.daylight.clone();
            if same_clouds == self.requested {
                self.view.temporal.relight();
            } else {
                self.view.temporal.reset();
            }
        }
        self.requested = settings.clone();
        self.effective = daylight::apply(settings);
        self.drawn = self.effective.clone();
        if self.cloudscape.is_none() {
            let wanted = [(SINGLE_CLOUD, 0, settings)];
            self.pool
                .assign(device, queue, &self.pipelines, &wanted, self.frame);
        }
        Ok(())
    }

    /// Records one frame at `time` seconds, seen by `camera`, into `target` over cumulo's sky.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target<'_>,
        camera: &Camera,
        time: f32,
    ) -> Result<(), Error> {
        check_frame_inputs(target, camera, time)?;
        self.render_frame(
            device,
            queue,
            encoder,
            &FrameInputs::new(*target, camera, time),
        )
    }

    /// Records one frame of `frame` (docs/INTEGRATION.md): the host's camera matrices, its
    /// scene depth if any, over the background it asks for. The frame's stages, over every
    /// cloud it draws (one, or a sky's):
    /// 1. select the clouds of this view (a plain value, `cloudscape.rs`) and give each its
    ///    slot of the pool;
    /// 2. the view's images: `render_scale`'s smaller image, temporal reuse's history;
    /// 3. each cloud's uniforms, grids plan and sorted billboards;
    /// 4. prepare every cloud: voxelize, highlight, mips (each over all clouds), then the
    ///    grids of physical lighting and the shadow maps;
    /// 5. the scene depth, once;
    /// 6. the background and every cloud: paper lighting's billboards (back to front over the
    ///    sky, or front to back into the accumulation image, cloud by cloud near to far),
    ///    physical lighting's march (over the target, or into the radiance image cloud by
    ///    cloud far to near, in linear premultiplied radiance);
    /// 7. the temporal resolve and the upsample or composite over the background, once.
    pub fn render_frame(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &FrameInputs<'_>,
    ) -> Result<(), Error> {
        let target = &frame.target;
        check_target_and_time(target, frame.time)?;
        frame.camera.check()?;
        if let Some(depth) = &frame.scene_depth {
            depth.check(target)?;
            self.pipelines
                .scene_depth
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .prepare(device, &self.pipelines.frame_layout, depth.encoding)?;
        }
        self.frame += 1;
        // 1. The clouds of this view.
        let size = (frame.target.width, frame.target.height);
        self.select_clouds(device, queue, &frame.camera, size, frame.time);
        // 2. The view's images.
        let mut performance = self.effective.performance;
        // A layer of straight alpha is divided by its coverage after the front-to-back sum.
        if frame.background == Background::Transparent(AlphaMode::Straight) {
            performance.early_termination = true;
        }
        let phases = performance.temporal_phases;
        let scene_depth = frame.scene_depth.is_some();
        let physical = self.effective.lighting == Lighting::Physical;
        let pivot = self.pivot(frame);
        // A sky's physical clouds are blended in linear radiance, tone-mapped once: through the
        // radiance image even at full size.
        let sky_radiance = physical && self.cloudscape.is_some();
        self.view.begin_frame(
            device,
            frame,
            performance.render_scale,
            phases,
            pivot,
            sky_radiance,
        );
        // Paper lighting's smaller image is the front-to-back accumulation.
        if self.view.scaled.is_some() {
            performance.early_termination = true;
        }
        self.background = frame.background;
        // A frame's timings start here, or where its preparation was recorded ahead of it.
        let prepared_ahead = self.prepared == Some((frame.time.to_bits(), self.prepared_slots()));
        if let (Some(timer), false) = (&mut self.timer, prepared_ahead) {
            timer.begin_frame();
        }
        // 3. Each cloud's uniforms and billboards; the atmosphere's tables and the clouds'
        //    ambient.
        self.write_uniforms(device, queue, frame, performance.early_termination);
        self.encode_atmosphere(queue, encoder, Some(frame.camera.position()));
        // 4. Prepare every cloud; then the aerial perspective and light shafts through their
        //    shadows (a `prepare_view` that built them for this camera leaves them).
        let aerial_prepared = std::mem::take(&mut self.view.aerial_prepared) && prepared_ahead;
        if !prepared_ahead {
            self.encode_preparation(queue, encoder, frame.time);
        }
        if !aerial_prepared {
            self.encode_aerial(device, queue, encoder, size);
        }
        self.prepared = None;
        // 5. The scene depth.
        self.encode_scene_depth(device, encoder, frame);
        // 6 and 7. The background, the clouds, the resolve and the upsample.
        if physical {
            self.encode_physical(device, encoder, target);
        } else {
            self.encode_paper(device, encoder, target, &performance, frame.time);
        }
        self.view.end_frame(&frame.camera, phases, scene_depth);
        if let Some(timer) = &mut self.timer {
            timer.end_frame(encoder);
        }
        // Since the last frame: its own and those of a `prepare_view` before it.
        let voxelized = std::mem::take(&mut self.voxelized_since_frame);
        let grids = std::mem::take(&mut self.grids_since_frame);
        let lighting_grids = std::mem::take(&mut self.lighting_since_frame);
        if let Some((sky, mut stats)) = self.cloudscape.as_mut().zip(self.sky_stats) {
            stats.voxelized = voxelized;
            stats.grids = grids;
            stats.lighting_grids = lighting_grids;
            stats.slots = self.pool.slots().len() as u32;
            sky.set_stats(stats);
        }
        Ok(())
    }

    /// The clouds this frame draws, far to near, each in its slot of the pool: the settings'
    /// one cloud, or the clouds of the sky that the view sees (`Cloudscape::select`).
    fn select_clouds(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        camera: &CameraMatrices,
        size: (u32, u32),
        time: f32,
    ) {
        let Some(sky) = &self.cloudscape else {
            self.drawn_clouds = vec![self.single_cloud()];
            self.casters.clear();
            self.splat_plan = SplatPlan::default();
            self.sky_shadow = None;
            return;
        };
        let selection = sky.select(camera, size, time);
        // A sky frees the slots of clouds long out of view (before this frame's slots are
        // taken, so that they stay valid until the next frame); the one cloud keeps its slot.
        self.pool.free_unused(self.frame);
        let wanted: Vec<_> = selection
            .clouds
            .iter()
            .chain(&selection.casters)
            .map(|c| (c.cloud.id, c.lod, &c.settings))
            .collect();
        let mut slots = self
            .pool
            .assign(device, queue, &self.pipelines, &wanted, self.frame);
        self.cloud_light.hold(
            device,
            &self.pipelines.physical_photons,
            self.pool.slots().len(),
        );
        self.casters = slots.split_off(selection.clouds.len());
        self.drawn_clouds = selection
            .clouds
            .iter()
            .zip(slots)
            .map(|(cloud, slot)| DrawnCloud {
                slot,
                rect: Some(cloud.rect),
                centre: cloud.cloud.centre,
            })
            .collect();
        self.drawn = background_settings(&self.effective, &self.requested, camera.position());
        self.sky_stats = Some(selection.stats);
        self.plan_shadows(device, queue, camera.position());
    }

    /// A sky's shadows this frame (`sky_shadow.rs`): the splats of every prepared cloud's
    /// columns onto the drawn clouds' entry images (where `field.shade_each_other`) and onto
    /// the sky's shadow map around `eye` (where `shadows.enabled`), written for the GPU.
    fn plan_shadows(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, eye: Vec3) {
        let settings = &self.effective;
        let slots = self.pool.slots();
        let cloud = |slot: usize, drawn: bool| {
            let settings = &slots[slot].cloud.settings;
            ShadowCloud {
                slot,
                square: SunSquare::of_cloud(settings),
                centre: Vec3::from(settings.volume.position),
                drawn,
            }
        };
        let clouds: Vec<ShadowCloud> = self
            .drawn_clouds
            .iter()
            .map(|d| cloud(d.slot, true))
            .chain(self.casters.iter().map(|&slot| cloud(slot, false)))
            .filter(|c| slots[c.slot].cloud.sized.shadow.is_some())
            .collect();
        let resolution = settings.field.shadow_resolution;
        if !settings.shadows.enabled {
            self.sky_shadow = None;
        } else if self.sky_shadow.as_ref().map(SkyShadowMap::resolution) != Some(resolution) {
            self.sky_shadow = Some(SkyShadowMap::new(device, &self.pipelines, resolution));
        }
        if let Some(sky) = &mut self.sky_shadow {
            sky.square = SunSquare::sky(settings, eye);
            queue.write_buffer(
                &sky.half_width,
                0,
                bytemuck::cast_slice(&[sky.square.half_width, 0.0, 0.0, 0.0]),
            );
        }
        self.splat_plan = plan_splats(
            &clouds,
            settings.field.shade_each_other,
            self.sky_shadow.as_ref().map(|sky| &sky.square),
        );
        let instances = &self.splat_plan.instances;
        self.splats
            .get_or_insert_with(|| SplatBuffer::new(device, instances.len()))
            .upload(device, queue, instances);
    }

    /// The frame's shadows: each receiver's splats added up in its image (cleared first), then
    /// the sky's sum resolved into its map. With `clouds_read`, only the clouds of those slots
    /// receive theirs: physical lighting reads a cloud's image only when it makes the cloud's
    /// lighting grid, so the others keep their last (paper lighting reads every drawn cloud's
    /// every frame).
    fn encode_shadows(&self, encoder: &mut wgpu::CommandEncoder, clouds_read: Option<&[usize]>) {
        let (Some(splats), Some(_)) = (&self.splats, &self.cloudscape) else {
            return;
        };
        let slots = self.pool.slots();
        for (receiver, runs) in &self.splat_plan.receivers {
            if let (Receiver::Cloud(slot), Some(read)) = (receiver, clouds_read) {
                if !read.contains(slot) {
                    continue;
                }
            }
            let view = match receiver {
                Receiver::Cloud(slot) => match slots.get(*slot) {
                    Some(s) => &s.cloud.sized.entry_view,
                    None => continue,
                },
                Receiver::Sky => match &self.sky_shadow {
                    Some(sky) => &sky.sum,
                    None => continue,
                },
            };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("ShadowSplat::pass"),
                color_attachments: &[color_attachment(view, Some(wgpu::Color::TRANSPARENT))],
                ..Default::default()
            });
            for &(caster, instance) in runs {
                if let Some(map) = slots
                    .get(caster)
                    .and_then(|s| s.cloud.sized.shadow.as_ref())
                {
                    self.pipelines.shadow_splat.splat(
                        &mut pass,
                        &map.columns,
                        &splats.buffer,
                        instance,
                    );
                }
            }
        }
        if let Some(sky) = &self.sky_shadow {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("ShadowSplat::resolve"),
                timestamp_writes: None,
            });
            self.pipelines
                .shadow_splat
                .resolve(&mut pass, &sky.summed_group, sky.resolution());
        }
    }

    /// The settings' one cloud (without `[field]`), in slot 0 and over the whole target.
    fn single_cloud(&self) -> DrawnCloud {
        DrawnCloud {
            slot: 0,
            rect: None,
            centre: Vec3::from(self.effective.volume.position),
        }
    }

    /// The point temporal reuse measures a camera's move against: the nearest drawn cloud's
    /// centre, or a point ahead of the eye where none is drawn.
    fn pivot(&self, frame: &FrameInputs<'_>) -> Vec3 {
        self.drawn_clouds.last().map_or_else(
            || frame.camera.position() + frame.camera.forward() * 100.0,
            |cloud| cloud.centre,
        )
    }

    /// The atmosphere's values for the eye at `eye` (or the last frame's, for a preparation
    /// ahead of its frame) and this frame's sun and clouds, its tables and the clouds' ambient
    /// where the air, the sun, the eye's or the clouds' altitude changed
    /// (`passes/atmosphere.rs`), and that ambient copied into every prepared cloud's uniforms.
    fn encode_atmosphere(
        &mut self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        eye: Option<Vec3>,
    ) {
        let eye = eye.unwrap_or(self.view.atmosphere_eye);
        self.view.atmosphere_eye = eye;
        let lit = &self.effective;
        let sun = -LightCamera::new(lit).direction;
        let disc = &self.drawn.sun;
        let distance = Vec3::from(disc.position).distance(eye).max(1e-3);
        let radius = if disc.visible {
            (disc.inner_radius / distance).atan()
        } else {
            0.0
        };
        // The clouds' ambient is seen from their mean height.
        let slots = self.prepared_slots();
        let clouds_y = if slots.is_empty() {
            lit.volume.position[1]
        } else {
            let height = |&slot: &usize| self.pool.slots()[slot].cloud.settings.volume.position[1];
            slots.iter().map(height).sum::<f32>() / slots.len() as f32
        };
        let air = &self.drawn.atmosphere;
        let values = AtmosphereUniforms::new(air, [eye.y, clouds_y], sun, radius);
        let due = self.view.atmosphere.update(queue, values);
        let timestamps = due
            .any()
            .then(|| {
                self.timer
                    .as_mut()?
                    .compute_pass(timing::ATMOSPHERE, Span::Whole)
            })
            .flatten();
        self.view
            .atmosphere
            .encode(encoder, &self.pipelines.atmosphere, due, timestamps);
        if air.enabled && self.effective.lighting == Lighting::Physical {
            for &slot in &slots {
                let cloud = &self.pool.slots()[slot].cloud;
                for uniforms in [&cloud.uniforms, &cloud.layer_uniforms] {
                    self.view.atmosphere.copy_ambient(encoder, uniforms);
                }
            }
        }
    }

    /// The aerial perspective volume for the view's camera (its frame uniforms) and a target
    /// of `size` pixels, after the frame's shadow maps: its light shafts read the sky's (or the
    /// cloud's) this frame. Says whether it built it (the atmosphere and its aerial perspective
    /// or light shafts on).
    fn encode_aerial(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        size: (u32, u32),
    ) -> bool {
        let air = &self.drawn.atmosphere;
        if !(air.enabled && (air.aerial_perspective || air.light_shafts)) {
            return false;
        }
        let limit = device.limits().max_texture_dimension_3d;
        let columns = crate::passes::atmosphere::aerial_columns(air, size, limit);
        // `Renderer::cloud_shadow`, from the fields the volume's pass does not borrow.
        let shadow = air
            .light_shafts
            .then(|| {
                let sky = self.sky_shadow.as_ref();
                frame_shadow(self.cloudscape.is_some(), sky, &self.pool)
            })
            .flatten()
            .map(|shadow| (shadow.view, shadow.map_from_world));
        let timestamps = self
            .timer
            .as_mut()
            .and_then(|t| t.compute_pass(timing::AERIAL, Span::Whole));
        self.view.atmosphere.encode_aerial(
            device,
            queue,
            encoder,
            &self.pipelines.atmosphere,
            &self.view.frame_group,
            columns,
            shadow,
            timestamps,
        );
        self.view.aerial_built = true;
        true
    }

    /// This frame's uniforms: the view's (its background's settings), then each drawn cloud's,
    /// its grids plan and its billboards sorted for the camera.
    fn write_uniforms(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &FrameInputs<'_>,
        front_to_back: bool,
    ) {
        let target = &frame.target;
        for drawn in &self.drawn_clouds {
            let cloud = &mut self.pool.slots_mut()[drawn.slot].cloud;
            let fragments =
                estimated_fragments_for(&cloud.spheres, &frame.camera, target.width, target.height);
            cloud.plan = plan(&cloud.settings, fragments);
            cloud.upload_sorted_spheres(device, queue, &frame.camera, front_to_back);
        }
        // Paper lighting's billboards, in one order across the clouds (physical lighting
        // marches instead).
        self.billboard_runs.clear();
        if self.effective.lighting == Lighting::Paper {
            let slots = self.pool.slots();
            let keys: Vec<CloudKeys> = self
                .drawn_clouds
                .iter()
                .map(|drawn| CloudKeys {
                    keys: &slots[drawn.slot].cloud.back_to_front_keys,
                    rect: drawn.rect,
                })
                .collect();
            self.billboard_runs = billboard_order::back_to_front(&keys);
        } else {
            self.plan_marches(device, queue, &frame.camera);
        }
        let context = UniformContext {
            frame,
            output_srgb: self.output_srgb,
            output_hdr: self.output_hdr,
            scaled: self.view.scaled,
            reuse: self.view.reuse,
            history_size: self.view.history.as_ref().map(|images| images.size),
            march_jitter: self.effective.lighting == Lighting::Physical
                && self.effective.performance.march_jitter,
        };
        // One cloud: the view's uniforms are the cloud's own (the same plan), so its frame is
        // what a frame of that cloud alone always was.
        let view_plan = match (&self.cloudscape, self.drawn_clouds.first()) {
            (None, Some(drawn)) => self.pool.slots()[drawn.slot].cloud.plan,
            _ => FramePlan::default(),
        };
        let view = context.full(&self.drawn, &view_plan);
        queue.write_buffer(&self.view.uniforms, 0, bytemuck::bytes_of(&view));
        // The clouds that only cast shadows are prepared with the same uniforms, no grids.
        for &slot in &self.casters {
            self.pool.slots_mut()[slot].cloud.plan = FramePlan::default();
        }
        let prepared = self
            .drawn_clouds
            .iter()
            .map(|d| d.slot)
            .chain(self.casters.iter().copied());
        for slot in prepared {
            let cloud = &self.pool.slots()[slot].cloud;
            let full = context.full(&cloud.settings, &cloud.plan);
            queue.write_buffer(&cloud.uniforms, 0, bytemuck::bytes_of(&full));
            if let Some(layer) = context.layer(&cloud.settings, &cloud.plan, &full) {
                queue.write_buffer(&cloud.layer_uniforms, 0, bytemuck::bytes_of(&layer));
            }
        }
        let (Some(reuse), Some(size)) = (self.view.reuse, context.history_size) else {
            return;
        };
        // Temporal reuse: the history image's uniforms (the unjittered camera) and the resolve's.
        let history_image = context.image(&self.drawn, &view_plan, &view, &frame.camera, size);
        queue.write_buffer(
            &self.view.history_uniforms,
            0,
            bytemuck::bytes_of(&history_image),
        );
        let previous = self.view.temporal.previous_camera().unwrap_or(frame.camera);
        let resolve = TemporalUniforms::new(
            &reuse,
            previous.clip_from_world(),
            previous != frame.camera || reuse.changed,
            // A jittered march averages its samples from the second time a pixel is drawn.
            if context.march_jitter
                && reuse.age >= u64::from(self.effective.performance.temporal_phases)
            {
                0.5
            } else {
                1.0
            },
        );
        queue.write_buffer(&self.view.resolve_uniforms, 0, bytemuck::bytes_of(&resolve));
    }

    /// Physical lighting's marches over the drawn clouds, back to front (`march_order.rs`), and
    /// the uniforms of the joint ones written for the GPU.
    fn plan_marches(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        camera: &CameraMatrices,
    ) {
        let slots = self.pool.slots();
        let clouds: Vec<MarchCloud> = self
            .drawn_clouds
            .iter()
            .map(|drawn| {
                let (bounds_min, bounds_max) = slots[drawn.slot].cloud.settings.volume.world_box();
                MarchCloud {
                    bounds_min,
                    bounds_max,
                    rect: drawn.rect,
                }
            })
            .collect();
        let view = if camera.is_orthographic() {
            Viewpoint::Along(camera.forward())
        } else {
            Viewpoint::Eye(camera.position())
        };
        // Joint marches copy their members' grids into the atlas, whose slots are at most
        // JOINT_ATLAS_RESOLUTION (and the device's 3D textures) a side: members finer than that
        // are marched one by one, in the centres' order.
        let limit = JOINT_ATLAS_RESOLUTION
            .min(device.limits().max_texture_dimension_3d / (2 * MAX_JOINT as u32));
        let resolution = |i: usize| {
            slots[self.drawn_clouds[i].slot]
                .cloud
                .settings
                .physical
                .density_resolution
        };
        self.marches = march_order::back_to_front(&clouds, view)
            .into_iter()
            .flat_map(|march| {
                if march.len() > 1 && march.iter().any(|&i| resolution(i) > limit) {
                    march.into_iter().map(|i| vec![i]).collect()
                } else {
                    vec![march]
                }
            })
            .collect();
        let joint_resolution = self
            .marches
            .iter()
            .filter(|march| march.len() > 1)
            .flatten()
            .map(|&i| resolution(i))
            .max();
        let atlas_resolution = match (&self.joint_atlas, joint_resolution) {
            (_, None) => 0,
            (Some(atlas), Some(r)) if atlas.resolution >= r => atlas.resolution,
            (_, Some(r)) => {
                self.joint_atlas = Some(JointAtlas::new(device, r));
                r
            }
        };
        let joint: Vec<JointMembers> = self
            .marches
            .iter()
            .filter(|march| march.len() > 1)
            .map(|march| {
                let mut members = JointMembers {
                    count: [march.len() as u32, atlas_resolution, 0, 0],
                    ..JointMembers::default()
                };
                for (member, &i) in members.member.iter_mut().zip(march) {
                    let physical = &slots[self.drawn_clouds[i].slot].cloud.settings.physical;
                    let (min, max) = (clouds[i].bounds_min, clouds[i].bounds_max);
                    let step = min.distance(max) / physical.view_steps_per_diagonal() as f32;
                    *member = JointMember {
                        box_min: min.extend(physical.density_resolution as f32).into(),
                        box_max: max.extend(step).into(),
                    };
                }
                members
            })
            .collect();
        while self.joint_uniforms.len() < joint.len() {
            self.joint_uniforms
                .push(device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("Physical::joint_uniforms"),
                    size: std::mem::size_of::<JointMembers>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }));
        }
        for (buffer, members) in self.joint_uniforms.iter().zip(&joint) {
            queue.write_buffer(buffer, 0, bytemuck::bytes_of(members));
        }
    }

    /// The frame bind group of `uniforms` and this frame's scene distance or the placeholder.
    fn image_group(&self, device: &wgpu::Device, uniforms: &wgpu::Buffer) -> wgpu::BindGroup {
        let distance = match &self.view.scene_distance {
            Some(image) if self.view.scene_depth_on => &image.view,
            _ => &self.pipelines.placeholder_distance,
        };
        scene_depth::frame_bind_group(device, &self.pipelines.frame_layout, uniforms, distance)
    }

    /// The frame bind group of the view's own passes: with this frame's scene distance, or the
    /// placeholder.
    fn view_group(&self) -> &wgpu::BindGroup {
        match &self.view.scene_distance {
            Some(image) if self.view.scene_depth_on => &image.frame_group,
            _ => &self.view.frame_group,
        }
    }

    /// The frame bind groups each drawn cloud's passes draw with, in the order drawn: into the
    /// target (with this frame's scene distance where it has one) or, with `scaled`, into the
    /// smaller image.
    fn cloud_groups(&self, device: &wgpu::Device, scaled: bool) -> Vec<wgpu::BindGroup> {
        self.drawn_clouds
            .iter()
            .map(|drawn| {
                let cloud = &self.pool.slots()[drawn.slot].cloud;
                if scaled {
                    self.image_group(device, &cloud.layer_uniforms)
                } else if self.view.scene_depth_on {
                    self.image_group(device, &cloud.uniforms)
                } else {
                    cloud.frame_group.clone()
                }
            })
            .collect()
    }

    /// Forgets temporal reuse's history: the next frame is drawn from its own pixels alone,
    /// as after a camera cut. Call it when the host's view jumps in a way the camera matrices
    /// do not show (a teleport the cut test misses, a new scene behind the clouds).
    /// [`Renderer::set_settings`] does it when the settings change.
    pub fn reset_history(&mut self) {
        self.view.temporal.reset();
    }

    /// Temporal reuse's resolve: this frame's layer and the reprojected history into the next
    /// history image, which the upsample then lays into the target; `None` where the frame
    /// does not reuse.
    fn encode_resolve(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        layer: &wgpu::TextureView,
    ) -> Option<&wgpu::TextureView> {
        let images = self.view.reused_history()?;
        let frame = self.image_group(device, &self.view.history_uniforms);
        self.pipelines.temporal.encode(
            device,
            encoder,
            &frame,
            &ResolveInputs {
                layer,
                cloud_depth: &images.cloud_depth,
                history: images.previous(),
                uniforms: &self.view.resolve_uniforms,
            },
            images.next(),
        );
        Some(images.next())
    }

    /// The GPU milliseconds of each pass of a recent frame, where the device has timestamp
    /// queries and [`Renderer::after_submit`] is called after each frame's submit. Each entry
    /// spans its passes over every cloud the frame drew.
    pub fn gpu_timings(&self) -> Option<PassTimings> {
        self.timer.as_ref().and_then(GpuTimer::latest)
    }

    /// Call after submitting the encoder of [`Renderer::render`]: starts reading that frame's
    /// GPU timestamps back (without waiting for them).
    pub fn after_submit(&mut self) {
        if let Some(timer) = &mut self.timer {
            timer.after_submit();
        }
    }

    /// The host's depth turned into the distance along each view ray, once a frame, for the
    /// cloud passes to read (where the frame has a scene depth).
    fn encode_scene_depth(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        frame: &FrameInputs<'_>,
    ) {
        self.view.scene_depth_on = false;
        let Some(depth) = &frame.scene_depth else {
            return;
        };
        let size = (frame.target.width, frame.target.height);
        if self.view.scene_distance.as_ref().map(|image| image.size) != Some(size) {
            self.view.scene_distance = Some(SceneDistanceImage::new(
                device,
                &self.pipelines.frame_layout,
                &self.view.uniforms,
                size.0,
                size.1,
            ));
        }
        if let Some(image) = &self.view.scene_distance {
            self.pipelines
                .scene_depth
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .encode(device, encoder, &self.view.frame_group, depth, image);
            self.view.scene_depth_on = true;
        }
    }

    /// The paper's shading: every cloud's light and fog volumes where asked for, then the sky,
    /// the sun and the billboards.
    fn encode_paper(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target<'_>,
        performance: &PerformanceSettings,
        time: f32,
    ) {
        let drawn: Vec<usize> = self.drawn_clouds.iter().map(|d| d.slot).collect();
        let gridded: Vec<(usize, (bool, bool))> = drawn
            .into_iter()
            .map(|slot| {
                (
                    slot,
                    self.pool.slots_mut()[slot].cloud.paper_grids_due(time),
                )
            })
            .filter(|(_, (light, fog))| *light || *fog)
            .collect();
        for (i, &(slot, grids)) in gridded.iter().enumerate() {
            self.pool.slots()[slot].cloud.encode_grids(
                &self.pipelines,
                encoder,
                self.timer.as_mut(),
                span_of(i, gridded.len()),
                grids,
            );
        }
        if performance.early_termination {
            self.encode_front_to_back(device, encoder, target, performance.batch_size);
            return;
        }
        let groups = self.cloud_groups(device, false);
        let mut pass = self.begin_sky_pass(encoder, target, true);
        for run in &self.billboard_runs {
            let cloud = &self.pool.slots()[self.drawn_clouds[run.cloud].slot].cloud;
            self.pipelines.cloud.draw(
                &mut pass,
                &groups[run.cloud],
                &cloud.sized.cloud_inputs,
                &self.view.atmosphere.sky_group,
                &cloud.camera_spheres.buffer,
                run.range.clone(),
                Blending::BackToFront,
            );
        }
    }

    /// Physical lighting's view march: over the whole target where one cloud is drawn at full
    /// size, else into the radiance image, cloud by cloud far to near over the pixels each
    /// one's box covers, then the resolve and the upsample over the sky.
    fn encode_physical(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target<'_>,
    ) {
        if self.view.scaled.is_some() {
            self.encode_physical_scaled(device, encoder, target);
            return;
        }
        let groups = self.cloud_groups(device, false);
        let (Some(drawn), Some(group)) = (self.drawn_clouds.first(), groups.first()) else {
            return;
        };
        let Some(grids) = &self.pool.slots()[drawn.slot].cloud.sized.physical else {
            return;
        };
        let clear = self.physical_clear();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("Physical::pass"),
            color_attachments: &[color_attachment(target.view, clear)],
            depth_stencil_attachment: None,
            timestamp_writes: self
                .timer
                .as_mut()
                .and_then(|t| t.render_pass(CLOUDS, Span::Whole)),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let groups = MarchGroups {
            frame: group,
            inputs: &grids.march_inputs,
            sky: &self.view.atmosphere.sky_group,
        };
        self.pipelines.physical.draw(&mut pass, groups, false);
    }

    /// The load operation of physical lighting's full-size pass: cumulo's sky is drawn by the
    /// march (or the upsample) itself, over transparent black; a host's pixels are kept.
    fn physical_clear(&self) -> Option<wgpu::Color> {
        match self.background {
            Background::Sky if self.view.scene_depth_on => None,
            Background::Keep => None,
            Background::Sky | Background::Transparent(_) => Some(wgpu::Color::TRANSPARENT),
        }
    }

    /// Physical lighting through the radiance image (at `render_scale`, with temporal reuse, or
    /// for a sky): every cloud's march into it (linear radiance, premultiplied, far to near),
    /// then the upsample composes it with the sky into the target.
    fn encode_physical_scaled(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target<'_>,
    ) {
        let Some(size) = self.view.scaled else {
            return;
        };
        self.view.ensure_radiance(device, size);
        let groups = self.cloud_groups(device, true);
        let Some(layer) = &self.view.radiance else {
            return;
        };
        let cloud_depth = self.view.cloud_depth();
        let march_pipeline = self
            .pipelines
            .physical_radiance
            .as_ref()
            .unwrap_or(&self.pipelines.physical);
        // Each march's scissor, frame bind group (its first cloud's), inputs and whether it
        // is joint.
        let slots = self.pool.slots();
        let mut joint_uniforms = self.joint_uniforms.iter();
        let marches: Vec<_> = self
            .marches
            .iter()
            .flat_map(|march| {
                let members: Vec<_> = march
                    .iter()
                    .filter_map(|&i| {
                        let drawn = self.drawn_clouds.get(i)?;
                        let grids = slots.get(drawn.slot)?.cloud.sized.physical.as_ref()?;
                        Some((i, drawn, grids))
                    })
                    .collect();
                let uniforms = (march.len() > 1).then(|| joint_uniforms.next()).flatten();
                let joint = match (uniforms, &self.joint_atlas) {
                    (Some(uniforms), Some(atlas)) if members.len() == march.len() => {
                        march_pipeline.bind_joint(device, uniforms, atlas)
                    }
                    _ => None,
                };
                match joint {
                    // One draw over the members' rectangles; their grids copied into the atlas
                    // before it.
                    Some(inputs) => {
                        let rect = march_order::union_rect(members.iter().map(|(_, d, _)| d.rect));
                        let copies: Vec<_> = members
                            .iter()
                            .map(|(_, _, g)| (&g.density, &g.lighting))
                            .collect();
                        vec![(rect, groups[march[0]].clone(), inputs, true, copies)]
                    }
                    // A cloud alone, or members that cannot be marched jointly: one by one.
                    None => members
                        .iter()
                        .map(|&(i, drawn, grids)| {
                            let inputs = grids.march_inputs.clone();
                            (drawn.rect, groups[i].clone(), inputs, false, Vec::new())
                        })
                        .collect(),
                }
            })
            .collect();
        // The first pass clears the image (and draws the first march, if any).
        for i in 0..marches.len().max(1) {
            if let (Some((.., copies)), Some(atlas)) = (marches.get(i), &self.joint_atlas) {
                for (slot, (density, lighting)) in copies.iter().enumerate() {
                    atlas.copy_in(encoder, slot as u32, density, lighting);
                }
            }
            let load = |view| color_attachment(view, (i == 0).then_some(wgpu::Color::TRANSPARENT));
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("Physical::radiance_pass"),
                color_attachments: present(&[load(&layer.view), cloud_depth.and_then(load)]),
                depth_stencil_attachment: None,
                timestamp_writes: self
                    .timer
                    .as_mut()
                    .filter(|_| i == 0)
                    .and_then(|t| t.render_pass(CLOUDS, Span::First)),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let Some((rect, group, inputs, joint, _)) = marches.get(i) else {
                continue;
            };
            if let Some(rect) = *rect {
                let [x, y, width, height] = scale_rect(rect, (target.width, target.height), size);
                pass.set_scissor_rect(x, y, width, height);
            }
            let groups = MarchGroups {
                frame: group,
                inputs,
                sky: &self.view.atmosphere.sky_group,
            };
            if *joint {
                march_pipeline.draw_joint(&mut pass, groups, cloud_depth.is_some());
            } else {
                march_pipeline.draw(&mut pass, groups, cloud_depth.is_some());
            }
        }
        let upsampled = self
            .encode_resolve(device, encoder, &layer.view)
            .unwrap_or(&layer.view);
        let inputs = self.pipelines.upsample.bind(device, upsampled);
        let clear = self.physical_clear();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("Upsample::pass"),
            color_attachments: &[color_attachment(target.view, clear)],
            depth_stencil_attachment: None,
            timestamp_writes: self
                .timer
                .as_mut()
                .and_then(|t| t.render_pass(CLOUDS, Span::Last)),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        self.pipelines.upsample.draw(
            &mut pass,
            [self.view_group(), &inputs, &self.view.atmosphere.sky_group],
            true,
        );
    }

    /// Records what a frame at `time` needs before any camera looks at it: the voxelization, the
    /// grids of physical lighting and the cloud's shadow map. [`Renderer::render_frame`] does
    /// it itself; a host calls this first when its own scene reads this frame's shadow map
    /// ([`Renderer::cloud_shadow`]), then draws its scene, then calls `render_frame` with the
    /// same time in the same encoder (docs/INTEGRATION.md). A sky's clouds depend on the view:
    /// for a sky this does nothing; use [`Renderer::prepare_view`].
    pub fn prepare(
        &mut self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        time: f32,
    ) -> Result<(), Error> {
        if !time.is_finite() {
            return Err(Error::NonFiniteTime { time });
        }
        if self.cloudscape.is_some() {
            return Ok(());
        }
        self.drawn_clouds = vec![self.single_cloud()];
        self.record_preparation(queue, encoder, time, None);
        Ok(())
    }

    /// [`Renderer::prepare`] for the view `camera` sees on a target of `width` x `height`:
    /// for a sky, its clouds chosen for that view and every one of them prepared (the drawn and
    /// those out of view casting into it), with the frame's shadows, so that
    /// [`Renderer::cloud_shadow`] holds this frame's sky shadow map while the host draws its
    /// scene. Then call `render_frame` with the same camera, target size and time in the same
    /// encoder: it draws what was prepared (a frame whose view chooses other clouds prepares
    /// them again).
    pub fn prepare_view(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        camera: &CameraMatrices,
        (width, height): (u32, u32),
        time: f32,
    ) -> Result<(), Error> {
        if !time.is_finite() {
            return Err(Error::NonFiniteTime { time });
        }
        camera.check()?;
        if width == 0 || height == 0 {
            return Err(Error::EmptyTarget { width, height });
        }
        if self.cloudscape.is_none() {
            // One cloud: prepared as `prepare` does, the aerial perspective for this camera.
            self.drawn_clouds = vec![self.single_cloud()];
            let view = (device, camera.position(), (width, height));
            self.record_preparation(queue, encoder, time, Some(view));
            return Ok(());
        }
        self.select_clouds(device, queue, camera, (width, height), time);
        let view = (device, camera.position(), (width, height));
        self.record_preparation(queue, encoder, time, Some(view));
        Ok(())
    }

    /// The preparation of this frame's clouds at `time` ahead of its frame: each prepared
    /// cloud's uniforms (the preparation reads none of the camera's; the frame writes them
    /// again), its passes, and what was prepared, so that the frame does not prepare again.
    fn record_preparation(
        &mut self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        time: f32,
        view: Option<(&wgpu::Device, Vec3, (u32, u32))>,
    ) {
        let slots = self.prepared_slots();
        for &slot in &slots {
            let cloud = &self.pool.slots()[slot].cloud;
            let view = Camera::from(&cloud.settings.camera);
            let uniforms = FrameUniforms::new(&cloud.settings, &view, 1.0, time, self.output_srgb);
            queue.write_buffer(&cloud.uniforms, 0, bytemuck::bytes_of(&uniforms));
        }
        if let Some(timer) = &mut self.timer {
            timer.begin_frame();
        }
        self.encode_atmosphere(queue, encoder, view.map(|(_, eye, _)| eye));
        self.encode_preparation(queue, encoder, time);
        // With the view's camera (`prepare_view`), the aerial perspective volume is built for it
        // too, through this preparation's shadows: its uniforms are the frame's, written before
        // this submission runs.
        self.view.aerial_prepared = match view {
            Some((device, _, size)) => self.encode_aerial(device, queue, encoder, size),
            None => false,
        };
        self.prepared = Some((time.to_bits(), slots));
    }

    /// The slots this frame prepares: the drawn clouds', then the casters'.
    fn prepared_slots(&self) -> Vec<usize> {
        self.drawn_clouds
            .iter()
            .map(|d| d.slot)
            .chain(self.casters.iter().copied())
            .collect()
    }

    /// Every drawn cloud's preparation, stage by stage over all of them: voxelize, highlight,
    /// mips (where due), then physical lighting's extinction grids and shadow maps, then its
    /// lighting grids (or paper lighting's shadow maps).
    fn encode_preparation(
        &mut self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        time: f32,
    ) {
        let drawn: Vec<usize> = self.drawn_clouds.iter().map(|d| d.slot).collect();
        // The drawn clouds, and those that only cast shadows into the view.
        let prepared: Vec<usize> = drawn.iter().chain(&self.casters).copied().collect();
        let due: Vec<usize> = prepared
            .iter()
            .copied()
            .filter(|&slot| self.pool.slots()[slot].cloud.voxelization_due())
            .collect();
        let n = due.len();
        self.voxelized_since_frame += n as u32;
        let voxelization: [CloudStage; 3] = [
            CloudResources::encode_voxelize,
            |c, p, e, t, s| c.encode_highlight(p, e, t, s),
            |c, p, e, t, s| c.encode_mips(p, e, t, s),
        ];
        for stage in voxelization {
            self.run_stage(encoder, stage, &due, |i| span_of(i, n));
        }
        if self.effective.lighting == Lighting::Physical {
            let (density, light) = self.grids_due(&prepared, &drawn, time);
            // The clouds with a record of the light they scatter: those whose lighting grids
            // are made now trace theirs anew, the other drawn ones keep theirs
            // (cloud_light.rs).
            let neighbours: Vec<Neighbour> = drawn
                .iter()
                .filter(|&&slot| {
                    let traced = self.pool.slots()[slot].cloud.photons_traced();
                    self.effective.field.light_each_other
                        && self.cloud_light.holds(slot)
                        && traced.is_some_and(|traced| traced || light.contains(&slot))
                })
                .map(|&slot| {
                    let (low, high) = self.pool.slots()[slot].cloud.settings.volume.world_box();
                    Neighbour { slot, low, high }
                })
                .collect();
            let lit = self.cloud_light.write_list(queue, &neighbours);
            for &slot in &light {
                let traces = lit && neighbours.iter().any(|n| n.slot == slot);
                let records = &self.cloud_light.bind_group;
                self.pool.slots_mut()[slot]
                    .cloud
                    .prepare_photons(queue, slot, traces, records);
                if traces {
                    self.cloud_light.clear_record(encoder, slot);
                }
            }
            // The grids entry's first timestamp at the first extinction grid, its last at the
            // last lighting grid.
            let (d, k) = (density.len(), density.len() + light.len());
            self.grids_since_frame += d as u32;
            self.lighting_since_frame += light.len() as u32;

            self.run_stage(
                encoder,
                |c, p, e, t, s| c.encode_physical_density(p, e, t, s),
                &density,
                |i| span_of(i, k),
            );
            self.encode_shadows(encoder, Some(&light));
            if lit {
                self.run_stage(
                    encoder,
                    |c, p, e, t, s| c.encode_photon_appearance(p, e, t, s),
                    &light,
                    |_| None,
                );
            }
            self.run_stage(
                encoder,
                |c, p, e, t, s| c.encode_physical_light(p, e, t, s),
                &light,
                |i| span_of(d + i, k),
            );
        } else {
            self.run_stage(
                encoder,
                |c, p, e, _, _| c.encode_paper_shadow(p, e),
                &prepared,
                |_| None,
            );
            self.encode_shadows(encoder, None);
        }
    }

    /// The clouds whose physical grids this frame at `time` makes: the extinction grids (and
    /// shadow columns) of the prepared clouds that are due ([`CloudResources::grids_due`]), the
    /// lighting grids of the drawn clouds whose own grids are due or that another set of clouds
    /// shades (a caster re-voxelized within the tolerance shows in the next lighting grid the
    /// receiver makes for itself). With `performance.grids_per_frame`, at most that many drawn
    /// clouds make theirs, those without grids first, then those that waited longest; the
    /// others keep theirs and stay due. Marks each cloud.
    fn grids_due(
        &mut self,
        prepared: &[usize],
        drawn: &[usize],
        time: f32,
    ) -> (Vec<usize>, Vec<usize>) {
        let casters = |receiver: usize| -> Vec<usize> {
            self.splat_plan
                .receivers
                .iter()
                .find(|(r, _)| *r == Receiver::Cloud(receiver))
                .map(|(_, runs)| runs.iter().map(|&(caster, _)| caster).collect())
                .unwrap_or_default()
        };
        self.grid_frames += 1;
        let frame = self.grid_frames;
        let slots = self.pool.slots_mut();
        // The drawn clouds due: whether their extinction grids are, and their casters now.
        let mut due = Vec::new();
        for &slot in drawn {
            let lit_by = casters(slot);
            let cloud = &mut slots[slot].cloud;
            cloud.density_now = false;
            cloud.light_now = false;
            let density_due = cloud.grids_due(time);
            if density_due || cloud.lit_by != lit_by {
                due.push(((slot, density_due, lit_by), cloud.lighting_made));
            }
        }
        // Without kept work every frame makes every grid (`revoxelize_voxels` at 0).
        let performance = &self.effective.performance;
        let budget = if performance.revoxelize_voxels > 0.0 {
            performance.grids_per_frame
        } else {
            0
        };
        let mut density = Vec::new();
        let mut make_density = |cloud: &mut CloudResources, slot: usize, due: bool| {
            cloud.density_now = due;
            if due {
                cloud.grids_made(time);
                density.push(slot);
            }
        };
        let mut light = Vec::new();
        for (slot, density_due, lit_by) in in_turn(due, budget) {
            let cloud = &mut slots[slot].cloud;
            make_density(cloud, slot, density_due);
            cloud.light_now = true;
            cloud.lit_by = lit_by;
            cloud.lighting_made = Some(frame);
            light.push(slot);
        }
        // The clouds that only cast shadows into the view: their extinction grids as due.
        for &slot in prepared.iter().filter(|slot| !drawn.contains(slot)) {
            let cloud = &mut slots[slot].cloud;
            let due = cloud.grids_due(time);
            make_density(cloud, slot, due);
        }
        (density, light)
    }

    /// Records `stage` for the clouds of `slots` in turn, the `i`th of them as `span(i)` of its
    /// timed entry.
    fn run_stage(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        stage: CloudStage,
        slots: &[usize],
        span: impl Fn(usize) -> Option<Span>,
    ) {
        for (i, &slot) in slots.iter().enumerate() {
            let cloud = &mut self.pool.slots_mut()[slot].cloud;
            stage(
                cloud,
                &self.pipelines,
                encoder,
                self.timer.as_mut(),
                span(i),
            );
        }
    }

    /// The cloud's shadow map as the last frame made it, and the matrix to read it
    /// (shadow.rs; for a sky, the sky's map around the eye, sky_shadow.rs), or `None` where
    /// `shadows.enabled` is off.
    pub fn cloud_shadow(&self) -> Option<CloudShadow<'_>> {
        frame_shadow(
            self.cloudscape.is_some(),
            self.sky_shadow.as_ref(),
            &self.pool,
        )
    }

    /// Begins the clouds' pass over the frame's background: clears `target` to the sky and
    /// draws the sun, keeps what it holds, or clears it to transparent. The pass stays open for
    /// the clouds. With `whole_stage`, it writes both timestamps of the clouds stage, else only
    /// the last.
    fn begin_sky_pass<'e>(
        &mut self,
        encoder: &'e mut wgpu::CommandEncoder,
        target: &Target<'_>,
        whole_stage: bool,
    ) -> wgpu::RenderPass<'e> {
        let sky = self.drawn.sky.color;
        let [r, g, b] = if self.output_srgb {
            sky.map(srgb_to_linear)
        } else {
            sky
        }
        .map(f64::from);
        let span = if whole_stage { Span::Whole } else { Span::Last };
        let timestamp_writes = self
            .timer
            .as_mut()
            .and_then(|t| t.render_pass(CLOUDS, span));
        // Behind a host's scene, or from the atmosphere, the sky is drawn where the scene has
        // no geometry.
        let fill_sky = self.background == Background::Sky
            && (self.view.scene_depth_on || self.drawn.atmosphere.enabled);
        let clear = match self.background {
            Background::Sky if !fill_sky => Some(wgpu::Color { r, g, b, a: 1.0 }),
            Background::Sky | Background::Keep => None,
            Background::Transparent(_) => Some(wgpu::Color::TRANSPARENT),
        };
        let mut pass = encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("Cloud::sky_pass"),
                color_attachments: &[color_attachment(target.view, clear)],
                depth_stencil_attachment: None,
                timestamp_writes,
                occlusion_query_set: None,
                multiview_mask: None,
            })
            .forget_lifetime();
        if fill_sky {
            self.pipelines.sky.fill(
                &mut pass,
                self.view_group(),
                &self.view.atmosphere.sky_group,
            );
        }
        if self.drawn.sun.visible && self.background == Background::Sky {
            self.pipelines.sky.draw(&mut pass, self.view_group());
        }
        pass
    }

    /// `performance.early_termination`: every cloud's billboards front to back into the
    /// accumulation image, cloud by cloud near to far, in batches of `batch_size`, each batch
    /// skipping the pixels the earlier ones made opaque; then the sky, the sun and the
    /// accumulated image over them.
    fn encode_front_to_back(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target<'_>,
        batch_size: u32,
    ) {
        let size = self.view.scaled.unwrap_or((target.width, target.height));
        self.view.ensure_accumulation(device, &self.pipelines, size);
        let groups = self.cloud_groups(device, self.view.scaled.is_some());
        let Some(accumulation) = &self.view.accumulation else {
            return;
        };
        let transparent = Some(wgpu::Color::TRANSPARENT);
        let cloud_depth = self.view.cloud_depth();
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("Accumulation::clear"),
            color_attachments: present(&[
                color_attachment(&accumulation.image_view, transparent),
                color_attachment(&accumulation.snapshot_view, transparent),
                cloud_depth.and_then(|view| color_attachment(view, transparent)),
            ]),
            depth_stencil_attachment: None,
            timestamp_writes: self
                .timer
                .as_mut()
                .and_then(|t| t.render_pass(CLOUDS, Span::First)),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let counts: Vec<u32> = self
            .drawn_clouds
            .iter()
            .map(|drawn| self.pool.slots()[drawn.slot].cloud.spheres.len() as u32)
            .collect();
        let front_to_back = billboard_order::reversed(&self.billboard_runs, &counts);
        let blending = match cloud_depth {
            Some(_) => Blending::FrontToBackWithDepth(&accumulation.snapshot_inputs),
            None => Blending::FrontToBack(&accumulation.snapshot_inputs),
        };
        for (i, batch) in billboard_order::batches(&front_to_back, batch_size)
            .iter()
            .enumerate()
        {
            if i > 0 {
                encoder.copy_texture_to_texture(
                    accumulation.image.as_image_copy(),
                    accumulation.snapshot.as_image_copy(),
                    accumulation.image.size(),
                );
            }
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("Cloud::front_to_back_batch"),
                color_attachments: present(&[
                    color_attachment(&accumulation.image_view, None),
                    cloud_depth.and_then(|view| color_attachment(view, None)),
                ]),
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            for run in batch {
                let cloud = &self.pool.slots()[self.drawn_clouds[run.cloud].slot].cloud;
                self.pipelines.cloud.draw(
                    &mut pass,
                    &groups[run.cloud],
                    &cloud.sized.cloud_inputs,
                    &self.view.atmosphere.sky_group,
                    &cloud.camera_spheres.buffer,
                    run.range.clone(),
                    blending,
                );
            }
        }
        let composite_inputs = accumulation.composite_inputs.clone();
        let straight = self.background == Background::Transparent(AlphaMode::Straight);
        let upsampled = self
            .encode_resolve(device, encoder, &accumulation.image_view)
            .unwrap_or(&accumulation.image_view);
        let upsample_inputs = self
            .view
            .scaled
            .map(|_| self.pipelines.upsample.bind(device, upsampled));
        let mut pass = self.begin_sky_pass(encoder, target, false);
        match &upsample_inputs {
            Some(inputs) => self.pipelines.upsample.draw(
                &mut pass,
                [self.view_group(), inputs, &self.view.atmosphere.sky_group],
                false,
            ),
            None => self
                .pipelines
                .composite
                .draw(&mut pass, &composite_inputs, straight),
        }
    }

    /// The start of a debug frame: the frame's uniforms, and a fresh voxelization of the cloud
    /// of [`Renderer::spheres`] to look at.
    fn begin_debug_frame(
        &mut self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target<'_>,
        camera: &Camera,
        time: f32,
        what: &'static str,
    ) -> Result<usize, Error> {
        check_frame_inputs(target, camera, time)?;
        let slot = match &self.cloudscape {
            None => 0,
            Some(_) => {
                self.drawn_clouds
                    .last()
                    .ok_or(Error::NoCloudDrawn { what })?
                    .slot
            }
        };
        self.background = Background::Sky;
        self.view.scene_depth_on = false;
        let frame = FrameInputs::new(*target, camera, time);
        let context = UniformContext {
            frame: &frame,
            output_srgb: self.output_srgb,
            output_hdr: self.output_hdr,
            scaled: None,
            reuse: None,
            history_size: None,
            march_jitter: false,
        };
        let cloud = &mut self
            .pool
            .slots_mut()
            .get_mut(slot)
            .ok_or(Error::NoCloudDrawn { what })?
            .cloud;
        let uniforms = context.full(&cloud.settings, &cloud.plan);
        queue.write_buffer(&cloud.uniforms, 0, bytemuck::bytes_of(&uniforms));
        cloud.encode_voxelization(&self.pipelines, encoder);
        Ok(slot)
    }

    /// Voxelizes the cloud of [`Renderer::spheres`] and draws one of the intermediate images
    /// into `target` instead of the clouds.
    pub fn render_debug(
        &mut self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target<'_>,
        camera: &Camera,
        time: f32,
        view: DebugView,
    ) -> Result<(), Error> {
        let slot = self.begin_debug_frame(queue, encoder, target, camera, time, "a debug view")?;
        let cloud = &self.pool.slots()[slot].cloud;
        self.pipelines.debug.encode(
            queue,
            encoder,
            target.view,
            [target.width, target.height],
            &cloud.frame_group,
            &cloud.sized.debug_inputs,
            view,
            cloud.settings.volume.resolution,
        );
        Ok(())
    }

    /// Voxelizes the cloud of [`Renderer::spheres`] and draws its voxels as cubes into `target`
    /// (the paper's Figure 3): lit white, inside black.
    #[allow(clippy::too_many_arguments)]
    pub fn render_voxels(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target<'_>,
        camera: &Camera,
        time: f32,
        options: VoxelViewOptions,
    ) -> Result<(), Error> {
        let slot =
            self.begin_debug_frame(queue, encoder, target, camera, time, "the voxel view")?;
        let cloud = &self.pool.slots()[slot].cloud;
        let [r, g, b] = cloud.settings.sky.color.map(f64::from);
        self.pipelines.voxels.encode(
            device,
            queue,
            encoder,
            target,
            &cloud.frame_group,
            &cloud.sized.voxels_inputs,
            wgpu::Color { r, g, b, a: 1.0 },
            cloud.settings.volume.resolution,
            options,
        );
        Ok(())
    }

    /// The volume's 3D texture (all mips; red = lit, green = inside) of the cloud of
    /// [`Renderer::spheres`], for tests and tools.
    pub fn volume_texture(&self) -> Option<&wgpu::Texture> {
        self.focus().map(|cloud| &cloud.sized.volume.texture)
    }

    /// The light volume's 3D texture (`r16float`, the cone trace of each voxel) of the cloud of
    /// [`Renderer::spheres`], written each frame where `performance.light_volume` is on.
    pub fn light_volume_texture(&self) -> Option<&wgpu::Texture> {
        self.focus().map(|cloud| &cloud.sized.light_volume.texture)
    }

    /// The fog volume's 3D texture (`rgba16float`: the octaves' summed gradient xyz and
    /// density) of the cloud of [`Renderer::spheres`], written each frame where
    /// `performance.fog_volume` makes one (else 1³).
    pub fn fog_volume_texture(&self) -> Option<&wgpu::Texture> {
        self.focus().map(|cloud| &cloud.sized.fog_volume.texture)
    }

    /// The extinction grid of physical lighting (`r16float`, σt per world unit at each grid
    /// point, x fastest) of the cloud of [`Renderer::spheres`] as the last frame built it, or
    /// `None` in paper lighting.
    pub fn density_texture(&self) -> Option<&wgpu::Texture> {
        self.focus()?
            .sized
            .physical
            .as_ref()
            .map(|grids| &grids.density.texture)
    }

    /// Every cloud the last frame prepared, with its box in world units, its volume and its
    /// extinction grid: the drawn clouds far to near, then those out of view that cast shadows
    /// into it. Read the grids back and join them with
    /// [`crate::grid::ExtinctionGrid::union`] to check a whole sky with a path tracer.
    pub fn prepared_clouds(&self) -> Vec<PreparedCloud<'_>> {
        let slots = self.pool.slots();
        self.drawn_clouds
            .iter()
            .map(|d| (d.slot, true))
            .chain(self.casters.iter().map(|&slot| (slot, false)))
            .filter_map(|(slot, drawn)| {
                let cloud = &slots.get(slot)?.cloud;
                let (bounds_min, bounds_max) = cloud.settings.volume.world_box();
                Some(PreparedCloud {
                    volume: &cloud.sized.volume.texture,
                    density: cloud.sized.physical.as_ref().map(|g| &g.density.texture),
                    lighting: cloud.sized.physical.as_ref().map(|g| &g.lighting.texture),
                    bounds_min,
                    bounds_max,
                    drawn,
                    settings: &cloud.settings,
                })
            })
            .collect()
    }

    /// The noise texture and the CPU bytes it was made from (of the cloud of
    /// [`Renderer::spheres`]).
    pub fn noise(&self) -> Option<&NoiseVolume> {
        self.focus().map(|cloud| &*cloud.sized.noise)
    }

    /// The aerial perspective volume of the last frame or preparation, for a host's shaders
    /// ([`crate::atmosphere::AERIAL_WGSL`]), where the atmosphere and its aerial perspective are
    /// on and a view has been seen; else `None`. [`Renderer::prepare_view`] builds it for its
    /// camera, so a host that draws its world between that and `render_frame` reads this
    /// frame's.
    pub fn aerial_perspective(&self) -> Option<crate::atmosphere::AerialPerspective<'_>> {
        let air = &self.drawn.atmosphere;
        if !(air.enabled && air.aerial_perspective && self.view.aerial_built) {
            return None;
        }
        let (texture, view) = self.view.atmosphere.aerial();
        Some(crate::atmosphere::AerialPerspective {
            texture,
            view,
            km_per_unit: air.meters_per_unit * 1e-3,
        })
    }

    /// The atmosphere's tables as last built (`passes/atmosphere.rs`): the transmittance
    /// table, the multiple scattering table and its share from the lit ground, the sky-view
    /// table, the aerial perspective volume and the light shafts' image (what the clouds'
    /// shadows take from each of its columns), `Rgba16Float`; for checks and debug views.
    pub fn atmosphere_tables(&self) -> [&wgpu::Texture; 6] {
        self.view.atmosphere.textures()
    }

    /// Bytes of GPU memory this renderer holds: every cloud's resources in the pool (the
    /// volume and its packed levels, the light map, the light and fog volumes, physical
    /// lighting's grids, the shadow map, the sphere buffers) and the view's images (the
    /// front-to-back, radiance, history and scene distance images); not the shared noise
    /// texture or the pipelines.
    pub fn gpu_bytes(&self) -> u64 {
        self.pool.gpu_bytes()
            + self.cloud_light.gpu_bytes()
            + self.view.gpu_bytes()
            + self.sky_shadow.as_ref().map_or(0, SkyShadowMap::gpu_bytes)
            + self.splats.as_ref().map_or(0, SplatBuffer::gpu_bytes)
            + self.joint_atlas.as_ref().map_or(0, JointAtlas::gpu_bytes)
    }
}
