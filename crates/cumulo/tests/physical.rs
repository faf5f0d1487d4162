//! Physical lighting against a path tracer: each scene of `tests/physical/` rendered here in
//! linear HDR and compared over the cloud's pixels with the committed Mitsuba 3 reference of
//! the same extinction grid (made by `tools/physical_references.sh`; this test needs no
//! Mitsuba). Both models of the orders above the first are checked: the default, computed by
//! photons (nothing fitted; issue 27's bounds on every scene), and the octaves kept as an option
//! (`physical.multiple = "octaves"`), whose weights were fitted on the fit scenes only; the
//! held-out scenes (other clouds, suns, a camera below and one inside the cloud, one phase lobe)
//! check that each model holds beyond them. The numbers are in docs/PHYSICAL.md.

mod common;
mod physical_scenes;

use std::sync::{Arc, Mutex, OnceLock};

use common::{assert_no_wgpu_errors, gpu};
use cumulo::MultipleScattering;
use physical_scenes::{Comparison, Errors, FIT, FRESH, HELD_OUT, SKY};

/// The largest mean relative luminance error allowed over a fit scene's cloud pixels: measured
/// on lavapipe, the worst is dense-low-sun at 19.5% (docs/PHYSICAL.md).
const FIT_RELATIVE_ERROR: f64 = 0.20;
/// The largest mean relative luminance error allowed over a held-out scene's cloud pixels (issue
/// 10: 15%; measured at most 14.3%, thin-overhead).
const HELD_OUT_RELATIVE_ERROR: f64 = 0.15;
/// The largest mean relative luminance error allowed over the held-out scenes together
/// (measured 10.6%).
const HELD_OUT_MEAN_ERROR: f64 = 0.12;
/// The smallest silhouette IoU with the path tracer's on any scene: measured at least 0.971
/// (cluster-of-three; 0.972 the two-cloud sky, the others 0.990 to 1.000). The margin, 0.024,
/// is for the reference's own noise: at 1024 samples a pixel of coverage near the 0.2 threshold
/// reads within ±0.013 of it (one standard deviation), enough to move a ring of boundary pixels.
const SILHOUETTE_IOU: f64 = 0.95;
/// The bound for a camera inside the cloud (issue 10: 15%; measured 7.3% and 9.2%).
const INSIDE_RELATIVE_ERROR: f64 = 0.15;
/// The largest mean signed error (bias) allowed over the held-out scenes together.
const HELD_OUT_BIAS: f64 = 0.05;

/// How much a scene's mean error may rise over its recorded value: 2 points, so a real
/// regression of a few per cent fails even where the bound has room. The spread of
/// the recorded values between runs and drivers is far under it (docs/PHYSICAL.md: lavapipe
/// run again, the same to 0.1 points; GL's llvmpipe within 0.1 points, but for the joint
/// march, which GL draws empty).
const REGRESSION: f64 = 0.02;
/// How much a scene's silhouette IoU with the path tracer's may fall below its recorded value.
const IOU_DROP: f64 = 0.02;

/// Each scene's mean relative luminance error with `multiple = "octaves"` and its silhouette
/// IoU (cloud pixels of coverage over 0.2 in cumulo's image and in the path tracer's coverage)
/// as recorded on lavapipe on 2026-12-20 (docs/PHYSICAL.md): the fit scenes, the held-out, the
/// fresh held-out, the sky. The three scenes of placed cumulus (cluster-of-three and the
/// two-cloud sky) were path-traced again on 2026-12-23 for their kind's new shape (issue 28:
/// the flat base and the outline) and recorded again: 0.146 / 0.974 → 0.147 / 0.971,
/// two-clouds-low-sun 0.103 / 0.978 → 0.103 / 0.972, two-clouds-far-alone 0.117 / 0.985 →
/// 0.149 / 0.986 (the octaves do worse on its flat-based cloud seen from below the sun's
/// side; the photons, the default, are checked on it too); nothing of the light model
/// changed.
/// A change that moves a scene's error on purpose records its new value here, in the same
/// commit, with the reason.
const RECORDED: [(&str, f64, f64); 23] = [
    ("front-lit", 0.093, 0.997),
    ("side-lit", 0.136, 0.997),
    ("back-lit", 0.096, 0.996),
    ("wide-cloud", 0.149, 0.991),
    ("dense-low-sun", 0.195, 0.993),
    ("inside-cumulus", 0.092, 1.000),
    ("thin-front", 0.100, 0.996),
    ("thin-overhead", 0.143, 0.995),
    ("small-cloud", 0.095, 0.994),
    ("below", 0.069, 0.999),
    ("inside", 0.073, 1.000),
    ("one-lobe", 0.135, 0.996),
    ("back-low-thin", 0.100, 0.996),
    ("thin-high-side", 0.117, 0.997),
    ("mid-overhead", 0.113, 0.992),
    ("sheet-from-below", 0.123, 0.996),
    ("towering", 0.135, 0.993),
    ("cluster-of-three", 0.147, 0.971),
    ("thin-wisp", 0.075, 0.990),
    ("from-above", 0.178, 0.992),
    ("strong-forward", 0.191, 0.995),
    ("two-clouds-low-sun", 0.103, 0.972),
    ("two-clouds-far-alone", 0.149, 0.986),
];

