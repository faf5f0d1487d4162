//! The `cumulo` command: headless renders of presets and settings files, animations, debug
//! images of the pipeline's intermediate steps, the preset list and the device's facts.

/// `println!` that ignores a closed standard output (`cumulo presets | head`): the command
/// goes on and exits as it would, instead of panicking on the broken pipe.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!` that ignores a closed standard output, as [`say!`].
macro_rules! say_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

mod bench;
mod commands;
mod fidelity;
mod output;
mod plot;
mod settings_file;
mod viewer;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Real-time volumetric clouds from spherical billboards, voxel cone tracing and noise.
#[derive(Parser, Debug)]
#[command(name = "cumulo", version, about, long_about = None)]
struct Cli {
    /// GPU backend to use [default: $WGPU_BACKEND, else Vulkan/Metal/DX12, else GL].
    #[arg(long, global = true, value_enum)]
    backend: Option<Backend>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Open the interactive viewer: every setting live, orbit/fly camera, debug views.
    View(ViewArgs),
    /// Render one frame to a PNG (or a linear EXR), or a debug image of one pass.
    Render(RenderArgs),
    /// Render an animation to a GIF, or to a folder of numbered PNGs.
    Animate(AnimateArgs),
    /// List the presets, or print one as TOML.
    Presets {
        #[command(subcommand)]
        action: Option<PresetAction>,
    },
    /// Print the adapter, backend, driver and the limits that matter.
    Info,
    /// Measure frame times per pass (GPU timestamps) and on the CPU; sweep them over a variable.
    Bench(BenchArgs),
    /// Write the extinction grid that physical lighting marches (raw f32) and a JSON sidecar
    /// with its size, world box, camera, sun, sky and medium, for other renderers.
    ExportDensity(ExportDensityArgs),
    /// Measure how close the figure presets look to the paper's figures: opacity-weighted grey
    /// and mean opacity over the sky (docs/FIDELITY.md).
    Fidelity(FidelityArgs),
}

#[derive(Args, Debug)]
struct FidelityArgs {
    /// Image size of the renders, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    size: (u32, u32),
    /// The folder of the paper's figures (shared/reference): measure them too, instead of using
    /// the numbers measured from them before.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Also write each render to this folder as paper-figN.png.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Exit with an error when a figure with a goal misses it.
    #[arg(long)]
    check: bool,
}

#[derive(Args, Debug)]
struct ExportDensityArgs {
    /// A built-in preset (see `cumulo presets`); paper presets are exported as their
    /// physical-lighting version.
    #[arg(long, conflicts_with = "settings")]
    preset: Option<String>,
    /// A settings TOML file.
    #[arg(long)]
    settings: Option<PathBuf>,
    /// Time in seconds (drives the wind, which moves the noise that erodes the body).
    #[arg(long, default_value_t = 0.0)]
    time: f32,
    /// The grid: `.f32`, little-endian, x fastest; the sidecar is written next to it as
    /// `.json`.
    #[arg(short, long, default_value = "grid.f32")]
    output: PathBuf,
}

#[derive(Subcommand, Debug)]
enum PresetAction {
    /// Print a preset with every key, as TOML to copy and edit.
    Show {
        /// Preset name (see `cumulo presets`).
        name: String,
    },
}

/// Where the scene comes from.
#[derive(Args, Debug, Clone, Default)]
struct SceneArgs {
    /// A built-in preset (see `cumulo presets`).
    #[arg(long, conflicts_with = "settings")]
    preset: Option<String>,
    /// A settings TOML file (e.g. from `cumulo presets show NAME > my.toml`).
    #[arg(long)]
    settings: Option<PathBuf>,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    size: (u32, u32),
    /// The world around the clouds: `valley` draws the demo terrain (`[terrain]`), `none` the
    /// clouds alone; without it, as the settings say.
    #[arg(long, value_enum)]
    scene: Option<WorldScene>,
    /// The clouds' resolution per axis as a share of the image's, in [0.25, 1]
    /// (`performance.render_scale`; 0.5 draws a quarter of the pixels).
    #[arg(long)]
    render_scale: Option<f32>,
    /// Temporal reuse: draw one pixel of every 2x2 (4) or 4x4 (16) block a frame and reuse
    /// the earlier frames for the rest, or 1 for off (`performance.temporal_phases`). A still
    /// `render` draws as many frames as phases, so its image is the converged one.
    #[arg(long)]
    temporal_phases: Option<u32>,
    /// Data the clouds come from (docs/DATA.md).
    #[command(flatten)]
    data: DataArgs,
    /// The lighting model in place of the settings' (`lighting`): `paper` (the paper's cone
    /// tracing) or `physical` (docs/PHYSICAL.md; the sky presets' own).
    #[arg(long, value_enum)]
    lighting: Option<LightingChoice>,
}

