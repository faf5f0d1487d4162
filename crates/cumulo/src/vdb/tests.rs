//! The reader against OpenVDB: files written by OpenVDB 10 (tools/vdb_test_files.py), each
//! compared with the active voxels OpenVDB itself reads back from it (the `.voxels` dumps).

use super::*;

macro_rules! test_file {
    ($name:literal) => {
        include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/vdb/", $name))
    };
}

const SPHERE: &[u8] = test_file!("sphere.vdb");

/// OpenVDB's dump: (index, value) of every active voxel, sorted.
fn dumped(bytes: &[u8]) -> Vec<([i32; 3], f32)> {
    bytes
        .chunks_exact(16)
        .map(|r| {
            let word = |i: usize| r[4 * i..4 * i + 4].try_into().expect("4 bytes");
            let index = [0, 1, 2].map(|i| i32::from_le_bytes(word(i)));
            (index, f32::from_le_bytes(word(3)))
        })
        .collect()
}

fn active(grid: &DensityGrid) -> Vec<([i32; 3], f32)> {
    let mut voxels = Vec::new();
    grid.for_each_active(|at, value| voxels.push((at, value)));
    voxels.sort_by_key(|&(at, _)| at);
    voxels
}

fn read(name: &str, bytes: &[u8]) -> DensityGrid {
    DensityGrid::read(name, bytes, "density").unwrap_or_else(|e| panic!("{e}"))
}

/// The same voxels and the same values, bit for bit.
fn assert_exact(grid: &DensityGrid, dump: &[u8]) {
    let (ours, theirs) = (active(grid), dumped(dump));
    assert_eq!(ours.len(), theirs.len(), "{}: active voxels", grid.file);
    assert_eq!(grid.active_voxels, theirs.len() as u64);
    for (a, b) in ours.iter().zip(&theirs) {
        assert_eq!(a.0, b.0, "{}: voxel index", grid.file);
        assert_eq!(
            a.1.to_bits(),
            b.1.to_bits(),
            "{}: value at {:?}",
            grid.file,
            a.0
        );
    }
}

#[test]
fn every_compression_reads_the_voxels_openvdb_reads() {
    let dump = test_file!("sphere.voxels");
    let files: [(&str, &[u8]); 4] = [
        ("sphere.vdb (blosc + active mask)", SPHERE),
        ("sphere-zip.vdb", test_file!("sphere-zip.vdb")),
        ("sphere-none.vdb", test_file!("sphere-none.vdb")),
        ("sphere-mask.vdb", test_file!("sphere-mask.vdb")),
    ];
    for (name, bytes) in files {
        let grid = read(name, bytes);
        assert_exact(&grid, dump);
        assert_eq!(grid.voxel_size, [0.1; 3], "{name}");
        assert_eq!(grid.translation, [0.0; 3], "{name}");
        assert_eq!(
            (grid.index_min, grid.index_max),
            ([0; 3], [23; 3]),
            "{name}"
        );
        assert!(!grid.half);
    }
    let half = read("sphere-half.vdb", test_file!("sphere-half.vdb"));
    assert!(half.half);
    assert_exact(&half, test_file!("sphere-half.voxels"));
}

