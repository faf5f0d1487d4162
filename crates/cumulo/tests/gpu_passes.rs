//! Each GPU pass against its CPU port in `cumulo::reference`, on small inputs, on the GPU the
//! suite runs on (lavapipe on a machine without one). Every test also fails on any wgpu
//! validation error.

mod common;

use common::{assert_no_wgpu_errors, gpu, iou, read_volume_levels, render, renderer};
use cumulo::noise::NoiseVolume;
use cumulo::reference::LightVolumeLevel;
use cumulo::reference::{self, ReferenceFrame, VolumeLevel};
use cumulo::uniforms::FrameUniforms;
use cumulo::{Camera, PerformanceSettings, Renderer, Settings};

/// A small cloud: 24 billboards of radius 2 to 4 within ±3 in a ±10, 32³ volume of 4 mip levels,
/// a 128² light map, a side-lit sun.
/// How near the reference the blended estimate of `photon_estimates_converge_over_frames_and_
/// restart_on_a_change` must be, as a share of the first frame's error: measured on lavapipe
/// 0.71 (0.781/255 against 1.106/255; 0.55 with the sums of the day before, the first frame's
/// error being one draw of its noise), plus 0.14. A batch replacing the estimate reads 1.66;
/// the blend's steady state in theory, about 0.67.
const BLENDED_NOISE: f64 = 0.85;

fn small_cloud() -> Settings {
    let mut settings = Settings::default();
    settings.volume.bounds_min = [-10.0; 3];
    settings.volume.bounds_max = [10.0; 3];
    settings.volume.mip_levels = 4;
    settings.billboards.offset_min = [-3.0; 3];
    settings.billboards.offset_max = [3.0; 3];
    settings.billboards.count = 24;
    settings.billboards.seed = 11;
    settings.billboards.radius_min = 2.0;
    settings.billboards.radius_max = 4.0;
    settings.volume.resolution = 32;
    settings.volume.light_map_resolution = 128;
    settings.sun.position = [10.0, 18.0, -12.0];
    settings.sun.visible = false;
    settings.camera.position = [8.0, 2.0, 3.0];
    // The frames here are tiny: use the light and fog volumes anyway, to test them.
    settings.performance.automatic = false;
    settings
}

fn voxelized_on_gpu(
    settings: &Settings,
) -> (cumulo::headless::GpuContext, Renderer, Vec<VolumeLevel>) {
    let gpu = gpu();
    let mut renderer = Renderer::new(
        &gpu.device,
        &gpu.queue,
        wgpu::TextureFormat::Rgba8Unorm,
        settings,
    )
    .expect("renderer");
    render(&gpu, &mut renderer, settings, 64, 36, 0.0);
    let levels = read_volume_levels(&gpu, &renderer);
    assert_no_wgpu_errors(&gpu);
    (gpu, renderer, levels)
}

fn flags(level: &VolumeLevel, channel: usize) -> Vec<bool> {
    level
        .texels
        .chunks_exact(4)
        .map(|t| t[channel] > 0)
        .collect()
}

/// The GPU's "inside" and "lit" voxel sets match the CPU's. Discretisation allows no exact
/// match: a voxel is decided by where a chord sample or a position-map point falls, and the
/// GPU's rasterizer, its interpolated positions and the position map's 16-bit floats move
/// points lying within a hair of a voxel face to the neighbour. Only such boundary voxels
/// may differ, so we require IoU >= 0.98 for the body and >= 0.95 for the lit shell (a thin
/// set, where each boundary voxel weighs more). Measured on lavapipe: 1.000 and 0.999.
#[test]
fn voxelization_matches_cpu_reference() {
    let settings = small_cloud();
    let (_gpu, _renderer, levels) = voxelized_on_gpu(&settings);
    let cpu = reference::voxelize(&settings);
    let inside_iou = iou(&flags(&levels[0], 1), &flags(&cpu, 1));
    let lit_iou = iou(&flags(&levels[0], 0), &flags(&cpu, 0));
    let inside_count = flags(&cpu, 1).iter().filter(|f| **f).count();
    let lit_count = flags(&cpu, 0).iter().filter(|f| **f).count();
    eprintln!("inside: IoU {inside_iou:.4} over {inside_count} voxels; lit: IoU {lit_iou:.4} over {lit_count} voxels");
    assert!(
        inside_count > 500 && lit_count > 100,
        "the test cloud is too small to mean much"
    );
    assert!(inside_iou >= 0.98, "inside IoU {inside_iou}");
    assert!(lit_iou >= 0.95, "lit IoU {lit_iou}");
}

/// Level 0's body channel (inside, not lit) is exactly the CPU's, and every further mip level
/// equals the box filter of the GPU's own level above, to one 8-bit step; with the reference's
/// 4 levels and with the full chain.
#[test]
fn mip_chain_matches_cpu_box_filter_level_by_level() {
    for mip_levels in [4, 6] {
        let mut settings = small_cloud();
        settings.volume.mip_levels = mip_levels;
        check_mip_chain(&settings);
    }
}