/// `name`'s errors against its recorded values: what is wrong, if anything.
fn against_the_record(name: &str, e: &Errors) -> Option<String> {
    let Some(&(_, mean, iou)) = RECORDED.iter().find(|(n, ..)| *n == name) else {
        return Some(format!("{name}: no recorded value"));
    };
    if e.mean > mean + REGRESSION {
        return Some(format!(
            "{name}: mean error {:.3}, recorded {mean:.3} (allowed +{REGRESSION})",
            e.mean
        ));
    }
    (e.iou < iou - IOU_DROP).then(|| {
        format!(
            "{name}: silhouette IoU {:.3} with the path tracer's, recorded {iou:.3} (allowed \
             -{IOU_DROP})",
            e.iou
        )
    })
}

/// Scene `name` rendered with `settings` and read against its reference, once per run of this
/// file: several tests read the same scene under the same model (its error, its silhouette, its
/// base over its top), and a first frame of photons costs seconds on lavapipe. The frame is a
/// function of the settings alone (each render is a fresh renderer's first frame), so a cached
/// one is the frame the test would render; a request with other settings renders anew.
fn rendered(
    gpu: &cumulo::headless::GpuContext,
    name: &str,
    settings: &cumulo::Settings,
) -> Arc<Comparison> {
    type Cell = Arc<OnceLock<Arc<Comparison>>>;
    static FRAMES: Mutex<Vec<(String, cumulo::Settings, Cell)>> = Mutex::new(Vec::new());
    let cell = {
        let mut frames = FRAMES
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        match frames.iter().find(|(n, s, _)| n == name && s == settings) {
            Some((_, _, cell)) => Arc::clone(cell),
            None => {
                let cell: Cell = Arc::default();
                frames.push((name.to_string(), settings.clone(), Arc::clone(&cell)));
                cell
            }
        }
    };
    Arc::clone(cell.get_or_init(|| Arc::new(Comparison::new(gpu, name, settings))))
}

/// Photons a cloud's estimate holds in these tests where its scene names none and its camera
/// is outside the cloud: half the default 2 million, for CI's time (the default's first frame
/// traced for 14 s a scene on lavapipe). Fewer photons only add noise; at 500 000 it showed
/// (strong-forward's mean 8.9% → 10.0%, the bound). A camera inside the cloud keeps the
/// default: it sees a few cells up close, where fewer photons read as a bias (inside-cumulus
/// +2.2% → +11.8% at 500 000). The records below are at these counts.
const TEST_PHOTONS: u32 = 1_000_000;

/// Scene `name` with the orders above the first lit by `model` (the photons at
/// [`TEST_PHOTONS`] where the scene names no count and its camera is outside).
fn scene_with(name: &str, model: MultipleScattering) -> cumulo::Settings {
    let mut settings = physical_scenes::scene(name);
    settings.physical.multiple = model;
    let default = cumulo::settings::PhysicalSettings::default().photons;
    if settings.physical.photons == default && !name.starts_with("inside") {
        settings.physical.photons = TEST_PHOTONS;
    }
    settings
}

/// Scene `name` with the octave model against its path-traced reference, its clouds covering
/// at least 900 pixels (the two-cloud sky covers 973 since its cumulus have flat bases).
fn compare(gpu: &cumulo::headless::GpuContext, name: &str) -> Arc<Comparison> {
    compare_over(gpu, name, MultipleScattering::Octaves, 900)
}

/// Scene `name` lit by `model` against its path-traced reference, its clouds covering at least
/// `pixels` pixels.
fn compare_over(
    gpu: &cumulo::headless::GpuContext,
    name: &str,
    model: MultipleScattering,
    pixels: usize,
) -> Arc<Comparison> {
    let comparison = rendered(gpu, name, &scene_with(name, model));
    let e = comparison.errors();
    eprintln!(
        "{name} ({model:?}): {} cloud pixels, relative luminance error mean {:.3}, median \
         {:.3}, 90th percentile {:.3}, bias {:+.3}; silhouette IoU {:.3}",
        e.pixels, e.mean, e.median, e.p90, e.bias, e.iou
    );
    assert!(
        e.pixels > pixels,
        "{name}: the cloud covers only {} pixels",
        e.pixels
    );
    comparison
}

