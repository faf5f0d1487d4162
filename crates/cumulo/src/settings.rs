//! Every user-facing knob of the method, as one documented, serde-ready struct.
//!
//! The groups and defaults follow the parameter table of SPEC.md ("Parameters"), which lists the
//! original program's UI: Sun, Volume, Billboards, Cone trace (VXGI), Noise, plus the camera the
//! presets need. Units are world units (the cloud's default volume spans ±10) and seconds.
//!
//! Settings are plain data: [`Settings::validate`] is the one place that says what is allowed,
//! and the GPU never sees this struct directly (see `uniforms.rs` for the derived GPU data).

use serde::{Deserialize, Serialize};

use crate::error::SettingsError;
use crate::field::FieldParams;
use crate::shape::ShapeSettings;

/// The largest number of noise octaves the fog shader sums (keep in sync with `MAX_OCTAVES`
/// in `common.wgsl`).
pub const MAX_OCTAVES: u32 = 10;

/// The largest number of billboards a cloud may have.
pub const MAX_BILLBOARDS: u32 = 100_000;

/// A complete description of one cloud scene: sun, sky, volume, billboards, shading and camera.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// How the cloud is lit: the paper's shading, or physically based (`[physical]`).
    pub lighting: Lighting,
    /// The sun: where the light comes from, and the disc drawn in the sky.
    pub sun: SunSettings,
    /// The background.
    pub sky: SkySettings,
    /// The cloud's 3D texture: where it is, how big, how many voxels.
    pub volume: VolumeSettings,
    /// The spheres (billboards) the cloud is made of.
    pub billboards: BillboardSettings,
    /// Voxel cone tracing toward the sun (SPEC.md stage 2).
    pub cone_trace: ConeTraceSettings,
    /// Soft-particle noise fog (SPEC.md stage 3).
    pub noise: NoiseSettings,
    /// The viewer's camera.
    pub camera: CameraSettings,
    /// Switches for debugging the pipeline.
    pub debug: DebugSettings,
    /// How the frame is computed: the optimisations that keep the image (docs/PERFORMANCE.md).
    pub performance: PerformanceSettings,
    /// The physically based lighting of `lighting = "physical"` (docs/PHYSICAL.md).
    pub physical: PhysicalSettings,
    /// The cloud's shadow map, for a host's scene (docs/INTEGRATION.md).
    pub shadows: ShadowSettings,
    /// The demo world of the cumulo app (`--scene valley`): a terrain the clouds hang over. The
    /// library itself draws no terrain; a host draws its own world.
    pub terrain: TerrainSettings,
    /// Time of day: the sun and the sky from the sun's angles or the calendar (`daylight.rs`).
    pub daylight: DaylightSettings,
    /// A cloudscape: a field of many clouds over an area, drifting, forming and fading, drawn
    /// by a [`crate::Cloudscape`] (`field.rs`, `cloudscape.rs`).
    pub field: FieldParams,
    /// The cloud's flat base and how its erosion grows toward the top (`shape.rs`); a sky's
    /// clouds take theirs from their kind.
    pub shape: ShapeSettings,
    /// The air the sky is drawn from, per pixel (`atmosphere.rs`).
    pub atmosphere: crate::atmosphere::AtmosphereSettings,
    /// Where the one cloud's billboards come from: a sphere list a host read (`spheres.rs`,
    /// docs/DATA.md), or the random and hand-placed ones of `[billboards]`.
    pub source: crate::spheres::SourceSettings,
}

/// Time of day (`daylight.rs`). Where `enabled`, it replaces `sun.position`, the sun disc's
/// colours, `sky.color`, `physical.sun_irradiance`, `physical.sky_top` and
/// `physical.sky_bottom`, and tints paper lighting's clouds by the sun and the sky.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DaylightSettings {
    /// Take the sun and the sky from the time of day.
    pub enabled: bool,
    /// Take the sun's angles from `latitude_degrees`, `day_of_year` and `hour`; else from
    /// `azimuth_degrees` and `elevation_degrees`.
    pub from_calendar: bool,
    /// The sun's azimuth, degrees clockwise from north (-z; east is +x), in [-360, 360].
    pub azimuth_degrees: f32,
    /// The sun's elevation above the horizon, degrees, in [-90, 90]; below 0 is dusk and night.
    pub elevation_degrees: f32,
    /// Latitude, degrees north, in [-90, 90].
    pub latitude_degrees: f32,
    /// Day of the year, in [1, 366] (172: the northern summer solstice).
    pub day_of_year: u32,
    /// Local solar time, hours, in [0, 24] (12: the sun at its highest).
    pub hour: f32,
    /// Haze of the air (Preetham et al.'s turbidity), in [1.7, 10]: 2 very clear, 3 clear,
    /// 6 hazy.
    pub turbidity: f32,
    /// Distance of the sun's position (the light camera's eye) from the volume's centre,
    /// world units, in [1, 1000].
    pub sun_distance: f32,
    /// Multiply `physical.exposure` (and the paper's sky) as an eye adapts to the light: dusk
    /// and night are brightened, partly (`daylight::exposure_factor`).
    pub auto_exposure: bool,
}

impl Default for DaylightSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            from_calendar: false,
            azimuth_degrees: 135.0,
            elevation_degrees: 35.0,
            latitude_degrees: 47.0,
            day_of_year: 172,
            hour: 15.0,
            turbidity: 3.0,
            sun_distance: 60.0,
            auto_exposure: true,
        }
    }
}

/// The cumulo app's demo world: a seeded height field, a valley between hills, lit by the same
/// sun and shadowed by the clouds (`crates/cumulo-viewer/src/world`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainSettings {
    /// Draw the terrain (the app's `--scene valley` turns it on, `--scene none` off).
    pub enabled: bool,
    /// The terrain's center (x, z) and the height of the valley floor (y), world units, each in
    /// [-10000, 10000].
    pub center: [f32; 3],
    /// Side of the square terrain, world units, in [1, 10000].
    pub size: f32,
    /// Height of the highest hills above the valley floor, world units, in [0, 1000].
    pub height: f32,
    /// Share of the side the valley's flat floor takes, in [0, 1].
    pub valley_width: f32,
    /// Vertices per side of the height field, in [2, 1024].
    pub resolution: u32,
    /// The height field's seed.
    pub seed: u64,
    /// Ground color on the valley floor (linear RGB reflectance, each in [0, 1]).
    pub low_color: [f32; 3],
    /// Ground color on the hilltops.
    pub high_color: [f32; 3],
}

impl Default for TerrainSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            center: [25.0, -12.0, 0.0],
            size: 120.0,
            height: 24.0,
            valley_width: 0.25,
            resolution: 192,
            seed: 7,
            low_color: [0.16, 0.3, 0.1],
            high_color: [0.42, 0.38, 0.33],
        }
    }
}

