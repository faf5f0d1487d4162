//! `cumulo bench`: frame times of a fixed scene, per pass on the GPU (timestamp queries) and on
//! the CPU, over many frames after a warm-up, as median and 95th percentile; optionally swept
//! over billboards, image size, volume and light-map resolution and cone steps.

use std::time::Instant;

use anyhow::{bail, Context, Result};
use cumulo::headless::{GpuContext, OffscreenTarget};
use cumulo::timing::TIMED_PASSES;
use cumulo::{Camera, Renderer, Settings};
use cumulo_viewer::world::World;
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// What one benchmark run measures.
#[derive(Clone, Debug)]
pub struct BenchPlan {
    /// The scene.
    pub settings: Settings,
    /// Image size.
    pub size: (u32, u32),
    /// Frames measured.
    pub frames: u32,
    /// Frames rendered first and not measured.
    pub warmup: u32,
    /// Orbit the camera once around the cloud over the measured frames (else still).
    pub orbit: bool,
}

/// Median and 95th percentile of a series, milliseconds.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// Median.
    pub median_ms: f64,
    /// 95th percentile.
    pub p95_ms: f64,
}

impl Summary {
    fn of(values: &mut [f64]) -> Self {
        if values.is_empty() {
            return Self {
                median_ms: f64::NAN,
                p95_ms: f64::NAN,
            };
        }
        values.sort_by(f64::total_cmp);
        let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
        Self {
            median_ms: at(0.5),
            p95_ms: at(0.95),
        }
    }
}

/// One measured configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Measurement {
    /// What was varied, e.g. `billboards=200`, or `preset` for the scene as given.
    pub label: String,
    /// Image width and height.
    pub size: [u32; 2],
    /// Number of billboards.
    pub billboards: usize,
    /// Frames measured.
    pub frames: u32,
    /// GPU time of each pass, by name (empty without timestamp queries).
    pub gpu_passes: Vec<(String, Summary)>,
    /// GPU time of the whole frame (the passes summed).
    pub gpu_frame: Option<Summary>,
    /// CPU time to record and submit a frame (settings upload, sorting, encoding).
    pub cpu_frame: Summary,
    /// Wall time of a frame including waiting for the GPU.
    pub wall_frame: Summary,
    /// A cloudscape's last frame: clouds alive, culled (outside the view), drawn.
    #[serde(default)]
    pub clouds: Option<[u32; 3]>,
    /// GPU memory of a cloudscape's pool of cloud resources, bytes.
    #[serde(default)]
    pub cloud_pool_bytes: Option<u64>,
    /// The last frame's RGBA8 pixels, for comparing images.
    #[serde(skip, default)]
    pub last_image: Vec<u8>,
}

impl Measurement {
    /// The frame time to compare runs by: the wall time of a frame, from recording to the
    /// GPU's finishing it. (Per-pass timestamps can miss work: lavapipe's compute-pass
    /// timestamps read near zero however long the dispatch takes.)
    pub fn frame_ms(&self) -> f64 {
        self.wall_frame.median_ms
    }
}

/// The first implementation and the optimised frame of one configuration, measured in the
/// same run.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// The configuration.
    pub label: String,
    /// Median frame of the first implementation (`performance` all off), ms.
    pub first_implementation_ms: f64,
    /// Median frame of the optimised one (the settings' `performance`), ms.
    pub optimised_ms: f64,
    /// `first_implementation_ms / optimised_ms`.
    pub speedup: f64,
    /// The two last frames' mean absolute difference, in 1/255 steps (every channel).
    pub image_mean_difference: f64,
    /// The share of pixels where a channel differs by more than 16/255.
    pub image_share_over_16: f64,
    /// Where the configuration draws the clouds at fewer pixels (`render_scale` below 1 or
    /// temporal reuse): the same `performance` at full resolution, measured in the same run.
    pub full_resolution: Option<FullResolution>,
}

/// The optimised frame against the same settings at full resolution (no render scale, no
/// temporal reuse).
#[derive(Clone, Debug, Serialize)]
pub struct FullResolution {
    /// Median frame at full resolution, ms.
    pub full_resolution_ms: f64,
    /// `full_resolution_ms / optimised_ms`.
    pub speedup: f64,
    /// The two last frames' mean absolute difference, in 1/255 steps.
    pub image_mean_difference: f64,
    /// The share of pixels where a channel differs by more than 16/255.
    pub image_share_over_16: f64,
}

