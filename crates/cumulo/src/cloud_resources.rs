//! One cloud's GPU resources, the second of the frame's three owners: its volume and light
//! map, the light, fog and physical grids, its shadow map, its billboard buffers and the
//! uniforms of the passes that draw it, and the passes that fill them before any camera looks
//! at the cloud (the voxelization, SPEC.md §1; the grids; the shadow map). The one rule for
//! rebuilding them is [`needs_new_resources`].

use std::sync::Arc;

use glam::Vec3;

use crate::daylight;
use crate::gpu::texture_bytes;
use crate::noise::NoiseVolume;
use crate::passes::cloud_shadow;
use crate::passes::debug::DebugInputs;
use crate::passes::fog_volume;
use crate::passes::light_volume;
use crate::passes::mips::MipChain;
use crate::passes::physical_density;
use crate::passes::physical_light;
use crate::passes::physical_photons::PhotonGrids;
use crate::passes::scene_depth;
use crate::passes::shadow_splat::SPLAT_FORMAT;
use crate::passes::voxelize::LightTargets;
use crate::pipelines::Pipelines;
use crate::plan::FramePlan;
use crate::scene::{cloud_spheres, LightCamera, Sphere};
use crate::settings::MultipleScattering;
use crate::settings::{Lighting, Settings};
use crate::shadow::{self, CloudShadow};
use crate::timing::{GpuTimer, Span, LIGHT_VOLUME};
use crate::uniforms::FrameUniforms;
use crate::view::CameraMatrices;
use crate::volume::{GridTexture, Volume};

/// A buffer of sphere instances that grows when a cloud needs more room.
pub(crate) struct SphereBuffer {
    label: &'static str,
    pub(crate) buffer: wgpu::Buffer,
    capacity: usize,
}

impl SphereBuffer {
    pub(crate) fn new(device: &wgpu::Device, label: &'static str, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: capacity as u64 * crate::passes::SPHERE_INSTANCE_BYTES,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            label,
            buffer,
            capacity,
        }
    }

    pub(crate) fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        spheres: &[[f32; 5]],
    ) {
        if spheres.len() > self.capacity {
            *self = Self::new(device, self.label, spheres.len().next_power_of_two());
        }
        if !spheres.is_empty() {
            queue.write_buffer(&self.buffer, 0, bytemuck::cast_slice(spheres));
        }
    }
}

/// A cloud's resources whose size depends on its settings: rebuilt when those change
/// ([`needs_new_resources`]).
pub(crate) struct SizedResources {
    pub(crate) volume: Volume,
    pub(crate) mip_chain: MipChain,
    pub(crate) light: LightTargets,
    pub(crate) noise: Arc<NoiseVolume>,
    pub(crate) light_volume: GridTexture,
    pub(crate) light_volume_inputs: wgpu::BindGroup,
    pub(crate) fog_volume: GridTexture,
    pub(crate) fog_volume_inputs: wgpu::BindGroup,
    /// The grids of `lighting = "physical"`, only made for it.
    pub(crate) physical: Option<PhysicalGrids>,
    /// The cloud's shadow map, where `shadows.enabled`.
    pub(crate) shadow: Option<ShadowMap>,
    /// The other clouds' optical depth toward the sun over the cloud's light square
    /// (sky_shadow.rs): as large as the shadow map, else one texel of 0.
    pub(crate) entry: wgpu::Texture,
    pub(crate) entry_view: wgpu::TextureView,
    pub(crate) voxelize_inputs: wgpu::BindGroup,
    pub(crate) highlight_inputs: wgpu::BindGroup,
    pub(crate) cloud_inputs: wgpu::BindGroup,
    pub(crate) debug_inputs: wgpu::BindGroup,
    pub(crate) voxels_inputs: wgpu::BindGroup,
}

/// The extinction and lighting grids of physical lighting and their bind groups.
pub(crate) struct PhysicalGrids {
    pub(crate) density: GridTexture,
    pub(crate) lighting: GridTexture,
    pub(crate) density_inputs: wgpu::BindGroup,
    pub(crate) light_inputs: wgpu::BindGroup,
    pub(crate) march_inputs: wgpu::BindGroup,
    /// With `physical.multiple = "photons"`: the photons' sums, their estimate and the bind
    /// groups of their passes.
    pub(crate) photons: Option<PhotonGrids>,
}

/// The shadow map, the bind group of its pass, and of the splats that lay it over other
/// clouds (sky_shadow.rs).
pub(crate) struct ShadowMap {
    pub(crate) texture: wgpu::Texture,
    pub(crate) view: wgpu::TextureView,
    pub(crate) inputs: wgpu::BindGroup,
    pub(crate) columns: wgpu::BindGroup,
}

fn sphere_instance(sphere: &Sphere) -> [f32; 5] {
    [
        sphere.center.x,
        sphere.center.y,
        sphere.center.z,
        sphere.radius,
        sphere.density,
    ]
}