/// The cloud's shadow map: each frame, the sunlight's optical depth through the cloud over a
/// square seen from the sun, which a host reads with the shipped WGSL function
/// (`cumulo::shadow::WGSL`) to shade its own surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShadowSettings {
    /// Make the shadow map every frame.
    pub enabled: bool,
    /// Texels per side, in [8, 2048] (and the device's 2D texture limit); 2048² of `rgba32float`
    /// is 64 MiB.
    pub resolution: u32,
    /// Samples along each column toward the sun, in [4, 1024].
    pub steps: u32,
    /// Paper lighting: extinction per world unit of fully inside voxels, in [0, 100]
    /// (physical lighting uses its own extinction grid).
    pub paper_extinction: f32,
}

impl Default for ShadowSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            resolution: 128,
            steps: 64,
            paper_extinction: 1.5,
        }
    }
}

/// How the cloud is lit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lighting {
    /// The paper's shading (SPEC.md §2-§4): lit-voxel counts toward the sun times the noise
    /// fog, blended billboard by billboard.
    #[default]
    Paper,
    /// A participating medium: the voxelized body eroded by the noise is an extinction field,
    /// marched along each view ray with single scattering of the sun and the sky, a two-lobe
    /// phase function and approximate multiple scattering, in linear HDR units.
    Physical,
}

/// The tone map of `lighting = "physical"` for 8-bit outputs (EXR outputs stay linear).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ToneMap {
    /// The ACES filmic curve (Narkowicz's fit).
    #[default]
    Aces,
    /// No curve: the exposed radiance clamped to [0, 1].
    None,
}

/// How `lighting = "physical"` lights the orders of scattering above the first.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MultipleScattering {
    /// Wrenninge et al.'s octaves, with weights fitted on path-traced scenes
    /// (`scattering_octaves`, `octave_*`, `multiple_tail`): cheaper, for comparison and weak
    /// hardware.
    Octaves,
    /// Computed: photons from the sun and the sky traced through the extinction grid, their
    /// track lengths gathered into a grid of the fluence (`photons` of them; docs/PHYSICAL.md).
    #[default]
    Photons,
}

/// The physically based lighting (`lighting = "physical"`). Radiances and irradiances are
/// linear RGB in arbitrary consistent units; lengths are world units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicalSettings {
    /// Extinction coefficient σt of the densest cloud, per world unit, in (0, 100].
    pub extinction: f32,
    /// Single-scattering albedo σs / σt, in [0, 1] (clouds: about 0.99).
    pub albedo: f32,
    /// How much the noise erodes the body's edges, in [0, 1]: 0 keeps the voxelized body,
    /// 1 lets the noise cut it to nothing where the noise is lowest.
    pub erosion: f32,
    /// Mip level of the volume's "inside" channel the body is read from, in [0, 4] (clamped to
    /// the volume's last level): higher is a softer, rounder body.
    pub body_lod: f32,
    /// How much a finer, billowy noise erodes the body where it is thin, in [0, 1]: 0 keeps the
    /// smooth edges of the body and the base noise, higher cuts cauliflower-like billows into
    /// them (the core, where the body is dense, is left alone). It is part of the extinction
    /// field, so the sun march, the view march and `export-density` all see it.
    pub detail: f32,
    /// World units per repeat of the detail noise, in [0.1, 1000]; its finest features are
    /// about this over 64 (three octaves of the 32³ noise texture). Smaller than the density
    /// grid's spacing it is lost between grid points.
    pub detail_scale: f32,
    /// Grid points per axis of the density (and lighting) grid, a power of two in [16, 256].
    pub density_resolution: u32,
    /// Steps of the view march across the volume's diagonal, in [8, 2048]; the march takes at
    /// most two per grid cell ([`PhysicalSettings::view_steps_per_diagonal`]), so a coarse
    /// grid (a distant cloud's level of detail, `density_resolution` 32 or less) is marched in
    /// fewer steps.
    pub view_steps: u32,
    /// Steps of each grid point's march toward the sun across the volume's diagonal, in
    /// [4, 1024].
    pub sun_steps: u32,
    /// Henyey-Greenstein asymmetry of the forward lobe, in [0, 0.99].
    pub forward_g: f32,
    /// Henyey-Greenstein asymmetry of the backward lobe, in [-0.99, 0].
    pub back_g: f32,
    /// Weight of the forward lobe, in [0, 1] (the backward lobe has the rest).
    pub forward_weight: f32,
    /// Scattering orders of the multiple-scattering approximation (Wrenninge et al. 2013), in
    /// [1, 8]; 1 is single scattering alone.
    pub scattering_octaves: u32,
    /// Each order's extinction factor `a` (optical depth times a^n), in [0, 1].
    pub octave_extinction: f32,
    /// Each order's contribution factor `b` (b^n), in [0, 1].
    pub octave_contribution: f32,
    /// Each order's phase eccentricity factor `c` (g times c^n), in [0, 1].
    pub octave_eccentricity: f32,
    /// Weight of the orders beyond `scattering_octaves`, in [0, 4]: their geometric sum
    /// `(b e)^N / (1 - b e)` scattered evenly, attenuated as order N. It lights the core of a
    /// thick cloud, where light has scattered many times, more than the edge (where the
    /// embedding e is low); 0 ends the series at `scattering_octaves`.
    pub multiple_tail: f32,
    /// Strength of the "powder" darkening of edges facing the sun, in [0, 1]; 0 is off.
    pub powder: f32,
    /// How the orders above the first are lit: `"octaves"` (fitted) or `"photons"`
    /// (computed).
    pub multiple: MultipleScattering,
    /// Photons of one estimate when `multiple = "photons"`, in [10000, 16777216]: traced at
    /// once the first time the lighting grid is made and after a lighting setting changed,
    /// else spread over `photon_frames` frames.
    pub photons: u32,
    /// Frames an estimate of the photons is spread over, in [1, 64]: each time the lighting
    /// grid is made again it traces `photons / photon_frames` photons and blends them into the
    /// estimate kept from before (weight 1 / (photon_frames + 1)), so a moving cloud's light
    /// follows it over about that many frames; 1 traces every photon every time.
    pub photon_frames: u32,
    /// Sun irradiance (color times intensity), each channel in [0, 1000].
    pub sun_irradiance: [f32; 3],
    /// Sky radiance straight up, each channel in [0, 1000].
    pub sky_top: [f32; 3],
    /// Sky radiance toward the horizon and below, each channel in [0, 1000].
    pub sky_bottom: [f32; 3],
    /// Exposure multiplier before the tone map, in (0, 1000].
    pub exposure: f32,
    /// The tone map for 8-bit outputs.
    pub tone_map: ToneMap,
}

