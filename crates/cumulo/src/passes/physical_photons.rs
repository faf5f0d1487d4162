//! Physical lighting, step 2b (docs/PHYSICAL.md): with `physical.multiple = "photons"`, the
//! orders of scattering above the first computed rather than fitted. Three compute passes:
//! the trace sends a batch of photons from the sun and the sky through the extinction grid of
//! step 1 and sums their track lengths into a fluence grid (fixed-point atomics); the blend
//! turns the sums into the fluence and the net flux per cell and blends them into the estimate
//! the cloud keeps (clearing the sums); the resolve writes, at every lighting-grid point, the
//! in-scattered radiance and the flux from that estimate in place of the octaves' terms (the
//! optical depth toward the sun is kept).
//!
//! A batch is the whole estimate (`physical.photons`) the first time and after a lighting
//! setting changed ([`PhotonHistory`]), else `photons / photon_frames` blended in with weight
//! 1 / (photon_frames + 1): the estimate of a still cloud converges, a moving one's follows it.

use super::{
    compose, compute_pipeline, dispatch, pipeline_layout, read_only_storage_entry, sampler_binding,
    sampler_entry, shader_module, storage_buffer_entry, texture_binding, texture_entry,
    uniform_entry, COMMON_WGSL, FILTERABLE,
};
use crate::settings::{PhysicalSettings, Settings};
use crate::volume::GridTexture;
use glam::Vec3;

/// Photons a workgroup traces (physical_photons.wgsl).
const PHOTONS_PER_GROUP: u32 = 64;
/// Workgroups along x of a dispatch; the rest along y.
const GROUPS_PER_ROW: u32 = 4096;
/// The sums each fluence cell keeps (i32), and the estimate's values (f32): 11 used.
const SUMS_PER_CELL: u64 = 16;
/// Fluence cells a workgroup of the blend covers (physical_photons_blend.wgsl).
const CELLS_PER_GROUP: u32 = 64;
/// The light's turn, in radians, past which a frame starts a new estimate (a sun dragged
/// across the sky), rather than blending into one lit from elsewhere. Daylight's sun moves by
/// far less a frame.
const SUN_TURN_RESTART: f32 = 0.035;

pub(crate) fn trace_source() -> String {
    compose(&[
        COMMON_WGSL,
        crate::shadow::WGSL,
        super::SHADOW_SUM_WGSL,
        super::BETWEEN_CLOUDS_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        include_str!("physical_photons.wgsl"),
    ])
}

pub(crate) fn blend_source() -> String {
    compose(&[
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        include_str!("physical_photons_blend.wgsl"),
    ])
}

pub(crate) fn resolve_source() -> String {
    compose(&[
        COMMON_WGSL,
        super::PHYSICAL_COMMON_WGSL,
        include_str!("physical_photons_resolve.wgsl"),
    ])
}

/// Cells per axis of the fluence grid for a density grid of `density_resolution` points: half
/// as many (the fluence is smooth where the medium is not), at least 8.
pub fn resolution(density_resolution: u32) -> u32 {
    (density_resolution / 2).max(8)
}

/// The settings an estimate depends on: all but the extinction (a cloud's life fades it),
/// the exposure, the tone map and the view march's steps.
fn estimate_key(physical: &PhysicalSettings) -> PhysicalSettings {
    PhysicalSettings {
        extinction: 0.0,
        exposure: 1.0,
        tone_map: Default::default(),
        view_steps: 0,
        ..physical.clone()
    }
}

/// Whether two estimates' settings (`estimate_key`) light alike: equal but for the sun's and
/// the sky's colours, which may differ by 2% of their brightest channel (time of day moves
/// them a little each frame).
fn same_shape(a: &PhysicalSettings, b: &PhysicalSettings) -> bool {
    let close = |x: [f32; 3], y: [f32; 3]| {
        let scale = x.into_iter().chain(y).fold(1e-6, f32::max);
        x.iter().zip(&y).all(|(u, v)| (u - v).abs() <= 0.02 * scale)
    };
    let colourless = |p: &PhysicalSettings| PhysicalSettings {
        sun_irradiance: [0.0; 3],
        sky_top: [0.0; 3],
        sky_bottom: [0.0; 3],
        ..p.clone()
    };
    colourless(a) == colourless(b)
        && close(a.sun_irradiance, b.sun_irradiance)
        && close(a.sky_top, b.sky_top)
        && close(a.sky_bottom, b.sky_bottom)
}