impl Comparison {
    /// Compares two measurements of the same configuration, and the optimised one with its
    /// full-resolution twin where there is one.
    pub fn new(
        first: &Measurement,
        optimised: &Measurement,
        full_resolution: Option<&Measurement>,
    ) -> Self {
        let (mean, share) = image_difference(&first.last_image, &optimised.last_image);
        Self {
            label: optimised.label.clone(),
            first_implementation_ms: first.frame_ms(),
            optimised_ms: optimised.frame_ms(),
            speedup: first.frame_ms() / optimised.frame_ms(),
            image_mean_difference: mean,
            image_share_over_16: share,
            full_resolution: full_resolution.map(|full| {
                let (mean, share) = image_difference(&full.last_image, &optimised.last_image);
                FullResolution {
                    full_resolution_ms: full.frame_ms(),
                    speedup: full.frame_ms() / optimised.frame_ms(),
                    image_mean_difference: mean,
                    image_share_over_16: share,
                }
            }),
        }
    }
}

/// The plan's settings at full resolution (render scale 1, no temporal reuse), where the plan
/// draws the clouds at fewer pixels.
pub fn full_resolution_twin(plan: &BenchPlan) -> Option<BenchPlan> {
    let performance = &plan.settings.performance;
    if performance.render_scale >= 1.0 && performance.temporal_phases <= 1 {
        return None;
    }
    let mut twin = plan.clone();
    twin.settings.performance.render_scale = 1.0;
    twin.settings.performance.temporal_phases = 1;
    Some(twin)
}

/// Mean absolute difference (1/255 steps) and share of pixels more than 16/255 off, of two
/// RGBA8 images of the same size (alpha is ignored).
pub fn image_difference(a: &[u8], b: &[u8]) -> (f64, f64) {
    if a.len() != b.len() || a.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let (mut sum, mut over) = (0u64, 0u64);
    for (pa, pb) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        let worst = (0..3).map(|c| pa[c].abs_diff(pb[c])).max().unwrap_or(0);
        sum += (0..3)
            .map(|c| u64::from(pa[c].abs_diff(pb[c])))
            .sum::<u64>();
        over += u64::from(worst > 16);
    }
    let pixels = (a.len() / 4) as f64;
    (sum as f64 / (pixels * 3.0), over as f64 / pixels)
}

/// Renders `plan.warmup + plan.frames` frames and measures the last `plan.frames`.
pub fn measure(context: &GpuContext, plan: &BenchPlan, label: &str) -> Result<Measurement> {
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let (width, height) = plan.size;
    let target = OffscreenTarget::new(&context.device, width, height, format)?;
    let mut renderer = Renderer::new(&context.device, &context.queue, format, &plan.settings)?;
    let mut world = World::new(&context.device, format, &plan.settings);
    let base = Camera::from(&plan.settings.camera);
    let center = Vec3::from(plan.settings.volume.position);
    let mut per_pass: Vec<Vec<f64>> = vec![Vec::new(); TIMED_PASSES.len()];
    let (mut cpu, mut wall, mut gpu_total) = (Vec::new(), Vec::new(), Vec::new());
    for frame in 0..plan.warmup + plan.frames {
        let mut camera = base;
        if plan.orbit {
            let angle = std::f32::consts::TAU * frame as f32 / plan.frames.max(1) as f32;
            let offset = base.position - center;
            camera.position = center + glam::Quat::from_rotation_y(angle) * offset;
            camera.target = center;
        }
        let start = Instant::now();
        let mut encoder = context.device.create_command_encoder(&Default::default());
        world.render(
            &context.device,
            &context.queue,
            &mut encoder,
            &mut renderer,
            &target.target(),
            &camera,
            frame as f32 / 30.0,
        )?;
        context.queue.submit([encoder.finish()]);
        renderer.after_submit();
        let recorded = start.elapsed();
        let _ = context.device.poll(wgpu::PollType::wait_indefinitely());
        let finished = start.elapsed();
        if frame < plan.warmup {
            continue;
        }
        cpu.push(recorded.as_secs_f64() * 1e3);
        wall.push(finished.as_secs_f64() * 1e3);
        if let Some(timings) = renderer.gpu_timings() {
            for (series, ms) in per_pass.iter_mut().zip(timings.milliseconds) {
                series.push(ms);
            }
            gpu_total.push(timings.total());
        }
    }
    let errors = context.take_errors();
    if !errors.is_empty() {
        bail!("the GPU reported errors:\n{}", errors.join("\n"));
    }
    let last_image = context.read_texture(&target.texture, 0);
    let has_gpu = !gpu_total.is_empty();
    Ok(Measurement {
        label: label.to_string(),
        size: [width, height],
        billboards: renderer.spheres().len(),
        frames: plan.frames,
        gpu_passes: if has_gpu {
            TIMED_PASSES
                .iter()
                .zip(per_pass.iter_mut())
                .map(|(name, series)| (name.to_string(), Summary::of(series)))
                .collect()
        } else {
            Vec::new()
        },
        gpu_frame: has_gpu.then(|| Summary::of(&mut gpu_total)),
        cpu_frame: Summary::of(&mut cpu),
        wall_frame: Summary::of(&mut wall),
        clouds: renderer.cloudscape().map(|sky| {
            let stats = sky.stats();
            [stats.clouds, stats.culled, stats.drawn]
        }),
        cloud_pool_bytes: renderer.cloudscape().map(|_| renderer.gpu_bytes()),
        last_image,
    })
}