/// Every scene within `bound` (a camera inside the cloud within the inside bound, if lower);
/// returns each scene's errors.
fn assert_scenes_close(names: &[&str], bound: f64) -> Vec<Errors> {
    let gpu = gpu();
    let mut failures = Vec::new();
    let mut errors = Vec::new();
    for name in names {
        let e = compare(&gpu, name).errors();
        let bound = if name.starts_with("inside") {
            bound.min(INSIDE_RELATIVE_ERROR)
        } else {
            bound
        };
        if e.mean > bound {
            failures.push(format!(
                "{name}: mean error {:.3} (allowed {bound})",
                e.mean
            ));
        }
        failures.extend(against_the_record(name, &e));
        errors.push(e);
    }
    assert_no_wgpu_errors(&gpu);
    assert!(failures.is_empty(), "over the bound: {failures:?}");
    errors
}

/// The scenes the octaves' weights were fitted on, with the octaves.
#[test]
fn fit_scenes_match_the_path_tracer() {
    assert_scenes_close(&FIT, FIT_RELATIVE_ERROR);
}

/// The scenes held out of the octaves' fit, the camera inside the cloud among them, with the
/// octaves: each within issue 10's 15%, closer together, and no overall bias (cumulo neither
/// darker nor brighter on average).
#[test]
fn held_out_scenes_match_the_path_tracer_without_bias() {
    let errors = assert_scenes_close(&HELD_OUT, HELD_OUT_RELATIVE_ERROR);
    let (mean, bias) = physical_scenes::mean_and_bias(&errors);
    eprintln!("held-out scenes: mean error {mean:.3}, mean bias {bias:+.3}");
    assert!(
        mean <= HELD_OUT_MEAN_ERROR,
        "held-out mean error {mean:.3} (allowed {HELD_OUT_MEAN_ERROR})"
    );
    assert!(
        bias.abs() <= HELD_OUT_BIAS,
        "held-out bias {bias:+.3} (allowed ±{HELD_OUT_BIAS})"
    );
}

/// The fresh held-out scenes (issue 26: a stratocumulus sheet from below, a towering cumulus, a
/// cluster of three, a thin wisp, a cloud seen from above, another medium), frozen before any
/// further change to the physical model and never used to choose anything, with the octaves:
/// each as it came out, no worse than recorded, and with its silhouette where the path tracer's
/// is. Issue 27's 10% on every scene holds for the default model, the photons
/// ([`computed_multiple_scattering_holds_every_scene`]), not for the octaves.
#[test]
fn fresh_held_out_scenes_hold_their_recorded_errors() {
    let gpu = gpu();
    let mut failures = Vec::new();
    let mut errors = Vec::new();
    for name in FRESH {
        let e = compare_over(&gpu, name, MultipleScattering::Octaves, 500).errors();
        failures.extend(against_the_record(name, &e));
        errors.push(e);
    }
    let (mean, bias) = physical_scenes::mean_and_bias(&errors);
    eprintln!("fresh held-out scenes: mean error {mean:.3}, mean bias {bias:+.3}");
    assert_no_wgpu_errors(&gpu);
    assert!(failures.is_empty(), "against the record: {failures:?}");
}

/// Every silhouette where the path tracer's is (the pixels were picked by cumulo's own coverage
/// until issue 26): over the twenty-three scenes, the IoU of the cloud masks (coverage over
/// 0.2 in cumulo's alpha and in the path tracer's `--coverage` image) at least
/// [`SILHOUETTE_IOU`]; each scene also within [`IOU_DROP`] of its recorded IoU, in the tests
/// above. The coverage does not depend on how the light is scattered: the scenes are rendered
/// with the octaves, which cost less.
#[test]
fn silhouettes_match_the_path_tracer() {
    for name in FIT.iter().chain(&HELD_OUT).chain(&FRESH) {
        assert!(
            RECORDED.iter().any(|(n, ..)| n == name),
            "{name} has no recorded values"
        );
    }
    let gpu = gpu();
    let mut failures = Vec::new();
    for (name, ..) in RECORDED {
        let settings = scene_with(name, MultipleScattering::Octaves);
        let e = rendered(&gpu, name, &settings).errors();
        eprintln!("{name}: silhouette IoU {:.3}", e.iou);
        if e.iou < SILHOUETTE_IOU {
            failures.push(format!("{name}: IoU {:.3}", e.iou));
        }
    }
    assert_no_wgpu_errors(&gpu);
    assert!(
        failures.is_empty(),
        "silhouettes unlike the path tracer's (allowed at least {SILHOUETTE_IOU}): {failures:?}"
    );
}

/// How much darker the far cloud of the two-cloud sky is than alone, over its pixels (the
/// right half of the image): cumulo's and the path tracer's.
fn far_cloud_darkening(both: &Comparison, alone: &Comparison) -> (f64, f64) {
    let right = |i: usize| i as u32 % physical_scenes::WIDTH > physical_scenes::WIDTH / 2;
    let (ours_both, ref_both) = both.mean_luminance(right);
    let (ours_alone, ref_alone) = alone.mean_luminance(right);
    (1.0 - ours_both / ours_alone, 1.0 - ref_both / ref_alone)
}

