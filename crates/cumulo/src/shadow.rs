//! The clouds' shadows on a host's world (docs/INTEGRATION.md).
//!
//! Each frame with `shadows.enabled`, the renderer makes a shadow map: a square seen from the
//! sun (the light camera's, which covers the volume from every side), one column per texel
//! along the light. A texel holds the column's optical depth and the light depths (distance
//! from the square's plane along the light) where the cloud starts and ends. A host binds the
//! texture ([`crate::Renderer::cloud_shadow`]) and includes [`WGSL`] in its shaders:
//!
//! ```wgsl
//! @group(2) @binding(0) var cloud_shadow_map: texture_2d<f32>;   // unfilterable float
//! @group(2) @binding(1) var<uniform> cloud_map_from_world: mat4x4f;
//! // ... in the fragment shader:
//! let sunlight = cumulo_cloud_transmittance(cloud_shadow_map, cloud_map_from_world, world);
//! ```
//!
//! [`transmittance`] is the same lookup on the CPU, for tests or for gameplay code that asks
//! whether a point is in a cloud's shadow.

use glam::{Mat4, Vec3};

use crate::settings::Settings;
use crate::sky_shadow::SunSquare;

/// The WGSL a host includes: `cumulo_cloud_transmittance(map, map_from_world, world) -> f32`.
pub const WGSL: &str = include_str!("shadow.wgsl");

/// The shadow map of the last frame and what a host needs to read it.
#[derive(Clone, Copy, Debug)]
pub struct CloudShadow<'a> {
    /// The `rgba32float` texture (`TEXTURE_BINDING`; read with `textureLoad`, no sampler).
    pub texture: &'a wgpu::Texture,
    /// Its view.
    pub view: &'a wgpu::TextureView,
    /// World to map space: x, y in [0, 1] across the map (y down), z the light depth.
    pub map_from_world: Mat4,
}

/// World to map space for the sun and volume of `settings`: x, y in [0, 1] across the light
/// camera's square (y down, as texture rows), z the distance from its plane along the light.
pub fn map_from_world(settings: &Settings) -> Mat4 {
    SunSquare::of_cloud(settings).map_from_world()
}

/// `cumulo_column_depth` of shadow.wgsl: a column's optical depth down to light depth `depth`.
pub fn column_depth(column: [f32; 4], depth: f32) -> f32 {
    if column[0] <= 0.0 {
        return 0.0;
    }
    let through = ((depth - column[1]) / (column[2] - column[1]).max(1e-4)).clamp(0.0, 1.0);
    column[0] * through
}

/// `cumulo_cloud_transmittance` of shadow.wgsl on the CPU: `texels` are the map's `size`²
/// texels read back (rows top to bottom).
pub fn transmittance(texels: &[[f32; 4]], size: u32, map_from_world: Mat4, world: Vec3) -> f32 {
    let p = map_from_world * world.extend(1.0);
    let texel = p.truncate().truncate() * size as f32 - 0.5;
    let base = texel.floor();
    let f = texel - base;
    let mut tau = 0.0;
    for corner in 0..4 {
        let (ox, oy) = (corner & 1, corner >> 1);
        let cx = (base.x as i32 + ox).clamp(0, size as i32 - 1) as usize;
        let cy = (base.y as i32 + oy).clamp(0, size as i32 - 1) as usize;
        let wx = if ox == 1 { f.x } else { 1.0 - f.x };
        let wy = if oy == 1 { f.y } else { 1.0 - f.y };
        tau += wx * wy * column_depth(texels[cy * size as usize + cx], p.z);
    }
    (-tau).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::LightCamera;
    use glam::Vec2;

    /// The lookup filters the map bilinearly: over a map whose optical depth rises along x by
    /// 0.1 a texel and along y by 0.01, a point between texel centres reads the depth linearly
    /// between them (exactly, as a bilinear filter of a linear function is), clamped at the
    /// edges.
    #[test]
    fn the_lookup_is_bilinear_between_texel_centres() {
        let size = 8u32;
        let texels: Vec<[f32; 4]> = (0..size * size)
            .map(|i| {
                let (x, y) = ((i % size) as f32, (i / size) as f32);
                // Optical depth, its column from light depth 0 to 1: wholly above depth 2.
                [0.1 * x + 0.01 * y + 0.05, 0.0, 1.0, 0.0]
            })
            .collect();
        // Map space is world space here: x, y across the map, z the light depth.
        let map = Mat4::IDENTITY;
        for (x, y) in [(0.3f32, 0.6f32), (0.5, 0.5), (0.77, 0.21), (0.9, 0.1)] {
            let texel = Vec2::new(x, y) * size as f32 - 0.5;
            let clamped = texel.clamp(Vec2::ZERO, Vec2::splat(size as f32 - 1.0));
            let tau = 0.1 * clamped.x + 0.01 * clamped.y + 0.05;
            let t = transmittance(&texels, size, map, Vec3::new(x, y, 2.0));
            assert!(
                (t - (-tau).exp()).abs() < 1e-5,
                "at ({x}, {y}): {t} vs {}",
                (-tau).exp()
            );
        }
    }

    #[test]
    fn the_map_spans_the_light_square_and_measures_depth_along_the_light() {
        let settings = Settings::default();
        let light = LightCamera::new(&settings);
        let m = map_from_world(&settings);
        let center = Vec3::from(settings.volume.position);
        let p = m.transform_point3(center);
        assert!(
            p.truncate().abs_diff_eq(glam::Vec2::splat(0.5), 1e-5),
            "{p}"
        );
        assert!((p.z - light.half_width).abs() < 1e-4, "{p}");
        // One half width along the light camera's right is the map's right edge.
        let right = light.view_from_world.inverse().x_axis.truncate();
        let edge = m.transform_point3(center + right * light.half_width);
        assert!((edge.x - 1.0).abs() < 1e-5, "{edge}");
    }

    #[test]
    fn a_column_shadows_below_the_cloud_not_above_it() {
        let column = [2.0, 10.0, 14.0, 1.0];
        assert_eq!(column_depth(column, 5.0), 0.0);
        assert!((column_depth(column, 12.0) - 1.0).abs() < 1e-6);
        assert_eq!(column_depth(column, 30.0), 2.0);
        let texels = vec![column; 4];
        let t = transmittance(&texels, 2, Mat4::IDENTITY, Vec3::new(0.5, 0.5, 30.0));
        assert!((t - (-2.0f32).exp()).abs() < 1e-6);
    }
}