/// The fewest photons `physical.photons` allows.
pub const MIN_PHOTONS: u32 = 10_000;
/// The most photons `physical.photons` allows.
pub const MAX_PHOTONS: u32 = 1 << 24;

impl Default for PhysicalSettings {
    fn default() -> Self {
        Self {
            extinction: 4.0,
            albedo: 0.99,
            erosion: 0.85,
            body_lod: 1.0,
            detail: 0.8,
            detail_scale: 6.0,
            density_resolution: 64,
            view_steps: 192,
            sun_steps: 96,
            forward_g: 0.8,
            back_g: -0.3,
            forward_weight: 0.7,
            scattering_octaves: 6,
            octave_extinction: 0.631,
            octave_contribution: 0.934,
            octave_eccentricity: 0.541,
            multiple_tail: 0.085,
            powder: 0.0,
            multiple: MultipleScattering::Photons,
            photons: 2_000_000,
            photon_frames: 32,
            sun_irradiance: [6.0, 5.8, 5.4],
            sky_top: [0.2, 0.4, 0.9],
            sky_bottom: [0.6, 0.7, 0.85],
            exposure: 0.6,
            tone_map: ToneMap::Aces,
        }
    }
}

impl PhysicalSettings {
    /// The view march's steps across the volume's diagonal: `view_steps`, at most two per grid
    /// cell along it (2√3 `density_resolution`). The grids are trilinear between their points,
    /// and the march's start is jittered frame to frame under temporal reuse, so finer steps
    /// cost time without adding detail.
    pub fn view_steps_per_diagonal(&self) -> u32 {
        let two_per_cell = (2.0 * 3f32.sqrt() * self.density_resolution as f32).ceil() as u32;
        self.view_steps.min(two_per_cell).max(1)
    }
}

/// The sun (SPEC.md §0, "Sun").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SunSettings {
    /// World position of the sun; the light camera looks from it toward the volume. Each
    /// component in [-100, 100], away from the volume's center. A sun inside the volume lights
    /// the cloud from its direction as seen from the center.
    pub position: [f32; 3],
    /// Color inside the inner radius of the disc, each channel in [0, 1].
    pub inner_color: [f32; 3],
    /// Color the disc fades to at its outer radius, each channel in [0, 1].
    pub outer_color: [f32; 3],
    /// Radius of the solid part of the disc, world units, in [0, 10].
    pub inner_radius: f32,
    /// Radius where the disc has faded out, world units, in [0, 10], at least `inner_radius`.
    pub outer_radius: f32,
    /// Whether the disc is drawn (the sun lights the cloud either way).
    pub visible: bool,
}

impl Default for SunSettings {
    fn default() -> Self {
        Self {
            position: [5.0, 20.0, -5.0],
            inner_color: [1.0, 1.0, 1.0],
            outer_color: [1.0, 1.0, 0.0],
            inner_radius: 1.0,
            outer_radius: 2.0,
            visible: true,
        }
    }
}

/// The background (SPEC.md §0: the clear color).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SkySettings {
    /// Clear color, each channel in [0, 1]. Written to 8-bit outputs as is (no sRGB
    /// encoding), so the default shows as (51, 77, 128) like the paper's images (the
    /// original's (0.2, 0.3, 0.5); green is 77/255 so every rasterizer rounds it to 77).
    pub color: [f32; 3],
}

impl Default for SkySettings {
    fn default() -> Self {
        Self {
            color: [0.2, 77.0 / 255.0, 0.5],
        }
    }
}

/// The cloud volume (SPEC.md §0, "One cloud volume").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VolumeSettings {
    /// World position of the volume's center; billboard offsets are relative to it. Each
    /// component in [-1000, 1000].
    pub position: [f32; 3],
    /// Local lower bound of the box on each axis, in [-20, -0.1]. The reference starts at ±5;
    /// its UI's "Scale" slider s sets every bound to ±s, but only once moved: the figures'
    /// "volume scale 10" leaves ±5, and Figure 12's 9.8 is ±9.8 (SPEC.md §0).
    pub bounds_min: [f32; 3],
    /// Local upper bound of the box on each axis, in [0.1, 20].
    pub bounds_max: [f32; 3],
    /// Multiplies every billboard's radius (the paper's "Fluffiness"), in [0.01, 2].
    pub fluffiness: f32,
    /// Voxels along each axis of the 3D texture: a power of two in [8, 256] (the paper: 32).
    pub resolution: u32,
    /// Levels of the volume's mip chain, level 0 included, in [1, log2(resolution) + 1]. The
    /// reference had 4 (32³ down to 4³); the cone trace's level of detail is clamped to the
    /// last one, and its samples beyond the volume read that level's edge texels, so fewer
    /// levels keep the sun-side shell bright where a full chain would read the whole volume's
    /// average (SPEC.md §1, "Mips").
    pub mip_levels: u32,
    /// Width and height in texels of the light's position map (pass 1's target), in
    /// [16, 4096]. The original used the window's size; a map a few times finer than the
    /// volume is enough and cheaper.
    pub light_map_resolution: u32,
}

impl VolumeSettings {
    /// The box in world units: its low and high corners.
    pub fn world_box(&self) -> (glam::Vec3, glam::Vec3) {
        let centre = glam::Vec3::from(self.position);
        (
            centre + glam::Vec3::from(self.bounds_min),
            centre + glam::Vec3::from(self.bounds_max),
        )
    }
}

impl Default for VolumeSettings {
    fn default() -> Self {
        Self {
            position: [25.0, 0.0, 0.0],
            bounds_min: [-5.0; 3],
            bounds_max: [5.0; 3],
            fluffiness: 1.0,
            resolution: 32,
            mip_levels: 4,
            light_map_resolution: 256,
        }
    }
}

/// One sphere of the cloud, relative to the volume's position.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Billboard {
    /// Sphere center relative to `volume.position`, each component in [-100, 100].
    pub offset: [f32; 3],
    /// Sphere radius before `volume.fluffiness`, in (0, 100].
    pub radius: f32,
    /// The sphere's share of the cloud's density, in (0, 1]; 1, the cloud's own, when unset
    /// (and then not written). Physical lighting's extinction (after the erosion) and paper
    /// lighting's fog and body take it (docs/DATA.md, "A density per sphere").
    #[serde(default = "full_density", skip_serializing_if = "is_full_density")]
    pub density: f32,
}

fn full_density() -> f32 {
    1.0
}

fn is_full_density(density: &f32) -> bool {
    *density == 1.0
}

