//! Extinction grids on the CPU: one cloud's, read back from physical lighting's `r16float`
//! grid ([`crate::Renderer::cloud_grids`]), and a sky's, the sum of its clouds' over the union
//! of their boxes, so that a path tracer can render what a frame drew (`cumulo export-density`,
//! docs/PHYSICAL.md). Sampling is the GPU's: trilinear between cell centres, clamped to the
//! edge cells inside the box, zero outside it.

use glam::{UVec3, Vec3};

/// The most cells along one axis of a sky's union grid.
pub const MAX_UNION_CELLS: u32 = 2048;
/// The most cells of a sky's union grid: 2²⁸, a GiB of `f32` (a path tracer holds it whole).
pub const MAX_UNION_TOTAL: u64 = 1 << 28;

/// A box of `dims` cells of σt (per world unit), x fastest, then y, then z.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtinctionGrid {
    /// Cells per axis.
    pub dims: [u32; 3],
    /// The box's corners in world units.
    pub bounds_min: Vec3,
    /// The box's corners in world units.
    pub bounds_max: Vec3,
    /// `dims[0] * dims[1] * dims[2]` values.
    pub values: Vec<f32>,
}

impl ExtinctionGrid {
    /// A cubic grid of `dim`³ cells from the `r16float` bytes of a texture read back.
    pub fn from_r16_bytes(
        dim: u32,
        bounds_min: Vec3,
        bounds_max: Vec3,
        bytes: &[u8],
    ) -> Result<Self, String> {
        let expected = (dim as usize).pow(3) * 2;
        if bytes.len() != expected {
            return Err(format!(
                "a {dim}³ r16float grid is {expected} bytes, not {}",
                bytes.len()
            ));
        }
        let values = bytes
            .chunks_exact(2)
            .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
            .collect();
        Ok(Self {
            dims: [dim; 3],
            bounds_min,
            bounds_max,
            values,
        })
    }

    /// A cubic grid of `dim`³ cells from one channel of `rgba8unorm` texels read back, times
    /// `scale` (paper lighting's "inside" channel times `shadows.paper_extinction`).
    pub fn from_rgba8_channel(
        dim: u32,
        bounds_min: Vec3,
        bounds_max: Vec3,
        texels: &[u8],
        channel: usize,
        scale: f32,
    ) -> Result<Self, String> {
        let expected = (dim as usize).pow(3) * 4;
        if texels.len() != expected || channel > 3 {
            return Err(format!(
                "a {dim}³ rgba8 grid is {expected} bytes, not {} (channel {channel})",
                texels.len()
            ));
        }
        let values = texels
            .chunks_exact(4)
            .map(|t| f32::from(t[channel]) / 255.0 * scale)
            .collect();
        Ok(Self {
            dims: [dim; 3],
            bounds_min,
            bounds_max,
            values,
        })
    }

    /// The optical depth along the ray from `origin` along the unit `direction` through the
    /// box, marched in steps of at most `step` between where the ray enters and leaves it.
    pub fn optical_depth_along(&self, origin: Vec3, direction: Vec3, step: f32) -> f32 {
        let inverse = direction.recip();
        let a = (self.bounds_min - origin) * inverse;
        let b = (self.bounds_max - origin) * inverse;
        let near = a.min(b).max_element().max(0.0);
        let far = a.max(b).min_element();
        // Also a NaN span (a ray along a face): no chord.
        if far.partial_cmp(&near) != Some(std::cmp::Ordering::Greater) {
            return 0.0;
        }
        let steps = ((far - near) / step).ceil().max(1.0) as u32;
        self.optical_depth(origin + direction * near, direction, far - near, steps)
    }

    fn at(&self, cell: UVec3) -> f32 {
        let [nx, ny, _] = self.dims;
        self.values[((cell.z * ny + cell.y) * nx + cell.x) as usize]
    }