/// Whether settings `a` light the clouds as `b` do, so that an estimate made under `b` may go
/// on under `a`: equal but for the camera, the time of day (its sun and sky move a little each
/// frame: [`PhotonHistory`] follows them), the debug, performance, terrain and shadow settings,
/// and the physical settings an estimate does not depend on (`estimate_key`). A user's change
/// of anything else (the extinction, the noise, the cloud's shape) starts every estimate anew,
/// where a cloud's own fading in a sky blends in.
pub fn lights_alike(a: &Settings, b: &Settings) -> bool {
    let mut a = a.clone();
    a.camera = b.camera.clone();
    a.daylight = b.daylight.clone();
    a.debug = b.debug.clone();
    a.performance = b.performance;
    a.terrain = b.terrain.clone();
    a.shadows = b.shadows;
    a.physical = PhysicalSettings {
        exposure: b.physical.exposure,
        tone_map: b.physical.tone_map,
        view_steps: b.physical.view_steps,
        ..a.physical
    };
    a == *b
}

/// One batch of photons, as the three passes read it (a uniform buffer).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PhotonBatch {
    /// Photons traced.
    pub photons: u32,
    /// The batch's number since the estimate started (the photons' random seed).
    pub seed: u32,
    /// The batch's weight in the estimate: 1 starts it anew.
    pub weight: f32,
    /// The cloud's slot: its record of the light it scatters (cloud_light.rs).
    pub slot: u32,
    /// Photons that trace that record, where the clouds light each other this frame.
    pub appearance: u32,
    /// Padding to 32 bytes.
    pub unused: [u32; 3],
}

/// What a cloud's estimate was made from, and how many photons it holds: the CPU's side of
/// the blend.
#[derive(Clone, Debug, Default)]
pub struct PhotonHistory {
    /// The physical settings (the extinction aside: a cloud's life fades it), the volume's box
    /// and the light's direction of the last batch.
    from: Option<(PhysicalSettings, [f32; 6], Vec3)>,
    /// Photons the estimate holds, at most `physical.photons`.
    held: u64,
    /// Batches since the estimate started.
    batches: u32,
}

impl PhotonHistory {
    /// The next batch for a cloud drawn with `physical` in the box `bounds` (min, max) lit
    /// from `light`: the whole estimate where there is none yet, a setting that shapes the
    /// light changed or the light turned (more than 2°) since the last batch; else a share of
    /// it, blended in.
    pub fn next(
        &mut self,
        physical: &PhysicalSettings,
        bounds: [f32; 6],
        light: Vec3,
    ) -> PhotonBatch {
        let key = estimate_key(physical);
        let restart = match &self.from {
            None => true,
            Some((settings, box_was, light_was)) => {
                !same_shape(settings, &key)
                    || *box_was != bounds
                    || light.angle_between(*light_was) > SUN_TURN_RESTART
            }
        };
        let whole = u64::from(physical.photons);
        if restart {
            self.held = 0;
            self.batches = 0;
        }
        let photons = if self.held == 0 {
            physical.photons
        } else {
            (physical.photons / physical.photon_frames.max(1)).max(1)
        };
        let weight = photons as f64 / (self.held + u64::from(photons)) as f64;
        self.held = (self.held + u64::from(photons)).min(whole);
        let batch = PhotonBatch {
            photons,
            seed: self.batches,
            weight: weight as f32,
            slot: 0,
            appearance: 0,
            unused: [0; 3],
        };
        self.batches = self.batches.wrapping_add(1);
        self.from = Some((key, bounds, light));
        batch
    }
}