fn check_mip_chain(settings: &Settings) {
    let (_gpu, _renderer, levels) = voxelized_on_gpu(settings);
    let cpu = reference::mip_chain(&levels[0], settings.volume.mip_levels);
    assert_eq!(levels.len(), settings.volume.mip_levels as usize);
    assert_eq!(cpu.len(), levels.len());
    let body = flags(&levels[0], 2).iter().filter(|f| **f).count();
    assert!(body > 100, "level 0 marks only {body} body voxels");
    for (mip, (gpu_level, cpu_level)) in levels.iter().zip(&cpu).enumerate() {
        assert_eq!(gpu_level.dim, cpu_level.dim);
        let worst = gpu_level
            .texels
            .iter()
            .zip(&cpu_level.texels)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap_or(0);
        assert!(worst <= 1, "mip {mip}: largest difference {worst}/255");
        let lit: u32 = gpu_level
            .texels
            .chunks_exact(4)
            .map(|t| u32::from(t[0]))
            .sum();
        assert!(lit > 0, "mip {mip} lost the lit shell");
    }
}

/// `small_cloud`'s billboards, those on the −x side at a density of 0.35 (a sphere list's
/// `density`), the rest at the cloud's own.
fn thin_on_one_side() -> Settings {
    let mut settings = small_cloud();
    settings.billboards.extra = cumulo::scene::billboards(&settings)
        .into_iter()
        .map(|mut b| {
            if b.offset[0] < 0.0 {
                b.density = 0.35;
            }
            b
        })
        .collect();
    settings.billboards.count = 0;
    settings
}

/// A sphere's density is its voxels' density byte (alpha; the densest sphere's where they
/// overlap, the inside bits green as before), the body byte of those not lit, and a share of
/// its billboard's opacity, as the CPU port has them: level 0 of the GPU's volume holds the
/// CPU's bytes, 89 (0.35 of 255) and 255 both present, at all but the voxels a boundary moves
/// (at least 98% of the inside voxels the same byte; measured on lavapipe: see the printed
/// line); the shading matches the CPU's at sampled pixels as
/// `combined_shading_matches_cpu_at_sampled_pixels` does; and the thin spheres draw the cloud
/// fainter than at full density (the mean difference from the sky over the cloud's pixels
/// lower by at least a tenth).
#[test]
fn a_spheres_density_is_its_voxels_density_byte_and_a_share_of_its_opacity() {
    let settings = thin_on_one_side();
    let (gpu, mut renderer, levels) = voxelized_on_gpu(&settings);
    let cpu = reference::voxelize(&settings);
    let (mut inside, mut same, mut thin, mut full) = (0usize, 0usize, 0usize, 0usize);
    for (g, c) in levels[0]
        .texels
        .chunks_exact(4)
        .zip(cpu.texels.chunks_exact(4))
    {
        if g[1] > 0 && c[1] > 0 {
            inside += 1;
            same += usize::from(g[3] == c[3] && g[1] == 255);
            thin += usize::from(g[3] == 89);
            full += usize::from(g[3] == 255);
        }
    }
    let share = same as f64 / inside as f64;
    eprintln!(
        "density bytes: {same} of {inside} the CPU's ({share:.4}); {thin} at 89, {full} at 255"
    );
    assert!(
        thin > 300 && full > 300,
        "{thin} thin and {full} full voxels"
    );
    assert!(share >= 0.98, "{share} of the density bytes are the CPU's");
    let body_of_thin = levels[0]
        .texels
        .chunks_exact(4)
        .filter(|t| t[1] == 89 && t[0] == 0)
        .all(|t| t[2] == 89);
    assert!(
        body_of_thin,
        "a thin voxel's body byte is not its density byte"
    );

    compare_pixels(&settings, 96, 54, 0.0).assert_close("spheres of their own density");

    let sky = [51u8, 77, 128];
    let from_sky = |pixels: &[u8]| {
        let (mut total, mut count) = (0.0f64, 0usize);
        for p in pixels.chunks_exact(4) {
            let d: u32 = (0..3).map(|c| u32::from(p[c].abs_diff(sky[c]))).sum();
            if d > 0 {
                total += f64::from(d);
                count += 1;
            }
        }
        total / count.max(1) as f64
    };
    let thin_frame = from_sky(&render(&gpu, &mut renderer, &settings, 96, 54, 0.0));
    let (full_gpu, mut full_renderer, _) = voxelized_on_gpu(&small_cloud());
    let full_frame = from_sky(&render(
        &full_gpu,
        &mut full_renderer,
        &small_cloud(),
        96,
        54,
        0.0,
    ));
    eprintln!("from the sky: {thin_frame:.2} thin, {full_frame:.2} at full density");
    assert!(
        thin_frame < 0.9 * full_frame,
        "{thin_frame} against {full_frame}"
    );
    assert_no_wgpu_errors(&gpu);
}

