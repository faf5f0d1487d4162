//! What each subcommand does.

use std::fs;

use anyhow::{bail, Context, Result};
use cumulo::grid::ExtinctionGrid;
use cumulo::headless::{render_and_read, GpuContext, OffscreenTarget};
use cumulo::{presets, Camera, DebugView, Renderer, Settings, VoxelViewOptions};
use indicatif::{ProgressBar, ProgressStyle};

use crate::bench::{self, BenchPlan};
use crate::fidelity::{self, FIGURES};
use crate::output::{self, ImageFormat};
use crate::viewer;
use crate::{
    AnimateArgs, Backend, BenchArgs, Cli, Command, DebugImage, ExportDensityArgs, FidelityArgs,
    PresetAction, RenderArgs, SceneArgs, WorldScene,
};
use cumulo_viewer::world::World;
use cumulo_viewer::ViewerOptions;

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Render(args)) => render(cli.backend, &args),
        Some(Command::Animate(args)) => animate(cli.backend, &args),
        Some(Command::Presets { action: None }) => {
            let width = presets::NAMES.iter().map(|n| n.len()).max().unwrap_or(0);
            for name in presets::NAMES {
                say!("{name:<width$}  {}", presets::description(name)?);
            }
            Ok(())
        }
        Some(Command::Presets {
            action: Some(PresetAction::Show { name }),
        }) => {
            let settings = presets::preset(&name)?;
            say!("# Preset `{name}`: {}", presets::description(&name)?);
            say_raw!("{}", settings.to_toml_string());
            Ok(())
        }
        Some(Command::Info) => info(cli.backend),
        Some(Command::Bench(args)) => bench(cli.backend, &args),
        Some(Command::ExportDensity(args)) => export_density(cli.backend, &args),
        Some(Command::Fidelity(args)) => fidelity(cli.backend, &args),
        Some(Command::View(args)) => {
            let settings = load_settings(&SceneArgs {
                preset: args.preset.clone(),
                settings: args.settings.clone(),
                scene: args.scene,
                render_scale: args.render_scale,
                temporal_phases: Some(args.temporal_phases.unwrap_or(VIEWER_TEMPORAL_PHASES)),
                data: args.data.clone(),
                lighting: args.lighting,
                ..SceneArgs::default()
            })?;
            viewer::run(
                viewer_backends(cli.backend),
                args.window_size,
                ViewerOptions {
                    settings,
                    exit_after_frames: args.exit_after_frames,
                    screenshot: args.screenshot.as_ref().map(|p| p.display().to_string()),
                    vsync: !args.no_vsync,
                    resize_to: args.resize_to,
                    show_quads: args.show_quads,
                    lose_device_after: args.lose_device_after,
                    ..ViewerOptions::default()
                },
            )
        }
        None => {
            if viewer::display_available() {
                let options = ViewerOptions {
                    settings: {
                        let mut settings = presets::preset("default")?;
                        settings.performance.temporal_phases = VIEWER_TEMPORAL_PHASES;
                        settings
                    },
                    vsync: true,
                    ..ViewerOptions::default()
                };
                match viewer::run(viewer_backends(cli.backend), (1280, 800), options) {
                    Ok(()) => return Ok(()),
                    Err(e) => eprintln!("cumulo: {e:#}; rendering headless instead."),
                }
            }
            say!(
                "cumulo: no display for the viewer; rendering the default preset to clouds.png \
                 instead (`cumulo view` opens the viewer, `cumulo --help` lists the commands)."
            );
            let args = RenderArgs {
                scene: SceneArgs {
                    preset: Some("default".into()),
                    settings: None,
                    size: (1280, 720),
                    scene: None,
                    render_scale: None,
                    temporal_phases: None,
                    data: Default::default(),
                    lighting: None,
                },
                time: 0.0,
                output: "clouds.png".into(),
                debug: None,
                paper_framing: false,
            };
            render(cli.backend, &args)
        }
    }
}

/// The viewer opens one instance: the chosen backends, all of the default ones otherwise.
fn viewer_backends(choice: Option<Backend>) -> wgpu::Backends {
    backends(choice)
        .into_iter()
        .fold(wgpu::Backends::empty(), |all, some| all | some)
}