    /// σt at world point `p`: trilinear between cell centres, clamped to the edge cells, zero
    /// outside the box.
    pub fn sample(&self, p: Vec3) -> f32 {
        let extent = self.bounds_max - self.bounds_min;
        let uvw = (p - self.bounds_min) / extent;
        if uvw.min_element() < 0.0 || uvw.max_element() > 1.0 {
            return 0.0;
        }
        let dims = UVec3::from(self.dims);
        let last = (dims - UVec3::ONE).as_vec3();
        let texel = (uvw * dims.as_vec3() - 0.5).clamp(Vec3::ZERO, last);
        let base = texel.floor();
        let f = texel - base;
        let base = base.as_uvec3();
        let mut sum = 0.0;
        for corner in 0..8u32 {
            let offset = UVec3::new(corner & 1, (corner >> 1) & 1, corner >> 2);
            let cell = (base + offset).min(dims - UVec3::ONE);
            let w = |axis: usize| {
                if offset[axis] == 1 {
                    f[axis]
                } else {
                    1.0 - f[axis]
                }
            };
            sum += w(0) * w(1) * w(2) * self.at(cell);
        }
        sum
    }

    /// The optical depth from `origin` along the unit `direction` over `length`, in `steps`
    /// midpoint steps.
    pub fn optical_depth(&self, origin: Vec3, direction: Vec3, length: f32, steps: u32) -> f32 {
        let ds = length / steps as f32;
        (0..steps)
            .map(|i| self.sample(origin + direction * ((i as f32 + 0.5) * ds)) * ds)
            .sum()
    }