/// How the cloud's billboards are made (SPEC.md §0, "Billboards").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BillboardSettings {
    /// Seed of the generator that places the random billboards; the same seed gives the same
    /// cloud.
    pub seed: u64,
    /// Number of random billboards, in [0, 100000].
    pub count: u32,
    /// Lower corner of the box the random offsets are drawn from, each component in
    /// [-100, 100]. The reference's start-up cloud uses ±2.5; its UI's random-cloud slider
    /// had one number for all axes (±3).
    pub offset_min: [f32; 3],
    /// Upper corner of that box, each component in [-100, 100] and at least `offset_min`'s.
    pub offset_max: [f32; 3],
    /// Lower bound of the random radii, in (0, 100].
    pub radius_min: f32,
    /// Upper bound of the random radii, in (0, 100], at least `radius_min`.
    pub radius_max: f32,
    /// Billboards placed by hand, drawn after the random ones.
    pub extra: Vec<Billboard>,
}

impl Default for BillboardSettings {
    fn default() -> Self {
        Self {
            seed: 1,
            count: 200,
            offset_min: [-2.5; 3],
            offset_max: [2.5; 3],
            radius_min: 1.0,
            radius_max: 2.5,
            extra: Vec::new(),
        }
    }
}

/// Voxel cone tracing toward the sun (SPEC.md §2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConeTraceSettings {
    /// Whether the cone trace lights the cloud; off, the fog alone is drawn.
    pub enabled: bool,
    /// Samples along the cone, in [1, 64].
    pub steps: u32,
    /// Full opening angle of the cone, radians, in [0, 3.1].
    pub angle: f32,
    /// Distance of the first sample from the surface, in voxels, in [0, 1].
    pub initial_height: f32,
    /// Added to each sample's mip level, in [0, 5].
    pub lod_offset: f32,
    /// Divides the accumulated light (the paper's "down scaling"), in [0.01, 10].
    pub down_scaling: f32,
    /// How much a voxel of the cloud's body that is not lit counts as lit, in [0, 1]. 0 is the
    /// method as written: only the lit shell lights. At the time of the paper's figures the
    /// reference stored 0.123456789 (31/255 in its R8 volume) for "inside" and its test meant
    /// to skip such voxels never matched, so the body counted as 31/255 of a lit voxel; the
    /// figure presets that look closer to the paper with it use 31/255 (SPEC.md §2).
    pub body: f32,
}

impl Default for ConeTraceSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            steps: 16,
            angle: 0.9,
            initial_height: 0.1,
            lod_offset: 0.0,
            down_scaling: 1.0,
            body: 0.0,
        }
    }
}

/// Soft-particle noise fog and its animation (SPEC.md §3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseSettings {
    /// Whether the fog shapes the cloud; off, the cone trace alone is drawn.
    pub enabled: bool,
    /// Seed of the noise texture; the same seed gives the same bytes.
    pub seed: u64,
    /// Texels along each axis of the noise texture: a power of two in [4, 128] (paper: 32).
    pub resolution: u32,
    /// March step in noise-texture units, in [0.001, 1].
    pub step_size: f32,
    /// Multiplies the accumulated opacity, in [0.1, 40].
    pub opacity: f32,
    /// Octaves summed per sample, in [1, 10].
    pub octaves: u32,
    /// Frequency multiplier from one octave to the next, in [0.01, 10].
    pub frequency: f32,
    /// Amplitude multiplier from one octave to the next, in [0.01, 1].
    pub persistence: f32,
    /// Wind of octave 0, noise-texture units per second, each component in [-1, 1].
    pub wind: [f32; 3],
    /// Octave k moves with `wind * wind_octave_factor^k`, in [0, 4]; 1 moves every octave
    /// with the same offset.
    pub wind_octave_factor: f32,
    /// World units per noise-texture repeat, in [0.1, 1000].
    pub scale: f32,
    /// Fewest samples per ray, in [2, 64].
    pub min_steps: u32,
    /// Most samples per ray, in [2, 64], at least `min_steps`.
    pub max_steps: u32,
    /// Grey of an unlit fog sample, in [0, 1].
    pub min_color: f32,
    /// Grey added by the half-Lambert light term, in [0, 1].
    pub color_scale: f32,
}

impl Default for NoiseSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            seed: 7,
            resolution: 32,
            step_size: 0.01,
            opacity: 4.0,
            octaves: 4,
            frequency: 3.0,
            persistence: 0.5,
            wind: [0.01, 0.0, 0.0],
            wind_octave_factor: 1.0,
            scale: 40.0,
            min_steps: 2,
            max_steps: 8,
            min_color: 0.2,
            color_scale: 0.45,
        }
    }
}

/// A perspective camera (SPEC.md §0, "Camera").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSettings {
    /// Eye position, world units, each component in [-10000, 10000].
    pub position: [f32; 3],
    /// Point looked at; must differ from `position`.
    pub target: [f32; 3],
    /// Vertical field of view, degrees, in [1, 170].
    pub fov_y_degrees: f32,
    /// Near plane distance, in (0, 100].
    pub near: f32,
    /// Far plane distance, greater than `near`, at most 1e6.
    pub far: f32,
    /// Frame the picture as the reference did, to lay renders over the paper's figures: it
    /// passed 45 as radians (a vertical field of view of about 58.3°, tan of half 0.558) and
    /// divided width by height in integers (1280/720 = 1), so its images are stretched
    /// horizontally (1.78x at 16:9). On, `fov_y_degrees` is not used.
    pub paper_framing: bool,
}

impl Default for CameraSettings {
    fn default() -> Self {
        Self {
            position: [0.0, 0.0, 0.0],
            target: [25.0, 0.0, 0.0],
            fov_y_degrees: 45.0,
            near: 0.01,
            far: 2500.0,
            paper_framing: false,
        }
    }
}

/// Switches for looking inside the pipeline (SPEC.md table, "Debug").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DebugSettings {
    /// Re-voxelize from the light every frame (passes 1, 2 and the mips). Off, the volume
    /// keeps what the last voxelization wrote (the first frame, or the first after a change
    /// of resolution, still voxelizes).
    pub voxelize: bool,
}

impl Default for DebugSettings {
    fn default() -> Self {
        Self { voxelize: true }
    }
}