/// A sky of two clouds along a low sun (issue 25), with the octaves: the near cloud between the
/// sun and the far one. The whole sky within the held-out bound of the path tracer of its
/// exported grid (both
/// clouds over their union), and the far cloud darker than alone by the path tracer's amount
/// within ±25% of it (over the far cloud's pixels, the right half of the image).
#[test]
fn clouds_shade_each_other_as_in_the_path_tracer() {
    let gpu = gpu();
    let both = compare(&gpu, "two-clouds-low-sun");
    let alone = compare_over(
        &gpu,
        "two-clouds-far-alone",
        MultipleScattering::Octaves,
        400,
    );
    let e = both.errors();
    for (name, errors) in [
        ("two-clouds-low-sun", &e),
        ("two-clouds-far-alone", &alone.errors()),
    ] {
        let failure = against_the_record(name, errors);
        assert!(failure.is_none(), "{failure:?}");
    }
    assert!(
        e.mean <= HELD_OUT_RELATIVE_ERROR,
        "two-clouds-low-sun: mean error {:.3} (allowed {HELD_OUT_RELATIVE_ERROR})",
        e.mean
    );
    let (ours, reference) = far_cloud_darkening(&both, &alone);
    eprintln!(
        "the far cloud with the near one between it and the sun: {:.1}% darker than alone, \
         the path tracer {:.1}%",
        ours * 100.0,
        reference * 100.0
    );
    assert!(
        reference > 0.02,
        "the reference scene shows no shading: {reference}"
    );
    assert!(
        (ours - reference).abs() <= 0.25 * reference,
        "darker by {ours:.3}, the path tracer {reference:.3} (allowed ±25% of it)"
    );
    assert_no_wgpu_errors(&gpu);
}

/// The same sky of two clouds with the default photons: each cloud's photons fly
/// through its own grid, the sun's dimmed by the other cloud between (as single scattering is).
/// The sky within issue 27's 10% of the path tracer, and the far cloud darker than alone by the
/// path tracer's amount within ±25% of it.
#[test]
fn photons_see_the_clouds_between_them_and_the_sun() {
    let gpu = gpu();
    let with_photons = |name: &str| {
        let comparison = rendered(&gpu, name, &scene_with(name, MultipleScattering::Photons));
        let e = comparison.errors();
        eprintln!(
            "{name} (photons): mean {:.3}, bias {:+.3}, {} cloud pixels",
            e.mean, e.bias, e.pixels
        );
        comparison
    };
    let both = with_photons("two-clouds-low-sun");
    let alone = with_photons("two-clouds-far-alone");
    for (name, comparison) in [
        ("two-clouds-low-sun", &both),
        ("two-clouds-far-alone", &alone),
    ] {
        let e = comparison.errors();
        assert!(
            e.mean <= COMPUTED_RELATIVE_ERROR && e.bias.abs() <= COMPUTED_BIAS,
            "{name} (photons): mean {:.3}, bias {:+.3} (allowed {COMPUTED_RELATIVE_ERROR}, \
             ±{COMPUTED_BIAS})",
            e.mean,
            e.bias
        );
    }
    let (ours, reference) = far_cloud_darkening(&both, &alone);
    eprintln!(
        "photons: the far cloud {:.1}% darker than alone, the path tracer {:.1}%",
        ours * 100.0,
        reference * 100.0
    );
    assert!(
        (ours - reference).abs() <= 0.25 * reference,
        "darker by {ours:.3}, the path tracer {reference:.3} (allowed ±25% of it)"
    );
    assert_no_wgpu_errors(&gpu);
}

/// The looks people expect, with either model: a darker base when lit from above (front- and
/// side-lit), by about the path tracer's ratio of base to top, and the silver lining of a
/// back-lit cloud (its thin edge, coverage under 0.9, brighter than the thick core, over 0.99,
/// by about the reference's factor).
#[test]
fn darker_base_and_silver_lining_as_in_the_path_tracer() {
    let gpu = gpu();
    let mut failures = Vec::new();
    for model in [MultipleScattering::Photons, MultipleScattering::Octaves] {
        for name in ["front-lit", "side-lit"] {
            let (ours, reference) = compare_over(&gpu, name, model, 1000).base_over_top();
            eprintln!(
                "{name} ({model:?}): base / top luminance {ours:.3} (reference {reference:.3})"
            );
            // As dark as the path tracer's: measured with the octaves 0.760 against 0.733
            // (front-lit, +3.7%) and 0.693 against 0.740 (side-lit, -6.4%), with the photons
            // 0.714 (-2.6%) and 0.730 (-1.4%); bound 10% of the reference's.
            if reference >= 0.9 || ours >= 0.9 || (ours / reference - 1.0).abs() >= 0.10 {
                failures.push(format!(
                    "{name} ({model:?}): base / top {ours:.3}, the path tracer {reference:.3} \
                     (allowed under 0.9 and ±10% of it)"
                ));
            }
        }
        let comparison = compare_over(&gpu, "back-lit", model, 1000);
        let thin = comparison.mean_luminance(|i| comparison.ours[i][3] < 0.9);
        let core = comparison.mean_luminance(|i| comparison.ours[i][3] > 0.99);
        let (ours, reference) = (thin.0 / core.0, thin.1 / core.1);
        eprintln!(
            "back-lit ({model:?}): edge / core luminance {ours:.3} (reference {reference:.3})"
        );
        if reference <= 1.3 || ours <= 1.3 || (ours / reference - 1.0).abs() >= 0.15 {
            failures.push(format!(
                "back-lit ({model:?}): silver lining {ours:.3}, the path tracer {reference:.3} \
                 (allowed over 1.3 and ±15% of it)"
            ));
        }
    }
    assert_no_wgpu_errors(&gpu);
    assert!(failures.is_empty(), "{failures:?}");
}