fn backends(choice: Option<Backend>) -> Vec<wgpu::Backends> {
    match choice {
        Some(Backend::Vulkan) => vec![wgpu::Backends::VULKAN],
        Some(Backend::Gl) => vec![wgpu::Backends::GL],
        Some(Backend::Metal) => vec![wgpu::Backends::METAL],
        Some(Backend::Dx12) => vec![wgpu::Backends::DX12],
        None => match wgpu::Backends::from_env() {
            Some(from_env) => vec![from_env],
            None => vec![wgpu::Backends::PRIMARY, wgpu::Backends::GL],
        },
    }
}

fn open_context(choice: Option<Backend>) -> Result<GpuContext> {
    let mut last_error = None;
    for backends in backends(choice) {
        match pollster::block_on(GpuContext::new(backends)) {
            Ok(context) => return Ok(context),
            Err(error) => last_error = Some(error),
        }
    }
    match last_error {
        Some(error) => Err(error.into()),
        None => bail!("no GPU backend to try"),
    }
}

/// The viewer's temporal reuse unless `--temporal-phases` says otherwise: one pixel of every
/// 4x4 block a frame, so that an interactive view stays interactive on a slow device
/// (docs/PERFORMANCE.md); a still view converges to the full-resolution image in 16 frames.
const VIEWER_TEMPORAL_PHASES: u32 = 16;

fn load_settings(scene: &SceneArgs) -> Result<Settings> {
    let mut settings = match &scene.settings {
        Some(path) => crate::settings_file::load(path)?,
        None => presets::preset(scene.preset.as_deref().unwrap_or("default"))?,
    };
    WorldScene::apply(scene.scene, &mut settings);
    if let Some(path) = &scene.data.weather_map {
        crate::settings_file::load_weather_map(&mut settings, path)?;
    }
    if let Some(path) = &scene.data.spheres {
        crate::settings_file::load_spheres(&mut settings, path)?;
    }
    if let Some(path) = &scene.data.vdb {
        if let Some(grid) = &scene.data.vdb_grid {
            settings.source.vdb_grid.clone_from(grid);
        }
        crate::settings_file::load_vdb(&mut settings, path)?;
    }
    // After the data: a VDB grid sets physical lighting, and `--lighting paper` is then refused
    // by name when the renderer is made.
    if let Some(lighting) = scene.lighting {
        settings.lighting = lighting.into();
    }
    if let Some(scale) = scene.render_scale {
        settings.performance.render_scale = scale;
        settings
            .validate()
            .context("--render-scale (allowed: 0.25 to 1)")?;
    }
    if let Some(phases) = scene.temporal_phases {
        settings.performance.temporal_phases = phases;
        settings
            .validate()
            .context("--temporal-phases (allowed: 1, 4 or 16)")?;
    }
    Ok(settings)
}

/// Records and submits one frame of `world` and `renderer` into `target`, and reads it back.
fn render_world_and_read(
    context: &GpuContext,
    renderer: &mut Renderer,
    world: &mut World,
    target: &OffscreenTarget,
    camera: &Camera,
    time: f32,
) -> Result<Vec<u8>> {
    let mut encoder = context.device.create_command_encoder(&Default::default());
    world.render(
        &context.device,
        &context.queue,
        &mut encoder,
        renderer,
        &target.target(),
        camera,
        time,
    )?;
    context.queue.submit([encoder.finish()]);
    renderer.after_submit();
    Ok(context.read_texture(&target.texture, 0))
}

/// Fails on any wgpu error the device recorded.
fn check_device_errors(context: &GpuContext) -> Result<()> {
    let errors = context.take_errors();
    if errors.is_empty() {
        Ok(())
    } else {
        bail!("the GPU reported errors:\n{}", errors.join("\n"))
    }
}

