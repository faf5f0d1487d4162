//! Shared helpers of the GPU tests: one software-friendly device per test, and a check that
//! wgpu reported no validation error.

#![allow(dead_code)]

use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::reference::VolumeLevel;
use cumulo::{Camera, Renderer, Settings};

/// A device on the backend named by `WGPU_BACKEND`, else Vulkan (lavapipe on a machine without
/// a GPU). A missing adapter fails the test: the suite needs one.
pub fn gpu() -> GpuContext {
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN);
    pollster::block_on(GpuContext::new(backends)).unwrap_or_else(|e| panic!("{e}"))
}

/// Fails the test on any wgpu error the device recorded.
pub fn assert_no_wgpu_errors(gpu: &GpuContext) {
    let errors = gpu.take_errors();
    assert!(
        errors.is_empty(),
        "wgpu reported errors:\n{}",
        errors.join("\n")
    );
}

/// `settings` with physical lighting's orders above the first lit by the octaves
/// (`multiple = "octaves"`), for the tests of other features: they compare frames across
/// renderers, scales, cameras or frame histories, and the default photons' estimate depends on
/// its history (a batch blended in a frame); and a sky's first frame of photons costs seconds
/// a cloud on lavapipe. The photons are checked in tests/physical.rs, tests/gpu_passes.rs and
/// the golden images.
pub fn octaves(mut settings: Settings) -> Settings {
    settings.physical.multiple = cumulo::MultipleScattering::Octaves;
    settings
}

/// A renderer for RGBA8 targets on the test device.
pub fn renderer(gpu: &GpuContext, settings: &Settings) -> Renderer {
    Renderer::new(
        &gpu.device,
        &gpu.queue,
        wgpu::TextureFormat::Rgba8Unorm,
        settings,
    )
    .expect("renderer")
}

/// Renders one frame with `renderer` into a new RGBA8 target and returns its pixels.
pub fn render(
    gpu: &GpuContext,
    renderer: &mut Renderer,
    settings: &Settings,
    width: u32,
    height: u32,
    time: f32,
) -> Vec<u8> {
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let target = OffscreenTarget::new(&gpu.device, width, height, format).expect("target");
    render_and_read(
        gpu,
        renderer,
        &target,
        &Camera::from(&settings.camera),
        time,
    )
    .expect("render")
}

/// Every mip level of the renderer's volume, read back from the GPU.
pub fn read_volume_levels(gpu: &GpuContext, renderer: &Renderer) -> Vec<VolumeLevel> {
    read_levels(
        gpu,
        renderer.volume_texture().expect("one cloud has a volume"),
    )
}

/// Every mip level of a cloud's volume `texture`, read back from the GPU.
pub fn read_levels(gpu: &GpuContext, texture: &wgpu::Texture) -> Vec<VolumeLevel> {
    (0..texture.mip_level_count())
        .map(|mip| VolumeLevel {
            dim: texture.width() >> mip,
            texels: gpu.read_texture(texture, mip),
        })
        .collect()
}

/// Intersection over union of two sets of voxels given as flags.
pub fn iou(a: &[bool], b: &[bool]) -> f64 {
    let both = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let either = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    if either == 0 {
        1.0
    } else {
        both as f64 / either as f64
    }
}

/// `settings` as a sky (`[field]`, no field clouds, no levels of detail) of one placed cumulus
/// where the one cloud stands, about its size: the same scene through a sky's frame path.
pub fn as_sky(settings: &Settings) -> Settings {
    let mut sky = settings.clone();
    sky.field.enabled = true;
    sky.field.coverage = 0.0;
    sky.field.billboards = 48;
    sky.field.lod = false;
    sky.field.placed = vec![cumulo::field::PlacedCloud {
        centre: settings.volume.position,
        half_extent: [5.0, 4.0, 5.0],
        kind: cumulo::field::CloudType::Cumulus,
        seed: 4,
    }];
    sky
}

/// Reads an `Rgba16Float` image as linear RGBA.
pub fn linear_pixels(bytes: &[u8]) -> Vec<[f32; 4]> {
    bytes
        .chunks_exact(8)
        .map(|p| [0, 1, 2, 3].map(|c| half::f16::from_le_bytes([p[2 * c], p[2 * c + 1]]).to_f32()))
        .collect()
}

/// The side of the local window [`masked_difference`] reports the worst of.
pub const WINDOW: u32 = 16;

/// Two images compared over the pixels that matter.
#[derive(Clone, Copy, Debug)]
pub struct MaskedDifference {
    /// Mean absolute RGB difference (1/255 steps) over the selected pixels.
    pub mean: f64,
    /// The largest such mean over one [`WINDOW`]x[`WINDOW`] window (windows half overlapping,
    /// each with at least a quarter of its pixels selected): a local trail or smear shows here
    /// even when the mean over the cloud hides it.
    pub worst_window: f64,
    /// Pixels selected.
    pub pixels: usize,
}

/// The mean absolute RGB difference of two RGBA8 images `width` pixels wide over the pixels
/// `mask` selects, and the worst local window of it.
pub fn masked_difference(a: &[u8], b: &[u8], width: u32, mask: &[bool]) -> MaskedDifference {
    assert_eq!(a.len(), b.len(), "images of different sizes");
    let difference: Vec<f64> = a
        .chunks_exact(4)
        .zip(b.chunks_exact(4))
        .map(|(p, q)| (0..3).map(|c| f64::from(p[c].abs_diff(q[c]))).sum::<f64>() / 3.0)
        .collect();
    masked_mean(&difference, width, mask)
}