/// How the frame is computed. Each switch keeps the picture within the golden-image tolerance
/// of the first implementation (both off), which `cumulo bench --compare` measures side by side.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerformanceSettings {
    /// Trace the cone toward the sun once per voxel each frame, in a compute pass, and let each
    /// billboard fragment read the result with one trilinear lookup, instead of tracing the cone
    /// from every fragment.
    pub light_volume: bool,
    /// Sum the noise octaves once per frame on a grid over the volume, fine enough for two
    /// grid points per texel of the finest octave, and let each fog sample inside it make one
    /// lookup instead of one per octave. Where the finest octave would need more than 128
    /// grid points per axis, the fog sums the octaves itself.
    pub fog_volume: bool,
    /// Use the light and fog volumes only in frames where they cost less than the work they
    /// save, judged from the billboards' estimated fragments (`plan.rs`); off, whenever they
    /// are on.
    pub automatic: bool,
    /// Draw the billboards front to back into a float accumulation image, in batches, and skip
    /// the fragments of pixels that earlier batches already made opaque; the sky is composited
    /// under the result. Off, the billboards are blended back to front into the target.
    pub early_termination: bool,
    /// Accumulated alpha at which a pixel counts as opaque for `early_termination`, in
    /// [0.9, 1]: what is behind it can change it by at most `1 - opaque_alpha`.
    pub opaque_alpha: f32,
    /// Billboards drawn between two opacity checks of `early_termination`, in [1, 100000].
    pub batch_size: u32,
    /// The clouds' resolution per axis as a share of the target's, in [0.25, 1]: below 1 the
    /// billboards (paper lighting) or the view march (physical) are drawn into a smaller
    /// image, then upsampled into the target with a filter that keeps the host's depth edges
    /// (`passes/upsample.*`); the sky and the sun stay at full resolution.
    pub render_scale: f32,
    /// Temporal reuse: each frame draws the clouds at one of this many sub-pixel phases (one
    /// pixel of every 2x2 block for 4, of every 4x4 block for 16; 1 is off) and fills the
    /// other pixels from the earlier frames, reprojected with the camera's motion and the
    /// cloud's depth and clamped to this frame's neighbourhood (`passes/temporal.*`). A still
    /// frame converges to the full-resolution image within this many frames; no pixel is
    /// older than that under a still camera. Combines with `render_scale`.
    pub temporal_phases: u32,
    /// With temporal reuse, start each view ray's march (physical lighting) at a per-pixel,
    /// per-frame offset within its first step, so that the history averages the steps'
    /// banding away.
    pub march_jitter: bool,
    /// Re-voxelize a cloud only when its billboards (relative to its volume) or its lit side
    /// (the direction of the sun, at the volume's bounding sphere) moved by more than this many
    /// voxels since it was last voxelized, in [0, 4]. 0 re-voxelizes every cloud every frame,
    /// as the paper does; a cloud that only drifts keeps its voxelization at any value (it
    /// moves with its volume). Above 0, physical lighting's grids are kept the same way: made
    /// again when the cloud was re-voxelized, its noise moved by more than this many grid
    /// cells relative to it, its extinction changed by more than 2%, or (the lighting grid)
    /// another set of clouds shades it; paper lighting's light volume and shadow map until the
    /// next voxelization, its fog volume until the noise moved by this many of its cells.
    pub revoxelize_voxels: f32,
    /// Physical lighting in a sky, with `revoxelize_voxels` above 0: at most this many drawn
    /// clouds make their grids in a frame (0: no limit). Those without grids yet always do,
    /// then those that waited longest; the others draw with the grids they have and stay due.
    /// Bounds the frame's grid work however many clouds `revoxelize_voxels` finds due, at the
    /// cost of grids a few frames late (docs/PERFORMANCE.md).
    pub grids_per_frame: u32,
}

/// The largest `performance.grids_per_frame`.
pub const MAX_GRIDS_PER_FRAME: u32 = 4096;

/// The allowed values of `performance.temporal_phases`.
pub const TEMPORAL_PHASES: [u32; 3] = [1, 4, 16];

impl Default for PerformanceSettings {
    fn default() -> Self {
        Self {
            light_volume: true,
            fog_volume: true,
            automatic: true,
            early_termination: false,
            opaque_alpha: 0.998,
            batch_size: 8,
            render_scale: 1.0,
            temporal_phases: 1,
            march_jitter: true,
            revoxelize_voxels: 0.0,
            grids_per_frame: 0,
        }
    }
}

impl PerformanceSettings {
    /// The first implementation: every optimisation off.
    pub fn first_implementation() -> Self {
        Self {
            light_volume: false,
            fog_volume: false,
            early_termination: false,
            render_scale: 1.0,
            temporal_phases: 1,
            ..Self::default()
        }
    }
}

impl Settings {
    /// Parses TOML text. Missing keys take their defaults; unknown keys, wrong types and
    /// out-of-range values are errors naming the key.
    pub fn from_toml_str(text: &str) -> Result<Self, SettingsError> {
        let settings: Settings = toml::from_str(text)
            .map_err(|e| SettingsError::Toml(with_suggestion(e.to_string())))?;
        settings.validate()?;
        Ok(settings)
    }

