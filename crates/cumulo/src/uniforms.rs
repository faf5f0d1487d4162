//! The GPU's view of [`Settings`]: one uniform block per frame, derived from the settings, the
//! camera and the time. Keep in sync with `Frame` in `passes/common.wgsl`.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

use crate::passes::LIGHT_VOLUME_FORMAT;
use crate::scene::{Camera, LightCamera};
use crate::settings::{Lighting, Settings, ToneMap, MAX_OCTAVES};
use crate::view::CameraMatrices;
use crate::volume::GridTexture;

pub use crate::volume::padded_row_texels;

/// Per-frame uniforms. Vectors are `[f32; 4]` with `w` unused, so the layout needs no hidden
/// padding; units as in [`Settings`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameUniforms {
    /// The camera's world-to-clip transform.
    pub camera_clip_from_world: [[f32; 4]; 4],
    /// The light's world-to-clip transform (orthographic).
    pub light_clip_from_world: [[f32; 4]; 4],
    /// Camera eye, world space.
    pub camera_position: [f32; 4],
    /// Camera right axis, world space.
    pub camera_right: [f32; 4],
    /// Camera up axis, world space.
    pub camera_up: [f32; 4],
    /// Direction the camera looks, world space.
    pub camera_forward: [f32; 4],
    /// Light camera right axis.
    pub light_right: [f32; 4],
    /// Light camera up axis.
    pub light_up: [f32; 4],
    /// Direction the light travels, from the sun toward the volume.
    pub light_direction: [f32; 4],
    /// Sun position, world space.
    pub sun_position: [f32; 4],
    /// Disc color inside the inner radius.
    pub sun_inner_color: [f32; 4],
    /// Disc color at the outer radius.
    pub sun_outer_color: [f32; 4],
    /// Clear color.
    pub sky_color: [f32; 4],
    /// World-space lower corner of the volume.
    pub volume_min: [f32; 4],
    /// World-space upper corner of the volume.
    pub volume_max: [f32; 4],
    /// World-space center of the volume.
    pub volume_center: [f32; 4],
    /// Noise offset of each octave at this frame's time, noise-texture units.
    pub wind_offsets: [[f32; 4]; MAX_OCTAVES as usize],
    /// Solid disc radius, world units.
    pub sun_inner_radius: f32,
    /// Faded disc radius, world units.
    pub sun_outer_radius: f32,
    /// Smallest voxel edge, world units.
    pub voxel_size: f32,
    /// Voxels per axis.
    pub resolution: u32,
    /// Texels per padded row of level 0 in the level buffer.
    pub row_stride: u32,
    /// Texels per side of the position map.
    pub light_map_resolution: u32,
    /// 1 when the target is sRGB-encoded.
    pub output_srgb: u32,
    /// 1 when the cone trace is on.
    pub cone_enabled: u32,
    /// Cone samples.
    pub cone_steps: u32,
    /// tan(angle / 2).
    pub cone_tan_half_angle: f32,
    /// First sample distance, voxels.
    pub cone_initial_height: f32,
    /// Added mip level.
    pub cone_lod_offset: f32,
    /// Divides the accumulated light.
    pub cone_down_scaling: f32,
    /// 1 when the fog is on.
    pub noise_enabled: u32,
    /// March step, noise units.
    pub noise_step_size: f32,
    /// Opacity multiplier.
    pub noise_opacity: f32,
    /// Octaves summed.
    pub noise_octaves: u32,
    /// Frequency multiplier per octave.
    pub noise_frequency: f32,
    /// Amplitude multiplier per octave.
    pub noise_persistence: f32,
    /// World units per noise repeat.
    pub noise_scale: f32,
    /// Fewest samples per ray.
    pub noise_min_steps: u32,
    /// Most samples per ray.
    pub noise_max_steps: u32,
    /// Grey of an unlit sample.
    pub noise_min_color: f32,
    /// Grey added by light.
    pub noise_color_scale: f32,
    /// 1 when the fragments read the cone trace from the light volume.
    pub light_volume_enabled: u32,
    /// Words (two `f16` texels each) per padded row of the light volume's buffer.
    pub light_row_words: u32,
    /// Alpha at which early termination counts a pixel as opaque.
    pub opaque_alpha: f32,
    /// Grid points per axis of the fog volume; 0 where the fog sums the octaves itself.
    pub fog_volume_resolution: u32,
    /// How much an unlit body voxel counts as lit in the cone trace.
    pub cone_body: f32,
    /// Physical lighting: strength of the detail erosion.
    pub physical_detail: f32,
    /// Physical lighting: world units per repeat of the detail noise.
    pub physical_detail_scale: f32,
    /// Physical lighting: weight of the scattering orders beyond the octaves.
    pub physical_tail: f32,

    /// Physical lighting: extinction, albedo, erosion, body mip level.
    pub physical_medium: [f32; 4],
    /// Physical lighting: forward g, backward g, forward weight, powder strength.
    pub physical_phase: [f32; 4],
    /// Physical lighting: the octaves' extinction, contribution and eccentricity factors, and
    /// their count.
    pub physical_octaves: [f32; 4],
    /// Physical lighting: sun irradiance (rgb) and exposure.
    pub physical_sun: [f32; 4],
    /// Physical lighting: sky radiance straight up (rgb) and the view march's steps.
    pub physical_sky_top: [f32; 4],
    /// Physical lighting: sky radiance at the horizon and below (rgb) and the sun march's steps.
    pub physical_sky_bottom: [f32; 4],
    /// 1 for physical lighting; density grid points per axis; tone map (0 ACES, 1 none);
    /// 1 when the target keeps linear HDR values (set by the renderer).
    pub physical_flags: [u32; 4],
    /// Clip to world space: unprojects a pixel to its view ray, and the scene depth.
    pub camera_world_from_clip: [[f32; 4]; 4],
    /// The target's width, height, and their inverses (set by the renderer).
    pub viewport: [f32; 4],
    /// 1 when a scene depth limits the clouds; 1 for an orthographic camera; the background
    /// (0 cumulo's sky, 1 kept, 2 transparent premultiplied, 3 transparent straight); unused.
    pub scene_flags: [u32; 4],
    /// The light camera's eye (xyz) and the half width of its square (w).
    pub light_eye: [f32; 4],
    /// The shadow map: paper extinction, steps, texels per side, 1 when made.
    pub shadow_params: [f32; 4],
    /// The near plane's distance along the view axis (may be 0 or negative for an
    /// orthographic camera); full-resolution pixels per pixel of this pass's target (1, or
    /// 1 / `render_scale` for the clouds' smaller image); the offset (x, y) in
    /// full-resolution pixels of this pass's pixels (0, or the phase's of temporal reuse).
    pub camera_near: [f32; 4],
    /// Temporal reuse: 1 where the view march jitters its start (`performance.march_jitter`
    /// with reuse on); the frame's jitter seed in [0, 1); unused ×2.
    pub temporal: [f32; 4],
    /// Paper lighting's clouds are multiplied by this colour (rgb; white without
    /// `[daylight]`); unused.
    pub paper_tint: [f32; 4],
    /// Physical lighting's computed multiple scattering (`physical.multiple = "photons"`): 1
    /// when on; unused; cells per axis of their fluence grid; unused (a batch's photons are in
    /// its own buffer, `physical_photons.rs`).
    pub physical_photons: [u32; 4],
    /// The cloud's shape (`[shape]`, `ShapeSettings::uniform`): the height (world y) below
    /// which nothing is drawn, the base's height, 1 / (the box's top − the base), the erosion
    /// at the base as a share of the top's.
    pub shape: [f32; 4],
    /// The outline's roughness (`ShapeSettings::fractal_uniform`): the largest octave's
    /// displacement (world units), its wavelength, the persistence, the finest wavelength.
    pub shape_fractal: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<FrameUniforms>() == 976);