/// One swept variable and its values, from `NAME=v1,v2,...`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// `billboards`, `size`, `volume`, `light-map`, `steps`, `lighting` (`paper`,
    /// `physical`), `scene` (`none`, `valley`: the demo world's terrain), `render-scale`
    /// (the clouds' share of the resolution per axis, 0.25 to 1) or `temporal` (temporal
    /// reuse's phases: 1, 4, 16) or `clouds` (a cloudscape of that many hand-placed clouds,
    /// a tenth of them in view and the rest behind the camera; [`cloud_sweep`]).
    pub name: String,
    /// The values as written.
    pub values: Vec<String>,
}

/// The variables `--sweep` knows.
pub const SWEEP_NAMES: [&str; 17] = [
    "billboards",
    "size",
    "volume",
    "light-map",
    "steps",
    "lighting",
    "multiple",
    "scene",
    "render-scale",
    "temporal",
    "revoxelize",
    "grids-per-frame",
    "clouds",
    "gathering",
    "atmosphere",
    "shafts",
    "light-each-other",
];

impl std::str::FromStr for Sweep {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let (name, values) = text.split_once('=').ok_or_else(|| {
            format!(
                "`{text}` is not NAME=v1,v2,...; NAME is one of {}",
                SWEEP_NAMES.join(", ")
            )
        })?;
        if !SWEEP_NAMES.contains(&name) {
            return Err(format!(
                "unknown sweep `{name}`: use one of {}",
                SWEEP_NAMES.join(", ")
            ));
        }
        let values: Vec<String> = values
            .split(',')
            .map(|v| v.trim().to_string())
            .filter(|v| !v.is_empty())
            .collect();
        if values.is_empty() {
            return Err(format!("the sweep `{name}` has no values"));
        }
        Ok(Self {
            name: name.to_string(),
            values,
        })
    }
}

/// A saved run (`--json`), for `--replot`.
pub struct SavedRun {
    /// Its sweeps, from its measurements' labels `NAME=VALUE`.
    pub sweeps: Vec<Sweep>,
    /// Its measurements.
    pub measurements: Vec<Measurement>,
    /// Its first-implementation measurements.
    pub first_implementation: Vec<Measurement>,
    /// A `clouds=` sweep's clouds in view alone.
    pub in_view_alone: Vec<Measurement>,
}

/// Reads a saved run (`--json`).
pub fn saved_run(text: &str) -> Result<SavedRun> {
    #[derive(Deserialize)]
    struct Saved {
        measurements: Vec<Measurement>,
        #[serde(default)]
        first_implementation: Vec<Measurement>,
        #[serde(default)]
        clouds_in_view_alone: Vec<Measurement>,
    }
    let saved: Saved = serde_json::from_str(text).context("reading the saved run")?;
    let mut sweeps: Vec<Sweep> = Vec::new();
    for m in &saved.measurements {
        let Some((name, value)) = m.label.split_once('=') else {
            continue;
        };
        match sweeps.iter_mut().find(|s| s.name == name) {
            Some(sweep) => sweep.values.push(value.to_string()),
            None => sweeps.push(Sweep {
                name: name.to_string(),
                values: vec![value.to_string()],
            }),
        }
    }
    Ok(SavedRun {
        sweeps,
        measurements: saved.measurements,
        first_implementation: saved.first_implementation,
        in_view_alone: saved.clouds_in_view_alone,
    })
}