fn render(backend: Option<Backend>, args: &RenderArgs) -> Result<()> {
    let mut settings = load_settings(&args.scene)?;
    settings.camera.paper_framing |= args.paper_framing;
    let format = ImageFormat::of(&args.output)?;
    let context = open_context(backend)?;
    let (width, height) = args.scene.size;
    let target_format = match format {
        ImageFormat::Png => wgpu::TextureFormat::Rgba8Unorm,
        ImageFormat::Exr => wgpu::TextureFormat::Rgba16Float,
    };
    let target = OffscreenTarget::new(&context.device, width, height, target_format)?;
    let mut renderer = Renderer::new(&context.device, &context.queue, target_format, &settings)?;
    let camera = Camera::from(&settings.camera);
    let mut world = World::new(&context.device, target_format, &settings);
    let pixels = match args.debug {
        None => {
            // With temporal reuse, one frame per phase draws every pixel of the still once.
            let frames = settings.performance.temporal_phases.max(1);
            let mut pixels = Vec::new();
            for _ in 0..frames {
                pixels = render_world_and_read(
                    &context,
                    &mut renderer,
                    &mut world,
                    &target,
                    &camera,
                    args.time,
                )?;
            }
            pixels
        }
        Some(image) => {
            let mut encoder = context.device.create_command_encoder(&Default::default());
            match debug_view(image) {
                Some(view) => renderer.render_debug(
                    &context.queue,
                    &mut encoder,
                    &target.target(),
                    &camera,
                    args.time,
                    view,
                )?,
                None => renderer.render_voxels(
                    &context.device,
                    &context.queue,
                    &mut encoder,
                    &target.target(),
                    &camera,
                    args.time,
                    VoxelViewOptions::default(),
                )?,
            }
            context.queue.submit([encoder.finish()]);
            context.read_texture(&target.texture, 0)
        }
    };
    check_device_errors(&context)?;
    match format {
        ImageFormat::Png => output::write_png(&args.output, width, height, &pixels)?,
        ImageFormat::Exr => {
            let linear = pixels
                .chunks_exact(2)
                .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                .collect();
            output::write_exr(&args.output, width, height, linear)?
        }
    }
    say!("wrote {} ({width}x{height})", args.output.display());
    if let Some(sky) = renderer.cloudscape() {
        say!("{}", describe_cloudscape(sky, renderer.gpu_bytes()));
    }
    Ok(())
}

/// One line on what a cloudscape's last frame drew, with the renderer's GPU bytes.
pub fn describe_cloudscape(sky: &cumulo::Cloudscape, gpu_bytes: u64) -> String {
    let stats = sky.stats();
    format!(
        "cloudscape: {} clouds alive, {} outside the view (culled), {} drawn ({} voxelized; by \
         level of detail {:?}), {} beyond field.max_visible, {} out of view casting shadows \
         into it; {} slots, {:.1} MB",
        stats.clouds,
        stats.culled,
        stats.drawn,
        stats.voxelized,
        stats.per_lod,
        stats.capped,
        stats.casters,
        stats.slots,
        gpu_bytes as f64 / 1e6
    )
}