/// The files a scene's clouds come from, for `render`, `animate`, `bench` and `view`.
#[derive(Args, Debug, Clone, Default)]
struct DataArgs {
    /// A weather map, PNG or EXR (`field.weather.file`, docs/SKY.md): where a sky's clouds
    /// are, of which kind and how tall; or a NetCDF weather-model file (`--weather`), its cloud
    /// fraction as the coverage (docs/DATA.md).
    #[arg(long, visible_alias = "weather")]
    weather_map: Option<PathBuf>,
    /// A sphere list, CSV or JSON (`source.spheres`, docs/DATA.md): the one cloud's
    /// billboards, its volume's box fitted around them.
    #[arg(long)]
    spheres: Option<PathBuf>,
    /// An OpenVDB file (`source.vdb`, docs/DATA.md): its float grid `--vdb-grid` as the one
    /// cloud, in physical lighting (with `--lighting paper`, as billboards packed into it), the
    /// volume's box the grid's.
    #[arg(long)]
    vdb: Option<PathBuf>,
    /// The grid of `--vdb` to draw (`source.vdb_grid`; default `density`).
    #[arg(long, requires = "vdb")]
    vdb_grid: Option<String>,
}

/// The lighting models of `--lighting`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightingChoice {
    /// The paper's: cone tracing toward the sun through the mipmapped volume.
    Paper,
    /// Single scattering marched and multiple scattering by photons (docs/PHYSICAL.md).
    Physical,
}

impl From<LightingChoice> for cumulo::Lighting {
    fn from(choice: LightingChoice) -> Self {
        match choice {
            LightingChoice::Paper => cumulo::Lighting::Paper,
            LightingChoice::Physical => cumulo::Lighting::Physical,
        }
    }
}

/// The demo worlds of `--scene`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum WorldScene {
    /// The clouds alone.
    None,
    /// The terrain of `[terrain]`: a valley between hills under the clouds.
    Valley,
}

impl WorldScene {
    /// Applies the choice to `settings`.
    pub fn apply(choice: Option<Self>, settings: &mut cumulo::Settings) {
        if let Some(choice) = choice {
            settings.terrain.enabled = choice == Self::Valley;
        }
    }
}

#[derive(Args, Debug)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Time in seconds (drives the wind).
    #[arg(long, default_value_t = 0.0)]
    time: f32,
    /// Output file: .png, or .exr for the linear image.
    #[arg(short, long, default_value = "clouds.png")]
    output: PathBuf,
    /// Write an intermediate image instead of the cloud.
    #[arg(long, value_enum)]
    debug: Option<DebugImage>,
    /// Frame the picture as the reference did (`camera.paper_framing`), to lay it over the
    /// paper's figures.
    #[arg(long)]
    paper_framing: bool,
}