    /// The settings as TOML text, every key written.
    pub fn to_toml_string(&self) -> String {
        // Serializing plain structs of numbers, bools and arrays cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every field against its documented range. This is the one place where what is
    /// allowed is decided.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.source.validate()?;
        let sun = &self.sun;
        vec3_in("sun.position", sun.position, -100.0, 100.0)?;
        vec3_in("sun.inner_color", sun.inner_color, 0.0, 1.0)?;
        vec3_in("sun.outer_color", sun.outer_color, 0.0, 1.0)?;
        in_range("sun.inner_radius", sun.inner_radius, 0.0, 10.0)?;
        in_range("sun.outer_radius", sun.outer_radius, sun.inner_radius, 10.0)?;
        vec3_in("sky.color", self.sky.color, 0.0, 1.0)?;

        let volume = &self.volume;
        vec3_in("volume.position", volume.position, -1000.0, 1000.0)?;
        vec3_in("volume.bounds_min", volume.bounds_min, -20.0, -0.1)?;
        vec3_in("volume.bounds_max", volume.bounds_max, 0.1, 20.0)?;
        in_range("volume.fluffiness", volume.fluffiness, 0.01, 2.0)?;
        power_of_two_in("volume.resolution", volume.resolution, 8, 256)?;
        count_in(
            "volume.mip_levels",
            volume.mip_levels,
            1,
            volume.resolution.ilog2() + 1,
        )?;
        count_in(
            "volume.light_map_resolution",
            volume.light_map_resolution,
            16,
            4096,
        )?;
        let sun_local = glam::Vec3::from(sun.position) - glam::Vec3::from(volume.position);
        if sun_local.length() < 1e-3 {
            return Err(SettingsError::OutOfRange {
                key: "sun.position".into(),
                value: format!("{:?}", sun.position),
                allowed: "a point away from volume.position (the light needs a direction)".into(),
            });
        }

        let boards = &self.billboards;
        count_in("billboards.count", boards.count, 0, MAX_BILLBOARDS)?;
        vec3_in("billboards.offset_min", boards.offset_min, -100.0, 100.0)?;
        vec3_in("billboards.offset_max", boards.offset_max, -100.0, 100.0)?;
        for (axis, (min, max)) in ["x", "y", "z"]
            .iter()
            .zip(boards.offset_min.iter().zip(boards.offset_max))
        {
            in_range(&format!("billboards.offset_max.{axis}"), max, *min, 100.0)?;
        }
        positive_at_most("billboards.radius_min", boards.radius_min, 100.0)?;
        in_range(
            "billboards.radius_max",
            boards.radius_max,
            boards.radius_min,
            100.0,
        )?;
        let total = boards.count as usize + boards.extra.len();
        if total > MAX_BILLBOARDS as usize {
            return Err(SettingsError::OutOfRange {
                key: "billboards.extra".into(),
                value: format!("{total} billboards in all"),
                allowed: format!("at most {MAX_BILLBOARDS} billboards, count plus extra"),
            });
        }
        for (i, board) in boards.extra.iter().enumerate() {
            vec3_in(
                &format!("billboards.extra[{i}].offset"),
                board.offset,
                -100.0,
                100.0,
            )?;
            positive_at_most(
                &format!("billboards.extra[{i}].radius"),
                board.radius,
                100.0,
            )?;
            positive_at_most(
                &format!("billboards.extra[{i}].density"),
                board.density,
                1.0,
            )?;
        }

        let cone = &self.cone_trace;
        count_in("cone_trace.steps", cone.steps, 1, 64)?;
        in_range("cone_trace.angle", cone.angle, 0.0, 3.1)?;
        in_range("cone_trace.initial_height", cone.initial_height, 0.0, 1.0)?;
        in_range("cone_trace.lod_offset", cone.lod_offset, 0.0, 5.0)?;
        in_range("cone_trace.down_scaling", cone.down_scaling, 0.01, 10.0)?;
        in_range("cone_trace.body", cone.body, 0.0, 1.0)?;

        let noise = &self.noise;
        power_of_two_in("noise.resolution", noise.resolution, 4, 128)?;
        in_range("noise.step_size", noise.step_size, 0.001, 1.0)?;
        in_range("noise.opacity", noise.opacity, 0.1, 40.0)?;
        count_in("noise.octaves", noise.octaves, 1, MAX_OCTAVES)?;
        in_range("noise.frequency", noise.frequency, 0.01, 10.0)?;
        in_range("noise.persistence", noise.persistence, 0.01, 1.0)?;
        vec3_in("noise.wind", noise.wind, -1.0, 1.0)?;
        in_range(
            "noise.wind_octave_factor",
            noise.wind_octave_factor,
            0.0,
            4.0,
        )?;
        in_range("noise.scale", noise.scale, 0.1, 1000.0)?;
        count_in("noise.min_steps", noise.min_steps, 2, 64)?;
        count_in("noise.max_steps", noise.max_steps, noise.min_steps, 64)?;
        in_range("noise.min_color", noise.min_color, 0.0, 1.0)?;
        in_range("noise.color_scale", noise.color_scale, 0.0, 1.0)?;

        let physical = &self.physical;
        positive_at_most("physical.extinction", physical.extinction, 100.0)?;
        in_range("physical.albedo", physical.albedo, 0.0, 1.0)?;
        in_range("physical.erosion", physical.erosion, 0.0, 1.0)?;
        in_range("physical.body_lod", physical.body_lod, 0.0, 4.0)?;
        in_range("physical.detail", physical.detail, 0.0, 1.0)?;
        in_range("physical.detail_scale", physical.detail_scale, 0.1, 1000.0)?;
        power_of_two_in(
            "physical.density_resolution",
            physical.density_resolution,
            16,
            256,
        )?;
        count_in("physical.view_steps", physical.view_steps, 8, 2048)?;
        count_in("physical.sun_steps", physical.sun_steps, 4, 1024)?;
        in_range("physical.forward_g", physical.forward_g, 0.0, 0.99)?;
        in_range("physical.back_g", physical.back_g, -0.99, 0.0)?;
        in_range("physical.forward_weight", physical.forward_weight, 0.0, 1.0)?;
        count_in(
            "physical.scattering_octaves",
            physical.scattering_octaves,
            1,
            8,
        )?;
        in_range(
            "physical.octave_extinction",
            physical.octave_extinction,
            0.0,
            1.0,
        )?;
        in_range(
            "physical.octave_contribution",
            physical.octave_contribution,
            0.0,
            1.0,
        )?;
        in_range(
            "physical.octave_eccentricity",
            physical.octave_eccentricity,
            0.0,
            1.0,
        )?;
        in_range("physical.multiple_tail", physical.multiple_tail, 0.0, 4.0)?;
        in_range("physical.powder", physical.powder, 0.0, 1.0)?;
        count_in(
            "physical.photons",
            physical.photons,
            MIN_PHOTONS,
            MAX_PHOTONS,
        )?;
        count_in("physical.photon_frames", physical.photon_frames, 1, 64)?;
        vec3_in(
            "physical.sun_irradiance",
            physical.sun_irradiance,
            0.0,
            1000.0,
        )?;
        vec3_in("physical.sky_top", physical.sky_top, 0.0, 1000.0)?;
        vec3_in("physical.sky_bottom", physical.sky_bottom, 0.0, 1000.0)?;
        positive_at_most("physical.exposure", physical.exposure, 1000.0)?;

        let terrain = &self.terrain;
        vec3_in("terrain.center", terrain.center, -10000.0, 10000.0)?;
        in_range("terrain.size", terrain.size, 1.0, 10000.0)?;
        in_range("terrain.height", terrain.height, 0.0, 1000.0)?;
        in_range("terrain.valley_width", terrain.valley_width, 0.0, 1.0)?;
        count_in("terrain.resolution", terrain.resolution, 2, 1024)?;
        vec3_in("terrain.low_color", terrain.low_color, 0.0, 1.0)?;
        vec3_in("terrain.high_color", terrain.high_color, 0.0, 1.0)?;

        let daylight = &self.daylight;
        in_range(
            "daylight.azimuth_degrees",
            daylight.azimuth_degrees,
            -360.0,
            360.0,
        )?;
        in_range(
            "daylight.elevation_degrees",
            daylight.elevation_degrees,
            -90.0,
            90.0,
        )?;
        in_range(
            "daylight.latitude_degrees",
            daylight.latitude_degrees,
            -90.0,
            90.0,
        )?;
        count_in("daylight.day_of_year", daylight.day_of_year, 1, 366)?;
        in_range("daylight.hour", daylight.hour, 0.0, 24.0)?;
        in_range("daylight.turbidity", daylight.turbidity, 1.7, 10.0)?;
        in_range("daylight.sun_distance", daylight.sun_distance, 1.0, 1000.0)?;

        self.field.validate()?;
        self.shape.validate()?;
        self.atmosphere.validate()?;

        let shadows = &self.shadows;
        count_in("shadows.resolution", shadows.resolution, 8, 2048)?;
        count_in("shadows.steps", shadows.steps, 4, 1024)?;
        in_range(
            "shadows.paper_extinction",
            shadows.paper_extinction,
            0.0,
            100.0,
        )?;

        let performance = &self.performance;
        in_range(
            "performance.opaque_alpha",
            performance.opaque_alpha,
            0.9,
            1.0,
        )?;
        in_range(
            "performance.render_scale",
            performance.render_scale,
            0.25,
            1.0,
        )?;
        in_range(
            "performance.revoxelize_voxels",
            performance.revoxelize_voxels,
            0.0,
            4.0,
        )?;
        count_in(
            "performance.grids_per_frame",
            performance.grids_per_frame,
            0,
            MAX_GRIDS_PER_FRAME,
        )?;
        if !TEMPORAL_PHASES.contains(&performance.temporal_phases) {
            return Err(SettingsError::OutOfRange {
                key: "performance.temporal_phases".into(),
                value: performance.temporal_phases.to_string(),
                allowed: "1 (off), 4 (one pixel of each 2x2 block a frame) or 16 (of each 4x4)"
                    .into(),
            });
        }
        count_in(
            "performance.batch_size",
            performance.batch_size,
            1,
            MAX_BILLBOARDS,
        )?;

        let camera = &self.camera;
        vec3_in("camera.position", camera.position, -10000.0, 10000.0)?;
        vec3_in("camera.target", camera.target, -10000.0, 10000.0)?;
        let view = glam::Vec3::from(camera.target) - glam::Vec3::from(camera.position);
        if view.length() < 1e-4 {
            return Err(SettingsError::OutOfRange {
                key: "camera.target".into(),
                value: format!("{:?}", camera.target),
                allowed: "a point different from camera.position".into(),
            });
        }
        in_range("camera.fov_y_degrees", camera.fov_y_degrees, 1.0, 170.0)?;
        positive_at_most("camera.near", camera.near, 100.0)?;
        if !(camera.far.is_finite() && camera.far > camera.near && camera.far <= 1e6) {
            return Err(SettingsError::OutOfRange {
                key: "camera.far".into(),
                value: camera.far.to_string(),
                allowed: format!("greater than camera.near ({}) and at most 1e6", camera.near),
            });
        }
        Ok(())
    }
}

