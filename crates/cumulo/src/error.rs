//! The library's errors: every way a user's input or a device can be refused.

/// A settings file or value that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// The TOML text does not parse, has an unknown key or a value of the wrong type. The
    /// message is the parser's, with the line, the column and the key.
    #[error("invalid settings TOML: {0}")]
    Toml(String),
    /// A value is outside what the renderer allows.
    #[error("{key} = {value} is out of range: allowed is {allowed}")]
    OutOfRange {
        /// The dotted key, e.g. `cone_trace.steps`.
        key: String,
        /// The value as given.
        value: String,
        /// What is allowed instead.
        allowed: String,
    },
    /// No preset has this name.
    #[error("unknown preset `{name}`: the presets are {}", crate::presets::NAMES.join(", "))]
    UnknownPreset {
        /// The name asked for.
        name: String,
    },
}

/// Everything [`crate::Renderer`] can refuse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The settings are not valid.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The adapter or device lacks a capability the method needs; `what` names it.
    #[error("this GPU backend cannot run cumulo: {what}")]
    Unsupported {
        /// The missing capability, and what would provide it.
        what: String,
    },
    /// No adapter of the requested backends is there.
    #[error("no GPU adapter found for backends {backends} ({reason}). On a machine without a GPU, install Mesa's software Vulkan driver (apt-get install mesa-vulkan-drivers), or pick another backend with WGPU_BACKEND=vulkan|gl|metal|dx12")]
    NoAdapter {
        /// The backends that were searched.
        backends: String,
        /// wgpu's reason.
        reason: String,
    },
    /// A size is beyond what the device allows.
    #[error("{what} of {requested} exceeds the device limit {limit_name} = {limit}")]
    LimitExceeded {
        /// Which resource is too big, e.g. "volume resolution".
        what: &'static str,
        /// The size asked for.
        requested: u64,
        /// The wgpu limit that refuses it.
        limit_name: &'static str,
        /// The limit's value on this device.
        limit: u64,
    },
    /// A render target size of zero on some axis.
    #[error("the render target is {width}x{height}: both sides must be at least 1")]
    EmptyTarget {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// The frame's time is NaN or infinite.
    #[error("time = {time} is not a finite number of seconds: a frame's time must be finite")]
    NonFiniteTime {
        /// The time given.
        time: f32,
    },
    /// The camera handed to a frame cannot make a picture; `what` names the field and what is
    /// allowed.
    #[error("invalid camera: {what}")]
    InvalidCamera {
        /// The field, its value and what is allowed.
        what: String,
    },
    /// The scene depth handed to a frame cannot be read; `what` names the problem and what is
    /// allowed.
    #[error("invalid scene depth: {what}")]
    InvalidSceneDepth {
        /// What is wrong with it.
        what: String,
    },
    /// A noise volume handed to [`crate::Pipelines::register_noise`] cannot be a noise
    /// texture; `what` names the problem and what is allowed.
    #[error("invalid noise volume: {what}")]
    InvalidNoise {
        /// What is wrong with it.
        what: String,
    },
    /// The target texture format is not one the renderer draws into.
    #[error("target format {0:?} is not supported: use Rgba8Unorm, Bgra8Unorm, their sRGB forms, or Rgba16Float")]
    UnsupportedTargetFormat(wgpu::TextureFormat),
    /// A view of one cloud (a debug view, the voxels) was asked of a sky whose frames have
    /// drawn no cloud yet.
    #[error(
        "{what} shows one cloud: this sky ([field]) has drawn none yet; render a frame that \
         sees a cloud first, or use settings without [field]"
    )]
    NoCloudDrawn {
        /// What was asked for.
        what: &'static str,
    },
}