/// The plan for one value of a sweep.
pub fn apply_sweep(base: &BenchPlan, name: &str, value: &str) -> Result<BenchPlan> {
    let mut plan = base.clone();
    let number = || -> Result<u32> {
        value
            .parse::<u32>()
            .with_context(|| format!("sweep {name}: `{value}` is not a whole number"))
    };
    match name {
        "billboards" => {
            plan.settings.billboards.count = number()?;
            plan.settings.billboards.extra.clear();
        }
        "size" => {
            plan.size = crate::parse_size(value).map_err(|e| anyhow::anyhow!("sweep size: {e}"))?;
        }
        "volume" => plan.settings.volume.resolution = number()?,
        "light-map" => plan.settings.volume.light_map_resolution = number()?,
        "steps" => plan.settings.cone_trace.steps = number()?,
        "lighting" => {
            // `--lighting`'s names.
            let choice = <crate::LightingChoice as clap::ValueEnum>::from_str(value, false)
                .map_err(|_| {
                    anyhow::anyhow!("sweep lighting: `{value}` is not `paper` or `physical`")
                })?;
            plan.settings.lighting = choice.into();
        }
        "multiple" => {
            plan.settings.physical.multiple = match value {
                "octaves" => cumulo::MultipleScattering::Octaves,
                "photons" => cumulo::MultipleScattering::Photons,
                other => bail!("sweep multiple: `{other}` is not `octaves` or `photons`"),
            }
        }
        "render-scale" => {
            plan.settings.performance.render_scale = value
                .parse()
                .with_context(|| format!("sweep render-scale: `{value}` is not a number"))?;
        }
        "temporal" => plan.settings.performance.temporal_phases = number()?,
        "revoxelize" => {
            plan.settings.performance.revoxelize_voxels = value
                .parse()
                .with_context(|| format!("sweep revoxelize: `{value}` is not a number"))?;
        }
        "grids-per-frame" => plan.settings.performance.grids_per_frame = number()?,
        "gathering" => {
            plan.settings.field.weather.gathering = value
                .parse()
                .with_context(|| format!("sweep gathering: `{value}` is not a number"))?;
        }
        "clouds" => {
            let count = number()?;
            plan.settings.field = cloud_sweep(&plan.settings, count, false);
        }
        "atmosphere" => {
            plan.settings.atmosphere.enabled = match value {
                "off" => false,
                "on" => true,
                other => bail!("sweep atmosphere: `{other}` is not `off` or `on`"),
            }
        }
        "shafts" => {
            plan.settings.atmosphere.light_shafts = match value {
                "off" => false,
                "on" => true,
                other => bail!("sweep shafts: `{other}` is not `off` or `on`"),
            }
        }
        "light-each-other" => {
            plan.settings.field.light_each_other = match value {
                "off" => false,
                "on" => true,
                other => bail!("sweep light-each-other: `{other}` is not `off` or `on`"),
            }
        }
        "scene" => {
            plan.settings.terrain.enabled = match value {
                "none" => false,
                "valley" => true,
                other => bail!("sweep scene: `{other}` is not `none` or `valley`"),
            }
        }
        other => bail!("unknown sweep `{other}`"),
    }
    plan.settings
        .validate()
        .with_context(|| format!("sweep {name}={value}"))?;
    Ok(plan)
}

/// The clouds of `clouds=COUNT`: a cloudscape with no field clouds and `count` hand-placed
/// cumulus, a tenth of them (at least one) scattered in view of the settings' camera between 30
/// and 150 units away, the others as far behind the camera (outside the view). With
/// `visible_only`, only those in view.
pub fn cloud_sweep(settings: &Settings, count: u32, visible_only: bool) -> cumulo::FieldParams {
    let camera = Camera::from(&settings.camera);
    let forward = (camera.target - camera.position).normalize();
    let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
    let up = right.cross(forward);
    let tan_y = (camera.fov_y_radians * 0.5).tan();
    let in_view = count.div_ceil(10).max(1).min(count);
    // A low-discrepancy spread (Halton, bases 2, 3, 5).
    let halton = |mut i: u32, base: u32| {
        let (mut f, mut r) = (1.0f32, 0.0f32);
        i += 1;
        while i > 0 {
            f /= base as f32;
            r += f * (i % base) as f32;
            i /= base;
        }
        r
    };
    let placed = (0..count)
        .filter(|&i| !visible_only || i < in_view)
        .map(|i| {
            let depth = 30.0 + 120.0 * halton(i, 3);
            let across = (2.0 * halton(i, 2) - 1.0) * 0.8 * depth * tan_y * 16.0 / 9.0;
            let high = (2.0 * halton(i, 5) - 1.0) * 0.6 * depth * tan_y;
            let along = if i < in_view { depth } else { -depth };
            let centre = camera.position + forward * along + right * across + up * high;
            cumulo::field::PlacedCloud {
                centre: centre.into(),
                half_extent: [4.5, 3.5, 4.5],
                kind: cumulo::field::CloudType::Cumulus,
                seed: u64::from(i) + 1,
            }
        })
        .collect();
    cumulo::FieldParams {
        enabled: true,
        coverage: 0.0,
        placed,
        // Every cloud in view is drawn.
        max_visible: settings
            .field
            .max_visible
            .max(in_view)
            .min(cumulo::field::MAX_VISIBLE_CLOUDS),
        ..settings.field.clone()
    }
}

