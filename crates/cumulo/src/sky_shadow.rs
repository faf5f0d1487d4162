//! The light between clouds and the sky's shadow map: the frame's shadows, after every cloud's
//! shadow columns (its `cloud_shadow` map, shadow.rs) and before anything is lit.
//!
//! Every cloud of a sky is seen from the sun along one direction, each through its own square
//! (its light camera's), so a point of one square lies in another at a scale and an offset.
//! A **splat** lays one cloud's columns over part of another square, added up in an image
//! (`passes/shadow_splat.rs`):
//! - **a cloud's entry image**, over its own square: the other clouds' columns between it and
//!   the sun, summed as the sky's map sums them (optical depth; the light depths where they
//!   start and end, weighted by it), so that each point of the cloud reads the optical depth
//!   down to its own light depth: a cloud behind it adds nothing, one beside it in depth shades
//!   its far side and not its near one (until 2026-12-24 every point read the columns counted
//!   down to the cloud's centre, which darkened the near sides of a sky's clouds: a whole sky
//!   read 12% darker than the path tracer). Paper lighting's cone trace is multiplied by its
//!   transmittance, physical lighting's optical depth toward the sun adds it, so a cloud in
//!   another's shadow is darker in both; a cloud alone reads 0.
//! - **the sky's shadow map**, a square that follows the eye (`field.area / √2` half wide, the
//!   periodic square's every turn around the eye), its centre snapped to whole texels so the
//!   shadows do not swim as the eye moves: every cloud's whole column, resolved into the
//!   `rgba32float` columns of shadow.wgsl (optical depth; the light depths where the clouds
//!   start and end, the mean of the clouds' weighted by their optical depth), so
//!   [`crate::Renderer::cloud_shadow`] and [`crate::shadow::WGSL`] work as for one cloud.
//!
//! Clouds outside the view that cast into it (onto the map's square, or onto a drawn cloud)
//! are prepared for it at the coarsest level (`Selection::casters`), not drawn.

use glam::{Mat4, Vec2, Vec3, Vec4};

use crate::gpu::{texture_2d, texture_bytes};
use crate::passes::cloud_shadow::SHADOW_MAP_FORMAT;
use crate::passes::shadow_splat::{SplatInstance, SPLAT_FORMAT};
use crate::pipelines::Pipelines;
use crate::scene::{stable_up, LightCamera};
use crate::settings::Settings;

/// A square seen from the sun: the point at its centre on its plane, the light's direction and
/// its basis (the light camera's), and its half width. Light depth is the distance from the
/// plane along the light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SunSquare {
    pub(crate) eye: Vec3,
    pub(crate) direction: Vec3,
    pub(crate) right: Vec3,
    pub(crate) up: Vec3,
    pub(crate) half_width: f32,
}

/// The light camera's right and up for light travelling along `direction`.
fn basis(direction: Vec3) -> (Vec3, Vec3) {
    let world_from_view = Mat4::look_at_rh(Vec3::ZERO, direction, stable_up(direction)).inverse();
    (
        world_from_view.x_axis.truncate(),
        world_from_view.y_axis.truncate(),
    )
}

impl SunSquare {
    /// The square of the light camera of `settings` (the one a cloud's shadow map covers).
    pub(crate) fn of_cloud(settings: &Settings) -> Self {
        let light = LightCamera::new(settings);
        let world_from_view = light.view_from_world.inverse();
        Self {
            eye: light.eye,
            direction: light.direction,
            right: world_from_view.x_axis.truncate(),
            up: world_from_view.y_axis.truncate(),
            half_width: light.half_width,
        }
    }

    /// The sky's square around `eye` for light along `direction`: `half_width` half wide, its
    /// centre snapped to whole texels of a map `resolution` texels wide, its plane
    /// `2 half_width` before the eye toward the sun.
    pub(crate) fn around(eye: Vec3, direction: Vec3, half_width: f32, resolution: u32) -> Self {
        let direction = direction.normalize();
        let (right, up) = basis(direction);
        let texel = 2.0 * half_width / resolution as f32;
        let snap = |axis: Vec3| (eye.dot(axis) / texel).round() * texel;
        let along = eye.dot(direction) - 2.0 * half_width;
        Self {
            eye: right * snap(right) + up * snap(up) + direction * along,
            direction,
            right,
            up,
            half_width,
        }
    }

    /// The sky's square for the drawn settings `effective` (`[daylight]` applied) seen from
    /// `eye`: `field.area / √2` half wide, `field.shadow_resolution` texels.
    pub(crate) fn sky(effective: &Settings, eye: Vec3) -> Self {
        Self::around(
            eye,
            LightCamera::new(effective).direction,
            sky_half_width(effective),
            effective.field.shadow_resolution,
        )
    }