fn vec4(v: Vec3) -> [f32; 4] {
    [v.x, v.y, v.z, 0.0]
}

fn with_w(v: [f32; 3], w: f32) -> [f32; 4] {
    [v[0], v[1], v[2], w]
}

impl FrameUniforms {
    /// The uniforms of one frame of `camera`, for a target of aspect ratio `aspect`.
    pub fn new(
        settings: &Settings,
        camera: &Camera,
        aspect: f32,
        time: f32,
        output_srgb: bool,
    ) -> Self {
        Self::with_matrices(
            settings,
            &CameraMatrices::from_camera(camera, aspect),
            time,
            output_srgb,
        )
    }

    /// The uniforms of one frame seen through `camera`'s matrices.
    pub fn with_matrices(
        settings: &Settings,
        camera: &CameraMatrices,
        time: f32,
        output_srgb: bool,
    ) -> Self {
        let light = LightCamera::new(settings);
        let camera_world_from_view = camera.world_from_view();
        let clip_from_world = camera.clip_from_world();
        let light_world_from_view = light.view_from_world.inverse();
        let center = Vec3::from(settings.volume.position);
        let (volume_min, volume_max) = settings.volume.world_box();
        let resolution = settings.volume.resolution;
        let voxel_size = ((volume_max - volume_min) / resolution as f32).min_element();
        let noise = &settings.noise;
        let mut wind_offsets = [[0.0; 4]; MAX_OCTAVES as usize];
        let mut octave_wind = Vec3::from(noise.wind);
        for offset in &mut wind_offsets {
            *offset = vec4(octave_wind * time);
            octave_wind *= noise.wind_octave_factor;
        }
        let cone = &settings.cone_trace;
        let sun = &settings.sun;
        let p = &settings.physical;
        Self {
            camera_clip_from_world: clip_from_world.to_cols_array_2d(),
            light_clip_from_world: light.clip_from_world.to_cols_array_2d(),
            camera_position: vec4(camera.position()),
            camera_right: vec4(camera_world_from_view.x_axis.truncate()),
            camera_up: vec4(camera_world_from_view.y_axis.truncate()),
            camera_forward: vec4(camera.forward()),
            light_right: vec4(light_world_from_view.x_axis.truncate()),
            light_up: vec4(light_world_from_view.y_axis.truncate()),
            light_direction: vec4(light.direction),
            sun_position: vec4(sun.position.into()),
            sun_inner_color: vec4(sun.inner_color.into()),
            sun_outer_color: vec4(sun.outer_color.into()),
            sky_color: vec4(settings.sky.color.into()),
            volume_min: vec4(volume_min),
            volume_max: vec4(volume_max),
            volume_center: vec4(center),
            wind_offsets,
            sun_inner_radius: sun.inner_radius,
            sun_outer_radius: if sun.visible { sun.outer_radius } else { 0.0 },
            voxel_size,
            resolution,
            row_stride: padded_row_texels(resolution),
            light_map_resolution: settings.volume.light_map_resolution,
            output_srgb: u32::from(output_srgb),
            cone_enabled: u32::from(cone.enabled),
            cone_steps: cone.steps,
            cone_tan_half_angle: (cone.angle * 0.5).tan(),
            cone_initial_height: cone.initial_height,
            cone_lod_offset: cone.lod_offset,
            cone_down_scaling: cone.down_scaling,
            noise_enabled: u32::from(noise.enabled),
            noise_step_size: noise.step_size,
            noise_opacity: noise.opacity,
            noise_octaves: noise.octaves,
            noise_frequency: noise.frequency,
            noise_persistence: noise.persistence,
            noise_scale: noise.scale,
            noise_min_steps: noise.min_steps,
            noise_max_steps: noise.max_steps,
            noise_min_color: noise.min_color,
            noise_color_scale: noise.color_scale,
            light_volume_enabled: u32::from(settings.performance.light_volume && cone.enabled),
            light_row_words: GridTexture::bytes_per_row(resolution, LIGHT_VOLUME_FORMAT) / 4,
            opaque_alpha: settings.performance.opaque_alpha,
            fog_volume_resolution: crate::passes::fog_volume::resolution(settings).unwrap_or(0),
            cone_body: cone.body,
            physical_detail: p.detail,
            physical_detail_scale: p.detail_scale,
            physical_tail: p.multiple_tail,

            physical_medium: [p.extinction, p.albedo, p.erosion, p.body_lod],
            physical_phase: [p.forward_g, p.back_g, p.forward_weight, p.powder],
            physical_octaves: [
                p.octave_extinction,
                p.octave_contribution,
                p.octave_eccentricity,
                p.scattering_octaves as f32,
            ],
            physical_sun: with_w(p.sun_irradiance, p.exposure),
            physical_sky_top: with_w(p.sky_top, p.view_steps_per_diagonal() as f32),
            physical_sky_bottom: with_w(p.sky_bottom, p.sun_steps as f32),
            physical_flags: [
                u32::from(settings.lighting == Lighting::Physical),
                p.density_resolution,
                match p.tone_map {
                    ToneMap::Aces => 0,
                    ToneMap::None => 1,
                },
                0,
            ],
            camera_world_from_clip: clip_from_world.inverse().to_cols_array_2d(),
            viewport: [1.0; 4],
            scene_flags: [
                0,
                u32::from(camera.is_orthographic()),
                0,
                u32::from(camera.is_reverse_z()),
            ],
            light_eye: with_w(light.eye.into(), light.half_width),
            camera_near: [camera.near_distance(), 1.0, 0.0, 0.0],
            temporal: [0.0; 4],
            paper_tint: with_w(crate::daylight::paper_tint(settings), 0.0),
            physical_photons: [
                u32::from(p.multiple == crate::settings::MultipleScattering::Photons),
                0,
                crate::passes::physical_photons::resolution(p.density_resolution),
                0,
            ],
            shape: settings.shape.uniform(volume_min.y, volume_max.y),
            shape_fractal: settings.shape.fractal_uniform(
                (volume_max - volume_min).max_element() / p.density_resolution as f32,
            ),
            shadow_params: [
                settings.shadows.paper_extinction,
                settings.shadows.steps as f32,
                settings.shadows.resolution as f32,
                f32::from(u8::from(settings.shadows.enabled)),
            ],
        }
    }

    /// Sets the target's size.
    pub fn set_viewport(&mut self, width: u32, height: u32) {
        let (w, h) = (width as f32, height as f32);
        self.viewport = [w, h, 1.0 / w, 1.0 / h];
    }

    /// Switches the light and fog volumes to what `plan` says (the settings alone allow them
    /// wherever `performance` does).
    pub fn apply(&mut self, plan: &crate::plan::FramePlan) {
        self.light_volume_enabled = u32::from(plan.light_volume);
        self.fog_volume_resolution = plan.fog_volume.unwrap_or(0);
    }

    /// The camera's world-to-clip transform as a matrix.
    pub fn camera_clip_from_world(&self) -> Mat4 {
        Mat4::from_cols_array_2d(&self.camera_clip_from_world)
    }
}
