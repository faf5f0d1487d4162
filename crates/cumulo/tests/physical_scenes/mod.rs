//! The physical-lighting reference set: scenes of `tests/physical/`, each with a Mitsuba 3
//! path-traced reference of its own exported extinction grid, and how cumulo's linear image
//! compares with it. Shared by `tests/physical.rs` and `examples/physical_fit.rs`.

#![allow(dead_code)]

use std::path::PathBuf;

use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::presets::{self, Base};
use cumulo::{Camera, Renderer, Settings};

/// The references' size.
pub const WIDTH: u32 = 128;
/// The references' size.
pub const HEIGHT: u32 = 72;
/// Pixels whose coverage (1 - transmittance) is above this are the cloud's; a camera inside
/// the cloud counts every pixel.
pub const CLOUD_COVERAGE: f32 = 0.2;

/// The scenes the multiple-scattering weights are fitted on (thin-front, the one thin cloud,
/// since 2026-12-18: docs/PHYSICAL.md).
pub const FIT: [&str; 7] = [
    "front-lit",
    "side-lit",
    "back-lit",
    "wide-cloud",
    "dense-low-sun",
    "inside-cumulus",
    "thin-front",
];
/// The scenes held out of the fit.
pub const HELD_OUT: [&str; 8] = [
    "thin-overhead",
    "small-cloud",
    "below",
    "inside",
    "one-lobe",
    "back-low-thin",
    "thin-high-side",
    "mid-overhead",
];

/// The fresh held-out scenes (issue 26): clouds of other shapes, generated and committed on
/// 2026-12-20 before any further change to the physical model and never used to choose
/// anything; reported apart from the held-out set above, which the fit's choices saw.
pub const FRESH: [&str; 6] = [
    "sheet-from-below",
    "towering",
    "cluster-of-three",
    "thin-wisp",
    "from-above",
    "strong-forward",
];

/// The whole skies (issue 28): the cloud field of the sky presets, many clouds at once under
/// the daylight sky (its gradient path-traced as an environment map), in physical lighting as
/// the sky presets draw it (32³ grids, 250000 photons a cloud). Made on 2026-12-24; each
/// reference is of the sum of every prepared cloud's grid (`cumulo export-density`).
pub const SKY: [&str; 4] = [
    "sky-high-sun",
    "sky-low-sun-behind",
    "sky-low-sun-ahead",
    "sky-deck-below",
];

pub fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/physical")
        .join(name)
}

/// A scene's settings (a scene may extend a preset or another scene file).
pub fn scene(name: &str) -> Settings {
    let text = std::fs::read_to_string(scene_path(&format!("{name}.toml"))).expect("scene");
    let mut find = |base: &str| {
        let path = scene_path(base);
        path.is_file().then(|| {
            std::fs::read_to_string(&path)
                .map(|text| Base {
                    id: base.to_string(),
                    text,
                })
                .map_err(|e| e.to_string())
        })
    };
    presets::settings_from_toml(&text, name, &mut find)
        .unwrap_or_else(|e| panic!("scene {name}: {e}"))
}

/// `settings` rendered by cumulo in linear RGBA (alpha = coverage) at the references' size.
pub fn render_linear(gpu: &GpuContext, settings: &Settings) -> Vec<[f32; 4]> {
    let format = wgpu::TextureFormat::Rgba16Float;
    let target = OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, format).expect("target");
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, settings).expect("renderer");
    let bytes = render_and_read(
        gpu,
        &mut renderer,
        &target,
        &Camera::from(&settings.camera),
        0.0,
    )
    .expect("render");
    bytes
        .chunks_exact(8)
        .map(|p| {
            let c = |i: usize| half::f16::from_le_bytes([p[2 * i], p[2 * i + 1]]).to_f32();
            [c(0), c(1), c(2), c(3)]
        })
        .collect()
}

/// The path-traced reference's linear RGB.
pub fn reference(name: &str) -> Vec<[f32; 3]> {
    let image = image::open(scene_path(&format!("{name}-reference.exr")))
        .unwrap_or_else(|e| panic!("{name}: the committed reference EXR: {e}"))
        .to_rgb32f();
    assert_eq!(
        image.dimensions(),
        (WIDTH, HEIGHT),
        "{name}: reference size"
    );
    image.pixels().map(|p| p.0).collect()
}

/// The path tracer's coverage, 1 - transmittance along each pixel's ray
/// (`tools/mitsuba_reference.py --coverage`).
pub fn reference_coverage(name: &str) -> Vec<f32> {
    let image = image::open(scene_path(&format!("{name}-coverage.exr")))
        .unwrap_or_else(|e| panic!("{name}: the committed coverage EXR: {e}"))
        .to_rgb32f();
    assert_eq!(image.dimensions(), (WIDTH, HEIGHT), "{name}: coverage size");
    image.pixels().map(|p| p.0[0]).collect()
}