    /// The sum of `grids` over the union of their boxes, its cells as small as the finest
    /// grid's along each axis; where that would make more than [`MAX_UNION_TOTAL`] cells (or
    /// more than [`MAX_UNION_CELLS`] along an axis), every axis's cells grow by one factor, so
    /// the cells keep their shape. `None` for no grids.
    pub fn union(grids: &[ExtinctionGrid]) -> Option<Self> {
        let first = grids.first()?;
        let (mut low, mut high) = (first.bounds_min, first.bounds_max);
        let mut cell = Vec3::splat(f32::INFINITY);
        for grid in grids {
            low = low.min(grid.bounds_min);
            high = high.max(grid.bounds_max);
            cell = cell.min((grid.bounds_max - grid.bounds_min) / UVec3::from(grid.dims).as_vec3());
        }
        let extent = high - low;
        let wanted = (extent / cell).max(Vec3::ONE);
        let total = f64::from(wanted.x) * f64::from(wanted.y) * f64::from(wanted.z);
        let by_total = (total / MAX_UNION_TOTAL as f64).cbrt().max(1.0) as f32;
        let by_axis = (wanted.max_element() / MAX_UNION_CELLS as f32).max(1.0);
        let by = by_total.max(by_axis);
        // Rounded up to keep the finest cells; down where they grew, to keep to the limits.
        let scaled = wanted / by;
        let dims = if by > 1.0 {
            scaled.floor()
        } else {
            scaled.ceil()
        }
        .as_uvec3()
        .clamp(UVec3::ONE, UVec3::splat(MAX_UNION_CELLS));
        let size = dims.as_vec3();
        let cells = extent / size;
        let mut values = vec![0.0f32; (dims.x * dims.y * dims.z) as usize];
        // Each grid adds itself over the union's cells whose centres its box holds: the work
        // is the grids' footprints, not the union's cells times the grids.
        for grid in grids {
            let from = ((grid.bounds_min - low) / cells - 0.5)
                .ceil()
                .max(Vec3::ZERO);
            let to = ((grid.bounds_max - low) / cells - 0.5)
                .floor()
                .min(size - 1.0);
            if to.cmplt(from).any() {
                continue;
            }
            let (from, to) = (from.as_uvec3(), to.as_uvec3());
            for z in from.z..=to.z {
                for y in from.y..=to.y {
                    let row = ((z * dims.y + y) * dims.x) as usize;
                    for x in from.x..=to.x {
                        let p = low + (UVec3::new(x, y, z).as_vec3() + 0.5) * cells;
                        values[row + x as usize] += grid.sample(p);
                    }
                }
            }
        }
        Some(Self {
            dims: dims.to_array(),
            bounds_min: low,
            bounds_max: high,
            values,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(dim: u32, low: Vec3, high: Vec3) -> ExtinctionGrid {
        let mut values = Vec::new();
        for z in 0..dim {
            for y in 0..dim {
                for x in 0..dim {
                    values.push((x + 2 * y + 3 * z) as f32);
                }
            }
        }
        ExtinctionGrid {
            dims: [dim; 3],
            bounds_min: low,
            bounds_max: high,
            values,
        }
    }

    #[test]
    fn samples_are_the_cells_at_their_centres_linear_between_and_zero_outside() {
        let grid = ramp(4, Vec3::ZERO, Vec3::splat(4.0));
        assert_eq!(grid.sample(Vec3::new(1.5, 2.5, 0.5)), 1.0 + 4.0);
        assert!((grid.sample(Vec3::new(2.0, 0.5, 0.5)) - 1.5).abs() < 1e-5);
        // Clamped to the edge cells inside the box, zero outside it.
        assert_eq!(grid.sample(Vec3::new(0.1, 0.5, 0.5)), 0.0);
        assert_eq!(grid.sample(Vec3::new(3.9, 0.5, 0.5)), 3.0);
        assert_eq!(grid.sample(Vec3::new(4.1, 0.5, 0.5)), 0.0);
        assert_eq!(grid.sample(Vec3::new(-0.1, 0.5, 0.5)), 0.0);
    }

    #[test]
    fn the_union_sums_the_grids_over_both_boxes_at_the_finest_cells() {
        let a = ramp(4, Vec3::ZERO, Vec3::splat(4.0));
        let b = ramp(8, Vec3::new(2.0, 0.0, 0.0), Vec3::new(6.0, 4.0, 4.0));
        let union = ExtinctionGrid::union(&[a.clone(), b.clone()]).expect("two grids");
        assert_eq!(union.bounds_min, Vec3::ZERO);
        assert_eq!(union.bounds_max, Vec3::new(6.0, 4.0, 4.0));
        assert_eq!(union.dims, [12, 8, 8]);
        for p in [
            Vec3::new(0.75, 1.25, 2.25),
            Vec3::new(3.25, 0.25, 3.75),
            Vec3::new(5.25, 3.75, 0.25),
        ] {
            let expected = a.sample(p) + b.sample(p);
            assert!((union.sample(p) - expected).abs() < 1e-4, "{p}");
        }
        assert!(ExtinctionGrid::union(&[]).is_none());
    }

    #[test]
    fn a_wide_union_keeps_its_cells_shape_within_the_limits() {
        // Two clouds 900 units apart, each 4 units across in 32 cells: the finest cells would
        // make 7264 x 8 x 8 along the line between them, over the axis limit.
        let a = ramp(32, Vec3::ZERO, Vec3::splat(4.0));
        let b = ramp(32, Vec3::new(904.0, 0.0, 0.0), Vec3::new(908.0, 4.0, 4.0));
        let union = ExtinctionGrid::union(&[a, b]).expect("two grids");
        let [x, y, z] = union.dims;
        assert_eq!(x, MAX_UNION_CELLS);
        let cell = (union.bounds_max - union.bounds_min) / UVec3::from(union.dims).as_vec3();
        assert!((cell.x / cell.y - 1.0).abs() < 0.3, "{cell}");
        assert!(u64::from(x) * u64::from(y) * u64::from(z) <= MAX_UNION_TOTAL);
        // A union too large in all three axes is held to the total.
        let c = ramp(64, Vec3::splat(900.0), Vec3::splat(904.0));
        let d = ramp(4, Vec3::ZERO, Vec3::splat(4.0));
        let union = ExtinctionGrid::union(&[c, d]).expect("two grids");
        let [x, y, z] = union.dims;
        assert!(u64::from(x) * u64::from(y) * u64::from(z) <= MAX_UNION_TOTAL);
        assert!(x > 512 && x == y && y == z, "{:?}", union.dims);
    }

    #[test]
    fn optical_depth_along_a_ray_is_the_constant_times_the_chord() {
        let grid = ExtinctionGrid {
            dims: [4; 3],
            bounds_min: Vec3::ZERO,
            bounds_max: Vec3::splat(4.0),
            values: vec![0.5; 64],
        };
        // Through the box along x, from outside: 4 units of 0.5.
        let tau = grid.optical_depth_along(Vec3::new(-3.0, 2.0, 2.0), Vec3::X, 0.1);
        assert!((tau - 2.0).abs() < 1e-4, "{tau}");
        // From inside, half way: 2 units; pointing away, missing: 0.
        let tau = grid.optical_depth_along(Vec3::new(2.0, 2.0, 2.0), Vec3::X, 0.1);
        assert!((tau - 1.0).abs() < 1e-4, "{tau}");
        assert_eq!(
            grid.optical_depth_along(Vec3::new(-3.0, 2.0, 2.0), -Vec3::X, 0.1),
            0.0
        );
        assert_eq!(
            grid.optical_depth_along(Vec3::new(-3.0, 9.0, 2.0), Vec3::X, 0.1),
            0.0
        );
    }
}