/// In physical lighting a sphere's density scales its extinction: two spheres apart, one at
/// 0.35 and one at the cloud's own. The mean σt of the extinction grid's points within half a
/// radius of each centre keeps their ratio: with the noise off (the body all there is) 0.35
/// within 0.02, the dense sphere's core the full `physical.extinction` within 2%; with the
/// noise's erosion on, the thin sphere is thinner, not eaten away (the density scales σt after
/// the erosion; the erosion cuts where the body is thin, at the edges): 0.35 within 0.05
/// (measured on lavapipe: 0.349 both ways, the cores' σt 1.394 and 3.995 with the noise; the
/// density put in the body before the erosion instead reads 0.025: the erosion eats the thin
/// core).
#[test]
fn a_spheres_density_scales_its_physical_extinction() {
    let gpu = gpu();
    for noise in [false, true] {
        let mut settings = small_cloud();
        settings.lighting = cumulo::Lighting::Physical;
        settings.noise.enabled = noise;
        settings.billboards.count = 0;
        let sphere = |x: f32, density: f32| cumulo::settings::Billboard {
            offset: [x, 0.0, 0.0],
            radius: 3.0,
            density,
        };
        settings.billboards.extra = vec![sphere(-4.5, 0.35), sphere(4.5, 1.0)];
        let mut renderer = renderer(&gpu, &settings);
        render(&gpu, &mut renderer, &settings, 64, 36, 0.0);
        let grid = renderer.density_texture().expect("physical grid");
        let dim = grid.width();
        let values = common::read_f16_texture(&gpu, grid);
        assert_no_wgpu_errors(&gpu);
        let (low, high) = (
            glam::Vec3::from(settings.volume.bounds_min),
            glam::Vec3::from(settings.volume.bounds_max),
        );
        let radius = 3.0 * settings.volume.fluffiness;
        let core = |x: f32| {
            let centre = glam::Vec3::new(x, 0.0, 0.0);
            let (mut sum, mut count) = (0.0f64, 0usize);
            for (i, v) in values.iter().enumerate() {
                let i = i as u32;
                let point = glam::UVec3::new(i % dim, (i / dim) % dim, i / (dim * dim));
                let world = low + (point.as_vec3() + 0.5) / dim as f32 * (high - low);
                if world.distance(centre) < 0.5 * radius {
                    sum += f64::from(*v);
                    count += 1;
                }
            }
            assert!(count > 20, "{count} grid points in the core at {x}");
            sum / count as f64
        };
        let (thin, full) = (core(-4.5), core(4.5));
        let ratio = thin / full;
        eprintln!("noise {noise}: physical cores {thin:.4} thin, {full:.4} full, ratio {ratio:.4}");
        let margin = if noise { 0.05 } else { 0.02 };
        assert!(
            (ratio - 0.35).abs() <= margin,
            "noise {noise}: ratio {ratio}"
        );
        if !noise {
            let extinction = f64::from(settings.physical.extinction);
            assert!(
                (full / extinction - 1.0).abs() <= 0.02,
                "{full} against {extinction}"
            );
        }
    }
}

/// Whether the optimised frame of `settings` sums the octaves in a fog volume.
fn fog_volume_in_use(settings: &Settings) -> bool {
    let mut optimised = settings.clone();
    optimised.performance = PerformanceSettings::default();
    cumulo::passes::fog_volume::resolution(&optimised).is_some()
}

/// How a GPU frame differs from the CPU's shading over the pixels the cloud covers.
struct PixelComparison {
    /// Pixels compared (those where either image is not plain sky).
    count: usize,
    /// Mean absolute channel difference, in steps of 1/255.
    mean: f64,
    /// Largest channel difference.
    worst: u8,
    /// Fraction of compared pixels with a channel more than 3 steps off.
    over_three_steps: f64,
}

impl PixelComparison {
    /// The agreement every shading test requires (see the tests for why).
    fn assert_close(&self, what: &str) {
        eprintln!(
            "{what}: {} pixels, mean |diff| {:.3}/255, worst {}/255, {:.2}% over 3/255",
            self.count,
            self.mean,
            self.worst,
            self.over_three_steps * 100.0
        );
        assert!(
            self.count > 100,
            "{what}: the cloud covers too few sampled pixels"
        );
        assert!(
            self.mean <= 1.0,
            "{what}: mean difference {}/255",
            self.mean
        );
        assert!(
            self.worst <= 8,
            "{what}: worst difference {}/255",
            self.worst
        );
        assert!(
            self.over_three_steps <= 0.03,
            "{what}: {:.2}% of pixels more than 3/255 off",
            self.over_three_steps * 100.0
        );
    }
}

/// Compares the GPU frame with the CPU's shading at every other pixel the cloud covers, in
/// the first implementation and in the optimised frame (light volume, front to back with early
/// termination; the CPU port follows the same `performance` settings); returns the optimised.
fn compare_pixels(settings: &Settings, width: u32, height: u32, time: f32) -> PixelComparison {
    let mut first = settings.clone();
    first.performance = PerformanceSettings::first_implementation();
    compare_pixels_as_set(&first, width, height, time).assert_close("first implementation");
    let mut every_optimisation = settings.clone();
    every_optimisation.performance.early_termination = true;
    compare_pixels_as_set(&every_optimisation, width, height, time)
        .assert_close("front to back with early termination");
    let mut optimised = settings.clone();
    optimised.performance = PerformanceSettings {
        automatic: false,
        ..PerformanceSettings::default()
    };
    compare_pixels_as_set(&optimised, width, height, time)
}

/// [`compare_pixels`] for the `performance` settings as they are.
fn compare_pixels_as_set(
    settings: &Settings,
    width: u32,
    height: u32,
    time: f32,
) -> PixelComparison {
    let (gpu, mut renderer, _) = voxelized_on_gpu(settings);
    let pixels = render(&gpu, &mut renderer, settings, width, height, time);
    let levels = read_volume_levels(&gpu, &renderer);
    assert_no_wgpu_errors(&gpu);
    let frame = ReferenceFrame::new(
        settings,
        &levels,
        renderer.noise().expect("one cloud"),
        width,
        height,
        time,
    );
    let sky = [51u8, 77, 128];
    let (mut total, mut worst, mut count, mut over) = (0.0, 0u8, 0usize, 0usize);
    for y in (0..height).step_by(2) {
        for x in (0..width).step_by(2) {
            let i = ((y * width + x) * 4) as usize;
            let gpu_rgb = [pixels[i], pixels[i + 1], pixels[i + 2]];
            let cpu_rgb = frame.pixel(x, y);
            if cpu_rgb == sky && gpu_rgb == sky {
                continue;
            }
            count += 1;
            let mut pixel_worst = 0;
            for c in 0..3 {
                let d = gpu_rgb[c].abs_diff(cpu_rgb[c]);
                total += f64::from(d);
                pixel_worst = pixel_worst.max(d);
            }
            worst = worst.max(pixel_worst);
            over += usize::from(pixel_worst > 3);
        }
    }
    PixelComparison {
        count,
        mean: total / (3 * count.max(1)) as f64,
        worst,
        over_three_steps: over as f64 / count.max(1) as f64,
    }
}