/// The cloud's soft edge: pixels of coverage between 0.05 and 0.95, where the cloud is neither
/// sky nor opaque body.
fn soft_edge(coverage: &[f32]) -> usize {
    coverage
        .iter()
        .filter(|c| (0.05..0.95).contains(*c))
        .count()
}

/// `physical.detail` pushes the body's surface in and out and cuts billows into its edge: on
/// the front-lit scene the soft edge is wider with it than without it (measured on lavapipe:
/// 689 pixels against 551).
#[test]
fn detail_erosion_makes_the_edges_billowy() {
    let gpu = gpu();
    // The coverage does not depend on how the light is scattered: the octaves cost less.
    let mut settings = scene_with("front-lit", MultipleScattering::Octaves);
    let coverage = |settings: &cumulo::Settings| -> Vec<f32> {
        physical_scenes::render_linear(&gpu, settings)
            .iter()
            .map(|p| p[3])
            .collect()
    };
    let with_detail = soft_edge(&coverage(&settings));
    settings.physical.detail = 0.0;
    let smooth = soft_edge(&coverage(&settings));
    eprintln!("soft edge: {with_detail} pixels with detail, {smooth} without");
    assert!(
        with_detail as f64 >= smooth as f64 * 1.15,
        "detail did not widen the soft edge: {with_detail} vs {smooth} pixels"
    );
    assert_no_wgpu_errors(&gpu);
}

/// Issue 27's bound on every scene: the mean relative luminance error of multiple scattering
/// computed (`physical.multiple = "photons"`, the default) at most 10%.
const COMPUTED_RELATIVE_ERROR: f64 = 0.10;
/// Issue 27's bound on each scene's bias: within ±5%.
const COMPUTED_BIAS: f64 = 0.05;

/// Each scene's mean error and bias with `multiple = "photons"` (the default; at
/// [`TEST_PHOTONS`], the inside views at the default 2 million, traced at once in a renderer's
/// first frame; the view march through the phase's first two bands), as measured on lavapipe
/// on 2026-12-24 (docs/PHYSICAL.md). The records at 2 million (2026-12-23) were within a point
/// of these, but for cluster-of-three's bias (-3.7% then): its three clouds light each other
/// since (cloud_light.rs). Nothing is fitted: the photons follow the settings' own medium and
/// phase.
const COMPUTED_RECORDED: [(&str, f64, f64); 21] = [
    ("front-lit", 0.059, -0.028),
    ("side-lit", 0.059, 0.033),
    ("back-lit", 0.044, -0.010),
    ("wide-cloud", 0.053, 0.004),
    ("dense-low-sun", 0.069, -0.044),
    ("inside-cumulus", 0.095, 0.022),
    ("thin-front", 0.059, -0.034),
    ("thin-overhead", 0.070, 0.039),
    ("small-cloud", 0.051, -0.002),
    ("below", 0.035, -0.009),
    ("inside", 0.072, -0.016),
    ("one-lobe", 0.046, 0.003),
    ("back-low-thin", 0.054, -0.023),
    ("thin-high-side", 0.072, 0.042),
    ("mid-overhead", 0.060, 0.026),
    ("sheet-from-below", 0.059, -0.009),
    ("towering", 0.060, -0.005),
    ("cluster-of-three", 0.064, -0.016),
    ("thin-wisp", 0.063, 0.016),
    ("from-above", 0.064, -0.034),
    ("strong-forward", 0.094, -0.025),
];