/// The mean of per-pixel `values` (an image `width` pixels wide) over the pixels `mask`
/// selects, and the worst [`WINDOW`]x[`WINDOW`] window's mean of them.
pub fn masked_mean(values: &[f64], width: u32, mask: &[bool]) -> MaskedDifference {
    assert_eq!(values.len(), mask.len(), "a mask of another size");
    let (width, height) = (width as usize, mask.len() / width as usize);
    let selected = |i: &usize| mask[*i];
    let pixels = (0..mask.len()).filter(selected).count();
    let mean = (0..mask.len())
        .filter(selected)
        .map(|i| values[i])
        .sum::<f64>()
        / pixels.max(1) as f64;
    let (side, stride) = (WINDOW as usize, WINDOW as usize / 2);
    let mut worst_window: f64 = 0.0;
    for y0 in (0..height.saturating_sub(side - 1)).step_by(stride) {
        for x0 in (0..width.saturating_sub(side - 1)).step_by(stride) {
            let inside = (y0..y0 + side).flat_map(|y| (x0..x0 + side).map(move |x| y * width + x));
            let (sum, count) = inside
                .filter(selected)
                .fold((0.0, 0usize), |(s, n), i| (s + values[i], n + 1));
            if count >= side * side / 4 {
                worst_window = worst_window.max(sum / count as f64);
            }
        }
    }
    MaskedDifference {
        mean,
        worst_window,
        pixels,
    }
}

/// The pixels of an RGBA8 `image` that differ from `backdrop` (the same view without the
/// clouds) by more than 4/255 in a channel: the clouds' pixels.
pub fn cloud_pixels(image: &[u8], backdrop: &[u8]) -> Vec<bool> {
    image
        .chunks_exact(4)
        .zip(backdrop.chunks_exact(4))
        .map(|(p, q)| (0..3).any(|c| p[c].abs_diff(q[c]) > 4))
        .collect()
}

/// The clouds' pixels of either of two RGBA8 images of one view (against `backdrop`, that view
/// without clouds): where a cloud is, was, or should be.
pub fn cloud_pixels_of_either(a: &[u8], b: &[u8], backdrop: &[u8]) -> Vec<bool> {
    cloud_pixels(a, backdrop)
        .into_iter()
        .zip(cloud_pixels(b, backdrop))
        .map(|(a, b)| a || b)
        .collect()
}

/// `settings` without their clouds, everything else the same: a sky's placed and field
/// clouds removed, a single cloud's billboards.
pub fn without_clouds(settings: &Settings) -> Settings {
    let mut clear = settings.clone();
    clear.field.coverage = 0.0;
    clear.field.placed.clear();
    clear.billboards.count = 0;
    clear.billboards.extra.clear();
    clear
}

/// Each pixel's cloud coverage (1 − transmittance) in a top-down orthographic frame of
/// `settings`' sky, `side` world units square around the origin at `pixels` per side, the
/// clouds alone over a transparent background.
pub fn top_down_coverage(
    gpu: &cumulo::headless::GpuContext,
    settings: &Settings,
    side: f32,
    pixels: u32,
) -> Vec<f32> {
    over_transparency(gpu, settings, top_down_camera(side), pixels, pixels)
        .iter()
        .map(|p| p[3])
        .collect()
}

/// Straight down from 300 units up onto a square of `side` around the origin, orthographic,
/// north (−z) up: the camera of [`top_down_coverage`].
pub fn top_down_camera(side: f32) -> cumulo::CameraMatrices {
    use glam::{Mat4, Vec3};
    let half = side / 2.0;
    cumulo::CameraMatrices {
        view_from_world: Mat4::look_at_rh(Vec3::new(0.0, 300.0, 0.0), Vec3::ZERO, Vec3::NEG_Z),
        clip_from_view: Mat4::orthographic_rh(-half, half, -half, half, 1.0, 600.0),
    }
}

/// One frame of `settings` seen by `camera` at `width` x `height`, the clouds alone over a
/// transparent background, premultiplied, in linear RGBA: alpha is their coverage (1 −
/// transmittance), in either lighting.
pub fn over_transparency(
    gpu: &cumulo::headless::GpuContext,
    settings: &Settings,
    camera: cumulo::CameraMatrices,
    width: u32,
    height: u32,
) -> Vec<[f32; 4]> {
    use cumulo::headless::OffscreenTarget;
    use cumulo::{AlphaMode, Background, FrameInputs};
    let format = wgpu::TextureFormat::Rgba16Float;
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, settings).expect("renderer");
    let target = OffscreenTarget::new(&gpu.device, width, height, format).expect("target");
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    renderer
        .render_frame(
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &FrameInputs {
                target: target.target(),
                camera,
                time: 0.0,
                scene_depth: None,
                background: Background::Transparent(AlphaMode::Premultiplied),
            },
        )
        .expect("frame");
    gpu.queue.submit([encoder.finish()]);
    renderer.after_submit();
    let bytes = gpu.read_texture(&target.texture, 0);
    assert_no_wgpu_errors(gpu);
    linear_pixels(&bytes)
}

/// Level 0 of a texture of one 16-bit float a texel (the extinction grid, the light volume),
/// read back from the GPU.
pub fn read_f16_texture(gpu: &cumulo::headless::GpuContext, texture: &wgpu::Texture) -> Vec<f32> {
    gpu.read_texture(texture, 0)
        .chunks_exact(2)
        .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
        .collect()
}
