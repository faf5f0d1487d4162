//! OpenVDB grids as a cloud (issue 30, docs/DATA.md): a float grid read from the bytes of a
//! `.vdb` file (the library reads no files; the app and the viewer hand it the bytes), reduced
//! to the extinction grid physical lighting marches by a box filter of σt, which keeps every
//! cell's optical depth through it.
//!
//! The reader follows OpenVDB's file format as OpenVDB 3 and later write it (file format 222
//! on; tested on OpenVDB 10's, 224; `openvdb/io/Archive.cc`, `Compression.h`, `tree/RootNode.h`, `InternalNode.h`,
//! `LeafNode.h`): the header, the grid descriptors, then each grid's compression, metadata,
//! transform, topology (root tiles and children, each internal node's child and value masks
//! and tile values) and the leaves' values, every value block optionally mask-compressed
//! (only the active values stored, the inactive ones marked by a selection mask) and zip- or
//! blosc-compressed. Float grids, full or half (`saveFloatAsHalf`), of any node sizes; the
//! transform a scale and a translation.

mod billboards;
mod blosc;

use std::sync::Arc;

pub use billboards::{MIN_RADIUS_CELLS, PACKING_CELLS};

use crate::settings::{Lighting, Settings};

/// The largest side of a grid's box in world units where `source.vdb_scale` is unset: the
/// side of the default volume's box (±5), which the presets' cameras frame.
pub const FIT_SIDE: f32 = 10.0;
/// The magic number every OpenVDB file starts with (an int64).
const MAGIC: i64 = 0x5644_4220;
/// The oldest file format read: node mask compression and per-grid compression (OpenVDB 3).
const OLDEST_FORMAT: u32 = 222;
/// Grid instancing: a parent's name in each descriptor.
const FORMAT_INSTANCING: u32 = 216;
/// OpenVDB's per-grid compression flags.
const COMPRESS_ZIP: u32 = 0x1;
const COMPRESS_ACTIVE_MASK: u32 = 0x2;
const COMPRESS_BLOSC: u32 = 0x4;
/// What a node's value block stores besides its values (`Compression.h`).
const NO_MASK_OR_INACTIVE_VALS: u8 = 0;
const NO_MASK_AND_ONE_INACTIVE_VAL: u8 = 2;
const MASK_AND_NO_INACTIVE_VALS: u8 = 3;
const MASK_AND_ONE_INACTIVE_VAL: u8 = 4;
const MASK_AND_TWO_INACTIVE_VALS: u8 = 5;
const NO_MASK_AND_ALL_VALS: u8 = 6;
/// The separator of a grid's unique name from its suffix.
const NAME_SEPARATOR: char = '\u{1e}';
/// The most leaves a grid may have: 2²¹ leaves of 8³ voxels are 2³⁰ voxels, 4 GiB as floats.
const MAX_LEAF_VOXELS: u64 = 1 << 30;
/// The largest index box a grid may span, voxels a side.
const MAX_SIDE: i64 = 1 << 20;

/// What a VDB file was refused for, naming the file, the problem and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("VDB file {name}: {problem}; allowed: {allowed}")]
pub struct VdbError {
    /// The file's name (a path).
    pub name: String,
    /// What is wrong.
    pub problem: String,
    /// What would be read.
    pub allowed: String,
}

/// A problem found while reading, before the file's name is put to it.
struct Problem {
    problem: String,
    allowed: &'static str,
}

const WHOLE_FILE: &str = "a whole .vdb file as OpenVDB writes it";
const FLOAT_GRID: &str = "a grid of floats (full or half), a fog volume of densities";

fn corrupt(problem: impl Into<String>) -> Problem {
    Problem {
        problem: problem.into(),
        allowed: WHOLE_FILE,
    }
}

type Read<T> = Result<T, Problem>;

