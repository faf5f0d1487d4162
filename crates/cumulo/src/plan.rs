//! Which of the optional grids a frame uses (docs/PERFORMANCE.md). The light volume and the fog
//! volume trade per-fragment work for a fixed per-frame cost over their grids, which only pays
//! where the billboards cover enough pixels: a small image of a few billboards is cheaper
//! without them. The plan compares the two costs, in texture lookups, from the frame's
//! estimated billboard fragments, the sum over the billboards of their projected discs.

use crate::passes::fog_volume;
use crate::scene::{Camera, Sphere};
use crate::settings::Settings;
use crate::view::CameraMatrices;

/// The grids one frame uses (the default: none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FramePlan {
    /// Light the fragments from the light volume.
    pub light_volume: bool,
    /// Grid points per axis of the fog volume the fog samples read, if it is used.
    pub fog_volume: Option<u32>,
}

impl FramePlan {
    /// Whether the frame computes any grid.
    pub fn uses_grids(&self) -> bool {
        self.light_volume || self.fog_volume.is_some()
    }
}

/// The frame's billboard fragments seen through `camera`'s matrices, estimated from the
/// projected discs (each at most the whole image).
pub fn estimated_fragments_for(
    spheres: &[Sphere],
    camera: &CameraMatrices,
    width: u32,
    height: u32,
) -> f64 {
    let image = f64::from(width) * f64::from(height);
    // Pixels per world unit at view depth 1 (perspective) or anywhere (orthographic).
    let scale = f64::from(height) * 0.5 * f64::from(camera.clip_from_view.y_axis.y.abs());
    let orthographic = camera.is_orthographic();
    spheres
        .iter()
        .map(|sphere| {
            let radius = f64::from(sphere.radius);
            if orthographic {
                let pixels = radius * scale;
                return (std::f64::consts::PI * pixels * pixels).min(image);
            }
            let depth = -f64::from(camera.view_from_world.transform_point3(sphere.center).z);
            if depth <= radius {
                // Around or behind the eye: count it as covering the image where in front.
                return if depth > -radius { image } else { 0.0 };
            }
            let pixels = radius * scale / depth;
            (std::f64::consts::PI * pixels * pixels).min(image)
        })
        .sum()
}

/// The frame's billboard fragments, estimated from the projected discs (each at most the
/// whole image).
pub fn estimated_fragments(spheres: &[Sphere], camera: &Camera, width: u32, height: u32) -> f64 {
    let matrices = CameraMatrices::from_camera(camera, width as f32 / height as f32);
    estimated_fragments_for(spheres, &matrices, width, height)
}