/// The cone trace (noise off: rgba = acc) at sampled pixels, shaded on the CPU from the
/// GPU's own volume so this checks the trace and the blending alone. Tolerance: texture
/// filtering on GPUs uses reduced-precision weights and blending rounds to 8 bits after every
/// billboard, so a few steps of 255 at some pixels: at most 8, at most 3% of pixels more than
/// 3 steps off, and a mean under one step.
#[test]
fn cone_trace_matches_cpu_at_sampled_pixels() {
    let mut settings = small_cloud();
    settings.noise.enabled = false;
    settings.cone_trace.steps = 20;
    settings.cone_trace.angle = 0.7;
    settings.cone_trace.initial_height = 0.4;
    settings.cone_trace.lod_offset = 0.5;
    settings.cone_trace.down_scaling = 1.3;
    settings.cone_trace.body = 0.3;
    compare_pixels(&settings, 96, 54, 0.0).assert_close("cone trace");
}

/// The fog alone (cone trace off) at sampled pixels, with wind at a non-zero time.
#[test]
fn fog_matches_cpu_at_sampled_pixels() {
    let mut settings = small_cloud();
    settings.cone_trace.enabled = false;
    settings.noise.wind = [0.05, 0.02, -0.03];
    settings.noise.wind_octave_factor = 1.5;
    settings.noise.octaves = 3;
    settings.noise.frequency = 1.6;
    settings.noise.persistence = 0.7;
    assert!(fog_volume_in_use(&settings));
    compare_pixels(&settings, 96, 54, 3.5).assert_close("fog");
}

/// Both together, as the paper draws them.
#[test]
fn combined_shading_matches_cpu_at_sampled_pixels() {
    let mut settings = small_cloud();
    settings.noise.frequency = 1.475;
    assert!(fog_volume_in_use(&settings));
    compare_pixels(&settings, 96, 54, 1.0).assert_close("combined");
}

/// The light-volume pass: the GPU's cone trace from every voxel center equals the CPU's, from
/// the GPU's own volume, within f16 rounding and filtering precision (measured on lavapipe:
/// see the printed line).
#[test]
fn light_volume_matches_cpu_cone_trace_at_voxel_centers() {
    let mut settings = small_cloud();
    settings.cone_trace.steps = 20;
    settings.cone_trace.lod_offset = 0.5;
    settings.cone_trace.body = 31.0 / 255.0;
    let (gpu, renderer, levels) = voxelized_on_gpu(&settings);
    let gpu_values =
        common::read_f16_texture(&gpu, renderer.light_volume_texture().expect("one cloud"));
    let camera = Camera::from(&settings.camera);
    let uniforms = FrameUniforms::new(&settings, &camera, 64.0 / 36.0, 0.0, false);
    let cpu = LightVolumeLevel::trace(&uniforms, &levels);
    assert_eq!(gpu_values.len(), cpu.values.len());
    let (mut worst, mut total) = (0.0f32, 0.0f64);
    for (g, c) in gpu_values.iter().zip(&cpu.values) {
        let d = (g - c).abs();
        worst = worst.max(d);
        total += f64::from(d);
    }
    let mean = total / cpu.values.len() as f64;
    let (lowest, highest) = cpu
        .values
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    eprintln!(
        "light volume: values in [{lowest:.3}, {highest:.3}], mean |diff| {mean:.5}, worst {worst:.4}"
    );
    assert!(
        highest - lowest > 0.5,
        "the traces are flat ({lowest}..{highest})"
    );
    // f16 keeps 11 bits (0.002 at 2.0); lavapipe filters with 8-bit weights.
    assert!(mean < 0.005, "mean difference {mean}");
    assert!(worst < 0.03, "worst difference {worst}");
    assert_no_wgpu_errors(&gpu);
}

/// The fog-volume pass: the GPU's octave sums at every grid point equal the CPU's, within
/// f16 rounding and filtering precision.
#[test]
fn fog_volume_matches_cpu_octave_sums_at_grid_points() {
    let mut settings = small_cloud();
    settings.noise.wind = [0.05, 0.02, -0.03];
    settings.noise.frequency = 1.475;
    let (gpu, renderer, _) = voxelized_on_gpu(&settings);
    let camera = Camera::from(&settings.camera);
    let uniforms = FrameUniforms::new(&settings, &camera, 64.0 / 36.0, 0.0, false);
    let cpu = reference::FogVolumeLevel::sum(&uniforms, renderer.noise().expect("one cloud"))
        .expect("a fog volume");
    let bytes = gpu.read_texture(renderer.fog_volume_texture().expect("one cloud"), 0);
    let gpu_values: Vec<f32> = bytes
        .chunks_exact(2)
        .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
        .collect();
    assert_eq!(
        gpu_values.len(),
        cpu.values.len() * 4,
        "grid of {}³",
        cpu.dim
    );
    let (mut worst, mut total) = (0.0f32, 0.0f64);
    for (g, c) in gpu_values.chunks_exact(4).zip(&cpu.values) {
        for channel in 0..4 {
            let d = (g[channel] - c[channel]).abs();
            worst = worst.max(d);
            total += f64::from(d);
        }
    }
    let mean = total / (cpu.values.len() * 4) as f64;
    let spread = cpu.values.iter().map(|v| v[3].abs()).fold(0.0f32, f32::max);
    eprintln!(
        "fog volume {}³: mean |diff| {mean:.5}, worst {worst:.4}, largest density {spread:.3}",
        cpu.dim
    );
    assert!(spread > 0.5, "the octave sums are flat ({spread})");
    assert!(mean < 0.003, "mean difference {mean}");
    assert!(worst < 0.03, "worst difference {worst}");
    assert_no_wgpu_errors(&gpu);
}