pub fn luminance(c: &[f32]) -> f64 {
    f64::from(0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2])
}

/// cumulo's image of a scene next to its reference.
pub struct Comparison {
    pub ours: Vec<[f32; 4]>,
    pub reference: Vec<[f32; 3]>,
    /// The path tracer's coverage of each pixel.
    pub reference_coverage: Vec<f32>,
}

/// The relative luminance error `(L_ours - L_ref) / L_ref` over a scene's cloud pixels.
#[derive(Clone, Copy, Debug)]
pub struct Errors {
    /// Mean of the absolute error.
    pub mean: f64,
    /// Median of the absolute error.
    pub median: f64,
    /// 90th percentile of the absolute error.
    pub p90: f64,
    /// Mean of the signed error: below 0, cumulo is darker.
    pub bias: f64,
    /// Pixels compared.
    pub pixels: usize,
    /// The silhouettes' intersection over union ([`Comparison::silhouette_iou`]).
    pub iou: f64,
}

/// Over several scenes, the mean of their mean errors and the mean of their biases.
pub fn mean_and_bias(errors: &[Errors]) -> (f64, f64) {
    let n = errors.len().max(1) as f64;
    let mean = errors.iter().map(|e| e.mean).sum::<f64>() / n;
    let bias = errors.iter().map(|e| e.bias).sum::<f64>() / n;
    (mean, bias)
}

impl Comparison {
    pub fn new(gpu: &GpuContext, name: &str, settings: &Settings) -> Self {
        Self {
            ours: render_linear(gpu, settings),
            reference: reference(name),
            reference_coverage: reference_coverage(name),
        }
    }

    /// The silhouettes' intersection over union: the pixels whose coverage is above
    /// [`CLOUD_COVERAGE`] in cumulo's image and in the path tracer's.
    pub fn silhouette_iou(&self) -> f64 {
        let (mut both, mut either) = (0usize, 0usize);
        for (ours, theirs) in self.ours.iter().zip(&self.reference_coverage) {
            let (a, b) = (ours[3] > CLOUD_COVERAGE, *theirs > CLOUD_COVERAGE);
            both += usize::from(a && b);
            either += usize::from(a || b);
        }
        both as f64 / either.max(1) as f64
    }

    pub fn cloud(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.ours.len()).filter(|&i| self.ours[i][3] > CLOUD_COVERAGE)
    }

    pub fn errors(&self) -> Errors {
        let mut signed: Vec<f64> = self
            .cloud()
            .map(|i| {
                let reference = luminance(&self.reference[i]);
                (luminance(&self.ours[i]) - reference) / reference.max(1e-6)
            })
            .collect();
        let n = signed.len().max(1);
        let bias = signed.iter().sum::<f64>() / n as f64;
        for e in &mut signed {
            *e = e.abs();
        }
        signed.sort_by(f64::total_cmp);
        let at = |q: f64| {
            signed
                .get(((signed.len().max(1) - 1) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        Errors {
            mean: signed.iter().sum::<f64>() / n as f64,
            median: at(0.5),
            p90: at(0.9),
            bias,
            pixels: signed.len(),
            iou: self.silhouette_iou(),
        }
    }

    /// Mean luminance of the cloud pixels `pick` selects, in our image and the reference.
    pub fn mean_luminance(&self, pick: impl Fn(usize) -> bool) -> (f64, f64) {
        let chosen: Vec<usize> = self.cloud().filter(|&i| pick(i)).collect();
        assert!(chosen.len() > 20, "too few pixels ({})", chosen.len());
        let mean = |f: &dyn Fn(usize) -> f64| {
            chosen.iter().map(|&i| f(i)).sum::<f64>() / chosen.len() as f64
        };
        (
            mean(&|i| luminance(&self.ours[i])),
            mean(&|i| luminance(&self.reference[i])),
        )
    }

    /// The cloud's lowest and highest quarter of rows: (ours, reference) luminance ratio of
    /// base to top.
    pub fn base_over_top(&self) -> (f64, f64) {
        let rows: Vec<u32> = self.cloud().map(|i| i as u32 / WIDTH).collect();
        let (top, bottom) = (
            rows.iter().min().copied().unwrap_or(0),
            rows.iter().max().copied().unwrap_or(0),
        );
        let quarter = (bottom - top) / 4;
        let (base_ours, base_ref) = self.mean_luminance(|i| i as u32 / WIDTH >= bottom - quarter);
        let (top_ours, top_ref) = self.mean_luminance(|i| i as u32 / WIDTH <= top + quarter);
        (base_ours / top_ours, base_ref / top_ref)
    }
}