/// A readable table of measurements.
pub fn table(measurements: &[Measurement]) -> String {
    let mut out = String::new();
    let mut header = format!("{:<22} {:>10} {:>7}", "configuration", "size", "boards");
    for name in TIMED_PASSES {
        header += &format!(" {:>14}", short(name));
    }
    header += &format!(
        " {:>14} {:>14} {:>14}\n",
        "GPU frame", "CPU frame", "wall frame"
    );
    out += &header;
    out += &format!("{:<22} {:>10} {:>7}", "", "", "");
    for _ in 0..TIMED_PASSES.len() + 3 {
        out += &format!(" {:>14}", "median/p95 ms");
    }
    out += "\n";
    for m in measurements {
        out += &format!(
            "{:<22} {:>10} {:>7}",
            m.label,
            format!("{}x{}", m.size[0], m.size[1]),
            m.billboards
        );
        if m.gpu_passes.is_empty() {
            for _ in TIMED_PASSES {
                out += &format!(" {:>14}", "n/a");
            }
        } else {
            for (_, summary) in &m.gpu_passes {
                out += &format!(" {:>14}", cell(summary));
            }
        }
        let gpu = m.gpu_frame.as_ref().map_or("n/a".to_string(), cell);
        out += &format!(
            " {:>14} {:>14} {:>14}\n",
            gpu,
            cell(&m.cpu_frame),
            cell(&m.wall_frame)
        );
    }
    out
}

/// A readable table of a `clouds=` sweep: each configuration's frame against its clouds in
/// view alone (`... in view alone`), measured in the same run.
pub fn clouds_table(measurements: &[Measurement], alone: &[Measurement]) -> String {
    let mut out = format!(
        "{:<16} {:>8} {:>8} {:>8} {:>12} {:>16} {:>9} {:>10}\n",
        "configuration",
        "clouds",
        "culled",
        "drawn",
        "frame ms",
        "in view alone ms",
        "ratio",
        "pool MB"
    );
    for m in measurements {
        let Some([clouds, culled, drawn]) = m.clouds else {
            continue;
        };
        let twin = alone
            .iter()
            .find(|a| a.label == format!("{} in view alone", m.label));
        let (alone_ms, ratio) = match twin {
            Some(a) => (
                format!("{:.2}", a.frame_ms()),
                format!("{:.3}x", m.frame_ms() / a.frame_ms()),
            ),
            None => ("(all in view)".into(), "".into()),
        };
        out += &format!(
            "{:<16} {:>8} {:>8} {:>8} {:>12.2} {:>16} {:>9} {:>10.1}\n",
            m.label,
            clouds,
            culled,
            drawn,
            m.frame_ms(),
            alone_ms,
            ratio,
            m.cloud_pool_bytes.unwrap_or(0) as f64 / 1e6
        );
    }
    out
}

/// A readable table of comparisons.
pub fn comparison_table(comparisons: &[Comparison]) -> String {
    let mut out = format!(
        "{:<22} {:>16} {:>12} {:>8} {:>14} {:>14}\n",
        "configuration", "first impl. ms", "optimised ms", "speedup", "mean diff/255", "px >16/255"
    );
    for c in comparisons {
        out += &format!(
            "{:<22} {:>16.2} {:>12.2} {:>7.2}x {:>14.3} {:>13.4}%\n",
            c.label,
            c.first_implementation_ms,
            c.optimised_ms,
            c.speedup,
            c.image_mean_difference,
            c.image_share_over_16 * 100.0
        );
    }
    let fewer: Vec<_> = comparisons
        .iter()
        .filter_map(|c| c.full_resolution.as_ref().map(|full| (c, full)))
        .collect();
    if !fewer.is_empty() {
        out += &format!(
            "\n{:<22} {:>16} {:>12} {:>8} {:>14} {:>14}\n",
            "against full res.",
            "full res. ms",
            "optimised ms",
            "speedup",
            "mean diff/255",
            "px >16/255"
        );
        for (c, full) in fewer {
            out += &format!(
                "{:<22} {:>16.2} {:>12.2} {:>7.2}x {:>14.3} {:>13.4}%\n",
                c.label,
                full.full_resolution_ms,
                c.optimised_ms,
                full.speedup,
                full.image_mean_difference,
                full.image_share_over_16 * 100.0
            );
        }
    }
    out
}

