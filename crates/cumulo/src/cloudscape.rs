//! A cloudscape: the clouds of a [`Field`] (and any hand-placed ones) that one view draws,
//! chosen on the CPU as a plain value ([`Cloudscape::select`]) before any GPU work, then drawn
//! by the renderer's one frame path with every other cloud (`renderer.rs`).
//!
//! Each frame's selection, in order:
//! 1. **the field at this time** — every cloud alive, at its image nearest the eye
//!    ([`Field::clouds_at`]);
//! 2. **culling** — a cloud whose bounding sphere lies wholly outside the camera's frustum, or
//!    whose box covers no pixel, is neither voxelized nor drawn ([`CloudscapeStats::culled`]);
//! 3. **level of detail** — each cloud left gets a level from the size of its voxels on screen
//!    ([`lod_of`]): level `k` has `2^-k` of the volume's resolution (its coarsest mip the same
//!    size in the world, the cone trace the same in world units) and of the billboards (the
//!    largest kept);
//! 4. **the cap** — the `field.max_visible` covering the most pixels are kept
//!    ([`CloudscapeStats::capped`]);
//! 5. **far to near** — the order the renderer draws them in, each with the settings it is
//!    drawn with ([`cloud_settings`]) and the pixels its box covers.
//!
//! The renderer keeps a pool of per-cloud resources (`cloud_resources.rs`): a cloud keeps its
//! slot while it stays in view, and a slot freed by a cloud leaving the view is taken by the
//! next cloud of its level. Each cloud is re-voxelized from the sun every frame, as the paper's
//! method does, so the clouds can grow, drift and fade with no precomputation.
//!
//! The clouds shade each other and the host's world through the frame's shadows
//! (`sky_shadow.rs`), for which clouds out of view that cast into it are prepared too
//! ([`Selection::casters`]). Not here yet: clouds that overlap on screen are ordered by their
//! centres (not per billboard across clouds).

use glam::{Mat4, Vec3, Vec4};

use crate::error::Error;
use crate::field::{billboard_count, billboards, Field, FieldCloud, FieldParams};
use crate::scene::Sphere;
use crate::settings::{Billboard, Settings};
use crate::view::CameraMatrices;

/// The most detail levels below the full one.
pub const MAX_LOD: u32 = 3;

/// The coarsest volume a level of detail uses, voxels per side: coarser, the one-voxel lit
/// shell no longer draws the cloud's lit side.
pub const MIN_LOD_RESOLUTION: u32 = 16;

/// What the last frame of a [`Cloudscape`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CloudscapeStats {
    /// Clouds alive at the frame's time (field and hand-placed).
    pub clouds: u32,
    /// Clouds wholly outside the camera's frustum, or covering no pixel: neither voxelized nor
    /// drawn.
    pub culled: u32,
    /// Clouds in view beyond `field.max_visible` (those covering the fewest pixels), not
    /// drawn.
    pub capped: u32,
    /// Clouds out of view prepared because their shadows reach into it (`Selection::casters`).
    pub casters: u32,
    /// Clouds drawn.
    pub drawn: u32,
    /// Voxelizations recorded this frame (at most one per cloud drawn or casting).
    pub voxelized: u32,
    /// Physical lighting's extinction grids made this frame (at most one per cloud drawn or
    /// casting; fewer where `performance.revoxelize_voxels` keeps them).
    pub grids: u32,
    /// Physical lighting's lighting grids made this frame (at most one per cloud drawn, and
    /// `performance.grids_per_frame` where it is not 0, but for clouds without grids yet).
    pub lighting_grids: u32,
    /// Clouds drawn at each level of detail.
    pub per_lod: [u32; MAX_LOD as usize + 1],
    /// Slots in the renderer's pool (each one cloud's resources).
    pub slots: u32,
}

/// A cloud one view draws this frame: which cloud, at which level, with which settings, over
/// which pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectedCloud {
    /// The cloud.
    pub cloud: FieldCloud,
    /// Its centre's distance from the eye.
    pub distance: f32,
    /// The continuous level of detail ([`lod_level`]), and its whole part.
    pub level: f32,
    /// The whole level: the size of the resources it is drawn with.
    pub lod: u32,
    /// Half the box its billboards fit in ([`half_box`]).
    pub half_box: Vec3,
    /// The settings it is drawn with ([`cloud_settings`]).
    pub settings: Settings,
    /// The target pixels its box covers (x, y, width, height).
    pub rect: [u32; 4],
}