/// Adds "did you mean `x`?" to an unknown-field message, naming the valid key nearest to the
/// unknown one (by edit distance).
fn with_suggestion(message: String) -> String {
    let Some(rest) = message.split("unknown field `").nth(1) else {
        return message;
    };
    let Some((unknown, expected)) = rest.split_once('`') else {
        return message;
    };
    let nearest = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .min_by_key(|candidate| edit_distance(unknown, candidate));
    match nearest {
        Some(name) => format!("{}\ndid you mean `{name}`?", message.trim_end()),
        None => message,
    }
}

/// Levenshtein distance between two short keys.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (above + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != *cb));
            diagonal = above;
        }
    }
    row[b.len()]
}

pub(crate) fn in_range(key: &str, value: f32, min: f32, max: f32) -> Result<(), SettingsError> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(SettingsError::OutOfRange {
            key: key.into(),
            value: value.to_string(),
            allowed: format!("a number in [{min}, {max}]"),
        })
    }
}

pub(crate) fn positive_at_most(key: &str, value: f32, max: f32) -> Result<(), SettingsError> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(SettingsError::OutOfRange {
            key: key.into(),
            value: value.to_string(),
            allowed: format!("a number in (0, {max}]"),
        })
    }
}

pub(crate) fn vec3_in(key: &str, value: [f32; 3], min: f32, max: f32) -> Result<(), SettingsError> {
    for (axis, component) in ["x", "y", "z"].iter().zip(value) {
        in_range(&format!("{key}.{axis}"), component, min, max)?;
    }
    Ok(())
}

pub(crate) fn count_in(key: &str, value: u32, min: u32, max: u32) -> Result<(), SettingsError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(SettingsError::OutOfRange {
            key: key.into(),
            value: value.to_string(),
            allowed: format!("a whole number in [{min}, {max}]"),
        })
    }
}

