//! A grid's billboards for paper lighting (docs/DATA.md, "A grid in paper lighting"). The
//! paper's cloud is a set of spheres voxelized from the light every frame, and its look comes
//! from many of them overlapping (the default cloud's 200 billboards pass about 15 through
//! each point of its inside, Figure 9's 400 about 30). A grid becomes such a set:
//!
//! 1. The grid is box-filtered to [`PACKING_CELLS`]³ cells over its box. A cell is inside
//!    where its density is at least `source.vdb_inside` of the densest cell's.
//! 2. Each inside cell's distance to the nearest cell outside (the box's outside counting as
//!    outside) is found exactly, in world units (a separable squared-distance transform).
//! 3. Spheres are drawn one by one (from `billboards.seed`): each at a point taken evenly over
//!    the inside cells, reaching 0.7 to 1 of the way to the inside's surface (the cell's
//!    distance less half a cell), at least [`MIN_RADIUS_CELLS`] and at most a quarter of the
//!    box's longest side (the paper's radii, up to 2.5 in a box of 10), until their summed
//!    volume is `source.vdb_overlap` times the inside's. An inside cell that none reached then
//!    gets one at its centre, so that every inside cell is in some sphere.
//! 4. Each sphere's density is its cell's over the densest cell's (a sphere list's `density`,
//!    at least 1/255): the grid's thin parts draw thinner.
//!
//! The spheres' union is the inside to within a sphere's least radius; their voxelization is
//! the cloud's inside volume, lit from the sun as the paper lights any cloud's (SPEC.md §1).

use super::DensityGrid;
use crate::scene::SeededRng;
use crate::settings::{Billboard, Settings, MAX_BILLBOARDS};

/// Cells a side of the grid the spheres are packed in.
pub const PACKING_CELLS: u32 = 32;
/// The smallest sphere's radius, in cells: smaller billboards draw as faint specks.
pub const MIN_RADIUS_CELLS: f32 = 2.0;

impl DensityGrid {
    /// The grid as the billboards of the cloud `settings` draw (the volume's box the grid's,
    /// as [`DensityGrid::apply`] sets it): each an offset from `volume.position`, its radius
    /// before `volume.fluffiness` and its density; the module's packing.
    pub fn billboards(&self, settings: &Settings) -> Vec<Billboard> {
        let cells = self.box_filter([PACKING_CELLS; 3]);
        let packing = Packing {
            inside_share: settings.source.vdb_inside,
            overlap: settings.source.vdb_overlap,
            seed: settings.billboards.seed,
        };
        packing
            .pack(
                &cells,
                PACKING_CELLS as usize,
                (settings.volume.bounds_min, settings.volume.bounds_max),
            )
            .into_iter()
            .map(|mut b| {
                b.radius /= settings.volume.fluffiness;
                b
            })
            .collect()
    }
}

/// How a grid's cells become spheres (the module's steps).
struct Packing {
    /// The share of the densest cell from which a cell is inside.
    inside_share: f32,
    /// The spheres' summed volume over the inside's.
    overlap: f32,
    seed: u64,
}