    /// Where `p` lies across the square: x, y in [0, 1] over it (y down, as texture rows).
    #[cfg(test)]
    pub(crate) fn uv(&self, p: Vec3) -> Vec2 {
        let d = p - self.eye;
        Vec2::new(d.dot(self.right), -d.dot(self.up)) / (2.0 * self.half_width) + 0.5
    }

    /// The light depth of `p`: its distance from the square's plane along the light.
    pub(crate) fn depth(&self, p: Vec3) -> f32 {
        (p - self.eye).dot(self.direction)
    }

    /// World to map space: x, y as [`SunSquare::uv`], z as [`SunSquare::depth`].
    pub(crate) fn map_from_world(&self) -> Mat4 {
        let scale = 0.5 / self.half_width;
        let row = |axis: Vec3, offset: f32| axis.extend(offset - axis.dot(self.eye));
        Mat4::from_cols(
            row(self.right * scale, 0.5),
            row(-self.up * scale, 0.5),
            row(self.direction, 0.0),
            Vec4::W,
        )
        .transpose()
    }
}

/// The splat of `caster`'s whole columns over `receiver`'s square, their light depths moved
/// into the receiver's square; `None` where the two squares do not overlap.
pub(crate) fn splat(receiver: &SunSquare, caster: &SunSquare) -> Option<SplatInstance> {
    let scale = receiver.half_width / caster.half_width;
    let between = receiver.eye - caster.eye;
    let offset = Vec2::new(
        ((between.dot(caster.right) - receiver.half_width) / caster.half_width + 1.0) * 0.5,
        (1.0 - (between.dot(caster.up) + receiver.half_width) / caster.half_width) * 0.5,
    );
    // The caster's square [0, 1]² in the receiver's uv, within the receiver's.
    let low = ((Vec2::ZERO - offset) / scale).max(Vec2::ZERO);
    let high = ((Vec2::ONE - offset) / scale).min(Vec2::ONE);
    if low.x >= high.x || low.y >= high.y {
        return None;
    }
    Some(SplatInstance {
        rect: [low.x, low.y, high.x, high.y],
        map: [scale, offset.x, offset.y, 0.0],
        depth: [
            -between.dot(caster.direction),
            receiver.half_width,
            0.0,
            0.0,
        ],
    })
}

/// A cloud the frame's shadows know: its slot, its square, its centre, and whether the frame
/// draws it (a cloud that only casts receives nothing).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ShadowCloud {
    pub(crate) slot: usize,
    pub(crate) square: SunSquare,
    pub(crate) centre: Vec3,
    pub(crate) drawn: bool,
}

/// Who a run of splats lands on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Receiver {
    /// The entry image of the cloud in this slot.
    Cloud(usize),
    /// The sky's shadow map.
    Sky,
}

/// A frame's splats: the instances, and for each receiver the runs that land on it (the
/// caster's slot and the instance).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct SplatPlan {
    pub(crate) instances: Vec<SplatInstance>,
    pub(crate) receivers: Vec<(Receiver, Vec<(usize, u32)>)>,
}

/// The splats of a frame: onto every drawn cloud's entry image (cleared; where `between`, from
/// every other cloud that reaches in front of its far side toward the sun) and onto the sky's
/// map (where `sky` is its square), each from every cloud, whole: a point reads the columns'
/// optical depth down to its own light depth (`between_clouds.wgsl`).
pub(crate) fn plan_splats(
    clouds: &[ShadowCloud],
    between: bool,
    sky: Option<&SunSquare>,
) -> SplatPlan {
    let mut plan = SplatPlan::default();
    let push = |plan: &mut SplatPlan, receiver, runs: Vec<(usize, SplatInstance)>| {
        let runs = runs
            .into_iter()
            .map(|(slot, instance)| {
                plan.instances.push(instance);
                (slot, plan.instances.len() as u32 - 1)
            })
            .collect();
        plan.receivers.push((receiver, runs));
    };
    for receiver in clouds.iter().filter(|c| c.drawn) {
        let runs = clouds
            .iter()
            .filter(|c| between && c.slot != receiver.slot)
            .filter_map(|caster| {
                // A caster wholly behind the receiver's far side adds nothing.
                let farthest = caster.square.depth(receiver.centre) + receiver.square.half_width;
                let nearest = caster.square.depth(caster.centre) - caster.square.half_width;
                (nearest < farthest)
                    .then(|| splat(&receiver.square, &caster.square))
                    .flatten()
                    .map(|instance| (caster.slot, instance))
            })
            .collect();
        push(&mut plan, Receiver::Cloud(receiver.slot), runs);
    }
    if let Some(square) = sky {
        let runs = clouds
            .iter()
            .filter_map(|caster| splat(square, &caster.square).map(|i| (caster.slot, i)))
            .collect();
        push(&mut plan, Receiver::Sky, runs);
    }
    plan
}