impl SizedResources {
    pub(crate) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        passes: &Pipelines,
        settings: &Settings,
    ) -> Self {
        let volume = Volume::new(
            device,
            settings.volume.resolution,
            settings.volume.mip_levels,
        );
        let light = LightTargets::new(device, settings.volume.light_map_resolution);
        let (noise, noise_view) = passes.noise(
            device,
            queue,
            settings.noise.seed,
            settings.noise.resolution,
        );
        let light_volume = light_volume::grid(device, settings.volume.resolution);
        let fog_volume = fog_volume::grid(device, settings);
        let entry_size = shadow_size(settings).unwrap_or(1);
        let entry = crate::gpu::texture_2d(
            device,
            "Cloud::entry",
            (entry_size, entry_size),
            SPLAT_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let entry_view = entry.create_view(&Default::default());
        let physical = physical_grid_size(settings).map(|resolution| {
            let density = physical_density::grid(device, resolution);
            let lighting = physical_light::grid(device, resolution);
            PhysicalGrids {
                density_inputs: passes.physical_density.bind_inputs(
                    device,
                    &volume.view,
                    &noise_view,
                    &density,
                ),
                light_inputs: passes.physical_light.bind_inputs(
                    device,
                    &density,
                    &lighting,
                    &entry_view,
                ),
                march_inputs: passes.physical.bind_inputs(device, &density, &lighting),
                photons: (settings.physical.multiple == MultipleScattering::Photons).then(|| {
                    passes.physical_photons.grids(
                        device,
                        resolution,
                        &density,
                        &lighting,
                        &entry_view,
                    )
                }),
                density,
                lighting,
            }
        });
        let shadow = shadow_size(settings).map(|resolution| {
            let texture = cloud_shadow::shadow_map(device, resolution);
            let view = texture.create_view(&Default::default());
            let medium = physical
                .as_ref()
                .map_or(&volume.view, |grids| &grids.density.view);
            ShadowMap {
                inputs: passes.cloud_shadow.bind_inputs(device, medium, &view),
                columns: passes.shadow_splat.bind_columns(device, &view),
                texture,
                view,
            }
        });
        Self {
            physical,
            shadow,
            mip_chain: passes.mips.chain(device, &volume),
            voxelize_inputs: passes.voxelize.bind_volume(device, &volume.levels),
            highlight_inputs: passes.highlight.bind_inputs(device, &volume.levels, &light),
            cloud_inputs: passes.cloud.bind_inputs(
                device,
                &volume.view,
                &noise_view,
                &light_volume.view,
                &fog_volume.view,
                &entry_view,
            ),
            fog_volume_inputs: passes
                .fog_volume
                .bind_inputs(device, &noise_view, &fog_volume),
            light_volume_inputs: passes.light_volume.bind_inputs(
                device,
                &volume.view,
                &light_volume,
            ),
            debug_inputs: passes.debug.bind_inputs(
                device,
                &DebugInputs {
                    position_map: &light.position_view,
                    volume: &volume.view,
                    noise: &noise_view,
                },
            ),
            voxels_inputs: passes.voxels.bind_inputs(device, &volume.view),
            volume,
            light,
            noise,
            light_volume,
            fog_volume,
            entry,
            entry_view,
        }
    }

    /// The photons' buffers, with `physical.multiple = "photons"`.
    fn photons_mut(&mut self) -> Option<&mut PhotonGrids> {
        self.physical.as_mut()?.photons.as_mut()
    }

    fn photons(&self) -> Option<&PhotonGrids> {
        self.physical.as_ref()?.photons.as_ref()
    }
}

/// Texels per side of the shadow map, where the settings make one.
pub(crate) fn shadow_size(settings: &Settings) -> Option<u32> {
    settings
        .shadows
        .enabled
        .then_some(settings.shadows.resolution)
}

/// Grid points per axis of physical lighting's grids, where the settings use it.
pub(crate) fn physical_grid_size(settings: &Settings) -> Option<u32> {
    (settings.lighting == Lighting::Physical).then_some(settings.physical.density_resolution)
}

/// One cloud drawn by a renderer: the settings it is drawn with, its billboards, its
/// resources, and the uniforms of the passes that draw it.
pub(crate) struct CloudResources {
    /// The settings as the caller set them.
    pub(crate) requested: Settings,
    /// The settings drawn: the caller's with `[daylight]` applied (`daylight::apply`).
    pub(crate) settings: Settings,
    /// The billboards in world space, in the light pass's order.
    pub(crate) spheres: Vec<Sphere>,
    light_spheres: SphereBuffer,
    /// The billboards sorted for this frame's camera.
    pub(crate) camera_spheres: SphereBuffer,
    sort_keys: Vec<(f32, u32)>,
    /// The sort keys of `camera_spheres`' billboards, back to front (`billboard_order.rs`).
    pub(crate) back_to_front_keys: Vec<f32>,
    sorted: Vec<[f32; 5]>,
    /// The frame's uniforms of this cloud, and of the passes drawing it into the smaller image
    /// (`render_scale`, temporal reuse's layer).
    pub(crate) uniforms: wgpu::Buffer,
    pub(crate) layer_uniforms: wgpu::Buffer,
    /// `uniforms` with the placeholder scene distance.
    pub(crate) frame_group: wgpu::BindGroup,
    pub(crate) sized: SizedResources,
    /// The grids this frame uses (`plan.rs`).
    pub(crate) plan: FramePlan,
    /// Whether the volume holds a voxelization (`debug.voxelize = false` keeps it).
    pub(crate) voxelized: bool,
    /// Voxelizations recorded so far.
    pub(crate) voxelizations: u64,
    /// What the volume was last voxelized from.
    voxelized_from: Option<VoxelSource>,
    /// What physical lighting's grids were last made from.
    grids_from: Option<GridSource>,
    /// Whether this frame makes the extinction grid (and the shadow columns) and the lighting
    /// grid ([`CloudResources::grids_due`]; the lighting grid also where a cloud shading this
    /// one changed).
    pub(crate) density_now: bool,
    pub(crate) light_now: bool,
    /// The slots whose shadows the lighting grid was last made with.
    pub(crate) lit_by: Vec<usize>,
    /// The renderer's frame (`Renderer::grids_due`) that last made the lighting grid, if any
    /// did since the grids were last made anew.
    pub(crate) lighting_made: Option<u64>,
    /// Paper lighting: the voxelization and shadow settings its shadow map was last made from,
    /// what its light volume (the voxelization, the cone trace) and its fog volume were.
    columns_from: Option<(u64, crate::settings::ShadowSettings)>,
    light_volume_from: Option<(u64, crate::settings::ConeTraceSettings)>,
    fog_volume_from: Option<FogSource>,
    /// A VDB grid's density (`[source] vdb`) box-filtered to the extinction grid's size, and
    /// the extinction its σt was last uploaded with.
    loaded_density: Option<LoadedDensity>,
}