/// The clouds a view draws this frame, far to near, and what the selection counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Selection {
    /// The clouds to draw, far to near.
    pub clouds: Vec<SelectedCloud>,
    /// The clouds out of view that cast shadows into it, the nearest first, at the coarsest
    /// level: prepared for the frame's shadows (sky_shadow.rs), not drawn; `rect` is empty.
    pub casters: Vec<SelectedCloud>,
    /// The counts (`drawn` and `per_lod` filled; `voxelized` and `slots` are the renderer's).
    pub stats: CloudscapeStats,
}

/// A cloudscape (`[field]`): its settings and field, and what its last frame drew. It holds no
/// GPU resources: the renderer draws what [`Cloudscape::select`] chooses.
pub struct Cloudscape {
    settings: Settings,
    field: Field,
    stats: CloudscapeStats,
}

impl Cloudscape {
    /// A cloudscape of `settings` (its `[field]`, lit and shaded as `settings` says).
    pub fn new(settings: &Settings) -> Result<Self, Error> {
        settings.validate()?;
        Self::checked(settings)
    }

    /// A cloudscape of settings already validated.
    pub(crate) fn checked(settings: &Settings) -> Result<Self, Error> {
        Ok(Self {
            field: Field::new(&settings.field)?,
            settings: settings.clone(),
            stats: CloudscapeStats::default(),
        })
    }

    /// The settings as they were set.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Replaces the settings; on an error the previous ones stay in force.
    pub fn set_settings(&mut self, settings: &Settings) -> Result<(), Error> {
        settings.validate()?;
        self.field = Field::new(&settings.field)?;
        self.settings = settings.clone();
        Ok(())
    }

    /// What the last frame did.
    pub fn stats(&self) -> CloudscapeStats {
        self.stats
    }

    /// Records what the renderer's frame did.
    pub(crate) fn set_stats(&mut self, stats: CloudscapeStats) {
        self.stats = stats;
    }

    /// Every cloud alive at `time`, at its image nearest `eye`: the field's (those the weather
    /// map gives a base standing on it, `atmosphere.meters_per_unit` metres a world unit above
    /// `atmosphere.ground_height`), then the hand-placed ones.
    pub fn clouds_at(&self, time: f32, eye: Vec3) -> Vec<FieldCloud> {
        let field = &self.settings.field;
        let air = &self.settings.atmosphere;
        let mut clouds = self.field.clouds_at(time, eye);
        for cloud in &mut clouds {
            if let Some(base) = cloud.base {
                let stands = air.ground_height + base / air.meters_per_unit;
                cloud.centre.y = stands + cloud.half_extent.y;
            }
        }
        clouds.extend(
            field
                .placed
                .iter()
                .enumerate()
                .map(|(i, placed)| FieldCloud {
                    id: (u32::MAX, i as u64),
                    kind: placed.kind,
                    centre: Vec3::from(placed.centre),
                    half_extent: Vec3::from(placed.half_extent),
                    growth: 1.0,
                    density: 1.0,
                    extinction: None,
                    base: None,
                    seed: placed.seed,
                }),
        );
        clouds
    }