/// Early termination: the front-to-back batches skip the pixels already opaque. With the
/// lowest threshold (0.9) the skipped layers are visible, and the GPU still matches the CPU
/// port, which skips the same fragments; the CPU's image without skipping differs, so this
/// test sees whether fragments are skipped at all.
#[test]
fn early_termination_skips_opaque_pixels_like_the_cpu() {
    let mut settings = small_cloud();
    settings.billboards.count = 60;
    settings.noise.opacity = 12.0;
    settings.performance.early_termination = true;
    settings.performance.opaque_alpha = 0.9;
    settings.performance.batch_size = 3;
    compare_pixels_as_set(&settings, 96, 54, 0.0).assert_close("early termination at 0.9");
    let (gpu, renderer, levels) = voxelized_on_gpu(&settings);
    let skipping = ReferenceFrame::new(
        &settings,
        &levels,
        renderer.noise().expect("one cloud"),
        96,
        54,
        0.0,
    );
    let mut exhaustive = settings.clone();
    exhaustive.performance.opaque_alpha = 1.0;
    exhaustive.performance.batch_size = 100_000;
    let all = ReferenceFrame::new(
        &exhaustive,
        &levels,
        renderer.noise().expect("one cloud"),
        96,
        54,
        0.0,
    );
    let changed = (0..54)
        .flat_map(|y| (0..96).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (a, b) = (skipping.pixel(x, y), all.pixel(x, y));
            (0..3).any(|c| a[c].abs_diff(b[c]) > 2)
        })
        .count();
    eprintln!("early termination at 0.9 changes {changed} of 5184 pixels by more than 2/255");
    assert!(
        changed > 20,
        "skipping at alpha 0.9 changed only {changed} pixels"
    );
    assert_no_wgpu_errors(&gpu);
}

/// The noise texture on the GPU holds exactly the bytes made from the seed.
#[test]
fn noise_texture_is_the_seeded_bytes() {
    let mut settings = small_cloud();
    settings.noise.seed = 1234;
    settings.noise.resolution = 16;
    let gpu = gpu();
    let renderer = renderer(&gpu, &settings);
    let expected = NoiseVolume::generate(1234, 16);
    assert_eq!(renderer.noise(), Some(&expected));
    // Read the texture itself back through a copy.
    let texture = renderer
        .noise()
        .expect("one cloud")
        .create_texture(&gpu.device, &gpu.queue);
    let bytes = gpu.read_texture(&texture, 0);
    let expected_bytes: Vec<u8> = expected.texels.iter().map(|b| *b as u8).collect();
    assert_eq!(bytes.len(), expected_bytes.len());
    let differing = bytes
        .iter()
        .zip(&expected_bytes)
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differing, 0, "{differing} of {} bytes differ", bytes.len());
    assert_ne!(NoiseVolume::generate(1235, 16), expected);
    assert_no_wgpu_errors(&gpu);
}

/// The same inputs give the same frame; another time gives another frame (the wind moves).
#[test]
fn frames_are_deterministic_and_animated_by_time() {
    let settings = small_cloud();
    let gpu = gpu();
    let mut renderer = renderer(&gpu, &settings);
    let a = render(&gpu, &mut renderer, &settings, 64, 36, 2.0);
    let b = render(&gpu, &mut renderer, &settings, 64, 36, 2.0);
    let c = render(&gpu, &mut renderer, &settings, 64, 36, 30.0);
    assert!(a == b, "the same inputs gave different frames");
    assert!(a != c, "the wind did not move the noise");
    assert_no_wgpu_errors(&gpu);
}

/// A wgpu validation error is caught by the hook every test uses.
#[test]
fn validation_errors_are_recorded() {
    let gpu = gpu();
    // A uniform buffer with usage that cannot be mapped for reading: a validation error.
    let _ = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("invalid"),
        size: 16,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::UNIFORM,
        mapped_at_creation: false,
    });
    assert!(!gpu.take_errors().is_empty());
}