fn power_of_two_in(key: &str, value: u32, min: u32, max: u32) -> Result<(), SettingsError> {
    if value.is_power_of_two() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(SettingsError::OutOfRange {
            key: key.into(),
            value: value.to_string(),
            allowed: format!("a power of two in [{min}, {max}]"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A three-component value is checked component by component, and the error names the
    /// component: `sky.color.y` = 1.5 is refused, as are `noise.wind.z` = 2 and
    /// `camera.position.x` = NaN.
    #[test]
    fn a_vector_out_of_range_is_refused_by_its_component() {
        let mut settings = Settings::default();
        settings.sky.color = [0.5, 1.5, 0.2];
        let error = settings.validate().expect_err("sky.color.y").to_string();
        assert!(error.contains("sky.color.y"), "{error}");
        let mut settings = Settings::default();
        settings.noise.wind = [0.0, 0.0, 2.0];
        let error = settings.validate().expect_err("noise.wind.z").to_string();
        assert!(error.contains("noise.wind.z"), "{error}");
        let mut settings = Settings::default();
        settings.camera.position = [f32::NAN, 0.0, 0.0];
        let error = settings
            .validate()
            .expect_err("camera.position.x")
            .to_string();
        assert!(error.contains("camera.position.x"), "{error}");
    }

    /// The sun must stand away from the volume's centre wherever the volume is: a sun at the
    /// centre of a volume moved to (5, -3, 7) is refused by name; a sun at the origin, away
    /// from that centre, is not.
    #[test]
    fn a_sun_at_the_volume_s_centre_is_refused_wherever_the_volume_is() {
        let mut settings = Settings::default();
        settings.volume.position = [5.0, -3.0, 7.0];
        settings.sun.position = [5.0, -3.0, 7.0];
        let error = settings
            .validate()
            .expect_err("the sun at the centre")
            .to_string();
        assert!(error.contains("sun.position"), "{error}");
        settings.sun.position = [0.0, 0.0, 0.0];
        assert!(settings.validate().is_ok(), "a sun away from the centre");
    }

    /// A volume has at most its full mip chain (log2 of its resolution plus one levels): six
    /// for 32³, seven refused by name; and the camera's far plane must be finite, beyond the
    /// near one and at most 1e6.
    #[test]
    fn the_mip_chain_and_the_far_plane_are_bounded() {
        let mut settings = Settings::default();
        settings.volume.resolution = 32;
        settings.volume.mip_levels = 6;
        assert!(settings.validate().is_ok(), "the full chain");
        settings.volume.mip_levels = 7;
        let error = settings.validate().expect_err("past the chain").to_string();
        assert!(error.contains("volume.mip_levels"), "{error}");
        let mut settings = Settings::default();
        for far in [f32::INFINITY, f32::NAN, 2.0e6, settings.camera.near / 2.0] {
            settings.camera.far = far;
            let error = settings
                .validate()
                .expect_err("a bad far plane")
                .to_string();
            assert!(error.contains("camera.far"), "far {far}: {error}");
        }
        settings.camera.far = 1.0e6;
        assert!(settings.validate().is_ok(), "1e6 is allowed");
    }

    /// The edit distance behind "did you mean" is Levenshtein's: insertions, deletions and
    /// substitutions, one each.
    #[test]
    fn the_edit_distance_is_levenshtein_s() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("flaw", "lawn"), 2);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("abc", ""), 3);
        assert_eq!(edit_distance("opacity", "opacity"), 0);
        assert_eq!(edit_distance("octaves", "octave"), 1);
    }

    /// Billboards in all (count plus extra) are limited to `MAX_BILLBOARDS`: at the limit
    /// valid, one more refused naming `billboards.extra`.
    #[test]
    fn billboards_in_all_are_limited() {
        let mut settings = Settings::default();
        settings.billboards.count = MAX_BILLBOARDS - 1;
        let board = Billboard {
            offset: [0.0; 3],
            radius: 1.0,
            density: 1.0,
        };
        settings.billboards.extra = vec![board];
        assert!(settings.validate().is_ok(), "at the limit");
        settings.billboards.extra.push(board);
        let error = settings
            .validate()
            .expect_err("one past the limit")
            .to_string();
        assert!(error.contains("billboards.extra"), "{error}");
    }

    /// The volume's box is its position plus its bounds, corner by corner.
    #[test]
    fn the_world_box_is_the_bounds_about_the_position() {
        let volume = VolumeSettings {
            position: [10.0, -5.0, 3.0],
            bounds_min: [-2.0, -3.0, -4.0],
            bounds_max: [6.0, 7.0, 8.0],
            ..VolumeSettings::default()
        };
        let (low, high) = volume.world_box();
        assert_eq!(low, glam::Vec3::new(8.0, -8.0, -1.0));
        assert_eq!(high, glam::Vec3::new(16.0, 2.0, 11.0));
    }

    /// Two steps per grid cell along the diagonal cap the view march: a 64³ grid keeps the
    /// default 192 (the cap is 222), a 32³ grid is marched in 111, a 16³ in 56; fewer asked
    /// for stay as asked.
    #[test]
    fn the_view_march_takes_at_most_two_steps_per_grid_cell() {
        let steps = |view_steps, density_resolution| {
            PhysicalSettings {
                view_steps,
                density_resolution,
                ..PhysicalSettings::default()
            }
            .view_steps_per_diagonal()
        };
        assert_eq!(steps(192, 64), 192);
        assert_eq!(steps(2048, 64), 222);
        assert_eq!(steps(192, 32), 111);
        assert_eq!(steps(192, 16), 56);
        assert_eq!(steps(8, 16), 8);
    }

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let settings = Settings::default();
        settings.validate().expect("defaults must be valid");
        let text = settings.to_toml_string();
        assert_eq!(Settings::from_toml_str(&text).expect("parse"), settings);
    }

    #[test]
    fn unknown_key_is_rejected_with_its_name() {
        let err =
            Settings::from_toml_str("[cone_trace]\nstepz = 3\n").expect_err("must be refused");
        let message = err.to_string();
        assert!(message.contains("stepz"), "{message}");
        assert!(
            message.contains("steps"),
            "expected the valid names: {message}"
        );
    }

    #[test]
    fn unknown_key_suggests_the_nearest_valid_name() {
        let message = Settings::from_toml_str("[noise]\noctavs = 3\n")
            .expect_err("must be refused")
            .to_string();
        assert!(message.contains("did you mean `octaves`?"), "{message}");
        assert!(message.contains("line 2"), "{message}");
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn wrong_type_names_the_key() {
        let err =
            Settings::from_toml_str("[noise]\noctaves = \"four\"\n").expect_err("must be refused");
        assert!(err.to_string().contains("octaves"), "{err}");
    }

    #[test]
    fn out_of_range_names_key_value_and_range() {
        let err =
            Settings::from_toml_str("[cone_trace]\nsteps = 99\n").expect_err("must be refused");
        let message = err.to_string();
        assert!(message.contains("cone_trace.steps"), "{message}");
        assert!(message.contains("99"), "{message}");
        assert!(message.contains("[1, 64]"), "{message}");
    }

    #[test]
    fn daylight_values_out_of_range_are_refused_by_name() {
        for (text, key) in [
            (
                "[daylight]\nlatitude_degrees = 95.0\n",
                "daylight.latitude_degrees",
            ),
            ("[daylight]\nday_of_year = 0\n", "daylight.day_of_year"),
            ("[daylight]\nhour = 25.0\n", "daylight.hour"),
            ("[daylight]\nturbidity = 0.5\n", "daylight.turbidity"),
            (
                "[daylight]\nelevation_degrees = nan\n",
                "daylight.elevation_degrees",
            ),
        ] {
            let message = Settings::from_toml_str(text)
                .expect_err("must be refused")
                .to_string();
            assert!(message.contains(key), "{text}: {message}");
        }
    }

    #[test]
    fn temporal_phases_are_one_four_or_sixteen() {
        for phases in [1, 4, 16] {
            let text = format!("[performance]\ntemporal_phases = {phases}\n");
            Settings::from_toml_str(&text).expect("allowed");
        }
        for phases in [0, 2, 8, 64] {
            let text = format!("[performance]\ntemporal_phases = {phases}\n");
            let message = Settings::from_toml_str(&text)
                .expect_err("must be refused")
                .to_string();
            assert!(message.contains("performance.temporal_phases"), "{message}");
            assert!(message.contains("1 (off), 4"), "{message}");
        }
    }

    #[test]
    fn non_finite_and_inverted_values_are_rejected() {
        let mut settings = Settings::default();
        settings.noise.scale = f32::NAN;
        assert!(settings.validate().is_err());
        let mut settings = Settings::default();
        settings.billboards.radius_min = 3.0;
        settings.billboards.radius_max = 1.0;
        let message = settings
            .validate()
            .expect_err("must be refused")
            .to_string();
        assert!(message.contains("billboards.radius_max"), "{message}");
        let mut settings = Settings::default();
        settings.volume.resolution = 48;
        assert!(settings
            .validate()
            .expect_err("must be refused")
            .to_string()
            .contains("power of two"));
    }
}