/// A loaded grid's density box-filtered to `resolution`³ cells, and what it was uploaded with.
struct LoadedDensity {
    grid: Arc<crate::vdb::DensityGrid>,
    resolution: u32,
    density: Arc<Vec<f32>>,
    uploaded_extinction: Option<f32>,
}

/// What physical lighting's grids were made from: the voxelization, the time and the volume's
/// place (the noise is anchored in the world and blown by its wind), the extinction (a cloud's
/// life fades it), and the rest of the physical settings (the lighting grid holds the sky's
/// transmittances summed over the octaves, or the photons' light).
#[derive(Clone, Debug, PartialEq)]
struct GridSource {
    voxelizations: u64,
    time: f32,
    position: [f32; 3],
    extinction: f32,
    physical: crate::settings::PhysicalSettings,
}

/// What a fog volume was made from: the time and the volume's place, its points per side, the
/// noise.
#[derive(Clone, Debug, PartialEq)]
struct FogSource {
    time: f32,
    position: [f32; 3],
    points: u32,
    noise: crate::settings::NoiseSettings,
}

/// How far, in world units, the noise of `settings` moved relative to its volume between
/// `time`, the volume at `position`, and `before` with the volume at `position_before`: the
/// largest over the octaves of each one's wind offset less the volume's move.
fn noise_moved(settings: &Settings, time: f32, before: f32, position_before: [f32; 3]) -> f32 {
    let noise = &settings.noise;
    let drift = Vec3::from(settings.volume.position) - Vec3::from(position_before);
    let dt = time - before;
    let mut wind = Vec3::from(noise.wind) * noise.scale;
    let mut moved = 0.0f32;
    for _ in 0..noise.octaves.max(1) {
        moved = moved.max((wind * dt - drift).length());
        wind *= noise.wind_octave_factor;
    }
    moved
}

/// What a volume is voxelized from: the billboards relative to the volume's centre, the
/// direction of the light and the volume's bounds. The voxelization moves with the volume, so a
/// cloud that only drifts keeps it.
#[derive(Clone, Debug, PartialEq)]
struct VoxelSource {
    spheres: Vec<(Vec3, f32)>,
    light: Vec3,
    bounds: ([f32; 3], [f32; 3]),
}

impl VoxelSource {
    fn of(settings: &Settings, spheres: &[Sphere]) -> Self {
        let centre = Vec3::from(settings.volume.position);
        Self {
            spheres: spheres
                .iter()
                .map(|s| (s.center - centre, s.radius))
                .collect(),
            light: LightCamera::new(settings).direction,
            bounds: (settings.volume.bounds_min, settings.volume.bounds_max),
        }
    }

    /// The most that a billboard's centre or radius, or the lit side under the light's turn
    /// (its angle times `reach`, the volume's bounding sphere), moved from `before`, in world
    /// units; infinite where the billboards' count or the bounds differ.
    fn moved_from(&self, before: &Self, reach: f32) -> f32 {
        if self.bounds != before.bounds || self.spheres.len() != before.spheres.len() {
            return f32::INFINITY;
        }
        let turned = self.light.dot(before.light).clamp(-1.0, 1.0).acos() * reach;
        self.spheres
            .iter()
            .zip(&before.spheres)
            .map(|((c, r), (c0, r0))| c.distance(*c0).max((r - r0).abs()))
            .fold(turned, f32::max)
    }
}

/// A uniform buffer of one [`FrameUniforms`].
pub(crate) fn uniform_buffer(device: &wgpu::Device, label: &str) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: std::mem::size_of::<FrameUniforms>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The clouds of `due` (each with the frame that last made its lighting grid, if any) that make
/// their grids this frame, in the order they do: those without grids first, then those that
/// waited longest (ties in the given order). Past `budget` of them (0: no limit), only those
/// without grids (`performance.grids_per_frame`).
pub(crate) fn in_turn<T>(mut due: Vec<(T, Option<u64>)>, budget: u32) -> Vec<T> {
    due.sort_by_key(|&(_, made)| made.map_or(0, |frame| frame.saturating_add(1)));
    let budget = if budget == 0 {
        usize::MAX
    } else {
        budget as usize
    };
    let mut taken = 0;
    due.into_iter()
        .filter(|&(_, made)| {
            let take = made.is_none() || taken < budget;
            taken += usize::from(take);
            take
        })
        .map(|(cloud, _)| cloud)
        .collect()
}

/// Whether physical lighting's grids made with `old` still light `new`: the same settings but
/// for the extinction, whose small changes (a cloud's life fading it) [`CloudResources::grids_due`]
/// tolerates on its own.
fn lit_alike(
    old: &crate::settings::PhysicalSettings,
    new: &crate::settings::PhysicalSettings,
) -> bool {
    let mut same = old.clone();
    same.extinction = new.extinction;
    same == *new
}