/// Settings changed on a live renderer give the frame a fresh renderer gives, including a
/// change of volume resolution, billboards and noise seed.
#[test]
fn changed_settings_render_like_a_fresh_renderer() {
    let first = small_cloud();
    let mut second = small_cloud();
    second.volume.resolution = 64;
    second.billboards.count = 40;
    second.noise.seed = 99;
    second.cone_trace.steps = 12;
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut live = Renderer::new(&gpu.device, &gpu.queue, format, &first).expect("renderer");
    let before = render(&gpu, &mut live, &first, 64, 36, 0.0);
    live.set_settings(&gpu.device, &gpu.queue, &second)
        .expect("valid settings");
    let after = render(&gpu, &mut live, &second, 64, 36, 0.0);
    let mut fresh = Renderer::new(&gpu.device, &gpu.queue, format, &second).expect("renderer");
    let fresh_frame = render(&gpu, &mut fresh, &second, 64, 36, 0.0);
    assert!(
        after == fresh_frame,
        "the changed renderer drew another frame than a fresh one"
    );
    assert!(before != after, "changing the settings changed nothing");
    // Invalid settings are refused and the renderer keeps the previous ones.
    let mut invalid = second.clone();
    invalid.noise.octaves = 0;
    assert!(live
        .set_settings(&gpu.device, &gpu.queue, &invalid)
        .is_err());
    assert_eq!(live.settings(), &second);
    assert_no_wgpu_errors(&gpu);
}

/// With re-voxelization off the volume keeps the last one: the frame is lit all the same.
#[test]
fn frozen_voxelization_keeps_the_last_volume() {
    let mut settings = small_cloud();
    settings.debug.voxelize = false;
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut frozen = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let frozen_frame = render(&gpu, &mut frozen, &settings, 64, 36, 0.0);
    settings.debug.voxelize = true;
    let mut live = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let live_frame = render(&gpu, &mut live, &settings, 64, 36, 0.0);
    assert!(
        frozen_frame == live_frame,
        "the frozen renderer drew another frame"
    );
    assert_no_wgpu_errors(&gpu);
}

/// On an sRGB target the stored bytes of opaque colors are the paper's values, as on a unorm
/// one (the sky here; translucent cloud pixels blend in linear space there, so they differ).
#[test]
fn srgb_targets_store_the_paper_values() {
    let settings = small_cloud();
    let gpu = gpu();
    let mut images = Vec::new();
    for format in [
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureFormat::Rgba8UnormSrgb,
    ] {
        let mut renderer =
            Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
        let target =
            cumulo::headless::OffscreenTarget::new(&gpu.device, 64, 36, format).expect("target");
        let camera = cumulo::Camera::from(&settings.camera);
        images.push(
            cumulo::headless::render_and_read(&gpu, &mut renderer, &target, &camera, 0.0)
                .expect("render"),
        );
    }
    let sky = [51u8, 77, 128, 255];
    let mut sky_pixels = 0;
    for (unorm, srgb) in images[0].chunks_exact(4).zip(images[1].chunks_exact(4)) {
        if unorm == sky {
            sky_pixels += 1;
            let worst = unorm
                .iter()
                .zip(srgb)
                .map(|(a, b)| a.abs_diff(*b))
                .max()
                .unwrap_or(0);
            // Vulkan lets sRGB encoding be approximate: lavapipe is 2 steps off in darks.
            assert!(worst <= 3, "sky stored as {srgb:?} on the sRGB target");
        }
    }
    assert!(
        sky_pixels > 100,
        "too few sky pixels to compare: {sky_pixels}"
    );
    assert_no_wgpu_errors(&gpu);
}

/// Physical lighting with its grids kept between frames (`performance.revoxelize_voxels` 1):
/// a changed lighting setting (an octave weight, then the photons) relights the kept grids,
/// so the frame is a fresh renderer's of the new settings, not the old lighting.
#[test]
fn kept_physical_grids_follow_a_changed_lighting_setting() {
    let mut first = small_cloud();
    first.lighting = cumulo::Lighting::Physical;
    first.physical.density_resolution = 32;
    first.performance.revoxelize_voxels = 1.0;
    first.noise.wind = [0.0; 3];
    first.physical.multiple = cumulo::MultipleScattering::Octaves;
    let mut weights = first.clone();
    weights.physical.octave_contribution = 0.5;
    let mut photons = weights.clone();
    photons.physical.multiple = cumulo::MultipleScattering::Photons;
    photons.physical.photons = 100_000;
    let mut fewer = photons.clone();
    fewer.physical.photons = 20_000;
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut live = Renderer::new(&gpu.device, &gpu.queue, format, &first).expect("renderer");
    let mut frame = render(&gpu, &mut live, &first, 64, 36, 0.0);
    for changed in [&weights, &photons, &fewer] {
        live.set_settings(&gpu.device, &gpu.queue, changed)
            .expect("valid settings");
        let after = render(&gpu, &mut live, changed, 64, 36, 0.0);
        let mut fresh = Renderer::new(&gpu.device, &gpu.queue, format, changed).expect("renderer");
        let fresh_frame = render(&gpu, &mut fresh, changed, 64, 36, 0.0);
        assert!(after != frame, "the change changed nothing");
        assert!(
            after == fresh_frame,
            "the kept grids drew the old lighting, not a fresh renderer's frame"
        );
        frame = after;
    }
    assert_no_wgpu_errors(&gpu);
}

