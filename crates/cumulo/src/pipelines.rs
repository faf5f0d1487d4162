//! The passes' pipelines, made once per target format and shared: the first of the frame's
//! three owners (pipelines shared, resources per cloud in `cloud_resources.rs`, targets per view
//! in `targets.rs`).

use std::sync::{Arc, Mutex};

use crate::error::Error;
use crate::gpu;
use crate::noise::NoiseVolume;
use crate::passes::atmosphere::AtmospherePasses;
use crate::passes::cloud::Cloud;
use crate::passes::cloud_shadow::CloudShadowPass;
use crate::passes::composite::Composite;
use crate::passes::debug::Debug;
use crate::passes::fog_volume::FogVolume;
use crate::passes::highlight::Highlight;
use crate::passes::light_volume::LightVolume;
use crate::passes::mips::Mips;
use crate::passes::physical::Physical;
use crate::passes::physical_density::PhysicalDensity;
use crate::passes::physical_light::PhysicalLight;
use crate::passes::physical_photons::PhysicalPhotons;
use crate::passes::scene_depth::{self, SceneDepthPass};
use crate::passes::shadow_splat::ShadowSplat;
use crate::passes::sky::Sky;
use crate::passes::temporal::Temporal;
use crate::passes::upsample::Upsample;
use crate::passes::voxelize::Voxelize;
use crate::passes::voxels::Voxels;
use crate::passes::{frame_bind_group_layout, ACCUMULATION_FORMAT};

/// The format of physical lighting's radiance image, which the view march draws into before
/// the upsample or the temporal resolve (paper lighting's is the front-to-back accumulation
/// image, of the same format).
pub(crate) const RADIANCE_FORMAT: wgpu::TextureFormat = ACCUMULATION_FORMAT;

/// The formats a [`crate::Renderer`] can draw into. On the sRGB forms the shaders undo the
/// encoding so the stored bytes of the paper's colors keep their values, within the driver's sRGB
/// precision (blending there happens in linear space, so translucent cloud pixels come out a
/// little brighter); `Rgba16Float` holds the linear image for EXR.
pub const SUPPORTED_TARGET_FORMATS: [wgpu::TextureFormat; 5] = [
    wgpu::TextureFormat::Rgba8Unorm,
    wgpu::TextureFormat::Rgba8UnormSrgb,
    wgpu::TextureFormat::Bgra8Unorm,
    wgpu::TextureFormat::Bgra8UnormSrgb,
    wgpu::TextureFormat::Rgba16Float,
];

/// Every pass's pipelines for targets of one format, and the noise volumes they sample: made
/// once ([`Pipelines::new`]) and shared, through an `Arc`, by every renderer drawing into that
/// format ([`crate::Renderer::with_pipelines`]): a host with several views, such as a Bevy app
/// with two cameras, compiles them once.
pub struct Pipelines {
    /// The noise volumes made so far, by seed and resolution, shared by the renderers, and
    /// those a host registered in a seed's place.
    noise: Mutex<Vec<SharedNoise>>,
    pub(crate) target_format: wgpu::TextureFormat,
    pub(crate) frame_layout: wgpu::BindGroupLayout,
    pub(crate) voxelize: Voxelize,
    pub(crate) highlight: Highlight,
    pub(crate) mips: Mips,
    /// The atmosphere's tables' passes, and the layout of the group the sky's passes read.
    pub(crate) atmosphere: AtmospherePasses,
    pub(crate) sky: Sky,
    pub(crate) cloud: Cloud,
    pub(crate) light_volume: LightVolume,
    pub(crate) fog_volume: FogVolume,
    pub(crate) composite: Composite,
    pub(crate) physical_density: PhysicalDensity,
    pub(crate) physical_light: PhysicalLight,
    pub(crate) physical_photons: PhysicalPhotons,
    pub(crate) physical: Physical,
    pub(crate) cloud_shadow: CloudShadowPass,
    pub(crate) shadow_splat: ShadowSplat,
    pub(crate) upsample: Upsample,
    pub(crate) temporal: Temporal,
    /// The view march into the smaller `Rgba16Float` image of `render_scale` (the target's
    /// own pipeline where the target is `Rgba16Float`).
    pub(crate) physical_radiance: Option<Physical>,
    pub(crate) debug: Debug,
    pub(crate) voxels: Voxels,
    /// The scene depth's pipelines, made for the first frame with a depth of each encoding.
    pub(crate) scene_depth: Mutex<SceneDepthPass>,
    /// The 1x1 scene distance bound where a frame has no scene depth.
    pub(crate) placeholder_distance: wgpu::TextureView,
}