impl Packing {
    /// The spheres of `cells` (`n`³, x fastest, over the box `low`..`high`), radii as drawn.
    fn pack(&self, cells: &[f32], n: usize, (low, high): ([f32; 3], [f32; 3])) -> Vec<Billboard> {
        let densest = cells.iter().copied().fold(0.0f32, f32::max);
        if densest <= 0.0 {
            return Vec::new();
        }
        let threshold = self.inside_share * densest;
        let inside: Vec<bool> = cells.iter().map(|&d| d > 0.0 && d >= threshold).collect();
        let size: [f32; 3] = std::array::from_fn(|a| (high[a] - low[a]) / n as f32);
        let smallest = size[0].min(size[1]).min(size[2]);
        let largest = size[0].max(size[1]).max(size[2]);
        let longest_side = largest * n as f32;
        let squared = squared_distance_to_outside(&inside, n, size);
        let inside_cells: Vec<usize> = (0..cells.len()).filter(|&i| inside[i]).collect();
        let cell_volume = size[0] * size[1] * size[2];
        let target = self.overlap * inside_cells.len() as f32 * cell_volume;
        let (least, most) = (MIN_RADIUS_CELLS * largest, 0.25 * longest_side);
        let mut rng = SeededRng::new(self.seed);
        let mut spheres = Vec::new();
        let mut held = vec![false; cells.len()];
        let add = |spheres: &mut Vec<Billboard>,
                   held: &mut [bool],
                   i: usize,
                   offset: [f32; 3],
                   radius: f32| {
            for_cells_within(n, low, size, offset, radius, |j, _| held[j] = true);
            spheres.push(Billboard {
                offset,
                radius,
                density: (cells[i] / densest).clamp(1.0 / 255.0, 1.0),
            });
            4.0 / 3.0 * std::f32::consts::PI * radius.powi(3)
        };
        let mut volume = 0.0f32;
        while volume < target && spheres.len() < MAX_BILLBOARDS as usize {
            let pick = (rng.next_unit() * inside_cells.len() as f32) as usize;
            let i = inside_cells[pick.min(inside_cells.len() - 1)];
            let at = [i % n, (i / n) % n, i / (n * n)];
            let offset: [f32; 3] =
                std::array::from_fn(|a| low[a] + (at[a] as f32 + rng.next_unit()) * size[a]);
            let depth = squared[i].sqrt() - 0.5 * smallest;
            let radius = (depth.min(most) * rng.range(0.7, 1.0)).max(least);
            volume += add(&mut spheres, &mut held, i, offset, radius);
        }
        // An inside cell that no sphere reached (near the surface, where the spheres are
        // small) gets one of its own, at its centre.
        for &i in &inside_cells {
            if held[i] || spheres.len() == MAX_BILLBOARDS as usize {
                continue;
            }
            let at = [i % n, (i / n) % n, i / (n * n)];
            let offset: [f32; 3] = std::array::from_fn(|a| low[a] + (at[a] as f32 + 0.5) * size[a]);
            let depth = squared[i].sqrt() - 0.5 * smallest;
            add(
                &mut spheres,
                &mut held,
                i,
                offset,
                depth.min(most).max(least),
            );
        }
        spheres
    }
}

/// Calls `f` with the index and distance of every cell whose centre lies within `radius` of
/// `centre`.
fn for_cells_within(
    n: usize,
    low: [f32; 3],
    size: [f32; 3],
    centre: [f32; 3],
    radius: f32,
    mut f: impl FnMut(usize, f32),
) {
    let range = |a: usize| {
        let from = ((centre[a] - radius - low[a]) / size[a] - 0.5)
            .floor()
            .max(0.0) as usize;
        let to = (((centre[a] + radius - low[a]) / size[a] - 0.5)
            .ceil()
            .max(0.0) as usize)
            .min(n - 1);
        from..=to
    };
    for z in range(2) {
        for y in range(1) {
            for x in range(0) {
                let at = [x, y, z];
                let d2: f32 = (0..3)
                    .map(|a| (low[a] + (at[a] as f32 + 0.5) * size[a] - centre[a]).powi(2))
                    .sum();
                if d2 <= radius * radius {
                    f((z * n + y) * n + x, d2.sqrt());
                }
            }
        }
    }
}