/// Whether going from `old` to `new` (both drawn settings) changes a size or seed of the
/// cloud's resources, so that they are made anew.
pub(crate) fn needs_new_resources(old: &Settings, new: &Settings) -> bool {
    old.volume.resolution != new.volume.resolution
        || old.volume.mip_levels != new.volume.mip_levels
        || old.volume.light_map_resolution != new.volume.light_map_resolution
        || old.noise.seed != new.noise.seed
        || old.noise.resolution != new.noise.resolution
        || fog_volume::resolution(old) != fog_volume::resolution(new)
        || physical_grid_size(old) != physical_grid_size(new)
        || old.physical.multiple != new.physical.multiple
        || shadow_size(old) != shadow_size(new)
}

impl CloudResources {
    /// The resources of `settings` (the caller's; the daylight is applied here).
    pub(crate) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &Pipelines,
        settings: &Settings,
    ) -> Self {
        let requested = settings.clone();
        let settings = daylight::apply(settings);
        let uniforms = uniform_buffer(device, "Frame::uniforms");
        let frame_group = scene_depth::frame_bind_group(
            device,
            &pipelines.frame_layout,
            &uniforms,
            &pipelines.placeholder_distance,
        );
        let spheres = cloud_spheres(&settings);
        let mut cloud = Self {
            sized: SizedResources::new(device, queue, pipelines, &settings),
            light_spheres: SphereBuffer::new(device, "Voxelize::spheres", spheres.len()),
            camera_spheres: SphereBuffer::new(device, "Cloud::spheres", spheres.len()),
            spheres,
            sort_keys: Vec::new(),
            back_to_front_keys: Vec::new(),
            sorted: Vec::new(),
            uniforms,
            layer_uniforms: uniform_buffer(device, "Frame::layer_uniforms"),
            frame_group,
            plan: FramePlan {
                light_volume: false,
                fog_volume: None,
            },
            voxelized: false,
            voxelizations: 0,
            voxelized_from: None,
            grids_from: None,
            density_now: true,
            light_now: true,
            lit_by: Vec::new(),
            lighting_made: None,
            columns_from: None,
            light_volume_from: None,
            fog_volume_from: None,
            loaded_density: None,
            requested,
            settings,
        };
        cloud.upload_light_spheres(device, queue);
        cloud.upload_loaded_density(queue);
        cloud
    }

    /// Draws `settings` (the caller's) from now on: the resources are made anew only where a
    /// size or seed changed ([`needs_new_resources`]), the billboards only where they moved.
    pub(crate) fn apply(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &Pipelines,
        settings: &Settings,
    ) {
        self.requested = settings.clone();
        let settings = daylight::apply(settings);
        let old = &self.settings;
        if needs_new_resources(old, &settings) {
            self.sized = SizedResources::new(device, queue, pipelines, &settings);
            self.voxelized = false;
            self.grids_from = None;
            self.lighting_made = None;
            self.columns_from = None;
            self.light_volume_from = None;
            self.fog_volume_from = None;
            if let Some(loaded) = &mut self.loaded_density {
                loaded.uploaded_extinction = None;
            }
        }
        // A VDB grid's billboards (before or after) follow its source, lighting and box too.
        let grid_moved = (old.source.density.is_some() || settings.source.density.is_some())
            && (old.source != settings.source
                || old.lighting != settings.lighting
                || old.volume.bounds_min != settings.volume.bounds_min
                || old.volume.bounds_max != settings.volume.bounds_max);
        let moved = old.billboards != settings.billboards
            || old.volume.position != settings.volume.position
            || old.volume.fluffiness != settings.volume.fluffiness
            || grid_moved;
        self.settings = settings;
        if moved {
            self.spheres = cloud_spheres(&self.settings);
            self.upload_light_spheres(device, queue);
        }
        self.upload_loaded_density(queue);
    }

    /// With a VDB grid (`[source] vdb`), its σt (`physical.extinction` × the density, box-
    /// filtered to the extinction grid's cells over the volume's box, which is the grid's) into
    /// the extinction grid, where the grid, the grid's size or the extinction changed: the
    /// extinction pass does not run for it.
    fn upload_loaded_density(&mut self, queue: &wgpu::Queue) {
        let (Some(grid), Some(grids)) = (&self.settings.source.density, &self.sized.physical)
        else {
            self.loaded_density = None;
            return;
        };
        let resolution = grids.density.resolution;
        let same = |l: &LoadedDensity| Arc::ptr_eq(&l.grid, grid) && l.resolution == resolution;
        if !self.loaded_density.as_ref().is_some_and(same) {
            self.loaded_density = Some(LoadedDensity {
                grid: Arc::clone(grid),
                resolution,
                density: grid.reduced(resolution),
                uploaded_extinction: None,
            });
        }
        let extinction = self.settings.physical.extinction;
        let Some(loaded) = self.loaded_density.as_mut() else {
            return;
        };
        if loaded.uploaded_extinction == Some(extinction) {
            return;
        }
        let sigma: Vec<u16> = loaded
            .density
            .iter()
            .map(|&d| half::f16::from_f32(d * extinction).to_bits())
            .collect();
        queue.write_texture(
            grids.density.texture.as_image_copy(),
            bytemuck::cast_slice(&sigma),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(resolution * 2),
                rows_per_image: Some(resolution),
            },
            wgpu::Extent3d {
                width: resolution,
                height: resolution,
                depth_or_array_layers: resolution,
            },
        );
        loaded.uploaded_extinction = Some(extinction);
    }

    fn upload_light_spheres(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) {
        self.sorted.clear();
        self.sorted.extend(self.spheres.iter().map(sphere_instance));
        self.light_spheres.upload(device, queue, &self.sorted);
    }

    /// Sorts the billboards back to front as `camera` sees them (by distance from the eye, or
    /// along the view axis for an orthographic camera) into the camera pass's buffer; with
    /// `front_to_back`, in exactly the reverse order.
    pub(crate) fn upload_sorted_spheres(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        camera: &CameraMatrices,
        front_to_back: bool,
    ) {
        let eye = camera.position();
        let orthographic = camera.is_orthographic().then(|| camera.forward());
        let key = |center: Vec3| match orthographic {
            Some(forward) => (center - eye).dot(forward),
            None => center.distance_squared(eye),
        };
        self.sort_keys.clear();
        self.sort_keys.extend(
            self.spheres
                .iter()
                .enumerate()
                .map(|(i, s)| (key(s.center), i as u32)),
        );
        self.sort_keys
            .sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        self.back_to_front_keys.clear();
        self.back_to_front_keys
            .extend(self.sort_keys.iter().map(|&(key, _)| key));
        self.sorted.clear();
        let spheres = &self.spheres;
        self.sorted.extend(
            self.sort_keys
                .iter()
                .map(|&(_, i)| sphere_instance(&spheres[i as usize])),
        );
        if front_to_back {
            self.sorted.reverse();
        }
        self.camera_spheres.upload(device, queue, &self.sorted);
    }

    /// Whether this frame re-voxelizes the cloud: where it holds no voxelization yet, and with
    /// `debug.voxelize` where its billboards or its lit side moved by more than
    /// `performance.revoxelize_voxels` voxels since (every frame at 0).
    pub(crate) fn voxelization_due(&self) -> bool {
        if !self.voxelized {
            return true;
        }
        let tolerance = self.settings.performance.revoxelize_voxels;
        if !self.settings.debug.voxelize {
            return false;
        }
        let Some(before) = self.voxelized_from.as_ref().filter(|_| tolerance > 0.0) else {
            return true;
        };
        let volume = &self.settings.volume;
        let (min, max) = (Vec3::from(volume.bounds_min), Vec3::from(volume.bounds_max));
        let voxel = (max - min).max_element() / volume.resolution as f32;
        let reach = min.abs().max(max.abs()).length();
        VoxelSource::of(&self.settings, &self.spheres).moved_from(before, reach) > tolerance * voxel
    }

    /// Whether this frame at `time` makes physical lighting's grids again: always with
    /// `performance.revoxelize_voxels` at 0; else where the cloud was re-voxelized since, its
    /// noise moved by more than that many grid cells relative to the volume (each octave's
    /// wind offset less the volume's drift since, in world units), its extinction changed by
    /// more than 2% (a cloud's life fades it) or another physical setting changed (an octave
    /// weight, the albedo, the phase, the sun, the photons). The frame adds the clouds whose
    /// shadows on this one changed.
    pub(crate) fn grids_due(&self, time: f32) -> bool {
        let tolerance = self.settings.performance.revoxelize_voxels;
        let Some(before) = self.grids_from.as_ref().filter(|_| tolerance > 0.0) else {
            return true;
        };
        let extinction = self.settings.physical.extinction;
        if before.voxelizations != self.voxelizations
            || (extinction - before.extinction).abs() > 0.02 * before.extinction.max(1e-6)
            || !lit_alike(&before.physical, &self.settings.physical)
        {
            return true;
        }
        let cell = self.extent() / self.settings.physical.density_resolution as f32;
        noise_moved(&self.settings, time, before.time, before.position) > tolerance * cell
    }

    /// The largest side of the volume's box, world units.
    fn extent(&self) -> f32 {
        let volume = &self.settings.volume;
        (Vec3::from(volume.bounds_max) - Vec3::from(volume.bounds_min)).max_element()
    }

    /// Records that this frame at `time` made the grids.
    pub(crate) fn grids_made(&mut self, time: f32) {
        self.grids_from = Some(GridSource {
            voxelizations: self.voxelizations,
            time,
            position: self.settings.volume.position,
            extinction: self.settings.physical.extinction,
            physical: self.settings.physical.clone(),
        });
    }

    /// The voxelization's first two passes (SPEC.md §1): the volume cleared, pass 1 (the
    /// billboards from the light into the position map, marking the inside), pass 2 (the lit
    /// shell). `span` is the pass's part of the timed entry, if any.
    pub(crate) fn encode_voxelize(
        &mut self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        timer: Option<&mut GpuTimer>,
        span: Option<Span>,
    ) {
        self.voxelized = true;
        self.voxelizations += 1;
        self.voxelized_from = Some(VoxelSource::of(&self.settings, &self.spheres));
        let sized = &self.sized;
        sized.volume.clear(encoder);
        pipelines.voxelize.encode(
            encoder,
            &sized.light,
            &self.frame_group,
            &sized.voxelize_inputs,
            &self.light_spheres.buffer,
            self.spheres.len() as u32,
            timer.zip(span).and_then(|(t, s)| t.render_pass(0, s)),
        );
    }

    /// The voxelization's pass 2: the lit shell from the position map.
    pub(crate) fn encode_highlight(
        &self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        timer: Option<&mut GpuTimer>,
        span: Option<Span>,
    ) {
        pipelines.highlight.encode(
            encoder,
            &self.frame_group,
            &self.sized.highlight_inputs,
            self.sized.light.resolution,
            timer.zip(span).and_then(|(t, s)| t.compute_pass(1, s)),
        );
    }

    /// The volume's mips, and its levels copied into its texture.
    pub(crate) fn encode_mips(
        &self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        timer: Option<&mut GpuTimer>,
        span: Option<Span>,
    ) {
        pipelines.mips.encode(
            encoder,
            &self.sized.mip_chain,
            &self.sized.volume,
            timer.zip(span).and_then(|(t, s)| t.compute_pass(2, s)),
        );
    }

    /// The whole voxelization, untimed: for the debug views.
    pub(crate) fn encode_voxelization(
        &mut self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
    ) {
        self.encode_voxelize(pipelines, encoder, None, None);
        self.encode_highlight(pipelines, encoder, None, None);
        self.encode_mips(pipelines, encoder, None, None);
    }

    /// Physical lighting's extinction grid (copied into its texture), then the shadow map,
    /// which reads it.
    pub(crate) fn encode_physical_density(
        &self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        timer: Option<&mut GpuTimer>,
        span: Option<Span>,
    ) {
        let Some(grids) = &self.sized.physical else {
            return;
        };
        if !self.density_now {
            return;
        }
        // A loaded grid's extinction was uploaded (`upload_loaded_density`): its pass is empty,
        // there only for the timed entry's timestamps.
        let made_here = self.loaded_density.is_none();
        {
            let mut pass = begin_grid_pass(encoder, "PhysicalDensity::pass", timer, span);
            if made_here {
                pipelines.physical_density.dispatch(
                    &mut pass,
                    &self.frame_group,
                    &grids.density_inputs,
                    &grids.density,
                );
            }
        }
        if made_here {
            grids.density.copy_to_texture(encoder);
        }
        self.encode_shadow(pipelines, encoder);
    }

    /// Drops the photons' estimate, if any: the next lighting grid starts a new one.
    pub(crate) fn forget_photons(&mut self) {
        if let Some(photons) = self.sized.photons_mut() {
            photons.forget();
        }
    }

    /// With `physical.multiple = "photons"`, sets the batch of photons this frame traces
    /// into its lighting grid (before the grid is made), the cloud in `slot` of the sky's
    /// records of scattered light (`records`, cloud_light.rs), its own traced anew where `lit`
    /// (the clouds light each other this frame).
    pub(crate) fn prepare_photons(
        &mut self,
        queue: &wgpu::Queue,
        slot: usize,
        lit: bool,
        records: &wgpu::BindGroup,
    ) {
        let settings = &self.settings;
        let Some(photons) = self.sized.photons_mut() else {
            return;
        };
        // The box the grids span, relative to the volume's place: a drifting cloud keeps
        // its estimate.
        let (min, max) = (settings.volume.bounds_min, settings.volume.bounds_max);
        let bounds = [min[0], min[1], min[2], max[0], max[1], max[2]];
        let light = LightCamera::new(settings).direction;
        photons.prepare(queue, &settings.physical, bounds, light, slot, lit, records);
    }

    /// Whether the cloud is lit by photons (`Some`), and whether its estimate holds some: its
    /// record of the light it scatters was traced with it (cloud_light.rs).
    pub(crate) fn photons_traced(&self) -> Option<bool> {
        self.sized.photons().map(PhotonGrids::traced)
    }

    /// The cloud's record of the light it scatters, for the other clouds' photons (after its
    /// extinction grid and shadows, before any cloud's lighting grid), where its lighting grid
    /// is made this frame and its batch asks for one.
    pub(crate) fn encode_photon_appearance(
        &mut self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        _timer: Option<&mut GpuTimer>,
        _span: Option<Span>,
    ) {
        let Some(photons) = self.sized.photons() else {
            return;
        };
        if !self.light_now {
            return;
        }
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("PhysicalPhotons::appearance_pass"),
            timestamp_writes: None,
        });
        pipelines
            .physical_photons
            .dispatch_appearance(&mut pass, &self.frame_group, photons);
    }

    /// Physical lighting's lighting grid (after the extinction grid), copied into its texture.
    pub(crate) fn encode_physical_light(
        &self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        timer: Option<&mut GpuTimer>,
        span: Option<Span>,
    ) {
        let Some(grids) = &self.sized.physical else {
            return;
        };
        if !self.light_now {
            return;
        }
        {
            let mut pass = begin_grid_pass(encoder, "PhysicalLight::pass", timer, span);
            pipelines.physical_light.dispatch(
                &mut pass,
                &self.frame_group,
                &grids.light_inputs,
                &grids.lighting,
            );
            if let Some(photons) = &grids.photons {
                pipelines.physical_photons.dispatch(
                    &mut pass,
                    &self.frame_group,
                    photons,
                    &grids.lighting,
                );
            }
        }
        grids.lighting.copy_to_texture(encoder);
    }

    /// Paper lighting's shadow map, where `shadows.enabled` and `performance.revoxelize_voxels`
    /// is 0, or where the volume was voxelized or the shadow settings changed since the map
    /// was made (it moves with the volume).
    pub(crate) fn encode_paper_shadow(
        &mut self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
    ) {
        let from = (self.voxelizations, self.settings.shadows);
        let kept = self.settings.performance.revoxelize_voxels > 0.0
            && self.columns_from == Some(from)
            && self.sized.shadow.is_some();
        if kept {
            return;
        }
        self.columns_from = Some(from);
        self.encode_shadow(pipelines, encoder);
    }

    /// The shadow map, where `shadows.enabled`: after the voxelization (paper lighting) or the
    /// extinction grid (physical).
    pub(crate) fn encode_shadow(&self, pipelines: &Pipelines, encoder: &mut wgpu::CommandEncoder) {
        let Some(map) = &self.sized.shadow else {
            return;
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("CloudShadow::pass"),
            timestamp_writes: None,
        });
        pipelines.cloud_shadow.dispatch(
            &mut pass,
            &self.frame_group,
            &map.inputs,
            map.texture.width(),
        );
    }

    /// Paper lighting's light and fog volumes, where this frame's plan asks for them: one
    /// compute pass, then the copies into their textures.
    pub(crate) fn encode_grids(
        &self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        timer: Option<&mut GpuTimer>,
        span: Option<Span>,
        (light, fog): (bool, bool),
    ) {
        if !light && !fog {
            return;
        }
        let sized = &self.sized;
        {
            let mut pass = begin_grid_pass(encoder, "Grids::pass", timer, span);
            if light {
                pipelines.light_volume.dispatch(
                    &mut pass,
                    &self.frame_group,
                    &sized.light_volume_inputs,
                    &sized.light_volume,
                );
            }
            if fog {
                pipelines.fog_volume.dispatch(
                    &mut pass,
                    &self.frame_group,
                    &sized.fog_volume_inputs,
                    &sized.fog_volume,
                );
            }
        }
        if light {
            sized.light_volume.copy_to_texture(encoder);
        }
        if fog {
            sized.fog_volume.copy_to_texture(encoder);
        }
    }

    /// Which of paper lighting's grids (light volume, fog volume) this frame at `time` makes:
    /// those the plan uses, and with `performance.revoxelize_voxels` above 0 only where they
    /// are not already held: the light volume kept until the next voxelization (or a change of
    /// the cone trace), the fog volume until the noise moved by more than that many of its
    /// cells relative to the volume (or its settings change). Recorded as made.
    pub(crate) fn paper_grids_due(&mut self, time: f32) -> (bool, bool) {
        let mut light = self.plan.light_volume;
        let mut fog = self.plan.fog_volume.is_some();
        if self.settings.performance.revoxelize_voxels > 0.0 {
            let tolerance = self.settings.performance.revoxelize_voxels;
            let light_from = (self.voxelizations, self.settings.cone_trace.clone());
            light &= self.light_volume_from.as_ref() != Some(&light_from);
            fog &= match (&self.fog_volume_from, self.plan.fog_volume) {
                (Some(before), Some(points)) => {
                    let cell = self.extent() / points as f32;
                    before.noise != self.settings.noise
                        || before.points != points
                        || noise_moved(&self.settings, time, before.time, before.position)
                            > tolerance * cell
                }
                _ => true,
            };
        }
        if light {
            self.light_volume_from = Some((self.voxelizations, self.settings.cone_trace.clone()));
        }
        if let (true, Some(points)) = (fog, self.plan.fog_volume) {
            self.fog_volume_from = Some(FogSource {
                time,
                position: self.settings.volume.position,
                points,
                noise: self.settings.noise.clone(),
            });
        }
        (light, fog)
    }

    /// The cloud's shadow map as the last frame made it and the matrix to read it, where
    /// `shadows.enabled`.
    pub(crate) fn cloud_shadow(&self) -> Option<CloudShadow<'_>> {
        self.sized.shadow.as_ref().map(|map| CloudShadow {
            texture: &map.texture,
            view: &map.view,
            map_from_world: shadow::map_from_world(&self.settings),
        })
    }

    /// Bytes of GPU memory of the cloud's resources: the volume and its packed levels, the
    /// light map, the light and fog volumes, physical lighting's grids, the shadow map and the
    /// sphere buffers (not the shared noise texture).
    pub(crate) fn gpu_bytes(&self) -> u64 {
        let sized = &self.sized;
        let grid = |g: &GridTexture| g.buffer.size() + texture_bytes(&g.texture);
        let mut bytes = texture_bytes(&sized.volume.texture)
            + sized.volume.levels.size()
            + texture_bytes(&sized.light.position_map)
            + texture_bytes(&sized.light.depth)
            + grid(&sized.light_volume)
            + grid(&sized.fog_volume)
            + self.light_spheres.buffer.size()
            + self.camera_spheres.buffer.size();
        if let Some(grids) = &sized.physical {
            bytes += grid(&grids.density) + grid(&grids.lighting);
        }
        if let Some(map) = &sized.shadow {
            bytes += texture_bytes(&map.texture);
        }
        bytes += texture_bytes(&sized.entry);
        bytes
    }
}