/// Half the width of the sky's shadow map for `settings`: `field.area / √2`, so that the
/// periodic square around the eye lies in it whatever the sun.
pub(crate) fn sky_half_width(settings: &Settings) -> f32 {
    settings.field.area * std::f32::consts::FRAC_1_SQRT_2
}

/// World to map space of the sky's shadow map that a frame of `settings` (a sky with
/// `shadows.enabled`) seen from `eye` makes ([`crate::Renderer::cloud_shadow`] gives the same
/// matrix): for a host that binds the map before it knows the frame, as the Bevy plugin does.
pub fn map_from_world(settings: &Settings, eye: Vec3) -> Mat4 {
    SunSquare::sky(&crate::daylight::apply(settings), eye).map_from_world()
}

/// The sky's shadow map: the sum of the splats, the resolved map a host reads, and its square.
pub(crate) struct SkyShadowMap {
    pub(crate) square: SunSquare,
    pub(crate) sum: wgpu::TextureView,
    sum_texture: wgpu::Texture,
    pub(crate) map: wgpu::Texture,
    pub(crate) map_view: wgpu::TextureView,
    pub(crate) summed_group: wgpu::BindGroup,
    /// The resolve's uniform: the square's half width.
    pub(crate) half_width: wgpu::Buffer,
}

impl SkyShadowMap {
    /// A map of `resolution`² texels.
    pub(crate) fn new(device: &wgpu::Device, pipelines: &Pipelines, resolution: u32) -> Self {
        let sum_texture = texture_2d(
            device,
            "SkyShadow::sum",
            (resolution, resolution),
            SPLAT_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let sum = sum_texture.create_view(&Default::default());
        let map = texture_2d(
            device,
            "SkyShadow::map",
            (resolution, resolution),
            SHADOW_MAP_FORMAT,
            wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
        );
        let map_view = map.create_view(&Default::default());
        let half_width = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("SkyShadow::half_width"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            square: SunSquare::around(Vec3::ZERO, Vec3::NEG_Y, 1.0, resolution),
            summed_group: pipelines
                .shadow_splat
                .bind_summed(device, &sum, &map_view, &half_width),
            sum,
            sum_texture,
            map,
            map_view,
            half_width,
        }
    }

    /// Texels per side.
    pub(crate) fn resolution(&self) -> u32 {
        self.map.width()
    }

    /// Bytes of GPU memory.
    pub(crate) fn gpu_bytes(&self) -> u64 {
        texture_bytes(&self.sum_texture) + texture_bytes(&self.map) + self.half_width.size()
    }
}

/// The instance buffer of a frame's splats, grown as needed.
pub(crate) struct SplatBuffer {
    pub(crate) buffer: wgpu::Buffer,
    capacity: usize,
}

impl SplatBuffer {
    pub(crate) fn new(device: &wgpu::Device, capacity: usize) -> Self {
        let capacity = capacity.max(16);
        Self {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ShadowSplat::instances"),
                size: (capacity * std::mem::size_of::<SplatInstance>()) as u64,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            capacity,
        }
    }

    /// Writes `instances`, growing the buffer where they do not fit.
    pub(crate) fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        instances: &[SplatInstance],
    ) {
        if instances.len() > self.capacity {
            *self = Self::new(device, instances.len().next_power_of_two());
        }
        if !instances.is_empty() {
            queue.write_buffer(&self.buffer, 0, bytemuck::cast_slice(instances));
        }
    }