/// Each cell's squared distance, in world units, from its centre to the nearest centre of a
/// cell outside (`!inside`, and every cell beyond the box's faces): 0 outside. Exact, one axis
/// at a time (the squared distance is a sum over the axes).
fn squared_distance_to_outside(inside: &[bool], n: usize, size: [f32; 3]) -> Vec<f32> {
    let mut squared: Vec<f32> = inside
        .iter()
        .map(|&i| if i { f32::INFINITY } else { 0.0 })
        .collect();
    let mut line = vec![0.0f32; n];
    for (axis, stride) in [1, n, n * n].into_iter().enumerate() {
        let w2 = size[axis] * size[axis];
        for other in 0..n * n {
            let (u, v) = (other % n, other / n);
            let start = match axis {
                0 => (v * n + u) * n,
                1 => v * n * n + u,
                _ => v * n + u,
            };
            for (q, slot) in line.iter_mut().enumerate() {
                *slot = squared[start + q * stride];
            }
            for q in 0..n {
                // The cells beyond either face are outside.
                let before = (q + 1) as f32;
                let after = (n - q) as f32;
                let mut best = before.min(after).powi(2) * w2;
                for (p, &f) in line.iter().enumerate() {
                    if f.is_finite() {
                        best = best.min(f + (q as f32 - p as f32).powi(2) * w2);
                    }
                }
                squared[start + q * stride] = best;
            }
        }
    }
    squared
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transform against brute force: every inside cell's distance is the smallest over
    /// all outside cells (and the box's outside), on a random inside of a 9 x 9 x 9 grid of
    /// unequal cells.
    #[test]
    fn the_distance_transform_is_exact() {
        let n = 9;
        let size = [0.5, 1.25, 0.75];
        let mut rng = SeededRng::new(3);
        let inside: Vec<bool> = (0..n * n * n).map(|_| rng.next_unit() < 0.8).collect();
        let squared = squared_distance_to_outside(&inside, n, size);
        let at = |i: usize| [i % n, (i / n) % n, i / (n * n)].map(|c| c as i64);
        for (i, &got) in squared.iter().enumerate() {
            let p = at(i);
            let to = |q: [i64; 3]| -> f32 {
                (0..3)
                    .map(|a| ((p[a] - q[a]) as f32 * size[a]).powi(2))
                    .sum()
            };
            let mut best = f32::INFINITY;
            for j in (0..inside.len()).filter(|&j| !inside[j]) {
                best = best.min(to(at(j)));
            }
            for a in 0..3 {
                let mut q = p;
                q[a] = -1;
                best = best.min(to(q));
                q[a] = n as i64;
                best = best.min(to(q));
            }
            assert!(
                (got - best).abs() <= 1e-4 * best.max(1.0),
                "{i}: {got} for {best}"
            );
        }
    }

    /// A ball of cells: every sphere's centre inside it, every inside cell in some sphere,
    /// the spheres reaching at most their least radius past the ball, about `overlap` spheres
    /// through each inside cell (within a fifth), and the densities the cells' share.
    #[test]
    fn a_ball_is_packed_with_overlapping_spheres() {
        let n = 32;
        let ball = 10.0f32;
        let mut cells = vec![0.0f32; n * n * n];
        let point = |i: usize| -> [f32; 3] {
            std::array::from_fn(|a| [i % n, (i / n) % n, i / (n * n)][a] as f32 + 0.5 - 16.0)
        };
        let length = |p: [f32; 3]| p.iter().map(|v| v * v).sum::<f32>().sqrt();
        for (i, c) in cells.iter_mut().enumerate() {
            let p = point(i);
            if length(p) < ball {
                // Half as dense on the −x side.
                *c = if p[0] < 0.0 { 0.25 } else { 0.5 };
            }
        }
        let packing = Packing {
            inside_share: 0.1,
            overlap: 12.0,
            seed: 1,
        };
        // One world unit a cell.
        let spheres = packing.pack(&cells, n, ([-16.0; 3], [16.0; 3]));
        eprintln!(
            "{} spheres for a ball of radius {ball} cells",
            spheres.len()
        );
        for s in &spheres {
            assert!(length(s.offset) < ball + 0.9, "a centre at {:?}", s.offset);
            assert!(
                length(s.offset) + s.radius <= ball + MIN_RADIUS_CELLS + 0.9,
                "{s:?} reaches past the ball"
            );
            let expected = if s.offset[0] < -1.0 {
                0.5
            } else if s.offset[0] > 1.0 {
                1.0
            } else {
                s.density
            };
            assert_eq!(s.density, expected, "{s:?}");
        }
        let (mut total, mut count) = (0usize, 0usize);
        for (i, _) in cells.iter().enumerate().filter(|(_, &c)| c > 0.0) {
            let p = point(i);
            let through = spheres
                .iter()
                .filter(|s| length(std::array::from_fn(|a| p[a] - s.offset[a])) <= s.radius)
                .count();
            assert!(through > 0, "cell {i} at {p:?} is in no sphere");
            total += through;
            count += 1;
        }
        let mean = total as f32 / count as f32;
        eprintln!("{mean:.2} spheres through each inside cell");
        assert!((mean / 12.0 - 1.0).abs() < 0.2, "{mean} through each cell");
    }
}