/// Multiple scattering computed by photons from the sun and the sky, on every fit, held-out
/// and fresh held-out scene with the same settings as the octave model's: each scene's mean
/// error within issue 27's 10% and no more than 2 points over its record, its bias within
/// issue 27's ±5%. The
/// photons' seed is fixed and their sums are integers, so a run repeats its numbers exactly on
/// one driver, and GL's llvmpipe read the same to 0.1 points (below, thin-wisp,
/// strong-forward; measured 2026-12-20 with the tracer of then); the 2 points are twenty times
/// that, for other drivers' rounding. Another seed moves the views from inside the most
/// (inside-cumulus 9.2% to 9.9%, bias −1.7% to +3.7%, before the second band): they see a few
/// cells up close.
#[test]
fn computed_multiple_scattering_holds_every_scene() {
    let gpu = gpu();
    let mut failures = Vec::new();
    assert_eq!(
        cumulo::Settings::default().physical.multiple,
        MultipleScattering::Photons,
        "the photons are the default"
    );
    for (name, recorded_mean, recorded_bias) in COMPUTED_RECORDED {
        let e = rendered(&gpu, name, &scene_with(name, MultipleScattering::Photons)).errors();
        eprintln!(
            "{name} (photons): mean {:.3} (recorded {recorded_mean:.3}), bias {:+.3}",
            e.mean, e.bias
        );
        let bound = COMPUTED_RELATIVE_ERROR.min(recorded_mean + REGRESSION);
        if e.mean > bound {
            failures.push(format!(
                "{name}: mean error {:.3} (allowed {bound:.3})",
                e.mean
            ));
        }
        if e.bias.abs() > COMPUTED_BIAS {
            failures.push(format!(
                "{name}: bias {:+.3} (recorded {recorded_bias:+.3}, allowed ±{COMPUTED_BIAS:.3})",
                e.bias
            ));
        }
    }
    assert_no_wgpu_errors(&gpu);
    assert!(
        failures.is_empty(),
        "computed multiple scattering: {failures:?}"
    );
}

/// Issue 28's bound on a whole sky: the mean relative luminance error over its cloud pixels at
/// most 15%.
const SKY_RELATIVE_ERROR: f64 = 0.15;
/// Issue 28's bound on the bias: each sky's signed error within ±5%, and the four skies' mean.
const SKY_BIAS: f64 = 0.05;

/// Each sky scene's mean error, bias and silhouette IoU in physical lighting as the sky presets
/// draw it, the clouds lighting each other (`field.light_each_other`, cloud_light.rs), measured
/// on lavapipe on 2026-12-24 (docs/PHYSICAL.md, "Whole skies"). Without that light they read
/// 0.099, 0.061, 0.065, 0.113 and biases -0.061, -0.034, -0.041, -0.028.
const SKY_RECORDED: [(&str, f64, f64, f64); 4] = [
    ("sky-high-sun", 0.088, -0.027, 0.975),
    ("sky-low-sun-behind", 0.057, -0.030, 0.962),
    ("sky-low-sun-ahead", 0.063, -0.038, 0.957),
    ("sky-deck-below", 0.110, 0.001, 0.985),
];

/// Whole skies against the path tracer: each of the four sky scenes (a few cumulus under a high
/// sun, a low sun behind the camera, a low sun in view, a stratocumulus deck from below), every
/// cloud the frame prepared summed into one grid and path-traced under the same daylight sky:
/// each within issue 28's 15% mean error and no more than 2 points over its record, its bias
/// within issue 28's ±5% and 2 points of its record, its silhouette as the path tracer's; the
/// four biases' mean within ±5% too.
#[test]
fn whole_skies_match_the_path_tracer() {
    let gpu = gpu();
    let mut failures = Vec::new();
    let mut biases = Vec::new();
    assert_eq!(SKY.len(), SKY_RECORDED.len());
    for (name, recorded_mean, recorded_bias, recorded_iou) in SKY_RECORDED {
        assert!(SKY.contains(&name), "{name} is not a sky scene");
        let comparison = compare_over(&gpu, name, MultipleScattering::Photons, 900);
        let e = comparison.errors();
        eprintln!(
            "{name}: mean {:.3} (recorded {recorded_mean:.3}), bias {:+.3} (recorded \
             {recorded_bias:+.3}), IoU {:.3} (recorded {recorded_iou:.3})",
            e.mean, e.bias, e.iou
        );
        let bound = SKY_RELATIVE_ERROR.min(recorded_mean + REGRESSION);
        if e.mean > bound {
            failures.push(format!(
                "{name}: mean error {:.3} (allowed {bound:.3})",
                e.mean
            ));
        }
        if (e.bias - recorded_bias).abs() > REGRESSION || e.bias.abs() > SKY_BIAS {
            failures.push(format!(
                "{name}: bias {:+.3}, recorded {recorded_bias:+.3} (allowed ±{REGRESSION} of \
                 it, and ±{SKY_BIAS})",
                e.bias
            ));
        }
        let iou = SILHOUETTE_IOU.max(recorded_iou - IOU_DROP);
        if e.iou < iou {
            failures.push(format!(
                "{name}: silhouette IoU {:.3} (allowed {iou:.3})",
                e.iou
            ));
        }
        biases.push(e.bias);
    }
    let bias = biases.iter().sum::<f64>() / biases.len() as f64;
    eprintln!("whole skies: mean bias {bias:+.3}");
    if bias.abs() > SKY_BIAS {
        failures.push(format!(
            "the skies' mean bias {bias:+.3} (allowed ±{SKY_BIAS})"
        ));
    }
    assert_no_wgpu_errors(&gpu);
    assert!(failures.is_empty(), "whole skies: {failures:?}");
}