#[test]
fn a_torus_a_noise_cloud_tiles_and_a_second_grid_read_as_openvdb_reads_them() {
    let torus = read("torus.vdb", test_file!("torus.vdb"));
    assert_exact(&torus, test_file!("torus.voxels"));
    // OpenVDB stores the transform's matrix as it composed it (0.05 reads 0.04999999999999999).
    let near = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
    assert!(near(torus.voxel_size, [0.05; 3]), "{:?}", torus.voxel_size);
    assert!(
        near(torus.translation, [0.3, 1.5, -0.2]),
        "{:?}",
        torus.translation
    );
    assert!(
        torus.index_min.iter().all(|&i| i < 0),
        "{:?}",
        torus.index_min
    );

    // Its voxels span several leaves and internal nodes, at negative indices.
    let noise = read("noise.vdb", test_file!("noise.vdb"));
    assert_exact(&noise, test_file!("noise.voxels"));
    assert!(noise.leaves.len() > 8, "{} leaves", noise.leaves.len());
    let (low, high) = (noise.index_min, noise.index_max);
    assert!(
        low[0] < 0 && high[0] >= 0 && low[1] < 128 && high[1] >= 128,
        "{low:?} to {high:?}"
    );

    let two = read("two-grids.vdb", test_file!("two-grids.vdb"));
    assert_exact(&two, test_file!("two-grids.voxels"));

    // A 16³ block OpenVDB keeps as eight active tiles of an internal node, beside three
    // voxels in leaves: the tiles read as their voxels, the filter counts them whole.
    let tiles = read("tiles.vdb", test_file!("tiles.vdb"));
    assert_eq!((tiles.tiles.len(), tiles.leaves.len()), (8, 3));
    assert_exact(&tiles, test_file!("tiles.voxels"));
    let cells = tiles.dims();
    let integral: f64 = tiles.box_filter(cells).iter().map(|&v| f64::from(v)).sum();
    assert!(
        (integral - (4096.0 * 0.5 + 0.25 + 1.0 + 0.75)).abs() < 1e-6,
        "{integral}"
    );
}

/// The box filter's definition, voxel by voxel: each cell the sum over the voxels of value
/// times the share of the cell's volume the voxel covers.
fn filtered_by_definition(grid: &DensityGrid, cells: [u32; 3]) -> Vec<f64> {
    let dims = grid.dims();
    let width: [f64; 3] = std::array::from_fn(|a| f64::from(dims[a]) / f64::from(cells[a]));
    let overlap = |a: usize, voxel: i32, cell: usize| {
        let v0 = f64::from(voxel - grid.index_min[a]);
        let c0 = cell as f64 * width[a];
        ((v0 + 1.0).min(c0 + width[a]) - v0.max(c0)).max(0.0) / width[a]
    };
    let mut out = vec![0.0; (cells[0] * cells[1] * cells[2]) as usize];
    let voxels = active(grid);
    for z in 0..cells[2] as usize {
        for y in 0..cells[1] as usize {
            for x in 0..cells[0] as usize {
                let cell = x + cells[0] as usize * (y + cells[1] as usize * z);
                for &(at, value) in &voxels {
                    let share = overlap(0, at[0], x) * overlap(1, at[1], y) * overlap(2, at[2], z);
                    out[cell] += f64::from(value) * share;
                }
            }
        }
    }
    out
}