fn short(name: &str) -> &str {
    name.split_whitespace().next().unwrap_or(name)
}

fn cell(summary: &Summary) -> String {
    format!("{:.2}/{:.2}", summary.median_ms, summary.p95_ms)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_difference_counts_mean_steps_and_far_pixels() {
        let a = [10, 10, 10, 255, 0, 0, 0, 255];
        let b = [13, 10, 10, 0, 0, 40, 0, 255];
        let (mean, share) = image_difference(&a, &b);
        assert!((mean - 43.0 / 6.0).abs() < 1e-9, "{mean}");
        assert_eq!(share, 0.5);
        assert!(image_difference(&a, &b[..4]).0.is_nan());
    }

    #[test]
    fn summaries_are_median_and_95th_percentile() {
        let mut values: Vec<f64> = (1..=100).map(f64::from).collect();
        let summary = Summary::of(&mut values);
        assert_eq!(summary.median_ms, 51.0);
        assert_eq!(summary.p95_ms, 95.0);
    }

    #[test]
    fn sweeps_parse_and_refuse_bad_input() {
        let sweep: Sweep = "billboards=10,50, 200".parse().expect("valid");
        assert_eq!(sweep.values, ["10", "50", "200"]);
        let unknown = "volumes=32".parse::<Sweep>().expect_err("unknown name");
        assert!(unknown.contains("billboards"), "{unknown}");
        assert!("steps".parse::<Sweep>().is_err());
        let plan = BenchPlan {
            settings: Settings::default(),
            size: (64, 36),
            frames: 1,
            warmup: 0,
            orbit: false,
        };
        assert_eq!(
            apply_sweep(&plan, "volume", "64")
                .expect("valid")
                .settings
                .volume
                .resolution,
            64
        );
        assert_eq!(
            apply_sweep(&plan, "size", "320x180").expect("valid").size,
            (320, 180)
        );
        let physical = apply_sweep(&plan, "lighting", "physical").expect("valid");
        assert_eq!(physical.settings.lighting, cumulo::Lighting::Physical);
        assert!(apply_sweep(&plan, "lighting", "pbr").is_err());
        let photons = apply_sweep(&plan, "multiple", "photons").expect("valid");
        assert_eq!(
            photons.settings.physical.multiple,
            cumulo::MultipleScattering::Photons
        );
        assert!(apply_sweep(&plan, "multiple", "diffusion").is_err());
        let sweep: Sweep = "gathering=0,1".parse().expect("a known sweep");
        assert_eq!(sweep.values, ["0", "1"]);
        let gathered = apply_sweep(&plan, "gathering", "0.5").expect("valid");
        assert_eq!(gathered.settings.field.weather.gathering, 0.5);
        assert!(apply_sweep(&plan, "gathering", "lots").is_err());
        let on = apply_sweep(&plan, "atmosphere", "on").expect("valid");
        assert!(on.settings.atmosphere.enabled);
        assert!(
            !apply_sweep(&plan, "atmosphere", "off")
                .expect("valid")
                .settings
                .atmosphere
                .enabled
        );
        assert!(apply_sweep(&plan, "atmosphere", "maybe").is_err());
        for (value, on) in [("off", false), ("on", true)] {
            let swept = apply_sweep(&plan, "shafts", value).expect("valid");
            assert_eq!(swept.settings.atmosphere.light_shafts, on);
        }
        assert!(apply_sweep(&plan, "shafts", "1").is_err());
        for (value, on) in [("off", false), ("on", true)] {
            let swept = apply_sweep(&plan, "light-each-other", value).expect("valid");
            assert_eq!(swept.settings.field.light_each_other, on);
        }
        assert!(apply_sweep(&plan, "light-each-other", "yes").is_err());
        let refused = apply_sweep(&plan, "volume", "48").expect_err("not a power of two");
        assert!(
            format!("{refused:#}").contains("volume.resolution"),
            "{refused:#}"
        );
    }
}