/// `cumulo export-density`: one physical-lighting frame, then its extinction grid read back
/// as f32 and its sidecar.
fn export_density(backend: Option<Backend>, args: &ExportDensityArgs) -> Result<()> {
    if args.output.extension().and_then(|e| e.to_str()) != Some("f32") {
        bail!(
            "{}: the grid file must end in .f32 (its sidecar is written as .json)",
            args.output.display()
        );
    }
    let mut settings = load_settings(&SceneArgs {
        preset: args.preset.clone(),
        settings: args.settings.clone(),
        ..SceneArgs::default()
    })?;
    settings.lighting = cumulo::Lighting::Physical;
    // The frame is drawn only to choose and prepare the clouds: their extinction grids do not
    // depend on how multiple scattering is lit, and the photons of every cloud of a sky (2
    // million each by default) took minutes on a software rasterizer for light nobody reads.
    settings.physical.multiple = cumulo::MultipleScattering::Octaves;
    let context = open_context(backend)?;
    let format = wgpu::TextureFormat::Rgba16Float;
    // A sky's clouds are the view's: chosen and levelled at the references' size.
    let (width, height) = if settings.field.enabled {
        (128, 72)
    } else {
        (16, 16)
    };
    let target = OffscreenTarget::new(&context.device, width, height, format)?;
    let mut renderer = Renderer::new(&context.device, &context.queue, format, &settings)?;
    let camera = Camera::from(&settings.camera);
    render_and_read(&context, &mut renderer, &target, &camera, args.time)?;
    // Every cloud the frame prepared: those it drew, and those out of view whose shadows
    // reach into it (they light what is drawn).
    let clouds = renderer.prepared_clouds();
    let mut grids = Vec::with_capacity(clouds.len());
    for cloud in &clouds {
        let texture = cloud
            .density
            .context("physical lighting made no extinction grid")?;
        let bytes = context.read_texture(texture, 0);
        grids.push(
            ExtinctionGrid::from_r16_bytes(
                texture.width(),
                cloud.bounds_min,
                cloud.bounds_max,
                &bytes,
            )
            .map_err(|e| anyhow::anyhow!("reading a cloud's grid back: {e}"))?,
        );
    }
    check_device_errors(&context)?;
    let boxes: Vec<serde_json::Value> = clouds
        .iter()
        .map(|c| {
            serde_json::json!({
                "bounds_min": c.bounds_min.to_array(),
                "bounds_max": c.bounds_max.to_array(),
                "drawn": c.drawn,
            })
        })
        .collect();
    let Some(grid) = ExtinctionGrid::union(&grids) else {
        bail!(
            "the view draws no cloud at time {} (camera at {:?} toward {:?}): nothing to \
             export; move the camera or pick another time",
            args.time,
            settings.camera.position,
            settings.camera.target
        );
    };
    if grid.values.iter().all(|&v| v <= 0.0) {
        bail!(
            "every extinction value of the {} cloud(s) drawn is 0 at time {}: nothing to export",
            clouds.len(),
            args.time
        );
    }
    let values: Vec<u8> = grid.values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let sidecar_path = args.output.with_extension("json");
    let sidecar = density_sidecar(renderer.effective_settings(), &grid, &boxes, args.time);
    let text = serde_json::to_string_pretty(&sidecar).context("encoding the sidecar")?;
    output::write_atomically(&args.output, |writer| {
        std::io::Write::write_all(writer, &values).context("writing the grid")
    })?;
    output::write_atomically(&sidecar_path, |writer| {
        std::io::Write::write_all(writer, text.as_bytes()).context("writing the sidecar")
    })?;
    let [nx, ny, nz] = grid.dims;
    say!(
        "wrote {} ({nx}x{ny}x{nz} extinction values over {} cloud(s)) and {}",
        args.output.display(),
        clouds.len(),
        sidecar_path.display()
    );
    Ok(())
}

/// What another renderer needs to render the exported grid as cumulo does: the grid's box,
/// every cloud's box in it, the camera, the sun, the sky and the medium.
fn density_sidecar(
    settings: &cumulo::Settings,
    grid: &ExtinctionGrid,
    clouds: &[serde_json::Value],
    time: f32,
) -> serde_json::Value {
    let light = cumulo::scene::LightCamera::new(settings);
    let physical = &settings.physical;
    serde_json::json!({
        "format": concat!(
            "f32 little-endian, x fastest, then y, then z: the extinction coefficient sigma_t ",
            "(per world unit) at the center of each grid cell; trilinear between cell centers, ",
            "zero outside the box; a sky's is the sum of its clouds' grids over the union of ",
            "their boxes (clouds)"
        ),
        "dims": grid.dims,
        "bounds_min": grid.bounds_min.to_array(),
        "bounds_max": grid.bounds_max.to_array(),
        "clouds": clouds,
        "time": time,
        "camera": {
            "position": settings.camera.position,
            "target": settings.camera.target,
            "up": [0.0, 1.0, 0.0],
            "fov_y_degrees": settings.camera.fov_y_degrees,
            // The reference's stretched framing (fov_y_degrees unused): no pinhole camera of
            // square pixels matches it.
            "paper_framing": settings.camera.paper_framing,
        },
        "sun": {
            "direction_to_sun": (-light.direction).to_array(),
            "irradiance": physical.sun_irradiance,
        },
        "sky": { "top": physical.sky_top, "bottom": physical.sky_bottom },
        "medium": {
            "albedo": physical.albedo,
            "phase": "forward_weight * HG(forward_g) + (1 - forward_weight) * HG(back_g)",
            "forward_g": physical.forward_g,
            "back_g": physical.back_g,
            "forward_weight": physical.forward_weight,
        },
    })
}