/// A compute pass of the grids entry of [`crate::timing::TIMED_PASSES`], `span` of it.
fn begin_grid_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    timer: Option<&mut GpuTimer>,
    span: Option<Span>,
) -> wgpu::ComputePass<'e> {
    encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(label),
        timestamp_writes: timer
            .zip(span)
            .and_then(|(t, s)| t.compute_pass(LIGHT_VOLUME, s)),
    })
}

/// The part of a timed entry that the `i`th of `n` passes of it is: the whole where it is the
/// only one, else the first, the last, or none.
pub(crate) fn span_of(i: usize, n: usize) -> Option<Span> {
    match (i, n) {
        (0, 1) => Some(Span::Whole),
        (0, _) => Some(Span::First),
        (i, n) if i + 1 == n => Some(Span::Last),
        _ => None,
    }
}

/// Who a slot of the pool draws: the settings' own cloud, or a cloud of a field (its id).
pub(crate) type CloudId = (u32, u64);

/// The id of the one cloud of settings without a `[field]`.
pub(crate) const SINGLE_CLOUD: CloudId = (u32::MAX - 1, 0);

/// Slots of a sky unused for this many frames are freed.
const SLOT_KEEP_FRAMES: u64 = 120;

/// One cloud's resources in the pool, and whom they drew last.
pub(crate) struct Slot {
    pub(crate) cloud: CloudResources,
    /// The level of detail its resources are sized for.
    lod: u32,
    /// The cloud it drew last.
    id: Option<CloudId>,
    /// The frame it last drew.
    last_frame: u64,
}