#[derive(Args, Debug)]
struct ViewArgs {
    /// A built-in preset (see `cumulo presets`).
    #[arg(long, conflicts_with = "settings")]
    preset: Option<String>,
    /// A settings TOML file.
    #[arg(long)]
    settings: Option<PathBuf>,
    /// The world around the clouds: `valley` (the demo terrain) or `none`.
    #[arg(long, value_enum)]
    scene: Option<WorldScene>,
    /// The clouds' resolution per axis as a share of the view's, in [0.25, 1].
    #[arg(long)]
    render_scale: Option<f32>,
    /// Temporal reuse: 1 (off), 4 or 16 phases (`performance.temporal_phases`); the viewer
    /// uses 16 unless told otherwise (the Performance panel changes it live).
    #[arg(long)]
    temporal_phases: Option<u32>,
    /// Data the clouds come from (docs/DATA.md).
    #[command(flatten)]
    data: DataArgs,
    /// The lighting model in place of the settings' (`lighting`): `paper` or `physical`.
    #[arg(long, value_enum)]
    lighting: Option<LightingChoice>,
    /// Don't wait for the display's refresh (the top bar's vsync box toggles it live).
    #[arg(long)]
    no_vsync: bool,
    /// Window size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x800", value_parser = parse_size)]
    window_size: (u32, u32),
    /// Resize the window to WIDTHxHEIGHT at the second frame (for scripts and tests).
    #[arg(long, value_parser = parse_size)]
    resize_to: Option<(u32, u32)>,
    /// Start with the billboard quads outlined (the paper's Figure 1a).
    #[arg(long)]
    show_quads: bool,
    /// Fault injection for tests: destroy the GPU device at this frame.
    #[arg(long, hide = true)]
    lose_device_after: Option<u32>,
    /// Close after this many frames (for scripts and tests).
    #[arg(long)]
    exit_after_frames: Option<u32>,
    /// With --exit-after-frames: save a screenshot of the window (PNG) before closing.
    #[arg(long, requires = "exit_after_frames")]
    screenshot: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct BenchArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Frames measured (after the warm-up).
    #[arg(long, default_value_t = 60)]
    frames: u32,
    /// Frames rendered first and not measured.
    #[arg(long, default_value_t = 5)]
    warmup: u32,
    /// Orbit the camera once around the cloud during the measured frames (else a still camera).
    #[arg(long)]
    orbit: bool,
    /// Also measure with one variable changed, e.g. billboards=10,50,200 or size=640x360,1280x720
    /// (volume=…, light-map=…, steps=…, lighting=paper,physical, multiple=octaves,photons,
    /// gathering=0,1, atmosphere=off,on, shafts=off,on too); repeatable.
    #[arg(long)]
    sweep: Vec<bench::Sweep>,
    /// Write the measurements as JSON to this file as well.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Measure every configuration twice in this run: with the first implementation
    /// (`performance` all off) and optimised (the settings' `performance`), and report the
    /// speedup and how much the images differ.
    #[arg(long)]
    compare: bool,
    /// Draw each sweep's cost against its variable into PNG plots in this folder.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Measure nothing: draw the plots (`--plots`) of a run saved with `--json`.
    #[arg(long, requires = "plots")]
    replot: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct AnimateArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Number of frames.
    #[arg(long, default_value_t = 120)]
    frames: u32,
    /// Frames per second (frame i is rendered at time start + i / fps).
    #[arg(long, default_value_t = 30)]
    fps: u32,
    /// Time of the first frame, seconds.
    #[arg(long, default_value_t = 0.0)]
    start_time: f32,
    /// Output: a .gif file, or a folder for frame_0000.png, frame_0001.png, ...
    #[arg(short, long, default_value = "clouds.gif")]
    output: PathBuf,
}

/// The intermediate images of the paper's Figures 2, 3 and 5.
#[derive(ValueEnum, Clone, Copy, Debug)]
enum DebugImage {
    /// The light's position map, color (Figure 2a).
    PositionMap,
    /// The light's position map, depth (Figure 2b).
    DepthMap,
    /// Every volume slice: lit white, inside black.
    Volume,
    /// The voxels as cubes from the camera: lit white, inside black, outlined (Figure 3).
    Voxels,
    /// A slice of the noise texture (Figure 5).
    Noise,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum Backend {
    Vulkan,
    Gl,
    Metal,
    Dx12,
}

pub(crate) fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{text}` is not a size: write WIDTHxHEIGHT, e.g. 1280x720"))?;
    let side = |s: &str, name: &str| {
        s.trim()
            .parse::<u32>()
            .map_err(|_| format!("the {name} `{s}` is not a whole number"))
            .and_then(|v| {
                if v == 0 {
                    Err(format!("the {name} must be at least 1"))
                } else {
                    Ok(v)
                }
            })
    };
    Ok((side(w, "width")?, side(h, "height")?))
}

/// Mesa's Vulkan device-select layer asks the Wayland compositor which GPU drives the display,
/// and libwayland prints "error: XDG_RUNTIME_DIR is invalid or not set" when there is no
/// session to ask, even though nothing failed. Without a runtime directory there is no
/// compositor and nothing for the layer to choose by, so turn it off (unless the user set it).
fn quiet_device_select_without_a_session() {
    let session =
        std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|dir| std::path::Path::new(&dir).is_dir());
    if !session && std::env::var_os("NODEVICE_SELECT").is_none() {
        // Before any other thread exists (edition 2021: `set_var` is safe to call).
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}

fn main() -> ExitCode {
    quiet_device_select_without_a_session();
    // Warnings and errors of wgpu, eframe and egui reach the terminal; RUST_LOG sets more.
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}