/// The full-screen debug view of an image, or `None` for the voxel cubes.
fn debug_view(image: DebugImage) -> Option<DebugView> {
    match image {
        DebugImage::PositionMap => Some(DebugView::PositionMap),
        DebugImage::DepthMap => Some(DebugView::DepthMap),
        DebugImage::Volume => Some(DebugView::Volume),
        DebugImage::Noise => Some(DebugView::Noise),
        DebugImage::Voxels => None,
    }
}

fn animate(backend: Option<Backend>, args: &AnimateArgs) -> Result<()> {
    let settings = load_settings(&args.scene)?;
    if args.frames == 0 || args.fps == 0 {
        bail!("--frames and --fps must be at least 1");
    }
    let as_gif = args
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gif"));
    if !as_gif {
        fs::create_dir_all(&args.output)
            .with_context(|| format!("cannot create the folder {}", args.output.display()))?;
    }
    let context = open_context(backend)?;
    let (width, height) = args.scene.size;
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let target = OffscreenTarget::new(&context.device, width, height, format)?;
    let mut renderer = Renderer::new(&context.device, &context.queue, format, &settings)?;
    let mut world = World::new(&context.device, format, &settings);
    // With the valley, the camera flies from the valley up through the cloud; else it stays.
    let camera_of = |index: u32| {
        if world_flies(&settings) {
            cumulo_viewer::world::flight(&settings, index as f32 / (args.frames - 1).max(1) as f32)
        } else {
            Camera::from(&settings.camera)
        }
    };
    let progress = ProgressBar::new(u64::from(args.frames)).with_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    progress.set_message("rendering");
    let time_of = |index: u32| args.start_time + index as f32 / args.fps as f32;
    if as_gif {
        let frames = (0..args.frames).map(|index| {
            let pixels = render_world_and_read(
                &context,
                &mut renderer,
                &mut world,
                &target,
                &camera_of(index),
                time_of(index),
            )?;
            check_device_errors(&context)?;
            progress.inc(1);
            Ok(pixels)
        });
        output::write_gif(&args.output, width, height, frames, args.fps)?;
    } else {
        for index in 0..args.frames {
            let pixels = render_world_and_read(
                &context,
                &mut renderer,
                &mut world,
                &target,
                &camera_of(index),
                time_of(index),
            )?;
            check_device_errors(&context)?;
            let path = args.output.join(format!("frame_{index:04}.png"));
            output::write_png(&path, width, height, &pixels)?;
            progress.inc(1);
        }
    }
    progress.finish_and_clear();
    say!(
        "wrote {} frames at {} fps to {}",
        args.frames,
        args.fps,
        args.output.display()
    );
    Ok(())
}

/// Whether `animate` flies the valley's camera path: where the terrain is drawn.
fn world_flies(settings: &Settings) -> bool {
    settings.terrain.enabled
}