/// A fresh whole sky (`tests/physical/sky-fresh-towers.toml`): the `towering-cumulus` preset's
/// field as it ships (gathered), 0.45 of the sky, the sun 30° up to the side, chosen on
/// 2026-12-24 after the clouds began to light each other and never used to choose anything.
/// Its reference is at 64 samples a pixel (the others' 256 and 512), whose own noise reads as
/// most of the mean error (16.1%, with or without the light between clouds), so only its
/// bias, which that noise does not move, and its silhouette are held: the bias within issue
/// 28's ±5% and 2 points of its record (−4.2%; −5.9% with `field.light_each_other` off), the
/// IoU at least 0.95 (0.976).
#[test]
fn a_fresh_sky_holds_its_bias() {
    let gpu = gpu();
    let name = "sky-fresh-towers";
    let e = compare_over(&gpu, name, MultipleScattering::Photons, 900).errors();
    let recorded = -0.042;
    assert!(
        e.bias.abs() <= SKY_BIAS && (e.bias - recorded).abs() <= REGRESSION,
        "{name}: bias {:+.3}, recorded {recorded:+.3} (allowed ±{REGRESSION} of it, and \
         ±{SKY_BIAS}); mean error {:.3}",
        e.bias,
        e.mean
    );
    assert!(
        e.iou >= SILHOUETTE_IOU,
        "{name}: silhouette IoU {:.3}",
        e.iou
    );
    assert_no_wgpu_errors(&gpu);
}

/// The largest mean relative luminance error allowed for a cloud read from an OpenVDB file
/// (issue 30: 15%).
const VDB_RELATIVE_ERROR: f64 = 0.15;

/// The scenes of clouds read from OpenVDB files (issue 30), each path-traced from the voxels
/// OpenVDB itself reads.
const VDB_SCENES: [&str; 2] = ["vdb-noise", "vdb-torus-back"];

/// Clouds read from OpenVDB files (issue 30): `tests/vdb/noise.vdb` (40 x 24 x 40 voxels)
/// box-filtered to a 32³ extinction grid under a high side sun, and `tests/vdb/torus.vdb` (its
/// 34 x 10 x 34 active voxels) filtered to 64³ (finer than the grid in y) under a low sun
/// behind it, both written by OpenVDB 10 and lit by the photons (the default), each against
/// the path tracer's render of the voxels OpenVDB itself reads from the file
/// (tools/vdb_reference.py: not cumulo's reader, not its filtered grid): within the 15%
/// over the cloud's pixels, its silhouette as the path tracer's.
#[test]
fn vdb_grids_match_the_path_tracer() {
    let gpu = gpu();
    let mut failures = Vec::new();
    for name in VDB_SCENES {
        let mut settings = scene_with(name, MultipleScattering::Photons);
        let file = settings.source.vdb.clone().expect("the scene's grid");
        let bytes = std::fs::read(physical_scenes::scene_path(&file)).expect("the grid's file");
        let grid = cumulo::vdb::DensityGrid::read(&file, &bytes, &settings.source.vdb_grid)
            .unwrap_or_else(|e| panic!("{e}"));
        Arc::new(grid).apply(&mut settings).expect("the grid fits");
        let e = rendered(&gpu, name, &settings).errors();
        eprintln!(
            "{name}: {} cloud pixels, mean relative luminance error {:.3}, median {:.3}, 90th \
             percentile {:.3}, bias {:+.3}; silhouette IoU {:.3}",
            e.pixels, e.mean, e.median, e.p90, e.bias, e.iou
        );
        if e.pixels <= 900 {
            failures.push(format!("{name}: the cloud covers only {} pixels", e.pixels));
        }
        if e.mean > VDB_RELATIVE_ERROR {
            failures.push(format!(
                "{name}: mean error {:.3} (allowed {VDB_RELATIVE_ERROR})",
                e.mean
            ));
        }
        if e.iou < SILHOUETTE_IOU {
            failures.push(format!("{name}: silhouette IoU {:.3}", e.iou));
        }
    }
    assert_no_wgpu_errors(&gpu);
    assert!(failures.is_empty(), "{failures:?}");
}

/// A paper-lit VDB grid against the path tracer's render of the same grid (issue 30): its
/// silhouette, at the path tracer's area, and the brightness of its two sides.
struct PaperGrid {
    /// The IoU of the path tracer's silhouette (coverage over `CLOUD_COVERAGE`) and ours at
    /// the same area (the as many pixels of ours that are most covered). Paper lighting's
    /// opacity is the noise's (`noise.opacity`), not the grid's σt, so the area is matched
    /// and the shape compared.
    iou: f64,
    /// The path tracer's silhouette's pixels.
    pixels: usize,
    /// The mean luminance of the cloud's colour (straight, not premultiplied) over its pixels
    /// (ours at that area) left of their centre, then right of it.
    sides: [f64; 2],
}