    /// Bytes of GPU memory.
    pub(crate) fn gpu_bytes(&self) -> u64 {
        self.buffer.size()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud_square(centre: Vec3, half_width: f32, direction: Vec3) -> SunSquare {
        let (right, up) = basis(direction);
        SunSquare {
            eye: centre - direction * half_width,
            direction,
            right,
            up,
            half_width,
        }
    }

    #[test]
    fn a_point_maps_to_the_same_place_through_a_splat_as_directly() {
        let direction = Vec3::new(0.3, -0.5, 0.2).normalize();
        let receiver = cloud_square(Vec3::new(10.0, 5.0, -3.0), 8.0, direction);
        let caster = cloud_square(Vec3::new(12.0, 9.0, -1.0), 5.0, direction);
        let s = splat(&receiver, &caster).expect("they overlap");
        for p in [Vec3::new(11.0, 6.0, -2.0), Vec3::new(12.5, 8.0, -0.5)] {
            let r = receiver.uv(p);
            let through = r * s.map[0] + Vec2::new(s.map[1], s.map[2]);
            assert!(
                through.abs_diff_eq(caster.uv(p), 1e-5),
                "{through} {}",
                caster.uv(p)
            );
            // Light depth moves by the offset between the squares' planes.
            let moved = caster.depth(p) + s.depth[0];
            assert!((moved - receiver.depth(p)).abs() < 1e-4);
        }
        // The rectangle is the caster's square within the receiver's.
        let corner = caster.eye + caster.right * caster.half_width + caster.up * caster.half_width;
        let uv = receiver.uv(corner);
        assert!(
            (s.rect[2] - uv.x.min(1.0)).abs() < 1e-5,
            "{:?} {uv}",
            s.rect
        );
        assert!(
            (s.rect[1] - uv.y.max(0.0)).abs() < 1e-5,
            "{:?} {uv}",
            s.rect
        );
    }

    #[test]
    fn only_clouds_toward_the_sun_shade_a_cloud_and_none_shades_itself() {
        let direction = Vec3::new(1.0, -0.2, 0.0).normalize();
        let at = |x: f32, slot: usize, drawn: bool| ShadowCloud {
            slot,
            square: cloud_square(Vec3::new(x, 0.0, 0.0), 4.0, direction),
            centre: Vec3::new(x, 0.0, 0.0),
            drawn,
        };
        // The sun is toward -x: the cloud at -20 shades the one at 0, not the other way round;
        // the one at 0 shades the one at +20 (drawn) but not the one at -20.
        let clouds = [
            at(-20.0, 0, false),
            at(0.0, 1, true),
            at(20.0, 2, true),
            at(0.0, 3, false),
        ];
        let clouds = &mut clouds.to_vec();
        clouds[3].centre.z = 100.0;
        clouds[3].square = cloud_square(clouds[3].centre, 4.0, direction);
        let plan = plan_splats(clouds, true, None);
        let casters = |receiver: usize| -> Vec<usize> {
            let runs = &plan
                .receivers
                .iter()
                .find(|(r, _)| *r == Receiver::Cloud(receiver))
                .expect("a drawn cloud receives")
                .1;
            runs.iter().map(|&(slot, _)| slot).collect()
        };
        assert_eq!(casters(1), vec![0]);
        assert_eq!(casters(2), vec![0, 1]);
        assert!(plan.receivers.iter().all(|(r, _)| *r != Receiver::Cloud(0)));
        let sky = SunSquare::around(Vec3::ZERO, direction, 50.0, 64);
        let plan = plan_splats(clouds, false, Some(&sky));
        // Without light between clouds each drawn cloud's entry is only cleared.
        assert_eq!(plan.receivers.len(), 3);
        assert!(plan.receivers[..2].iter().all(|(_, runs)| runs.is_empty()));
        // Every cloud in the sky's square casts onto it, the one 100 away off to the side not.
        let (receiver, runs) = &plan.receivers[2];
        assert_eq!(*receiver, Receiver::Sky);
        let sky_casters: Vec<usize> = runs.iter().map(|&(s, _)| s).collect();
        assert_eq!(sky_casters, vec![0, 1, 2]);
    }

    #[test]
    fn the_sky_square_moves_by_whole_texels_and_keeps_a_point_where_it_was() {
        let direction = Vec3::new(0.4, -0.6, 0.3).normalize();
        let (half_width, resolution) = (100.0, 128);
        let texel = 2.0 * half_width / resolution as f32;
        let ground = Vec3::new(3.0, 0.0, 7.0);
        let a = SunSquare::around(Vec3::new(0.0, 2.0, 0.0), direction, half_width, resolution);
        for step in 1..40 {
            let eye = Vec3::new(step as f32 * 0.37, 2.0, step as f32 * -0.21);
            let b = SunSquare::around(eye, direction, half_width, resolution);
            // The ground point's texel position differs by a whole number of texels.
            let moved = (b.uv(ground) - a.uv(ground)) * resolution as f32;
            let off = (moved - moved.round()).abs().max_element();
            assert!(off < 1e-3, "step {step}: {moved}");
            // The centre stays within half a texel of the eye across the light.
            let across = b.uv(eye) - Vec2::splat(0.5);
            assert!(across.abs().max_element() * 2.0 * half_width <= 0.5 * texel + 1e-4);
        }
    }

    #[test]
    fn map_from_world_agrees_with_uv_and_depth() {
        let square = SunSquare::around(
            Vec3::new(5.0, 1.0, 2.0),
            Vec3::new(0.2, -1.0, 0.1),
            30.0,
            64,
        );
        let m = square.map_from_world();
        let p = Vec3::new(9.0, 14.0, -6.0);
        let q = m.transform_point3(p);
        assert!(q.truncate().abs_diff_eq(square.uv(p), 1e-5));
        assert!((q.z - square.depth(p)).abs() < 1e-4);
    }
}