/// The plan of a frame of `settings` with `fragments` estimated billboard fragments.
pub fn plan(settings: &Settings, fragments: f64) -> FramePlan {
    let performance = &settings.performance;
    let cone = &settings.cone_trace;
    let noise = &settings.noise;
    let voxels = f64::from(settings.volume.resolution).powi(3);
    let steps = f64::from(cone.steps);
    // Per-fragment cone: `steps` lookups; light volume: `steps` per voxel plus one per fragment.
    let pays = |grid_cost: f64, saved: f64| !performance.automatic || grid_cost < saved;
    let light_volume =
        performance.light_volume && cone.enabled && pays(voxels * steps, fragments * (steps - 1.0));
    // Per fog sample: `octaves` lookups; fog volume: `octaves` per grid point plus one a sample.
    let samples = fragments * f64::from(noise.max_steps);
    let octaves = f64::from(noise.octaves);
    let fog_volume = fog_volume::resolution(settings).filter(|&points| {
        pays(
            f64::from(points).powi(3) * octaves,
            samples * (octaves - 1.0),
        )
    });
    FramePlan {
        light_volume,
        fog_volume,
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;

    #[test]
    fn the_grids_pay_only_for_many_fragments() {
        let settings = crate::presets::preset("paper-fig9").expect("fig9");
        let many = plan(&settings, 2.0e7);
        assert!(many.light_volume && many.fog_volume.is_some(), "{many:?}");
        let few = plan(&settings, 1.0e3);
        assert!(!few.light_volume && few.fog_volume.is_none(), "{few:?}");
        let mut always = settings.clone();
        always.performance.automatic = false;
        let forced = plan(&always, 1.0e3);
        assert!(
            forced.light_volume && forced.fog_volume.is_some(),
            "{forced:?}"
        );
        let mut off = settings.clone();
        off.performance = crate::settings::PerformanceSettings::first_implementation();
        let none = plan(&off, 2.0e7);
        assert!(!none.light_volume && none.fog_volume.is_none());
    }

    /// Each grid turns on where it costs fewer lookups than it saves: the light volume where
    /// `voxels * steps < fragments * (steps - 1)`, the fog volume where `points³ * octaves <
    /// fragments * max_steps * (octaves - 1)`; off at 0.9 times the break-even fragments, on at
    /// 1.1 times.
    #[test]
    fn each_grid_turns_on_where_it_pays() {
        let settings = crate::presets::preset("paper-fig9").expect("fig9");
        let voxels = f64::from(settings.volume.resolution).powi(3);
        let steps = f64::from(settings.cone_trace.steps);
        let light_even = voxels * steps / (steps - 1.0);
        assert!(!plan(&settings, 0.9 * light_even).light_volume);
        assert!(plan(&settings, 1.1 * light_even).light_volume);
        let points = f64::from(fog_volume::resolution(&settings).expect("a fog volume"));
        let octaves = f64::from(settings.noise.octaves);
        let max_steps = f64::from(settings.noise.max_steps);
        let fog_even = points.powi(3) * octaves / (max_steps * (octaves - 1.0));
        assert!(plan(&settings, 0.9 * fog_even).fog_volume.is_none());
        assert!(plan(&settings, 1.1 * fog_even).fog_volume.is_some());
    }

    /// Through an orthographic camera a sphere covers its disc at the camera's scale, wherever
    /// it stands: half-height 6 over 100 pixels is 100/12 pixels a unit, so radius 1.2 covers
    /// π 10² pixels; the whole image at most.
    #[test]
    fn an_orthographic_camera_sees_each_disc_at_its_scale() {
        let camera = CameraMatrices {
            view_from_world: glam::Mat4::IDENTITY,
            clip_from_view: glam::Mat4::orthographic_rh(-9.0, 9.0, -6.0, 6.0, 0.1, 100.0),
        };
        let at = |z: f32, radius: f32| Sphere {
            center: Vec3::new(0.0, 0.0, z),
            radius,
            density: 1.0,
        };
        let disc = std::f64::consts::PI * 100.0;
        for z in [-5.0, -50.0] {
            let got = estimated_fragments_for(&[at(z, 1.2)], &camera, 150, 100);
            assert!((got / disc - 1.0).abs() < 1e-4, "at {z}: {got} for {disc}");
        }
        let huge = estimated_fragments_for(&[at(-5.0, 500.0)], &camera, 150, 100);
        assert_eq!(huge, 15000.0);
    }

    #[test]
    fn fragments_grow_with_the_image_and_the_billboards() {
        let camera = Camera {
            position: Vec3::ZERO,
            target: Vec3::new(0.0, 0.0, -1.0),
            fov_y_radians: 1.0,
            near: 0.1,
            far: 100.0,
            paper_framing: false,
        };
        let sphere = Sphere {
            center: Vec3::new(0.0, 0.0, -10.0),
            radius: 1.0,
            density: 1.0,
        };
        let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-5;
        let one = estimated_fragments(&[sphere], &camera, 200, 100);
        let focal = 100.0 / (2.0 * 0.5f64.tan());
        assert!(
            close(one, std::f64::consts::PI * (focal / 10.0).powi(2)),
            "{one}"
        );
        assert!(close(
            estimated_fragments(&[sphere; 3], &camera, 200, 100),
            3.0 * one
        ));
        assert!(close(
            estimated_fragments(&[sphere], &camera, 400, 200),
            4.0 * one
        ));
        let around = Sphere {
            center: Vec3::ZERO,
            radius: 2.0,
            density: 1.0,
        };
        assert_eq!(estimated_fragments(&[around], &camera, 200, 100), 20000.0);
    }
}