fn bench(backend: Option<Backend>, args: &BenchArgs) -> Result<()> {
    if let (Some(saved), Some(folder)) = (&args.replot, &args.plots) {
        let text = std::fs::read_to_string(saved)
            .with_context(|| format!("reading {}", saved.display()))?;
        let run = bench::saved_run(&text)
            .with_context(|| format!("{} is not a `cumulo bench --json` file", saved.display()))?;
        for path in crate::plot::sweep_plots(
            folder,
            &run.sweeps,
            &run.measurements,
            &run.first_implementation,
            &run.in_view_alone,
        )? {
            say!("wrote {}", path.display());
        }
        return Ok(());
    }
    let mut scene = args.scene.clone();
    if scene.preset.is_none() && scene.settings.is_none() {
        scene.preset = Some("paper-fig9".into());
    }
    let settings = load_settings(&scene)?;
    if args.frames == 0 {
        bail!("--frames must be at least 1");
    }
    if args.plots.is_some() && args.sweep.is_empty() {
        bail!("--plots draws the sweeps: add at least one --sweep NAME=v1,v2,...");
    }
    let context = open_context(backend)?;
    let plan = BenchPlan {
        settings,
        size: scene.size,
        frames: args.frames,
        warmup: args.warmup,
        orbit: args.orbit,
    };
    let mut plans = vec![("preset".to_string(), plan.clone())];
    for sweep in &args.sweep {
        for value in &sweep.values {
            let label = format!("{}={value}", sweep.name);
            plans.push((label, bench::apply_sweep(&plan, &sweep.name, value)?));
        }
    }
    say!("adapter: {}", context.adapter_summary());
    say!(
        "scene: {}, {} frames after {} warm-up, camera {}",
        scene.preset.as_deref().unwrap_or("settings file"),
        args.frames,
        args.warmup,
        if args.orbit { "orbiting" } else { "still" }
    );
    let runs: usize = if args.compare {
        3 * plans.len()
    } else {
        plans.len()
    };
    let progress = ProgressBar::new(runs as u64);
    let mut measurements = Vec::new();
    let mut first_implementation = Vec::new();
    let mut full_resolution = Vec::new();
    let mut visible_alone = Vec::new();
    // Each configuration is measured once per run: a sweep's first implementation, or its
    // full-resolution twin, is often a configuration already measured.
    let mut measured: Vec<(bench::BenchPlan, bench::Measurement)> = Vec::new();
    let mut measure_once = |plan: &bench::BenchPlan, label: String| -> Result<bench::Measurement> {
        let same = |(done, _): &&(bench::BenchPlan, bench::Measurement)| {
            done.settings == plan.settings && done.size == plan.size
        };
        if let Some((_, earlier)) = measured.iter().find(same) {
            let mut again = earlier.clone();
            again.label = label;
            return Ok(again);
        }
        let measurement = bench::measure(&context, plan, &label)?;
        measured.push((plan.clone(), measurement.clone()));
        Ok(measurement)
    };
    for (label, plan) in &plans {
        progress.set_message(label.clone());
        if args.compare {
            let mut first = plan.clone();
            first.settings.performance = cumulo::PerformanceSettings::first_implementation();
            first_implementation.push(measure_once(&first, format!("{label} (first impl.)"))?);
            progress.inc(1);
            // The same settings at full resolution, where this plan draws fewer pixels.
            let twin = match bench::full_resolution_twin(plan) {
                Some(twin) => Some(measure_once(&twin, format!("{label} (full res.)"))?),
                None => None,
            };
            full_resolution.push(twin);
            progress.inc(1);
        }
        measurements.push(measure_once(plan, label.clone())?);
        progress.inc(1);
        // A sweep of clouds also measures the clouds in view alone, to show what the others
        // (culled) cost.
        if let Some(count) = label.strip_prefix("clouds=") {
            let mut alone = plan.clone();
            let count: u32 = count.parse().unwrap_or(0);
            alone.settings.field = bench::cloud_sweep(&plan.settings, count, true);
            if alone.settings.field.placed.len() < plan.settings.field.placed.len() {
                visible_alone.push(measure_once(&alone, format!("{label} in view alone"))?);
            }
        }
    }
    progress.finish_and_clear();
    if !visible_alone.is_empty() {
        say!("{}", bench::clouds_table(&measurements, &visible_alone));
    }
    let comparisons: Vec<bench::Comparison> = first_implementation
        .iter()
        .zip(&measurements)
        .zip(&full_resolution)
        .map(|((first, optimised), full)| bench::Comparison::new(first, optimised, full.as_ref()))
        .collect();
    let mut all = first_implementation.clone();
    all.extend(full_resolution.iter().flatten().cloned());
    all.extend(measurements.iter().cloned());
    all.extend(visible_alone.iter().cloned());
    say_raw!("{}", bench::table(&all));
    if args.compare {
        say!();
        say_raw!("{}", bench::comparison_table(&comparisons));
    }
    if let Some(folder) = &args.plots {
        for path in crate::plot::sweep_plots(
            folder,
            &args.sweep,
            &measurements,
            &first_implementation,
            &visible_alone,
        )? {
            say!("wrote {}", path.display());
        }
    }
    if let Some(path) = &args.json {
        let info = context.adapter.get_info();
        let report = serde_json::json!({
            "adapter": info.name,
            "backend": format!("{:?}", info.backend),
            "driver": format!("{} {}", info.driver, info.driver_info),
            "frames": args.frames,
            "warmup": args.warmup,
            "orbit": args.orbit,
            "measurements": measurements,
            "first_implementation": first_implementation,
            "comparisons": comparisons,
            "clouds_in_view_alone": visible_alone,
        });
        let text = serde_json::to_string_pretty(&report).context("encoding the JSON")?;
        output::write_atomically(path, |writer| {
            std::io::Write::write_all(writer, text.as_bytes()).context("writing the JSON")
        })?;
        say!("wrote {}", path.display());
    }
    Ok(())
}

