//! Physical lighting against a path tracer: each scene of `tests/physical/` rendered here in
//! linear HDR and compared over the cloud's pixels with the committed Mitsuba 3 reference of
//! the same extinction grid (made by `tools/physical_references.sh`; this test needs no
//! Mitsuba). The numbers are in docs/PHYSICAL.md.

mod common;

use common::{assert_no_wgpu_errors, gpu};
use cumulo::headless::{render_and_read, OffscreenTarget};
use cumulo::{Camera, Renderer, Settings};
use std::path::PathBuf;

const WIDTH: u32 = 128;
const HEIGHT: u32 = 72;
/// The largest mean relative luminance error allowed over a scene's cloud pixels (measured on
/// lavapipe: 0.110 front-lit, 0.094 side-lit, 0.076 back-lit).
const MEAN_RELATIVE_ERROR: f64 = 0.15;
/// Pixels whose coverage (1 - transmittance) is above this are the cloud's.
const CLOUD_COVERAGE: f32 = 0.2;

fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/physical")
        .join(name)
}

/// The scene's linear RGBA (alpha = coverage) rendered by cumulo.
fn render_linear(name: &str) -> Vec<[f32; 4]> {
    let text = std::fs::read_to_string(scene_path(&format!("{name}.toml"))).expect("scene");
    let settings = Settings::from_toml_str(&text).expect("valid scene");
    let gpu = gpu();
    let format = wgpu::TextureFormat::Rgba16Float;
    let target = OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, format).expect("target");
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
    let bytes = render_and_read(
        &gpu,
        &mut renderer,
        &target,
        &Camera::from(&settings.camera),
        0.0,
    )
    .expect("render");
    assert_no_wgpu_errors(&gpu);
    bytes
        .chunks_exact(8)
        .map(|p| {
            let c = |i: usize| half::f16::from_le_bytes([p[2 * i], p[2 * i + 1]]).to_f32();
            [c(0), c(1), c(2), c(3)]
        })
        .collect()
}

/// The path-traced reference's linear RGB.
fn reference(name: &str) -> Vec<[f32; 3]> {
    let image = image::open(scene_path(&format!("{name}-reference.exr")))
        .expect("the committed reference EXR")
        .to_rgb32f();
    assert_eq!(
        image.dimensions(),
        (WIDTH, HEIGHT),
        "{name}: reference size"
    );
    image.pixels().map(|p| p.0).collect()
}

fn luminance(c: &[f32]) -> f64 {
    f64::from(0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2])
}

/// What the test measures on one scene.
struct Comparison {
    ours: Vec<[f32; 4]>,
    reference: Vec<[f32; 3]>,
}

impl Comparison {
    fn of(name: &str) -> Self {
        Self {
            ours: render_linear(name),
            reference: reference(name),
        }
    }

    fn cloud(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.ours.len()).filter(|&i| self.ours[i][3] > CLOUD_COVERAGE)
    }

    /// Mean, median and 90th percentile of |L_ours - L_ref| / L_ref over the cloud.
    fn relative_errors(&self) -> (f64, f64, f64, usize) {
        let mut errors: Vec<f64> = self
            .cloud()
            .map(|i| {
                let reference = luminance(&self.reference[i]);
                (luminance(&self.ours[i]) - reference).abs() / reference.max(1e-6)
            })
            .collect();
        errors.sort_by(f64::total_cmp);
        let n = errors.len();
        let mean = errors.iter().sum::<f64>() / n.max(1) as f64;
        let at = |q: f64| errors[((n - 1) as f64 * q).round() as usize];
        (mean, at(0.5), at(0.9), n)
    }

    /// Mean luminance of the cloud pixels `pick` selects, in our image and the reference.
    fn mean_luminance(&self, pick: impl Fn(usize) -> bool) -> (f64, f64) {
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
    fn base_over_top(&self) -> (f64, f64) {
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

fn assert_close_to_reference(name: &str) -> Comparison {
    let comparison = Comparison::of(name);
    let (mean, median, p90, n) = comparison.relative_errors();
    eprintln!(
        "{name}: {n} cloud pixels, relative luminance error mean {mean:.3}, median {median:.3}, \
         90th percentile {p90:.3}"
    );
    assert!(n > 1000, "{name}: the cloud covers only {n} pixels");
    assert!(
        mean <= MEAN_RELATIVE_ERROR,
        "{name}: mean relative luminance error {mean:.3} (allowed {MEAN_RELATIVE_ERROR})"
    );
    comparison
}

/// Sun behind the camera: within the error bound, and the base darker than the top in both.
#[test]
fn front_lit_matches_the_path_tracer() {
    let comparison = assert_close_to_reference("front-lit");
    let (ours, reference) = comparison.base_over_top();
    eprintln!("front-lit: base / top luminance {ours:.3} (reference {reference:.3})");
    assert!(
        reference < 0.9 && ours < 0.9,
        "no darker base: {ours:.3}, reference {reference:.3}"
    );
}

/// Sun to the side: within the error bound, and the darker base.
#[test]
fn side_lit_matches_the_path_tracer() {
    let comparison = assert_close_to_reference("side-lit");
    let (ours, reference) = comparison.base_over_top();
    eprintln!("side-lit: base / top luminance {ours:.3} (reference {reference:.3})");
    assert!(
        reference < 0.9 && ours < 0.9,
        "no darker base: {ours:.3}, reference {reference:.3}"
    );
}

/// Sun behind the cloud: within the error bound, and the silver lining: the thin edge (coverage
/// under 0.9) brighter than the thick core (over 0.99), by about the reference's factor.
#[test]
fn back_lit_matches_the_path_tracer_with_a_silver_lining() {
    let comparison = assert_close_to_reference("back-lit");
    let thin = comparison.mean_luminance(|i| comparison.ours[i][3] < 0.9);
    let core = comparison.mean_luminance(|i| comparison.ours[i][3] > 0.99);
    let (ours, reference) = (thin.0 / core.0, thin.1 / core.1);
    eprintln!("back-lit: edge / core luminance {ours:.3} (reference {reference:.3})");
    assert!(
        reference > 1.3 && ours > 1.3,
        "no silver lining: {ours:.3}, reference {reference:.3}"
    );
    assert!(
        (ours / reference - 1.0).abs() < 0.15,
        "silver lining {ours:.3} vs {reference:.3}"
    );
}