/// A cloud's photon buffers and the bind groups of the three passes.
pub struct PhotonGrids {
    /// The fixed-point sums of the batch being traced (8 per cell).
    fluence: wgpu::Buffer,
    /// The estimate: per cell the sun's fluence per unit irradiance, the sky's per unit
    /// radiance of its two colours, the net flux (xyz) and the radiance's second moment (5),
    /// f32.
    _estimate: wgpu::Buffer,
    batch_buffer: wgpu::Buffer,
    trace: wgpu::BindGroup,
    blend: wgpu::BindGroup,
    resolve: wgpu::BindGroup,
    /// The batch this frame traces.
    batch: PhotonBatch,
    /// What the estimate was made from.
    history: PhotonHistory,
    /// The sky's records of the light its clouds scatter (cloud_light.rs), as this frame binds
    /// them.
    light: Option<wgpu::BindGroup>,
}

impl PhotonGrids {
    /// Drops the estimate: the next batch starts a new one.
    pub fn forget(&mut self) {
        self.history = PhotonHistory::default();
    }

    /// Sets this frame's batch for a cloud drawn with `physical` in the box `bounds` lit from
    /// `light`, its record of scattered light in `slot` of `records` (traced anew where
    /// `lit`: the clouds light each other this frame), and writes it for the passes.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn prepare(
        &mut self,
        queue: &wgpu::Queue,
        physical: &PhysicalSettings,
        bounds: [f32; 6],
        light: Vec3,
        slot: usize,
        lit: bool,
        records: &wgpu::BindGroup,
    ) {
        let batch = self.history.next(physical, bounds, light);
        self.batch = PhotonBatch {
            slot: slot as u32,
            appearance: if lit {
                appearance_photons(batch.photons)
            } else {
                0
            },
            ..batch
        };
        self.light = Some(records.clone());
        queue.write_buffer(&self.batch_buffer, 0, bytemuck::bytes_of(&self.batch));
    }

    /// Whether the estimate holds photons: its record of scattered light was traced with it.
    pub(crate) fn traced(&self) -> bool {
        self.history.held > 0
    }
}

/// Photons that trace a cloud's record of the light it scatters, beside a batch of `photons`
/// (the whole estimate, or a frame's share of it): an eighth of them, at least 1024 and at
/// most 32768 (the record's fixed point holds that many). A frame's share of an estimate
/// blends in with the others, and so do the records it read.
pub fn appearance_photons(photons: u32) -> u32 {
    (photons / 8).clamp(1024, 32768)
}

/// The three passes' pipelines and layouts.
pub struct PhysicalPhotons {
    trace: wgpu::ComputePipeline,
    appearance: wgpu::ComputePipeline,
    trace_layout: wgpu::BindGroupLayout,
    light_layout: wgpu::BindGroupLayout,
    blend: wgpu::ComputePipeline,
    blend_layout: wgpu::BindGroupLayout,
    resolve: wgpu::ComputePipeline,
    resolve_layout: wgpu::BindGroupLayout,
    grid_sampler: wgpu::Sampler,
}