    /// The clouds `camera` sees at `time` on a target of `width` x `height`, far to near: the
    /// field at this time, culled, each at its level of detail, capped, with its settings and
    /// pixels. A plain value: no GPU work.
    pub fn select(
        &self,
        camera: &CameraMatrices,
        (width, height): (u32, u32),
        time: f32,
    ) -> Selection {
        let eye = camera.position();
        let clouds = self.clouds_at(time, eye);
        let planes = frustum_planes(&camera.clip_from_world());
        let mut stats = CloudscapeStats {
            clouds: clouds.len() as u32,
            ..CloudscapeStats::default()
        };
        let base_resolution = self.settings.volume.resolution;
        let lod_enabled = self.settings.field.lod;
        let mut culled = Vec::new();
        let mut visible: Vec<(FieldCloud, f32, Vec3, [u32; 4])> = clouds
            .into_iter()
            .filter_map(|cloud| {
                let half_box = half_box(&cloud);
                let rect = sphere_in_frustum(&planes, cloud.centre, half_box.length())
                    .then(|| box_rect(camera, (width, height), cloud.centre, half_box))
                    .flatten();
                let Some(rect) = rect else {
                    stats.culled += 1;
                    culled.push(cloud);
                    return None;
                };
                Some((cloud, cloud.centre.distance(eye), half_box, rect))
            })
            .collect();
        // The `max_visible` that cover the most pixels (the nearer first where they tie),
        // then far to near.
        let pixels = |rect: &[u32; 4]| u64::from(rect[2]) * u64::from(rect[3]);
        visible.sort_by(|a, b| pixels(&b.3).cmp(&pixels(&a.3)).then(a.1.total_cmp(&b.1)));
        let max_visible = self.settings.field.max_visible as usize;
        if visible.len() > max_visible {
            stats.capped = (visible.len() - max_visible) as u32;
            visible.truncate(max_visible);
        }
        visible.sort_by(|a, b| b.1.total_cmp(&a.1));
        let clouds: Vec<SelectedCloud> = visible
            .into_iter()
            .map(|(cloud, distance, half_box, rect)| {
                let level = if lod_enabled {
                    lod_level(
                        camera,
                        height,
                        cloud.centre,
                        half_box.max_element(),
                        base_resolution,
                        self.settings.field.lod_voxel_pixels,
                    )
                } else {
                    0.0
                };
                let lod = level.floor() as u32;
                stats.drawn += 1;
                stats.per_lod[lod as usize] += 1;
                SelectedCloud {
                    settings: cloud_settings(&self.settings, &cloud, half_box, level),
                    cloud,
                    distance,
                    level,
                    lod,
                    half_box,
                    rect,
                }
            })
            .collect();
        let casters = self.casters(camera, &planes, culled, &mut stats);
        Selection {
            clouds,
            casters,
            stats,
        }
    }

    /// The clouds out of view whose shadow reaches into it (where the clouds shade each other
    /// or `shadows.enabled`): those whose bounding sphere, swept along the light down to
    /// `y = min(eye, 0)` (at most `field.area` far), reaches inside the frustum; the nearest
    /// `field.max_visible` of them, at the coarsest level.
    fn casters(
        &self,
        camera: &CameraMatrices,
        planes: &[Vec4],
        culled: Vec<FieldCloud>,
        stats: &mut CloudscapeStats,
    ) -> Vec<SelectedCloud> {
        let settings = &self.settings;
        if !(settings.field.shade_each_other || settings.shadows.enabled) {
            return Vec::new();
        }
        let direction = crate::scene::LightCamera::new(&crate::daylight::apply(settings)).direction;
        let eye = camera.position();
        let ground = eye.y.min(0.0);
        let reach = settings.field.area;
        let mut casters: Vec<(FieldCloud, f32, Vec3)> = culled
            .into_iter()
            .filter_map(|cloud| {
                let half_box = half_box(&cloud);
                let radius = half_box.length();
                let down = -direction.y;
                let length = if down > 1e-3 {
                    ((cloud.centre.y - ground).max(0.0) / down).min(reach)
                } else {
                    reach
                };
                sweep_in_frustum(planes, cloud.centre, radius, direction, length)
                    .then(|| (cloud, cloud.centre.distance(eye), half_box))
            })
            .collect();
        casters.sort_by(|a, b| a.1.total_cmp(&b.1));
        casters.truncate(settings.field.max_visible as usize);
        let coarsest = (settings.volume.resolution / MIN_LOD_RESOLUTION)
            .max(1)
            .ilog2()
            .min(if settings.field.lod { MAX_LOD } else { 0 });
        stats.casters = casters.len() as u32;
        casters
            .into_iter()
            .map(|(cloud, distance, half_box)| SelectedCloud {
                settings: cloud_settings(settings, &cloud, half_box, coarsest as f32),
                cloud,
                distance,
                level: coarsest as f32,
                lod: coarsest,
                half_box,
                rect: [0; 4],
            })
            .collect()
    }
}