#[test]
fn the_reduction_is_a_box_filter_of_the_density() {
    let grid = read("torus.vdb", test_file!("torus.vdb"));
    let dims = grid.dims();
    // At the grid's own size, the cells are the voxels.
    let same = grid.box_filter(dims);
    let mut dense = vec![0.0f32; same.len()];
    for (at, value) in active(&grid) {
        let i: [usize; 3] = std::array::from_fn(|a| (at[a] - grid.index_min[a]) as usize);
        dense[i[0] + dims[0] as usize * (i[1] + dims[1] as usize * i[2])] = value;
    }
    assert_eq!(same, dense);
    // Halved, and to sizes that share no factor with the grid's, against the definition; the
    // integral (cells times their volume) is the grid's either way.
    let total: f64 = active(&grid).iter().map(|&(_, v)| f64::from(v)).sum();
    for cells in [dims.map(|d| d / 2), [7, 5, 9], [64, 20, 3]] {
        let ours = grid.box_filter(cells);
        let definition = filtered_by_definition(&grid, cells);
        let worst = ours
            .iter()
            .zip(&definition)
            .map(|(&a, &b)| (f64::from(a) - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-5, "{cells:?}: off the definition by {worst}");
        let volume: f64 = (0..3)
            .map(|a| f64::from(dims[a]) / f64::from(cells[a]))
            .product();
        let integral: f64 = ours.iter().map(|&v| f64::from(v) * volume).sum();
        assert!(
            (integral / total - 1.0).abs() < 1e-5,
            "{cells:?}: {integral} vs {total}"
        );
    }
}

fn refusal(name: &str, bytes: &[u8], grid: &str) -> String {
    let error = DensityGrid::read(name, bytes, grid).expect_err("refused");
    let message = error.to_string();
    assert!(message.contains(name), "{message}");
    assert!(message.contains("allowed:"), "{message}");
    message
}

#[test]
fn bad_files_are_refused_by_name_and_reason() {
    let not_vdb = refusal("notes.txt", b"x,y,z,radius\n0,0,0,1\n", "density");
    assert!(not_vdb.contains("not an OpenVDB file"), "{not_vdb}");
    let missing = refusal("sphere.vdb", SPHERE, "smoke");
    assert!(
        missing.contains("no grid \"smoke\"") && missing.contains("\"density\" (Tree_float_5_4_3)"),
        "{missing}"
    );
    let two = test_file!("two-grids.vdb");
    let vectors = refusal("two-grids.vdb", two, "v");
    assert!(
        vectors.contains("a grid of vectors (Tree_vec3s_5_4_3)"),
        "{vectors}"
    );
    let nan = refusal("neg-nan.vdb", test_file!("neg-nan.vdb"), "density");
    // OpenVDB's dump holds 600 voxels: those below 0 or NaN are refused, counted.
    let bad = dumped(test_file!("neg-nan.voxels"))
        .iter()
        .filter(|(_, v)| v.is_nan() || *v < 0.0)
        .count();
    assert!(
        bad > 0
            && nan.contains(&format!(
                "has {bad} active voxels that are negative or not finite"
            )),
        "{nan}"
    );
    let level_set = refusal("level-set.vdb", test_file!("level-set.vdb"), "density");
    assert!(level_set.contains("a level set"), "{level_set}");
    let rotated = refusal("rotated.vdb", test_file!("rotated.vdb"), "density");
    assert!(rotated.contains("rotates"), "{rotated}");
}

#[test]
fn a_truncated_or_damaged_file_is_refused_without_a_panic() {
    // Cut anywhere: refused, naming the file, and never read past its end.
    for length in (0..SPHERE.len()).step_by(97).chain([SPHERE.len() - 1]) {
        let message = refusal("cut.vdb", &SPHERE[..length], "density");
        assert!(
            message.contains("truncated") || message.contains("not an OpenVDB file"),
            "{length} bytes: {message}"
        );
    }
    // Bytes flipped anywhere after the header: refused or read, never a panic.
    for at in (200..SPHERE.len()).step_by(331) {
        let mut damaged = SPHERE.to_vec();
        damaged[at] ^= 0x5a;
        let _ = DensityGrid::read("damaged.vdb", &damaged, "density");
    }
}

#[test]
fn an_absurd_size_is_refused_before_anything_is_allocated() {
    // The root's child count, set to 2³¹ - 1 in a real file.
    let grid = read("sphere.vdb", SPHERE);
    assert_eq!(grid.leaves.len(), 27);
    let count = 1u32.to_le_bytes();
    let background = 0f32.to_le_bytes();
    // The root's background, tile count 0 and child count 1, in that order.
    let root: Vec<u8> = [background, 0u32.to_le_bytes(), count].concat();
    let at = SPHERE
        .windows(root.len())
        .position(|w| w == root.as_slice())
        .expect("the root's counts");
    let mut absurd = SPHERE.to_vec();
    absurd[at + 8..at + 12].copy_from_slice(&i32::MAX.to_le_bytes());
    let message = refusal("absurd.vdb", &absurd, "density");
    assert!(message.contains("2147483647 children"), "{message}");
}