fn buffer_binding(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

impl PhysicalPhotons {
    /// Creates the pipelines.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let compute = wgpu::ShaderStages::COMPUTE;
        let trace_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("PhysicalPhotons::trace::inputs_layout"),
            entries: &[
                texture_entry(0, compute, wgpu::TextureViewDimension::D3, FILTERABLE),
                sampler_entry(1, compute),
                storage_buffer_entry(2, compute),
                texture_entry(3, compute, wgpu::TextureViewDimension::D2, FILTERABLE),
                uniform_entry(4, compute),
            ],
        });
        let light_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("PhysicalPhotons::cloud_light_layout"),
            entries: &[
                storage_buffer_entry(0, compute),
                read_only_storage_entry(1, compute),
            ],
        });
        let layout = pipeline_layout(
            device,
            "PhysicalPhotons::trace::pipeline_layout",
            &[frame_layout, &trace_layout, &light_layout],
        );
        let module = shader_module(device, "PhysicalPhotons::trace::shader", trace_source());
        let traced = |entry_point: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(&format!("PhysicalPhotons::{entry_point}::pipeline")),
                layout: Some(&layout),
                module: &module,
                entry_point: Some(entry_point),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let (trace, appearance) = (traced("main"), traced("appearance"));
        let (blend, blend_layout) = compute_pipeline(
            device,
            "PhysicalPhotons::blend",
            frame_layout,
            &[
                storage_buffer_entry(0, compute),
                storage_buffer_entry(1, compute),
                uniform_entry(2, compute),
            ],
            blend_source(),
        );
        let (resolve, resolve_layout) = compute_pipeline(
            device,
            "PhysicalPhotons::resolve",
            frame_layout,
            &[
                storage_buffer_entry(0, compute),
                storage_buffer_entry(1, compute),
            ],
            resolve_source(),
        );
        Self {
            trace,
            appearance,
            trace_layout,
            light_layout,
            blend,
            blend_layout,
            resolve,
            resolve_layout,
            grid_sampler: super::cloud::volume_sampler(device),
        }
    }

    /// A cloud's photon buffers, bound to its extinction grid, the lighting grid's buffer and
    /// its entry image (the other clouds' optical depth toward the sun, sky_shadow.rs), for a
    /// density grid of `density_resolution` points.
    pub fn grids(
        &self,
        device: &wgpu::Device,
        density_resolution: u32,
        density: &GridTexture,
        lighting: &GridTexture,
        entry_light: &wgpu::TextureView,
    ) -> PhotonGrids {
        let cells = u64::from(resolution(density_resolution)).pow(3);
        let storage = |label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: cells * SUMS_PER_CELL * 4,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        };
        let fluence = storage("PhysicalPhotons::fluence");
        let estimate = storage("PhysicalPhotons::estimate");
        let batch_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("PhysicalPhotons::batch"),
            size: std::mem::size_of::<PhotonBatch>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let trace = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalPhotons::trace_inputs"),
            layout: &self.trace_layout,
            entries: &[
                texture_binding(0, &density.view),
                sampler_binding(1, &self.grid_sampler),
                buffer_binding(2, &fluence),
                texture_binding(3, entry_light),
                buffer_binding(4, &batch_buffer),
            ],
        });
        let blend = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalPhotons::blend_inputs"),
            layout: &self.blend_layout,
            entries: &[
                buffer_binding(0, &fluence),
                buffer_binding(1, &estimate),
                buffer_binding(2, &batch_buffer),
            ],
        });
        let resolve = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalPhotons::resolve_inputs"),
            layout: &self.resolve_layout,
            entries: &[
                buffer_binding(0, &estimate),
                buffer_binding(1, &lighting.buffer),
            ],
        });
        PhotonGrids {
            fluence,
            _estimate: estimate,
            batch_buffer,
            trace,
            blend,
            resolve,
            batch: PhotonBatch {
                photons: 0,
                seed: 0,
                weight: 1.0,
                slot: 0,
                appearance: 0,
                unused: [0; 3],
            },
            history: PhotonHistory::default(),
            light: None,
        }
    }

    /// The sky's records of the light its clouds scatter and the list of this frame's clouds
    /// that have one (cloud_light.rs), bound for the trace.
    pub(crate) fn bind_cloud_light(
        &self,
        device: &wgpu::Device,
        records: &wgpu::Buffer,
        list: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("PhysicalPhotons::cloud_light"),
            layout: &self.light_layout,
            entries: &[buffer_binding(0, records), buffer_binding(1, list)],
        })
    }

    /// Traces the cloud's record of the light it scatters (after its extinction grid, before
    /// any cloud's estimate reads it), where this frame's batch asks for one.
    pub(crate) fn dispatch_appearance(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &wgpu::BindGroup,
        grids: &PhotonGrids,
    ) {
        let Some(light) = &grids.light else {
            return;
        };
        if grids.batch.appearance == 0 {
            return;
        }
        let groups = grids.batch.appearance.div_ceil(PHOTONS_PER_GROUP);
        pass.set_bind_group(2, light, &[]);
        dispatch(pass, &self.appearance, frame, &grids.trace, [groups, 1, 1]);
    }

    /// Traces this frame's batch into the fluence sums (zero: the blend clears them), blends
    /// it into the estimate, then writes the lighting grid's buffer from the estimate (after
    /// step 2 has written it).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        frame: &wgpu::BindGroup,
        grids: &PhotonGrids,
        lighting: &GridTexture,
    ) {
        let Some(light) = &grids.light else {
            return;
        };
        let groups = grids.batch.photons.div_ceil(PHOTONS_PER_GROUP);
        let rows = groups.div_ceil(GROUPS_PER_ROW);
        pass.set_bind_group(2, light, &[]);
        dispatch(
            pass,
            &self.trace,
            frame,
            &grids.trace,
            [groups.min(GROUPS_PER_ROW), rows, 1],
        );
        let cells = (grids.fluence.size() / (SUMS_PER_CELL * 4)) as u32;
        dispatch(
            pass,
            &self.blend,
            frame,
            &grids.blend,
            [cells.div_ceil(CELLS_PER_GROUP), 1, 1],
        );
        let points = lighting.resolution.div_ceil(4);
        dispatch(pass, &self.resolve, frame, &grids.resolve, [points; 3]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BOX: [f32; 6] = [-1.0, -1.0, -1.0, 1.0, 1.0, 1.0];

    #[test]
    fn an_estimate_starts_whole_then_blends_shares() {
        let physical = PhysicalSettings {
            photons: 1_600_000,
            photon_frames: 16,
            ..Default::default()
        };
        let mut history = PhotonHistory::default();
        let first = history.next(&physical, BOX, Vec3::NEG_Y);
        assert_eq!(
            (first.photons, first.seed, first.weight),
            (1_600_000, 0, 1.0)
        );
        let second = history.next(&physical, BOX, Vec3::NEG_Y);
        assert_eq!((second.photons, second.seed), (100_000, 1));
        assert!(
            (second.weight - 1.0 / 17.0).abs() < 1e-6,
            "{}",
            second.weight
        );
        // The estimate holds the whole count from then on: the weight stays 1 / 17.
        let third = history.next(&physical, BOX, Vec3::NEG_Y);
        assert!((third.weight - 1.0 / 17.0).abs() < 1e-6, "{}", third.weight);
    }

    #[test]
    fn a_changed_lighting_setting_box_or_sun_starts_anew_and_fading_does_not() {
        let physical = PhysicalSettings::default();
        let light = Vec3::new(0.0, -1.0, 0.0);
        let restarts = |change: &dyn Fn(&mut PhysicalSettings, &mut [f32; 6], &mut Vec3)| {
            let mut history = PhotonHistory::default();
            history.next(&physical, BOX, light);
            let (mut p, mut b, mut l) = (physical.clone(), BOX, light);
            change(&mut p, &mut b, &mut l);
            history.next(&p, b, l).weight == 1.0
        };
        assert!(!restarts(&|_, _, _| {}));
        assert!(!restarts(&|p, _, _| p.extinction *= 0.5));
        assert!(!restarts(&|p, _, _| p.exposure = 2.0));
        // A turn of 1° blends in; 3° starts anew.
        let turn = |degrees: f32| {
            let a = degrees.to_radians();
            Vec3::new(a.sin(), -a.cos(), 0.0)
        };
        assert!(!restarts(&|_, _, l| *l = turn(1.0)));
        assert!(restarts(&|_, _, l| *l = turn(3.0)));
        assert!(restarts(&|p, _, _| p.albedo = 0.9));
        assert!(restarts(&|p, _, _| p.photons = 1_000_000));
        assert!(restarts(&|p, _, _| p.sky_top = [1.0; 3]));
        assert!(!restarts(&|p, _, _| p.sun_irradiance[0] *= 1.01));
        assert!(restarts(&|p, _, _| p.sun_irradiance[0] *= 1.1));
        assert!(restarts(&|_, b, _| b[4] = 2.0));
    }

    #[test]
    fn a_changed_medium_lights_otherwise_and_a_moved_camera_does_not() {
        let base = Settings::default();
        let alike = |change: &dyn Fn(&mut Settings)| {
            let mut changed = base.clone();
            change(&mut changed);
            lights_alike(&changed, &base)
        };
        assert!(alike(&|_| {}));
        assert!(alike(&|s| s.camera.position[0] += 2.0));
        assert!(alike(&|s| s.daylight.hour += 1.0));
        assert!(alike(&|s| s.physical.exposure = 2.0));
        assert!(alike(&|s| s.performance.render_scale = 0.5));
        assert!(!alike(&|s| s.physical.extinction *= 0.4));
        assert!(!alike(&|s| s.physical.albedo = 0.9));
        assert!(!alike(&|s| s.noise.seed += 1));
        assert!(!alike(&|s| s.billboards.count += 1));
    }
}