/// The clouds' resources, one slot per cloud drawn: a cloud keeps its slot while it stays in
/// view; a slot freed by a cloud leaving the view is taken by the next cloud of its level
/// (resized where its sizes differ, [`needs_new_resources`]); slots unused for
/// `SLOT_KEEP_FRAMES` frames are freed.
#[derive(Default)]
pub(crate) struct CloudPool {
    slots: Vec<Slot>,
}

impl CloudPool {
    /// The slots.
    pub(crate) fn slots(&self) -> &[Slot] {
        &self.slots
    }

    /// The slots, to draw with.
    pub(crate) fn slots_mut(&mut self) -> &mut [Slot] {
        &mut self.slots
    }

    /// Drops every slot's photon estimate: the next lighting grids start new ones.
    pub(crate) fn forget_photons(&mut self) {
        for slot in &mut self.slots {
            slot.cloud.forget_photons();
        }
    }

    /// Forgets every slot.
    pub(crate) fn clear(&mut self) {
        self.slots.clear();
    }

    /// A slot for each of `wanted` (its id, level and settings), in its order: its own from the
    /// last frame where it kept its level, else the least recently used free slot of its level,
    /// else a new one; each slot's settings set to its cloud's. Returns the slots' indices.
    pub(crate) fn assign(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &Pipelines,
        wanted: &[(CloudId, u32, &Settings)],
        frame: u64,
    ) -> Vec<usize> {
        let mut taken = vec![false; self.slots.len()];
        let mut assigned: Vec<Option<usize>> = wanted
            .iter()
            .map(|&(id, lod, _)| {
                let own = self
                    .slots
                    .iter()
                    .position(|s| s.id == Some(id) && s.lod == lod)?;
                taken[own] = true;
                Some(own)
            })
            .collect();
        for (&(_, lod, settings), slot) in wanted.iter().zip(&mut assigned) {
            if slot.is_some() {
                continue;
            }
            let free = (0..self.slots.len())
                .filter(|&i| !taken[i] && self.slots[i].lod == lod)
                .min_by_key(|&i| self.slots[i].last_frame);
            let index = free.unwrap_or_else(|| {
                self.slots.push(Slot {
                    cloud: CloudResources::new(device, queue, pipelines, settings),
                    lod,
                    id: None,
                    last_frame: frame,
                });
                taken.push(false);
                self.slots.len() - 1
            });
            taken[index] = true;
            *slot = Some(index);
        }
        wanted
            .iter()
            .zip(assigned)
            .filter_map(|(&(id, _, settings), index)| {
                let index = index?;
                let slot = &mut self.slots[index];
                if slot.id != Some(id) {
                    // Another cloud's light is no start for this one's.
                    slot.cloud.forget_photons();
                }
                if slot.id != Some(id) || slot.cloud.requested != *settings {
                    slot.cloud.apply(device, queue, pipelines, settings);
                }
                slot.id = Some(id);
                slot.last_frame = frame;
                Some(index)
            })
            .collect()
    }