/// Physical lighting with photons on a still cloud remade every frame: the first frame traces
/// the whole estimate, each later one a share (`photons / photon_frames`) blended in, so that
/// after a dozen frames the image is nearer a 16-times-more-photons reference than the first
/// frame's (the blend averages the batches' noise, and does not drift), and each frame
/// differs from the one before (a new batch went in); a changed albedo, then a changed
/// extinction, starts anew: that frame is a fresh renderer's, byte for byte.
#[test]
fn photon_estimates_converge_over_frames_and_restart_on_a_change() {
    let mut settings = small_cloud();
    settings.lighting = cumulo::Lighting::Physical;
    settings.physical.density_resolution = 32;
    settings.physical.photons = 100_000;
    settings.physical.photon_frames = 4;
    settings.noise.wind = [0.0; 3];
    // The frames differ by their photons alone.
    settings.performance.march_jitter = false;
    let mut reference = settings.clone();
    reference.physical.photons = 1_600_000;
    let gpu = gpu();
    let (width, height) = (96, 54);
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let first_frame = |settings: &Settings| {
        let mut renderer =
            Renderer::new(&gpu.device, &gpu.queue, format, settings).expect("renderer");
        render(&gpu, &mut renderer, settings, width, height, 0.0)
    };
    let truth = first_frame(&reference);
    let mut live = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let burst = render(&gpu, &mut live, &settings, width, height, 0.0);
    let mut frame = burst.clone();
    let mut frames = Vec::new();
    for i in 1..=24 {
        let next = render(&gpu, &mut live, &settings, width, height, i as f32 * 0.1);
        assert!(next != frame, "frame {i} added no photons");
        frame = next;
        frames.push(frame.clone());
    }
    // Over the pixels the photons light (where the images are not all alike).
    let lit: Vec<usize> = (0..truth.len() / 4)
        .filter(|&p| {
            let pixel = 4 * p..4 * p + 3;
            truth[pixel.clone()] != burst[pixel.clone()]
                || frames
                    .iter()
                    .any(|f| truth[pixel.clone()] != f[pixel.clone()])
        })
        .collect();
    let error = |image: &[u8]| {
        let sum: u32 = lit
            .iter()
            .flat_map(|&p| (0..3).map(move |c| 4 * p + c))
            .map(|i| u32::from(image[i].abs_diff(truth[i])))
            .sum();
        f64::from(sum) / (3 * lit.len().max(1)) as f64
    };
    // One image's error swings with a few photons' long walks: the blend's is the mean over
    // frames 13 to 24, when the first frame's batch weighs under 7%.
    let first = error(&burst);
    let blended = frames[12..].iter().map(|f| error(f)).sum::<f64>() / 12.0;
    eprintln!(
        "{} lit pixels: first frame {first:.3}/255 from the reference, frames 13 to 24 \
         {blended:.3}/255 on average",
        lit.len()
    );
    assert!(lit.len() > 500, "the photons lit {} pixels", lit.len());
    assert!(
        blended <= BLENDED_NOISE * first,
        "the blend did not average the noise: {blended:.3} against {first:.3}"
    );
    let mut darker = settings.clone();
    darker.physical.albedo = 0.9;
    live.set_settings(&gpu.device, &gpu.queue, &darker)
        .expect("valid settings");
    let after = render(&gpu, &mut live, &darker, width, height, 1.3);
    assert!(
        after == first_frame(&darker),
        "a changed albedo blended into the old estimate"
    );
    // The extinction is not in the estimate's key (a sky's cloud fades by it, and blends in):
    // a user's change of it starts anew all the same.
    let mut thinner = darker.clone();
    thinner.physical.extinction *= 0.5;
    live.set_settings(&gpu.device, &gpu.queue, &thinner)
        .expect("valid settings");
    let after = render(&gpu, &mut live, &thinner, width, height, 1.4);
    assert!(
        after == first_frame(&thinner),
        "a changed extinction blended into the old estimate"
    );
    assert_no_wgpu_errors(&gpu);
}

/// A noise volume handed to `Pipelines::register_noise` that cannot be a noise texture is
/// refused by name (a side that is not a power of two in [4, 128], too few texel bytes), with
/// no wgpu error, and the seed keeps its own noise: a renderer of that seed samples the seeded
/// bytes.
#[test]
fn a_bad_noise_volume_is_refused_by_name() {
    let settings = small_cloud();
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let pipelines = cumulo::Pipelines::new(&gpu.device, format).expect("pipelines");
    let seed = settings.noise.seed;
    let refused = |volume: NoiseVolume| {
        pipelines
            .register_noise(&gpu.device, &gpu.queue, seed, volume)
            .expect_err("a bad volume")
            .to_string()
    };
    let error = refused(NoiseVolume::uniform(6, [0.0; 4]));
    assert!(
        error.contains("resolution 6") && error.contains("[4, 128]"),
        "{error}"
    );
    let mut short = NoiseVolume::uniform(32, [0.0; 4]);
    short.texels.truncate(100);
    let error = refused(short);
    assert!(error.contains("100 texel bytes"), "{error}");
    let renderer =
        Renderer::with_pipelines(&gpu.device, &gpu.queue, &pipelines, &settings).expect("renderer");
    assert_eq!(
        renderer.noise(),
        Some(&NoiseVolume::generate(seed, settings.noise.resolution)),
        "the seed kept its own noise"
    );
    assert_no_wgpu_errors(&gpu);
}