/// Whether a sphere swept `length` along `direction` reaches inside the frustum of `planes`:
/// tested at steps of at most its radius (at most 64 steps, each sphere grown to cover its
/// step).
pub fn sweep_in_frustum(
    planes: &[Vec4],
    centre: Vec3,
    radius: f32,
    direction: Vec3,
    length: f32,
) -> bool {
    let steps = ((length / radius.max(1e-3)).ceil() as u32).clamp(1, 64);
    let step = length / steps as f32;
    let grown = radius + 0.5 * step;
    (0..=steps).any(|i| sphere_in_frustum(planes, centre + direction * (i as f32 * step), grown))
}

/// Half the box a cloud's billboards fit in at maturity, down to its base: they lie within 0.75
/// of its half extents (above its centre; below it, down to the base, where everything lower is
/// cut) with radii up to 0.8 of its smallest one (`field::billboards`).
pub fn half_box(cloud: &FieldCloud) -> Vec3 {
    cloud.half_extent * 0.75 + Vec3::splat(0.8 * cloud.half_extent.min_element())
}

/// The level of detail of a cloud whose volume spans `2 half_size` around `centre`, drawn with
/// `resolution` voxels per side at level 0 into a target `height` pixels high, as a continuous
/// number: its whole part is the coarsest level whose voxels are at most `switch_pixels` wide
/// on screen (`field.lod_voxel_pixels`), its fraction how far the cloud is toward the next.
pub fn lod_level(
    camera: &CameraMatrices,
    height: u32,
    centre: Vec3,
    half_size: f32,
    resolution: u32,
    switch_pixels: f32,
) -> f32 {
    let scale = camera.clip_from_view.y_axis.y.abs() * 0.5 * height as f32;
    let depth = if camera.is_orthographic() {
        1.0
    } else {
        (centre - camera.position())
            .dot(camera.forward())
            .max(half_size)
    };
    let voxel_pixels = 2.0 * half_size / resolution as f32 * scale / depth;
    let coarsest = (resolution / MIN_LOD_RESOLUTION)
        .max(1)
        .ilog2()
        .min(MAX_LOD) as f32;
    if voxel_pixels <= 0.0 || !voxel_pixels.is_finite() {
        return coarsest;
    }
    (switch_pixels / voxel_pixels).log2().clamp(0.0, coarsest)
}

/// The whole level of [`lod_level`]: the size of the resources a cloud is drawn with.
pub fn lod_of(
    camera: &CameraMatrices,
    height: u32,
    centre: Vec3,
    half_size: f32,
    resolution: u32,
    switch_pixels: f32,
) -> u32 {
    lod_level(camera, height, centre, half_size, resolution, switch_pixels).floor() as u32
}