impl Pipelines {
    /// Builds every pass's pipelines for targets of `target_format` (one of
    /// [`SUPPORTED_TARGET_FORMATS`]), or says why the device cannot.
    pub fn new(
        device: &wgpu::Device,
        target_format: wgpu::TextureFormat,
    ) -> Result<Arc<Self>, Error> {
        if !SUPPORTED_TARGET_FORMATS.contains(&target_format) {
            return Err(Error::UnsupportedTargetFormat(target_format));
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let frame_layout = &frame_bind_group_layout(device);
        let passes = Arc::new(Self::build(device, frame_layout, target_format));
        if let Some(Some(error)) = gpu::ready_now(scope.pop()) {
            return Err(Error::Unsupported {
                what: format!("creating the passes failed: {error}"),
            });
        }
        Ok(passes)
    }

    /// The noise volume of `seed` and `resolution` and a view of its texture: generated
    /// once, then shared (the last few kept).
    pub(crate) fn noise(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        seed: u64,
        resolution: u32,
    ) -> (Arc<NoiseVolume>, wgpu::TextureView) {
        let mut cache = self.noise_cache();
        if let Some(entry) = cache
            .iter()
            .find(|e| (e.seed, e.resolution) == (seed, resolution))
        {
            return (Arc::clone(&entry.volume), entry.view.clone());
        }
        let volume = Arc::new(NoiseVolume::generate(seed, resolution));
        let view = volume
            .create_texture(device, queue)
            .create_view(&Default::default());
        if let Some(oldest) = cache.iter().position(|e| !e.registered) {
            if cache.len() >= 4 {
                cache.remove(oldest);
            }
        }
        cache.push(SharedNoise {
            seed,
            resolution,
            volume: Arc::clone(&volume),
            view: view.clone(),
            registered: false,
        });
        (volume, view)
    }

    /// Puts `volume` in the place of the seeded noise of `seed` at its resolution: renderers
    /// of these pipelines whose `noise.seed` is `seed` and `noise.resolution` is the volume's
    /// sample it from then on, both the fog and the fog volume, and [`crate::Renderer::noise`]
    /// returns it. A renderer already drawing that seed keeps the texture it has until its
    /// resources are made anew (a changed seed or size, or a new renderer). Refused, naming
    /// what is wrong, unless the volume is a power of two in [4, 128] per side with
    /// `resolution³ * 4` texels.
    pub fn register_noise(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        seed: u64,
        volume: NoiseVolume,
    ) -> Result<(), Error> {
        volume.check()?;
        let resolution = volume.resolution;
        let view = volume
            .create_texture(device, queue)
            .create_view(&Default::default());
        let mut cache = self.noise_cache();
        cache.retain(|e| (e.seed, e.resolution) != (seed, resolution));
        cache.push(SharedNoise {
            seed,
            resolution,
            volume: Arc::new(volume),
            view,
            registered: true,
        });
        Ok(())
    }

    fn noise_cache(&self) -> std::sync::MutexGuard<'_, Vec<SharedNoise>> {
        self.noise.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn build(
        device: &wgpu::Device,
        frame_layout: &wgpu::BindGroupLayout,
        target_format: wgpu::TextureFormat,
    ) -> Self {
        let atmosphere = AtmospherePasses::new(device, frame_layout);
        let sky_layouts = [frame_layout, &atmosphere.sky_layout];
        Self {
            noise: Mutex::new(Vec::new()),
            target_format,
            frame_layout: frame_layout.clone(),
            voxelize: Voxelize::new(device, frame_layout),
            highlight: Highlight::new(device, frame_layout),
            mips: Mips::new(device),
            sky: Sky::new(device, sky_layouts, target_format),
            cloud: Cloud::new(device, sky_layouts, target_format),
            light_volume: LightVolume::new(device, frame_layout),
            fog_volume: FogVolume::new(device, frame_layout),
            physical_density: PhysicalDensity::new(device, frame_layout),
            physical_light: PhysicalLight::new(device, frame_layout),
            physical_photons: PhysicalPhotons::new(device, frame_layout),
            physical: Physical::new(
                device,
                sky_layouts,
                target_format,
                target_format == RADIANCE_FORMAT,
            ),
            cloud_shadow: CloudShadowPass::new(device, frame_layout),
            shadow_splat: ShadowSplat::new(device),
            upsample: Upsample::new(device, sky_layouts, target_format),
            temporal: Temporal::new(device, frame_layout),
            physical_radiance: (target_format != RADIANCE_FORMAT)
                .then(|| Physical::new(device, sky_layouts, RADIANCE_FORMAT, true)),
            composite: Composite::new(device, target_format),
            debug: Debug::new(device, frame_layout, target_format),
            voxels: Voxels::new(device, frame_layout, target_format),
            scene_depth: Mutex::new(SceneDepthPass::new(device)),
            atmosphere,
            placeholder_distance: scene_depth::distance_texture(device, 1, 1)
                .create_view(&Default::default()),
        }
    }
}

/// A noise volume of [`Pipelines::noise`]'s cache.
struct SharedNoise {
    seed: u64,
    resolution: u32,
    volume: Arc<NoiseVolume>,
    view: wgpu::TextureView,
    /// Handed in by [`Pipelines::register_noise`]: never evicted.
    registered: bool,
}