/// A zero-sized target and an unsupported format are refused with errors, not panics.
#[test]
fn bad_targets_are_refused() {
    let settings = small_cloud();
    let gpu = gpu();
    let depth = Renderer::new(
        &gpu.device,
        &gpu.queue,
        wgpu::TextureFormat::Depth32Float,
        &settings,
    );
    assert!(matches!(
        depth,
        Err(cumulo::Error::UnsupportedTargetFormat(_))
    ));
    let zero =
        cumulo::headless::OffscreenTarget::new(&gpu.device, 0, 10, wgpu::TextureFormat::Rgba8Unorm);
    assert!(matches!(zero, Err(cumulo::Error::EmptyTarget { .. })));
    assert_no_wgpu_errors(&gpu);
    // A device with downlevel limits (2D textures up to 2048) refuses a light map of 4096 and
    // a 4000-pixel target, naming the limit, before wgpu could fail validation.
    let (small_device, small_queue) =
        pollster::block_on(gpu.adapter.request_device(&wgpu::DeviceDescriptor {
            required_limits: wgpu::Limits::downlevel_defaults(),
            ..Default::default()
        }))
        .expect("downlevel device");
    let mut huge = settings.clone();
    huge.volume.light_map_resolution = 4096;
    let refused = Renderer::new(
        &small_device,
        &small_queue,
        wgpu::TextureFormat::Rgba8Unorm,
        &huge,
    );
    match refused {
        Err(cumulo::Error::LimitExceeded {
            limit_name,
            requested,
            limit,
            ..
        }) => {
            assert_eq!(limit_name, "max_texture_dimension_2d");
            assert_eq!((requested, limit), (4096, 2048));
        }
        Err(other) => panic!("wrong error: {other}"),
        Ok(_) => panic!("a 4096 light map was accepted on a 2048-limited device"),
    }
    let too_wide = cumulo::headless::OffscreenTarget::new(
        &small_device,
        4000,
        10,
        wgpu::TextureFormat::Rgba8Unorm,
    );
    assert!(matches!(too_wide, Err(cumulo::Error::LimitExceeded { .. })));
    assert_no_wgpu_errors(&gpu);
}

/// The voxel view draws the volume's voxels as cubes: white lit ones and black inside ones
/// over the sky, and only the sky when the cloud is empty.
#[test]
fn voxel_view_draws_lit_and_inside_voxels() {
    let settings = small_cloud();
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let count = |settings: &Settings| {
        let mut renderer =
            Renderer::new(&gpu.device, &gpu.queue, format, settings).expect("renderer");
        let target =
            cumulo::headless::OffscreenTarget::new(&gpu.device, 96, 54, format).expect("target");
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let camera = cumulo::Camera::from(&settings.camera);
        renderer
            .render_voxels(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &target.target(),
                &camera,
                0.0,
                Default::default(),
            )
            .expect("voxels");
        gpu.queue.submit([encoder.finish()]);
        let pixels = gpu.read_texture(&target.texture, 0);
        let white = pixels
            .chunks_exact(4)
            .filter(|p| p[0] == 255 && p[1] == 255 && p[2] == 255)
            .count();
        let black = pixels
            .chunks_exact(4)
            .filter(|p| p[0] == 0 && p[1] == 0 && p[2] == 0)
            .count();
        (white, black)
    };
    let (white, black) = count(&settings);
    assert!(white > 50 && black > 20, "white {white}, black {black}");
    let mut empty = settings.clone();
    empty.billboards.count = 0;
    assert_eq!(count(&empty), (0, 0));
    assert_no_wgpu_errors(&gpu);
}

/// Where the device has timestamp queries (lavapipe does), every pass reports a GPU time a
/// frame or so after it ran (the atmosphere's where it is on, 0 where it is off); elsewhere
/// there are none.
#[test]
fn gpu_timings_cover_every_pass() {
    let gpu = gpu();
    for atmosphere in [false, true] {
        let mut settings = small_cloud();
        settings.atmosphere.enabled = atmosphere;
        let mut renderer = renderer(&gpu, &settings);
        // The eye rises a little each frame, so the atmosphere's sky-view table is due in every
        // frame (its tables are built only where the air, the sun or the eye changed).
        for k in 0..4 {
            let mut moved = settings.clone();
            moved.camera.position[1] += 0.5 * k as f32;
            render(&gpu, &mut renderer, &moved, 64, 36, 0.0);
        }
        if !gpu
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
        {
            assert!(renderer.gpu_timings().is_none());
            continue;
        }
        let timings = renderer.gpu_timings().expect("timings after four frames");
        for (i, (name, ms)) in cumulo::timing::TIMED_PASSES
            .iter()
            .zip(timings.milliseconds)
            .enumerate()
        {
            let air = [cumulo::timing::ATMOSPHERE, cumulo::timing::AERIAL].contains(&i);
            if air && !atmosphere {
                assert_eq!(ms, 0.0, "{name} with the atmosphere off");
            } else {
                assert!(ms > 0.0 && ms < 10_000.0, "{name}: {ms} ms");
            }
        }
    }
    assert_no_wgpu_errors(&gpu);
}

/// Edge cases with a defined behaviour: a sun inside the volume lights the cloud as the CPU
/// reference says (the light camera looks from the sun's direction; no NaN), and a zero wind
/// keeps the noise still.
#[test]
fn sun_inside_the_volume_and_zero_wind_are_defined() {
    let mut settings = small_cloud();
    settings.sun.position = [26.0, 1.0, 0.5]; // inside the ±10 box around (25, 0, 0)
    settings.sun.visible = false;
    compare_pixels(&settings, 96, 54, 0.0).assert_close("sun inside the volume");
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba8Unorm;
    settings.noise.wind = [0.0; 3];
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let still = render(&gpu, &mut renderer, &settings, 64, 36, 0.0);
    let later = render(&gpu, &mut renderer, &settings, 64, 36, 100.0);
    assert!(still == later, "a zero wind moved the noise");
    assert!(
        still.chunks_exact(4).any(|p| p != [51, 77, 128, 255]),
        "no cloud drawn"
    );
    assert_no_wgpu_errors(&gpu);
}