/// The settings one cloud is drawn with at the continuous level of detail `level`
/// ([`lod_level`]): the cloudscape's, moved to the cloud, sized for the whole level, with the
/// billboards of the level (fading toward the next) and faded by the cloud's density.
///
/// A coarser volume keeps the picture: its coarsest mip is the same size in the world, the
/// cone trace starts at the same height in the world (one unit of height is one voxel), and its
/// lit shell, one voxel thick, is twice as thick in the world at each level, so the lit voxels
/// count `2^-k` (`down_scaling` times `2^k`, `body` times `2^k`, so the body counts the same).
pub fn cloud_settings(base: &Settings, cloud: &FieldCloud, half_box: Vec3, level: f32) -> Settings {
    let lod = level.max(0.0).floor() as u32;
    let mut s = base.clone();
    s.field = FieldParams::default();
    let centre = cloud.centre;
    if !s.daylight.enabled {
        let from_volume = Vec3::from(base.sun.position) - Vec3::from(base.volume.position);
        s.sun.position = (centre + from_volume).into();
    }
    let volume = &mut s.volume;
    volume.position = centre.into();
    volume.bounds_min = (-half_box).into();
    volume.bounds_max = half_box.into();
    volume.fluffiness = 1.0;
    volume.resolution =
        (base.volume.resolution >> lod).max(MIN_LOD_RESOLUTION.min(base.volume.resolution));
    let coarser = (base.volume.resolution / volume.resolution).max(1);
    let k = coarser as f32;
    volume.mip_levels = base
        .volume
        .mip_levels
        .saturating_sub(coarser.ilog2())
        .clamp(1, volume.resolution.ilog2() + 1);
    volume.light_map_resolution = (base.volume.light_map_resolution / coarser).max(32);
    s.cone_trace.initial_height = base.cone_trace.initial_height / k;
    s.cone_trace.down_scaling = base.cone_trace.down_scaling * k;
    s.cone_trace.body = base.cone_trace.body * k;
    s.physical.density_resolution = (base.physical.density_resolution / coarser).max(16);
    // As many photons per fluence cell as the base cloud's.
    let cells = (base.physical.density_resolution / s.physical.density_resolution).pow(3);
    s.physical.photons = (base.physical.photons / cells.max(1)).max(crate::settings::MIN_PHOTONS);
    let boards = &mut s.billboards;
    boards.count = 0;
    boards.extra = cloud_billboards(cloud, base.field.billboards, level);
    s.noise.opacity = base.noise.opacity * cloud.density;
    // A weather model's extinction (σt per metre) in world units, within physical lighting's
    // range; else the field's.
    let extinction = cloud
        .extinction
        .map_or(base.physical.extinction, |per_metre| {
            (per_metre * base.atmosphere.meters_per_unit).clamp(1e-3, 100.0)
        });
    s.physical.extinction = extinction * cloud.density;
    s.performance.temporal_phases = 1;
    s.performance.render_scale = 1.0;
    // The shadow columns the frame's shadows lay over other clouds and the sky's map
    // (sky_shadow.rs): a texel per voxel column, a sample per half voxel at most.
    s.shadows.enabled = base.field.shade_each_other || base.shadows.enabled;
    s.shadows.resolution = s.volume.resolution.clamp(16, 256);
    s.shadows.steps = base.shadows.steps.min(2 * s.volume.resolution).max(4);
    s.terrain.enabled = false;
    // The kind's shape: cut flat at the layer's base (the cloud's centre lies a half height
    // above it, `Field::clouds_at`), eroded more toward the top; the outline's roughness is
    // the sky's (`[shape]`).
    let base = cloud.centre.y - cloud.half_extent.y;
    let floor = centre.y - half_box.y;
    s.shape.base = ((base - floor) / (2.0 * half_box.y)).clamp(1e-3, 0.9);
    s.shape.base_erosion = cloud.kind.shape().base_erosion;
    s
}

/// A cloud's billboards at the continuous level `level`, relative to its centre: of its
/// full set (`full` for a cumulus, [`billboard_count`] for its shape), level `k` keeps the `full / 2^k` largest. Those the next level drops shrink
/// smoothly to nothing over the second half of the level, and all are scaled so that their
/// summed volume stays the full set's, so no level change shows a jump.
fn cloud_billboards(cloud: &FieldCloud, full: u32, level: f32) -> Vec<Billboard> {
    let full = billboard_count(cloud, full);
    let mut spheres: Vec<Sphere> = billboards(cloud, full);
    spheres.sort_by(|a, b| b.radius.total_cmp(&a.radius));
    let volume_before: f32 = spheres.iter().map(|s| s.radius.powi(3)).sum();
    let smooth = |x: f32| {
        let x = x.clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x)
    };
    let mut kept: Vec<Sphere> = spheres
        .iter()
        .enumerate()
        .filter_map(|(rank, sphere)| {
            // The level at which this billboard is dropped: the first whose count it misses.
            let dropped_at = (1..=MAX_LOD + 1)
                .find(|&k| rank as u32 >= (full >> k).max(4))
                .unwrap_or(MAX_LOD + 2) as f32;
            let size = 1.0 - smooth((level - (dropped_at - 0.5)) / 0.5);
            (size > 1e-3).then_some(Sphere {
                center: sphere.center,
                radius: sphere.radius * size,
                density: sphere.density,
            })
        })
        .collect();
    let volume_after: f32 = kept.iter().map(|s| s.radius.powi(3)).sum();
    let scale = (volume_before / volume_after.max(1e-12)).cbrt();
    for sphere in &mut kept {
        sphere.radius *= scale;
    }
    kept.into_iter()
        .map(|s| Billboard {
            offset: (s.center - cloud.centre).into(),
            radius: s.radius,
            density: s.density,
        })
        .collect()
}