/// `cumulo fidelity`: each figure preset rendered and measured next to the paper's figure.
fn fidelity(backend: Option<Backend>, args: &FidelityArgs) -> Result<()> {
    let context = open_context(backend)?;
    let (width, height) = args.size;
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let target = OffscreenTarget::new(&context.device, width, height, format)?;
    if let Some(folder) = &args.out {
        fs::create_dir_all(folder)
            .with_context(|| format!("cannot create the folder {}", folder.display()))?;
    }
    say!(
        "figure  paper grey / opacity   cumulo grey / opacity ({width}x{height})   difference   goal (±{}, ±{:.2})",
        fidelity::GREY_GOAL,
        fidelity::OPACITY_GOAL
    );
    let mut missed = Vec::new();
    for figure in FIGURES {
        let paper = match &args.reference {
            Some(folder) => {
                let look = fidelity::measure_file(&folder.join(figure.file), figure.text)?;
                (look.grey, look.opacity)
            }
            None => figure.paper,
        };
        let settings = presets::preset(figure.preset)?;
        let mut renderer = Renderer::new(&context.device, &context.queue, format, &settings)?;
        let camera = Camera::from(&settings.camera);
        let pixels = render_and_read(&context, &mut renderer, &target, &camera, 0.0)?;
        check_device_errors(&context)?;
        if let Some(folder) = &args.out {
            let path = folder.join(format!("{}.png", figure.preset));
            output::write_png(&path, width, height, &pixels)?;
        }
        let ours = fidelity::measure(
            &fidelity::Image {
                width,
                height,
                rgba: &pixels,
            },
            &[],
        );
        let met = fidelity::within_goal(paper, &ours);
        let verdict = match (figure.goal, met) {
            (true, true) => "met",
            (true, false) => "MISSED",
            (false, true) => "(no goal) within",
            (false, false) => "(no goal) outside",
        };
        if figure.goal && !met {
            missed.push(figure.number);
        }
        say!(
            "{:>6}  {:>10.0} / {:.2}   {:>12.0} / {:.2}   {:>+10.0} / {:+.2}   {verdict}",
            figure.number,
            paper.0,
            paper.1,
            ours.grey,
            ours.opacity,
            ours.grey - paper.0,
            ours.opacity - paper.1,
        );
    }
    if args.check && !missed.is_empty() {
        bail!("figures {missed:?} are outside the goals");
    }
    Ok(())
}

fn info(backend: Option<Backend>) -> Result<()> {
    let context = open_context(backend)?;
    let info = context.adapter.get_info();
    let limits = context.device.limits();
    say!("adapter:  {}", info.name);
    say!("backend:  {:?}", info.backend);
    say!("type:     {:?}", info.device_type);
    say!("driver:   {} {}", info.driver, info.driver_info);
    say!(
        "timestamp queries: {}",
        context
            .adapter
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
    );
    say!(
        "max_texture_dimension_2d:        {}",
        limits.max_texture_dimension_2d
    );
    say!(
        "max_texture_dimension_3d:        {}",
        limits.max_texture_dimension_3d
    );
    say!(
        "max_storage_buffer_binding_size: {}",
        limits.max_storage_buffer_binding_size
    );
    say!(
        "max_buffer_size:                 {}",
        limits.max_buffer_size
    );
    say!(
        "max_compute_workgroup_size:      {}x{}x{}",
        limits.max_compute_workgroup_size_x,
        limits.max_compute_workgroup_size_y,
        limits.max_compute_workgroup_size_z
    );
    Ok(())
}