    /// Frees the slots unused since `frame - SLOT_KEEP_FRAMES`. Indices taken before are
    /// invalid after.
    pub(crate) fn free_unused(&mut self, frame: u64) {
        self.slots
            .retain(|slot| frame.saturating_sub(slot.last_frame) <= SLOT_KEEP_FRAMES);
    }

    /// Bytes of GPU memory of every slot.
    pub(crate) fn gpu_bytes(&self) -> u64 {
        self.slots.iter().map(|s| s.cloud.gpu_bytes()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::in_turn;

    #[test]
    fn grids_are_made_in_turn_within_the_budget() {
        // Clouds 0 to 4: 1 and 3 never made, the others last made in frames 7, 2 and 5.
        let due = || {
            vec![
                (0, Some(7)),
                (1, None),
                (2, Some(2)),
                (3, None),
                (4, Some(5)),
            ]
        };
        assert_eq!(
            in_turn(due(), 0),
            vec![1, 3, 2, 4, 0],
            "no limit: all, oldest first"
        );
        assert_eq!(in_turn(due(), 3), vec![1, 3, 2]);
        assert_eq!(in_turn(due(), 5), vec![1, 3, 2, 4, 0]);
        // Clouds without grids are made past the budget; no other cloud is then.
        assert_eq!(in_turn(due(), 1), vec![1, 3]);
        assert_eq!(
            in_turn(vec![(0, Some(0)), (1, Some(0))], 1),
            vec![0],
            "ties keep their order"
        );
        assert!(in_turn(Vec::<(u8, Option<u64>)>::new(), 2).is_empty());
    }

    #[test]
    fn a_cloud_left_out_is_made_before_those_made_since() {
        // Three clouds always due, a budget of one: each is made every third frame.
        let mut made = [Some(0); 3];
        let mut order = Vec::new();
        for frame in 1..=6 {
            let due = (0..3).map(|c| (c, made[c])).collect();
            for cloud in in_turn(due, 1) {
                made[cloud] = Some(frame);
                order.push(cloud);
            }
        }
        assert_eq!(order, vec![0, 1, 2, 0, 1, 2]);
    }
}