/// The six planes of a frustum (`a x + b y + c z + d >= 0` inside) from its clip-from-world
/// matrix, for depth in [0, 1] (standard or reverse, finite or infinite far: a plane with no
/// normal is left out).
pub fn frustum_planes(clip_from_world: &Mat4) -> Vec<Vec4> {
    let [r0, r1, r2, r3] = [0, 1, 2, 3].map(|i| clip_from_world.row(i));
    [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2]
        .into_iter()
        .filter_map(|plane| {
            let length = plane.truncate().length();
            (length > 1e-6 && length.is_finite()).then(|| plane / length)
        })
        .collect()
}

/// Whether a sphere reaches inside the frustum of `planes` (conservatively: a sphere near a
/// corner outside may count as inside).
pub fn sphere_in_frustum(planes: &[Vec4], centre: Vec3, radius: f32) -> bool {
    planes
        .iter()
        .all(|plane| plane.truncate().dot(centre) + plane.w >= -radius)
}

/// The pixels a box of half size `half_box` around `centre` covers on a target of `width` x
/// `height` as `camera` sees it (x, y, width, height, with two pixels of margin), the whole
/// target where the box reaches behind the eye, or `None` where it covers none.
pub fn box_rect(
    camera: &CameraMatrices,
    (width, height): (u32, u32),
    centre: Vec3,
    half_box: Vec3,
) -> Option<[u32; 4]> {
    let clip_from_world = camera.clip_from_world();
    let mut min = glam::Vec2::splat(f32::MAX);
    let mut max = glam::Vec2::splat(f32::MIN);
    for corner in 0..8 {
        let sign = |bit: u32| if corner & bit == 0 { -1.0 } else { 1.0 };
        let offset = Vec3::new(sign(1), sign(2), sign(4)) * half_box;
        let clip = clip_from_world * (centre + offset).extend(1.0);
        if clip.w <= 1e-4 {
            return Some([0, 0, width, height]);
        }
        let ndc = glam::Vec2::new(clip.x, clip.y) / clip.w;
        min = min.min(ndc);
        max = max.max(ndc);
    }
    // NDC to pixels (y down), two pixels of margin for the filters.
    let x0 = ((min.x * 0.5 + 0.5) * width as f32 - 2.0).floor().max(0.0);
    let x1 = ((max.x * 0.5 + 0.5) * width as f32 + 2.0)
        .ceil()
        .min(width as f32);
    let y0 = ((0.5 - max.y * 0.5) * height as f32 - 2.0).floor().max(0.0);
    let y1 = ((0.5 - min.y * 0.5) * height as f32 + 2.0)
        .ceil()
        .min(height as f32);
    (x1 > x0 && y1 > y0).then_some([x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Camera;

    fn camera() -> CameraMatrices {
        let camera = Camera {
            position: Vec3::new(0.0, 2.0, 0.0),
            target: Vec3::new(0.0, 10.0, -50.0),
            fov_y_radians: 60f32.to_radians(),
            near: 0.1,
            far: 500.0,
            paper_framing: false,
        };
        CameraMatrices::from_camera(&camera, 16.0 / 9.0)
    }

    #[test]
    fn spheres_outside_the_frustum_are_culled_and_ones_across_its_edge_kept() {
        let camera = camera();
        let planes = frustum_planes(&camera.clip_from_world());
        assert_eq!(planes.len(), 6);
        let ahead = Vec3::new(0.0, 10.0, -50.0);
        assert!(sphere_in_frustum(&planes, ahead, 1.0));
        // Behind the eye, far to the side, beyond the far plane.
        assert!(!sphere_in_frustum(&planes, Vec3::new(0.0, 10.0, 50.0), 5.0));
        assert!(!sphere_in_frustum(
            &planes,
            Vec3::new(200.0, 10.0, -50.0),
            5.0
        ));
        assert!(!sphere_in_frustum(
            &planes,
            Vec3::new(0.0, 10.0, -600.0),
            5.0
        ));
        // Its centre just outside the right edge, its sphere across it.
        let right = planes
            .iter()
            .map(|p| p.truncate().dot(ahead) + p.w)
            .fold(f32::MAX, f32::min);
        let across = ahead + Vec3::X * (right * 2.0 + 1.0);
        assert!(sphere_in_frustum(&planes, across, right * 2.0));
    }

    /// The selection is a plain value: every cloud alive is counted once (culled, capped or
    /// drawn), the drawn are far to near, each rect lies in the target, each cloud's settings
    /// are centred on it and its level is the one its size on screen gives.
    #[test]
    fn the_selection_counts_every_cloud_once_and_orders_far_to_near() {
        let settings = crate::presets::preset("scattered-cumulus").expect("preset");
        let mut sky = Cloudscape::new(&settings).expect("sky");
        let camera = CameraMatrices::from_camera(&Camera::from(&settings.camera), 16.0 / 9.0);
        let size = (320, 180);
        let selection = sky.select(&camera, size, 100.0);
        let stats = selection.stats;
        assert!(stats.drawn > 10, "{stats:?}");
        assert_eq!(stats.culled + stats.capped + stats.drawn, stats.clouds);
        assert_eq!(selection.clouds.len() as u32, stats.drawn);
        assert_eq!(stats.per_lod.iter().sum::<u32>(), stats.drawn);
        for pair in selection.clouds.windows(2) {
            assert!(pair[0].distance >= pair[1].distance, "not far to near");
        }
        for cloud in &selection.clouds {
            let lod = lod_of(
                &camera,
                size.1,
                cloud.cloud.centre,
                cloud.half_box.max_element(),
                settings.volume.resolution,
                settings.field.lod_voxel_pixels,
            );
            assert_eq!(cloud.lod, lod);
            let [x, y, w, h] = cloud.rect;
            assert!(
                w > 0 && h > 0 && x + w <= size.0 && y + h <= size.1,
                "{:?}",
                cloud.rect
            );
            assert_eq!(
                cloud.settings.volume.position,
                <[f32; 3]>::from(cloud.cloud.centre)
            );
            assert!(!cloud.settings.field.enabled);
        }
        // The cap keeps the clouds covering the most pixels, still far to near.
        let mut capped = settings.clone();
        capped.field.max_visible = 3;
        sky.set_settings(&capped).expect("settings");
        let few = sky.select(&camera, size, 100.0);
        assert_eq!(few.stats.drawn, 3);
        assert_eq!(few.stats.capped, stats.drawn + stats.capped - 3);
        let pixels = |c: &SelectedCloud| u64::from(c.rect[2]) * u64::from(c.rect[3]);
        let smallest_kept = few.clouds.iter().map(pixels).min().expect("three");
        let dropped = selection
            .clouds
            .iter()
            .filter(|c| few.clouds.iter().all(|k| k.cloud.id != c.cloud.id));
        for cloud in dropped {
            assert!(pixels(cloud) <= smallest_kept, "a larger cloud dropped");
        }
        for pair in few.clouds.windows(2) {
            assert!(pair[0].distance >= pair[1].distance, "not far to near");
        }
    }

    #[test]
    fn distant_clouds_get_coarser_levels_and_near_ones_the_full_one() {
        let camera = camera();
        let near = lod_of(&camera, 720, Vec3::new(0.0, 10.0, -20.0), 6.0, 32, 1.0);
        let far = lod_of(&camera, 720, Vec3::new(0.0, 10.0, -2000.0), 6.0, 32, 1.0);
        assert_eq!(near, 0);
        assert_eq!(far, 1, "a 32³ volume goes no coarser than 16³");
        let mut previous = 0;
        for step in 1..200 {
            let level = lod_of(
                &camera,
                720,
                Vec3::new(0.0, 10.0, -5.0 * step as f32),
                6.0,
                32,
                1.0,
            );
            assert!(level >= previous, "levels rise with distance");
            previous = level;
        }
    }
}