/// The bytes of a file and where the reading is.
struct Bytes<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Bytes<'a> {
    fn take(&mut self, n: usize, what: &str) -> Read<&'a [u8]> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&end| end <= self.bytes.len());
        let Some(end) = end else {
            return Err(Problem {
                problem: format!(
                    "the file ends at byte {} in {what} ({n} bytes from byte {}): it is truncated",
                    self.bytes.len(),
                    self.at
                ),
                allowed: WHOLE_FILE,
            });
        };
        let taken = &self.bytes[self.at..end];
        self.at = end;
        Ok(taken)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Read<[u8; N]> {
        Ok(self.take(N, what)?.try_into().expect("N bytes"))
    }

    fn u8(&mut self, what: &str) -> Read<u8> {
        Ok(self.array::<1>(what)?[0])
    }

    fn u32(&mut self, what: &str) -> Read<u32> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    fn i32(&mut self, what: &str) -> Read<i32> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    fn i64(&mut self, what: &str) -> Read<i64> {
        Ok(i64::from_le_bytes(self.array(what)?))
    }

    fn f32(&mut self, what: &str) -> Read<f32> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    fn f64s<const N: usize>(&mut self, what: &str) -> Read<[f64; N]> {
        let mut out = [0.0; N];
        for value in &mut out {
            *value = f64::from_le_bytes(self.array(what)?);
        }
        Ok(out)
    }

    fn coord(&mut self, what: &str) -> Read<[i32; 3]> {
        Ok([self.i32(what)?, self.i32(what)?, self.i32(what)?])
    }

    fn string(&mut self, what: &str) -> Read<String> {
        let n = self.u32(what)? as usize;
        Ok(String::from_utf8_lossy(self.take(n, what)?).into_owned())
    }

    /// A bit mask of `bits` bits, as 64-bit words.
    fn mask(&mut self, bits: usize, what: &str) -> Read<Vec<u64>> {
        let bytes = self.take(bits / 8, what)?;
        Ok(bytes
            .chunks_exact(8)
            .map(|w| u64::from_le_bytes(w.try_into().expect("8 bytes")))
            .collect())
    }

    fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// Skips a metadata map (a count, then name, type name, byte count and bytes each),
    /// returning the string value of `key` if it has one.
    fn metadata(&mut self, key: &str) -> Read<Option<String>> {
        let count = self.u32("a metadata count")?;
        let mut found = None;
        for _ in 0..count {
            let name = self.string("a metadata name")?;
            let kind = self.string("a metadata type")?;
            let size = self.u32("a metadata size")? as usize;
            let value = self.take(size, "a metadata value")?;
            if name == key && kind == "string" {
                found = Some(String::from_utf8_lossy(value).into_owned());
            }
        }
        Ok(found)
    }
}

fn is_on(mask: &[u64], i: usize) -> bool {
    mask[i >> 6] >> (i & 63) & 1 == 1
}

fn count_on(mask: &[u64]) -> usize {
    mask.iter().map(|w| w.count_ones() as usize).sum()
}

/// How a grid's values are stored.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Storage {
    compression: u32,
    half: bool,
    background: f32,
}

/// A leaf node: 8³ voxels (for the usual 5-4-3 tree), their values and which are active.
#[derive(Clone, Debug)]
struct Leaf {
    origin: [i32; 3],
    active: Vec<u64>,
    values: Vec<f32>,
}

/// An active tile: a cube of `side` voxels of one value.
#[derive(Clone, Copy, Debug)]
struct Tile {
    origin: [i32; 3],
    side: i32,
    value: f32,
}

/// A float grid read from a `.vdb` file: its active voxels (leaves and tiles), its transform,
/// and what it takes in memory. Densities: a fog volume's values, 0 where nothing is.
#[derive(Debug)]
pub struct DensityGrid {
    /// The file's name (a path), for messages.
    pub file: String,
    /// The grid's name in the file.
    pub grid: String,
    /// World units (the file's) per voxel along x, y and z.
    pub voxel_size: [f64; 3],
    /// Where index (0, 0, 0)'s centre is, the file's world units.
    pub translation: [f64; 3],
    /// The first and last active voxel's index along each axis (inclusive).
    pub index_min: [i32; 3],
    /// See `index_min`.
    pub index_max: [i32; 3],
    /// Active voxels, tiles counted voxel by voxel.
    pub active_voxels: u64,
    /// Whether the file holds the values as half floats.
    pub half: bool,
    leaf_log2: u32,
    leaves: Vec<Leaf>,
    tiles: Vec<Tile>,
    /// The last [`DensityGrid::reduced`] grid: its cells a side and densities.
    reduced: std::sync::Mutex<Option<(u32, Arc<Vec<f32>>)>>,
}

impl PartialEq for DensityGrid {
    /// The same grid read once: settings that share it compare equal, and a grid read again
    /// is uploaded again.
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
    }
}