/// Scene `name`'s grid in paper lighting (its sun moved to `sun_x` along x if given) against
/// the scene's path-traced coverage.
fn paper_grid(gpu: &cumulo::headless::GpuContext, name: &str, sun_x: Option<f32>) -> PaperGrid {
    let mut settings = physical_scenes::scene(name);
    let file = settings.source.vdb.clone().expect("the scene's grid");
    let bytes = std::fs::read(physical_scenes::scene_path(&file)).expect("the grid's file");
    let grid = cumulo::vdb::DensityGrid::read(&file, &bytes, &settings.source.vdb_grid)
        .unwrap_or_else(|e| panic!("{e}"));
    Arc::new(grid).apply(&mut settings).expect("the grid fits");
    settings.lighting = cumulo::Lighting::Paper;
    if let Some(x) = sun_x {
        settings.sun.position[0] = x;
    }
    let (width, height) = (physical_scenes::WIDTH, physical_scenes::HEIGHT);
    let camera = cumulo::CameraMatrices::from_camera(
        &cumulo::Camera::from(&settings.camera),
        width as f32 / height as f32,
    );
    let ours = common::over_transparency(gpu, &settings, camera, width, height);
    let theirs = physical_scenes::reference_coverage(name);
    let silhouette: Vec<bool> = theirs
        .iter()
        .map(|&c| c > physical_scenes::CLOUD_COVERAGE)
        .collect();
    let pixels = silhouette.iter().filter(|&&s| s).count();
    let mut by_coverage: Vec<usize> = (0..ours.len()).collect();
    by_coverage.sort_by(|&a, &b| ours[b][3].total_cmp(&ours[a][3]));
    let mut cloud = vec![false; ours.len()];
    for &i in &by_coverage[..pixels] {
        cloud[i] = true;
    }
    let width = physical_scenes::WIDTH as usize;
    let centre = by_coverage[..pixels]
        .iter()
        .map(|&i| (i % width) as f64)
        .sum::<f64>()
        / pixels.max(1) as f64;
    let mut sides = [(0.0f64, 0usize); 2];
    for &i in &by_coverage[..pixels] {
        let [r, g, b, a] = ours[i];
        let side = usize::from((i % width) as f64 >= centre);
        sides[side].0 += f64::from((0.2126 * r + 0.7152 * g + 0.0722 * b) / a.max(1e-3));
        sides[side].1 += 1;
    }
    PaperGrid {
        iou: common::iou(&cloud, &silhouette),
        pixels,
        sides: sides.map(|(sum, n)| sum / n.max(1) as f64),
    }
}

/// The paper-lit grids' silhouettes against the path tracer's at the same area, each at least
/// its record less 0.05 (measured on lavapipe: `vdb-noise` 0.746, its thin outlying wisps
/// below `source.vdb_inside` and not drawn; `vdb-torus-back` 0.964).
const PAPER_GRID_IOU: [(&str, f64); 2] = [("vdb-noise", 0.746), ("vdb-torus-back", 0.964)];

/// OpenVDB grids in paper lighting (issue 30): the grid packed into billboards
/// (`vdb/billboards.rs`), voxelized and lit from the sun as the paper's method lights any
/// cloud. Each of the two VDB scenes stands where the path tracer's render of the same voxels
/// does (the silhouettes' IoU at the same area, [`PAPER_GRID_IOU`]), and its lit side follows
/// the sun: with the sun moved to either side (x = ±40), the side of the cloud toward it is the
/// brighter, both ways, by at least a tenth of the mean (measured: see the printed lines).
#[test]
fn vdb_grids_in_paper_lighting_stand_as_the_grid_and_are_lit_from_the_sun() {
    let gpu = gpu();
    let mut failures = Vec::new();
    for (name, record) in PAPER_GRID_IOU {
        let m = paper_grid(&gpu, name, None);
        eprintln!(
            "{name} in paper lighting: silhouette IoU {:.3} over {} pixels",
            m.iou, m.pixels
        );
        if m.iou < record - 0.05 {
            failures.push(format!(
                "{name}: silhouette IoU {:.3} (record {record})",
                m.iou
            ));
        }
        // The camera looks along +z: the world's +x is the image's left.
        for (sun_x, lit) in [(40.0, 0), (-40.0, 1)] {
            let sides = paper_grid(&gpu, name, Some(sun_x)).sides;
            let lead = (sides[lit] - sides[1 - lit]) / (0.5 * (sides[0] + sides[1]));
            eprintln!("{name}, the sun at x = {sun_x}: sides {sides:.4?}, the lit side {lead:+.3} of the mean");
            if lead.is_nan() || lead < 0.1 {
                failures.push(format!(
                    "{name}, the sun at x = {sun_x}: the lit side leads by {lead:.3}"
                ));
            }
        }
    }
    assert_no_wgpu_errors(&gpu);
    assert!(failures.is_empty(), "{failures:?}");
}