/// The names and value types of a file's grids (`Tree_float_5_4_3` and the like).
fn describe(grids: &[(String, String)]) -> String {
    grids
        .iter()
        .map(|(name, kind)| format!("{name:?} ({kind})"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A grid type's value type, whether half, and node sizes (log2 of each level's side, the root's
/// children first): `Tree_float_5_4_3_HalfFloat` is ("float", true, [5, 4, 3]).
fn tree_type(kind: &str) -> Option<(&str, bool, Vec<u32>)> {
    let (kind, half) = match kind.strip_suffix("_HalfFloat") {
        Some(k) => (k, true),
        None => (kind, false),
    };
    let rest = kind.strip_prefix("Tree_")?;
    let mut parts = rest.split('_');
    let value = parts.next()?;
    let dims: Option<Vec<u32>> = parts.map(|p| p.parse().ok()).collect();
    let dims = dims.filter(|d| d.len() >= 2 && d.iter().all(|&l| (1..=7).contains(&l)))?;
    Some((value, half, dims))
}

impl DensityGrid {
    /// Reads the float grid `grid` of the VDB file `name` (its path, for messages) from its
    /// bytes, or says what is wrong: not a VDB file, truncated, no such grid (naming those
    /// present), not a float grid, a level set, a rotated transform, a grid too large, values
    /// that are not densities (negative or not finite).
    pub fn read(name: &str, bytes: &[u8], grid: &str) -> Result<Self, VdbError> {
        read_file(bytes, grid)
            .map_err(|p| VdbError {
                name: name.to_string(),
                problem: p.problem,
                allowed: p.allowed.to_string(),
            })
            .and_then(|mut g| {
                g.file = name.to_string();
                g.check_values().map_err(|problem| VdbError {
                    name: name.to_string(),
                    problem,
                    allowed: "densities: finite values of at least 0".into(),
                })?;
                Ok(g)
            })
    }

    /// Voxels along x, y and z of the active box.
    pub fn dims(&self) -> [u32; 3] {
        std::array::from_fn(|a| (self.index_max[a] - self.index_min[a] + 1).max(0) as u32)
    }

    /// The world box the active voxels fill (each voxel a cube about its index), the file's
    /// units.
    pub fn world_box(&self) -> ([f64; 3], [f64; 3]) {
        let corner = |index: i32, a: usize, side: f64| {
            (f64::from(index) + side) * self.voxel_size[a] + self.translation[a]
        };
        (
            std::array::from_fn(|a| corner(self.index_min[a], a, -0.5)),
            std::array::from_fn(|a| corner(self.index_max[a], a, 0.5)),
        )
    }

    /// Bytes the grid takes in memory (its leaves' values and masks).
    pub fn memory_bytes(&self) -> usize {
        let leaf = self.leaves.first().map_or(0, |l| {
            l.values.len() * 4 + l.active.len() * 8 + std::mem::size_of::<Leaf>()
        });
        self.leaves.len() * leaf + self.tiles.len() * std::mem::size_of::<Tile>()
    }

    /// Calls `f` with every active voxel's index and value (tiles voxel by voxel: a grid with
    /// large active tiles calls it that many times).
    pub fn for_each_active(&self, mut f: impl FnMut([i32; 3], f32)) {
        for (at, value) in self.leaf_voxels() {
            f(at, value);
        }
        for tile in &self.tiles {
            for i in 0..tile.side {
                for j in 0..tile.side {
                    for k in 0..tile.side {
                        let [x, y, z] = tile.origin;
                        f([x + i, y + j, z + k], tile.value);
                    }
                }
            }
        }
    }

    fn leaf_voxel(&self, leaf: &Leaf, n: usize, side: i32) -> [i32; 3] {
        let l = self.leaf_log2;
        let n = n as i32;
        let [x, y, z] = leaf.origin;
        [
            x + (n >> (2 * l)),
            y + ((n >> l) & (side - 1)),
            z + (n & (side - 1)),
        ]
    }

    fn check_values(&self) -> Result<(), String> {
        let mut bad = 0u64;
        let mut first = None;
        let mut check = |at: [i32; 3], value: f32, voxels: u64| {
            if !(value.is_finite() && value >= 0.0) {
                bad += voxels;
                first.get_or_insert((at, value));
            }
        };
        for (at, value) in self.leaf_voxels() {
            check(at, value, 1);
        }
        // A tile once, not voxel by voxel (a root tile is 4096³ voxels).
        for tile in &self.tiles {
            check(tile.origin, tile.value, (tile.side as u64).pow(3));
        }
        match first {
            None => Ok(()),
            Some((at, value)) => Err(format!(
                "grid {:?} has {bad} active voxels that are negative or not finite, the first \
                 {value} at index {at:?}",
                self.grid
            )),
        }
    }

    /// The grid reduced (or enlarged) to `cells` cells over its active box, x fastest: each
    /// cell the mean of the values over its box, every voxel weighted by the share of the cell
    /// it covers (a box filter of the density). The integral over any union of cells, and so
    /// the optical depth through them, is the grid's.
    pub fn box_filter(&self, cells: [u32; 3]) -> Vec<f32> {
        let dims = self.dims();
        let lo: [f64; 3] = std::array::from_fn(|a| f64::from(self.index_min[a]) - 0.5);
        let width: [f64; 3] = std::array::from_fn(|a| f64::from(dims[a]) / f64::from(cells[a]));
        // The cells an interval of index space overlaps, each with its share of the cell.
        let overlaps = |a: usize, from: f64, to: f64| -> Vec<(usize, f64)> {
            let first = ((from - lo[a]) / width[a]).floor().max(0.0) as usize;
            let last = (((to - lo[a]) / width[a]).ceil() as usize).min(cells[a] as usize);
            (first..last)
                .filter_map(|c| {
                    let (cell_from, cell_to) = (
                        lo[a] + c as f64 * width[a],
                        lo[a] + (c + 1) as f64 * width[a],
                    );
                    let share = (to.min(cell_to) - from.max(cell_from)) / width[a];
                    (share > 0.0).then_some((c, share))
                })
                .collect()
        };
        // Each voxel's overlaps along each axis, once.
        let voxel_overlaps: [Vec<Vec<(usize, f64)>>; 3] = std::array::from_fn(|a| {
            (0..dims[a])
                .map(|i| {
                    let centre = f64::from(self.index_min[a]) + f64::from(i);
                    overlaps(a, centre - 0.5, centre + 0.5)
                })
                .collect()
        });
        let (nx, ny) = (cells[0] as usize, cells[1] as usize);
        let mut sums = vec![0.0f64; nx * ny * cells[2] as usize];
        let mut add = |ox: &[(usize, f64)], oy: &[(usize, f64)], oz: &[(usize, f64)], v: f64| {
            for &(z, wz) in oz {
                for &(y, wy) in oy {
                    let row = (z * ny + y) * nx;
                    for &(x, wx) in ox {
                        sums[row + x] += v * wx * wy * wz;
                    }
                }
            }
        };
        for (at, value) in self.leaf_voxels().filter(|&(_, v)| v != 0.0) {
            let o: [&[(usize, f64)]; 3] = std::array::from_fn(|a| {
                voxel_overlaps[a][(at[a] - self.index_min[a]) as usize].as_slice()
            });
            add(o[0], o[1], o[2], f64::from(value));
        }
        for tile in self.tiles.iter().filter(|t| t.value != 0.0) {
            let o: [Vec<(usize, f64)>; 3] = std::array::from_fn(|a| {
                let from = f64::from(tile.origin[a]) - 0.5;
                overlaps(a, from, from + f64::from(tile.side))
            });
            add(&o[0], &o[1], &o[2], f64::from(tile.value));
        }
        sums.into_iter().map(|s| s as f32).collect()
    }

    /// [`DensityGrid::box_filter`] to `resolution`³ cells, made once for each size in turn
    /// (the renderer's extinction grid asks for it; a host may make it ahead, off its frame).
    pub fn reduced(&self, resolution: u32) -> Arc<Vec<f32>> {
        let mut cached = self
            .reduced
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        match &*cached {
            Some((r, cells)) if *r == resolution => Arc::clone(cells),
            _ => {
                let cells = Arc::new(self.box_filter([resolution; 3]));
                *cached = Some((resolution, Arc::clone(&cells)));
                cells
            }
        }
    }

    /// Makes the grid the one cloud of `settings`: the volume's box the grid's world box times
    /// `source.vdb_scale` (unset: scaled to [`FIT_SIDE`]; centred on the volume's position with `source.vdb_centred`), drawn
    /// in physical lighting (`lighting` becomes physical; set paper lighting after, and the
    /// grid is drawn as its billboards, [`DensityGrid::billboards`]) as σt =
    /// `physical.extinction` × the grid's values. Refused for a sky
    /// (`field.enabled`) and where the box would reach past ±20 world units from the volume's
    /// centre (the message gives the scale that fits).
    pub fn apply(self: &Arc<Self>, settings: &mut Settings) -> Result<(), VdbError> {
        let refuse = |problem: String, allowed: &str| VdbError {
            name: self.file.clone(),
            problem,
            allowed: allowed.into(),
        };
        if settings.field.enabled {
            return Err(refuse(
                "a VDB grid is one cloud, and these settings draw a sky (field.enabled = true)"
                    .into(),
                "settings of one cloud",
            ));
        }
        let (low, high) = self.world_box();
        let largest = (0..3).map(|a| high[a] - low[a]).fold(0.0, f64::max);
        let scale = settings
            .source
            .vdb_scale
            .map_or(f64::from(FIT_SIDE) / largest, f64::from);
        let centre: [f64; 3] = std::array::from_fn(|a| {
            if settings.source.vdb_centred {
                0.5 * (low[a] + high[a])
            } else {
                0.0
            }
        });
        let reach = (0..3)
            .map(|a| ((low[a] - centre[a]).abs().max((high[a] - centre[a]).abs())) * scale)
            .fold(0.0, f64::max);
        let limit = f64::from(crate::spheres::MAX_HALF_EXTENT);
        if reach.is_nan() || reach > limit {
            return Err(refuse(
                format!(
                    "grid {:?} reaches {reach:.4} world units from the volume's centre (its box \
                     {low:.4?} to {high:.4?} times a scale of {scale}{})",
                    self.grid,
                    if settings.source.vdb_centred {
                        ", centred"
                    } else {
                        ""
                    }
                ),
                &format!(
                    "within ±{limit} world units: source.vdb_scale = {:.3e} fits it",
                    0.9 * limit * scale / reach
                ),
            ));
        }
        settings.volume.bounds_min = std::array::from_fn(|a| ((low[a] - centre[a]) * scale) as f32);
        settings.volume.bounds_max =
            std::array::from_fn(|a| ((high[a] - centre[a]) * scale) as f32);
        settings.lighting = Lighting::Physical;
        // No billboards: nothing is voxelized for the grid's cloud.
        settings.billboards.count = 0;
        settings.billboards.extra.clear();
        settings.source.spheres = None;
        settings.source.list = None;
        settings.source.vdb = Some(self.file.clone());
        settings.source.vdb_grid.clone_from(&self.grid);
        settings.source.density = Some(Arc::clone(self));
        Ok(())
    }
}

fn read_file(bytes: &[u8], wanted: &str) -> Read<DensityGrid> {
    let mut r = Bytes { bytes, at: 0 };
    if bytes.len() < 8 || i64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) != MAGIC {
        return Err(Problem {
            problem: "it is not an OpenVDB file (it does not start with OpenVDB's magic number)"
                .into(),
            allowed: ".vdb files as OpenVDB writes them",
        });
    }
    r.at = 8;
    let format = r.u32("the file format version")?;
    if format < OLDEST_FORMAT {
        return Err(Problem {
            problem: format!("file format {format}, from before OpenVDB 3"),
            allowed: "file format 222 or later (OpenVDB 3 and later)",
        });
    }
    let _library = (r.u32("the library version")?, r.u32("the library version")?);
    let offsets = r.u8("the grid offsets flag")? != 0;
    r.take(36, "the file's UUID")?;
    r.metadata("")?;
    let count = r.i32("the grid count")?;
    if count < 0 || count as usize > r.remaining() / 16 {
        return Err(corrupt(format!(
            "the file claims {count} grids, more than its {} bytes left can hold: it is \
             truncated or damaged",
            r.remaining()
        )));
    }
    let mut present = Vec::new();
    for _ in 0..count {
        let unique = r.string("a grid's name")?;
        let name = unique
            .split(NAME_SEPARATOR)
            .next()
            .unwrap_or("")
            .to_string();
        let kind = r.string("a grid's type")?;
        if format >= FORMAT_INSTANCING {
            r.string("a grid's parent")?;
        }
        let _positions = (r.i64("a grid's offset")?, r.i64("a grid's offset")?);
        let end = r.i64("a grid's end")?;
        present.push((name.clone(), kind.clone()));
        if name == wanted {
            return read_grid(&mut r, &name, &kind);
        }
        if !offsets {
            // A stream written without offsets: a grid is skipped only by reading it.
            match read_grid(&mut r, &name, &kind) {
                Ok(_) => continue,
                Err(_) => break,
            }
        }
        if end < r.at as i64 || end as usize > bytes.len() {
            return Err(corrupt(format!(
                "grid {name:?} ends at byte {end}, outside the file"
            )));
        }
        r.at = end as usize;
    }
    Err(Problem {
        problem: format!(
            "it has no grid {wanted:?}; it has {}",
            if present.is_empty() {
                "no grids".to_string()
            } else {
                describe(&present)
            }
        ),
        allowed: "the name of one of its float grids (source.vdb_grid, --vdb-grid)",
    })
}

fn read_grid(r: &mut Bytes<'_>, name: &str, kind: &str) -> Read<DensityGrid> {
    let not_float = |what: &str| Problem {
        problem: format!("grid {name:?} is {what} ({kind})"),
        allowed: FLOAT_GRID,
    };
    let Some((value, half, dims)) = tree_type(kind) else {
        return Err(not_float("not a tree of values"));
    };
    match value {
        "float" => {}
        "vec3s" | "vec3d" | "vec3i" => return Err(not_float("a grid of vectors")),
        _ => return Err(not_float("not a grid of floats")),
    }
    let compression = r.u32("the grid's compression")?;
    let class = r.metadata("class")?;
    if class.as_deref() == Some("level set") {
        return Err(Problem {
            problem: format!("grid {name:?} is a level set (signed distances, not densities)"),
            allowed: "a fog volume: convert it with OpenVDB's sdfToFogVolume (Houdini: VDB \
                      Convert to fog; Blender: Volume to Mesh is not needed)",
        });
    }
    let (voxel_size, translation) = read_transform(r, name)?;
    r.i32("the tree's buffer count")?;
    let background = r.f32("the background value")?;
    let storage = Storage {
        compression,
        half,
        background,
    };
    let mut tree = Tree {
        dims,
        storage,
        leaves: Vec::new(),
        tiles: Vec::new(),
        leaf_voxels: 0,
    };
    let tiles = r.u32("the root's tile count")? as usize;
    let children = r.u32("the root's child count")? as usize;
    if tiles.saturating_add(children) > r.remaining() / 13 {
        return Err(corrupt(format!(
            "grid {name:?}'s root claims {tiles} tiles and {children} children, more than the \
             {} bytes left can hold: the file is truncated or damaged",
            r.remaining()
        )));
    }
    let root_side = 1i64 << tree.dims.iter().sum::<u32>();
    for _ in 0..tiles {
        let origin = r.coord("a root tile")?;
        let value = r.f32("a root tile")?;
        if r.u8("a root tile")? != 0 {
            tree.tile(origin, root_side, value)?;
        }
    }
    let mut roots = Vec::with_capacity(children);
    for _ in 0..children {
        let origin = r.coord("a root child")?;
        let first = tree.leaves.len();
        tree.internal_topology(r, 0, origin)?;
        roots.push((origin, first..tree.leaves.len()));
    }
    // OpenVDB keeps the root's children in a map ordered by origin, and writes their values in
    // that order.
    roots.sort_by_key(|(origin, _)| *origin);
    let leaf_log2 = *tree.dims.last().expect("a leaf level");
    let leaf_bits = 1usize << (3 * leaf_log2);
    for (_, range) in roots {
        for leaf in range {
            let active = r.mask(leaf_bits, "a leaf's value mask")?;
            let values = read_values(r, leaf_bits, &active, storage)?;
            tree.leaves[leaf].active = active;
            tree.leaves[leaf].values = values;
        }
    }
    let mut grid = DensityGrid {
        file: String::new(),
        grid: name.to_string(),
        voxel_size,
        translation,
        index_min: [i32::MAX; 3],
        index_max: [i32::MIN; 3],
        active_voxels: 0,
        half,
        leaf_log2,
        leaves: tree.leaves,
        tiles: tree.tiles,
        reduced: std::sync::Mutex::new(None),
    };
    grid.measure(name)?;
    Ok(grid)
}

/// A transform of a scale and a translation (index (i, j, k)'s centre at (i, j, k) × scale +
/// translation), or a refusal of any other.
fn read_transform(r: &mut Bytes<'_>, name: &str) -> Read<([f64; 3], [f64; 3])> {
    let map = r.string("the transform's type")?;
    let what = "the transform";
    let (scale, translation) = match map.as_str() {
        "UniformScaleMap" | "ScaleMap" => {
            let v = r.f64s::<15>(what)?;
            ([v[0], v[1], v[2]], [0.0; 3])
        }
        "UniformScaleTranslateMap" | "ScaleTranslateMap" => {
            let v = r.f64s::<18>(what)?;
            ([v[3], v[4], v[5]], [v[0], v[1], v[2]])
        }
        "TranslationMap" => ([1.0; 3], r.f64s::<3>(what)?),
        "AffineMap" | "UnitaryMap" => {
            let m = r.f64s::<16>(what)?;
            let diagonal = [m[0], m[5], m[10]];
            let largest = diagonal.iter().fold(0.0f64, |a, d| a.max(d.abs()));
            let off = [m[1], m[2], m[4], m[6], m[8], m[9], m[3], m[7], m[11]];
            if off.iter().any(|o| o.abs() > 1e-9 * largest) || m[15] != 1.0 {
                return Err(Problem {
                    problem: format!(
                        "grid {name:?}'s transform rotates, shears or projects ({map} with rows \
                         {:?})",
                        m.chunks(4).collect::<Vec<_>>()
                    ),
                    allowed: "a transform of a scale and a translation (resample the grid \
                              axis-aligned)",
                });
            }
            (diagonal, [m[12], m[13], m[14]])
        }
        other => {
            return Err(Problem {
                problem: format!("grid {name:?} has a {other} transform"),
                allowed: "a transform of a scale and a translation",
            })
        }
    };
    if scale.iter().any(|s| !(s.is_finite() && *s > 0.0))
        || translation.iter().any(|t| !t.is_finite())
    {
        return Err(Problem {
            problem: format!(
                "grid {name:?}'s transform scales by {scale:?} and moves by {translation:?}"
            ),
            allowed: "positive, finite voxel sizes and a finite translation",
        });
    }
    Ok((scale, translation))
}

/// The nodes read so far.
struct Tree {
    /// log2 of each level's side, the root's children first, the leaves last.
    dims: Vec<u32>,
    storage: Storage,
    leaves: Vec<Leaf>,
    tiles: Vec<Tile>,
    leaf_voxels: u64,
}

impl Tree {
    fn tile(&mut self, origin: [i32; 3], side: i64, value: f32) -> Read<()> {
        if side > MAX_SIDE {
            return Err(Problem {
                problem: format!("an active tile of {side}³ voxels at {origin:?}"),
                allowed: "grids within 2²⁰ voxels a side",
            });
        }
        self.tiles.push(Tile {
            origin,
            side: side as i32,
            value,
        });
        Ok(())
    }

    /// An internal node's masks, tile values and children, recursively (the leaves' values
    /// come later, after the whole topology).
    fn internal_topology(&mut self, r: &mut Bytes<'_>, level: usize, origin: [i32; 3]) -> Read<()> {
        let log2 = self.dims[level];
        let bits = 1usize << (3 * log2);
        let children = r.mask(bits, "an internal node's child mask")?;
        let active = r.mask(bits, "an internal node's value mask")?;
        let values = read_values(r, bits, &active, self.storage)?;
        let child_log2: u32 = self.dims[level + 1..].iter().sum();
        let leaf_child = level + 2 == self.dims.len();
        let side = 1i32 << log2;
        for (n, &value) in values.iter().enumerate() {
            let offset = [
                (n >> (2 * log2)) as i32,
                ((n >> log2) as i32) & (side - 1),
                (n as i32) & (side - 1),
            ];
            let child_origin: [i32; 3] =
                std::array::from_fn(|a| origin[a].wrapping_add(offset[a] << child_log2));
            if is_on(&children, n) {
                if leaf_child {
                    self.leaf_voxels += 1 << (3 * child_log2);
                    if self.leaf_voxels > MAX_LEAF_VOXELS {
                        return Err(Problem {
                            problem: format!(
                                "the grid's leaves hold more than {MAX_LEAF_VOXELS} voxels"
                            ),
                            allowed: "grids of at most 2³⁰ voxels in leaves (4 GiB of floats)",
                        });
                    }
                    // A leaf's topology is its value mask; the mask comes again with its
                    // values.
                    let active = r.mask(1 << (3 * child_log2), "a leaf's value mask")?;
                    self.leaves.push(Leaf {
                        origin: child_origin,
                        active,
                        values: Vec::new(),
                    });
                } else {
                    self.internal_topology(r, level + 1, child_origin)?;
                }
            } else if is_on(&active, n) {
                self.tile(child_origin, 1 << child_log2, value)?;
            }
        }
        Ok(())
    }
}

/// One node's `count` values (`readCompressedValues`): the block's flag, its inactive values and
/// selection mask where it has them, then the values, only the active ones where the grid
/// mask-compresses, zip- or blosc-compressed where it does.
fn read_values(
    r: &mut Bytes<'_>,
    count: usize,
    active: &[u64],
    storage: Storage,
) -> Read<Vec<f32>> {
    let masked = storage.compression & COMPRESS_ACTIVE_MASK != 0;
    let flag = r.u8("a value block's flag")?;
    if flag > NO_MASK_AND_ALL_VALS {
        return Err(corrupt(format!(
            "a value block with the flag {flag} (0 to 6 are defined)"
        )));
    }
    let background = storage.background;
    let mut inactive = [
        if flag == NO_MASK_OR_INACTIVE_VALS {
            background
        } else {
            -background
        },
        background,
    ];
    if matches!(
        flag,
        NO_MASK_AND_ONE_INACTIVE_VAL | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS
    ) {
        inactive[0] = r.f32("an inactive value")?;
        if flag == MASK_AND_TWO_INACTIVE_VALS {
            inactive[1] = r.f32("an inactive value")?;
        }
    }
    let selection = if matches!(
        flag,
        MASK_AND_NO_INACTIVE_VALS | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS
    ) {
        Some(r.mask(count, "a selection mask")?)
    } else {
        None
    };
    let stored = if masked && flag != NO_MASK_AND_ALL_VALS {
        count_on(active)
    } else {
        count
    };
    let values = read_data(r, stored, storage)?;
    if stored == count {
        return Ok(values);
    }
    let mut stored_values = values.into_iter();
    Ok((0..count)
        .map(|n| {
            if is_on(active, n) {
                stored_values.next().unwrap_or(0.0)
            } else {
                let selected = selection.as_ref().is_some_and(|s| is_on(s, n));
                inactive[usize::from(selected)]
            }
        })
        .collect())
}

/// `count` floats (or halves), raw or in a zip or blosc chunk (an int64 size first, ≤ 0 for
/// bytes stored as they are).
fn read_data(r: &mut Bytes<'_>, count: usize, storage: Storage) -> Read<Vec<f32>> {
    let size = if storage.half { 2 } else { 4 };
    if storage.half && count == 0 {
        // OpenVDB's HalfWriter writes nothing at all for no values (not even a chunk's size).
        return Ok(Vec::new());
    }
    let expected = count * size;
    let raw: std::borrow::Cow<'_, [u8]> =
        if storage.compression & (COMPRESS_BLOSC | COMPRESS_ZIP) != 0 {
            let chunk = r.i64("a compressed chunk's size")?;
            if chunk <= 0 {
                let stored = chunk.unsigned_abs() as usize;
                if stored != expected {
                    return Err(corrupt(format!(
                        "a chunk of {stored} bytes where {expected} were expected"
                    )));
                }
                r.take(stored, "a chunk's values")?.into()
            } else {
                let data = r.take(chunk as usize, "a compressed chunk")?;
                if storage.compression & COMPRESS_BLOSC != 0 {
                    blosc::decode(data, expected).map_err(corrupt)?.into()
                } else {
                    let mut out = vec![0u8; expected];
                    blosc::inflate(data, &mut out).map_err(corrupt)?;
                    out.into()
                }
            }
        } else {
            r.take(expected, "a node's values")?.into()
        };
    Ok(if storage.half {
        raw.chunks_exact(2)
            .map(|h| half::f16::from_le_bytes([h[0], h[1]]).to_f32())
            .collect()
    } else {
        raw.chunks_exact(4)
            .map(|f| f32::from_le_bytes([f[0], f[1], f[2], f[3]]))
            .collect()
    })
}

impl DensityGrid {
    /// The active box and count, or a refusal of a grid with nothing active or too large a box.
    fn measure(&mut self, name: &str) -> Read<()> {
        let (mut low, mut high, mut count) = ([i32::MAX; 3], [i32::MIN; 3], 0u64);
        for (at, _) in self.leaf_voxels() {
            count += 1;
            for a in 0..3 {
                low[a] = low[a].min(at[a]);
                high[a] = high[a].max(at[a]);
            }
        }
        for tile in &self.tiles {
            count += (tile.side as u64).pow(3);
            for a in 0..3 {
                low[a] = low[a].min(tile.origin[a]);
                high[a] = high[a].max(tile.origin[a].saturating_add(tile.side - 1));
            }
        }
        if count == 0 {
            return Err(Problem {
                problem: format!("grid {name:?} has no active voxels"),
                allowed: "a grid with a cloud in it",
            });
        }
        let largest = (0..3)
            .map(|a| i64::from(high[a]) - i64::from(low[a]) + 1)
            .max();
        if largest.unwrap_or(0) > MAX_SIDE {
            return Err(Problem {
                problem: format!(
                    "grid {name:?}'s active voxels span {low:?} to {high:?}, more than 2²⁰ \
                     voxels a side"
                ),
                allowed: "grids within 2²⁰ voxels a side",
            });
        }
        (self.index_min, self.index_max, self.active_voxels) = (low, high, count);
        Ok(())
    }

    /// The leaves' active voxels: index and value, leaf by leaf, each leaf's in its mask's
    /// order (the set bits of each word of the mask).
    fn leaf_voxels(&self) -> impl Iterator<Item = ([i32; 3], f32)> + '_ {
        let side = 1i32 << self.leaf_log2;
        self.leaves.iter().flat_map(move |leaf| {
            leaf.active
                .iter()
                .enumerate()
                .flat_map(move |(word, &bits)| {
                    std::iter::successors((bits != 0).then_some(bits), |b| {
                        let rest = b & (b - 1);
                        (rest != 0).then_some(rest)
                    })
                    .map(move |b| {
                        let n = word * 64 + b.trailing_zeros() as usize;
                        (self.leaf_voxel(leaf, n, side), leaf.values[n])
                    })
                })
        })
    }
}

/// Whether `bytes` start as an OpenVDB file does.
pub fn is_vdb(bytes: &[u8]) -> bool {
    bytes.len() >= 8 && i64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) == MAGIC
}

#[cfg(test)]
mod tests;
