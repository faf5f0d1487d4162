//! cumulo settings as a Bevy asset: a `.toml` file (the viewer's format; `extends` names a
//! preset or another asset, relative to the file) loaded through the `AssetServer`, applied to the cameras that name it, and applied again
//! when it changes on disk (with Bevy's `file_watcher` feature, this crate's `hot-reload`) or
//! is reloaded. A file that does not parse is refused by name and the settings drawn stay.
//!
//! ```no_run
//! # use bevy::prelude::*;
//! # use cumulo_bevy::{CloudSettingsHandle, CumuloClouds};
//! fn setup(mut commands: Commands, assets: Res<AssetServer>) {
//!     commands.spawn((
//!         Camera3d::default(),
//!         CumuloClouds::new(cumulo::Settings::default()),
//!         CloudSettingsHandle(assets.load("sky.toml")),
//!     ));
//! }
//! ```

use bevy::asset::io::Reader;
use bevy::asset::{AssetLoadFailedEvent, AssetLoader, AssetPath, LoadContext};
use bevy::prelude::*;

use crate::CumuloClouds;

/// Settings loaded from a TOML file.
#[derive(Asset, TypePath, Clone, Debug)]
pub struct CloudSettings(pub cumulo::Settings);

/// Why a settings file was refused.
#[derive(Debug, thiserror::Error)]
pub enum CloudSettingsError {
    /// The file could not be read.
    #[error("the cloud settings file could not be read: {0}")]
    Read(#[from] std::io::Error),
    /// The file is not UTF-8 text.
    #[error("the cloud settings file is not UTF-8 text: {0}")]
    Text(#[from] std::str::Utf8Error),
    /// The TOML does not describe valid settings.
    #[error("the cloud settings were refused: {0}")]
    Settings(#[from] cumulo::SettingsError),
    /// `extends` named more files than [`MAX_BASES`].
    #[error("the cloud settings extend more than {MAX_BASES} files")]
    TooManyBases,
}

/// The most files one settings file's `extends` chain may read.
pub const MAX_BASES: usize = 16;

/// A base file an `extends` asked for: its path and text, or why it cannot be read.
type FoundBase = Result<(String, String), String>;

/// Loads `.toml` files as [`CloudSettings`] (`cumulo::Settings::from_toml_str`).
#[derive(Default, TypePath)]
pub struct CloudSettingsLoader;

impl AssetLoader for CloudSettingsLoader {
    type Asset = CloudSettings;
    type Settings = ();
    type Error = CloudSettingsError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        context: &mut LoadContext<'_>,
    ) -> Result<CloudSettings, CloudSettingsError> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        let text = std::str::from_utf8(&bytes)?;
        let own = context.path().clone_owned();
        // `extends` names a preset or another asset (relative to this file): the settings
        // are resolved again each time a base is missing, after reading it through the
        // asset server (which then reloads this file when the base changes).
        let mut bases: Vec<(String, FoundBase)> = Vec::new();
        for _ in 0..MAX_BASES {
            let mut wanted = None;
            let resolved = cumulo::presets::settings_from_toml(
                text,
                &own.to_string(),
                &mut |name| match bases.iter().find(|(asked, _)| asked == name) {
                    Some((_, Ok((id, text)))) => Some(Ok(cumulo::presets::Base {
                        id: id.clone(),
                        text: text.clone(),
                    })),
                    Some((_, Err(message))) => Some(Err(message.clone())),
                    None => {
                        wanted = Some(name.to_string());
                        None
                    }
                },
            );
            let name = match (resolved, wanted) {
                (Ok(settings), _) => return Ok(CloudSettings(settings)),
                (Err(error), None) => return Err(error.into()),
                (Err(_), Some(name)) => name,
            };
            let path = own.resolve_embed(&AssetPath::from(name.clone()));
            let base = match context.read_asset_bytes(path.clone()).await {
                Ok(bytes) => String::from_utf8(bytes)
                    .map(|text| (path.to_string(), text))
                    .map_err(|_| format!("{path} is not UTF-8 text")),
                Err(error) => Err(format!("{path} cannot be read: {error}")),
            };
            bases.push((name, base));
        }
        Err(CloudSettingsError::TooManyBases)
    }

    fn extensions(&self) -> &[&str] {
        &["toml"]
    }
}

/// On a camera with [`CumuloClouds`]: its settings come from this file, each time it loads.
#[derive(Component, Clone, Debug)]
pub struct CloudSettingsHandle(pub Handle<CloudSettings>);

pub(crate) struct SettingsAssetPlugin;

impl Plugin for SettingsAssetPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<CloudSettings>()
            .init_asset_loader::<CloudSettingsLoader>()
            .add_systems(Update, apply_settings_files);
    }
}

/// Copies a loaded (or reloaded) file's settings into the cameras that name it, and into a
/// camera whose handle was just set to a file already loaded.
fn apply_settings_files(
    mut events: MessageReader<AssetEvent<CloudSettings>>,
    mut failures: MessageReader<AssetLoadFailedEvent<CloudSettings>>,
    files: Res<Assets<CloudSettings>>,
    mut cameras: Query<(Ref<CloudSettingsHandle>, &mut CumuloClouds)>,
) {
    let changed: Vec<AssetId<CloudSettings>> = events
        .read()
        .filter_map(|event| match event {
            AssetEvent::Added { id }
            | AssetEvent::Modified { id }
            | AssetEvent::LoadedWithDependencies { id } => Some(*id),
            _ => None,
        })
        .collect();
    for failure in failures.read() {
        error!(
            "cumulo: {} was refused, the clouds keep their settings: {}",
            failure.path, failure.error
        );
    }
    for (handle, mut clouds) in &mut cameras {
        let id = handle.0.id();
        if !(handle.is_changed() || changed.contains(&id)) {
            continue;
        }
        if let Some(CloudSettings(settings)) = files.get(id)
            && &clouds.settings != settings
        {
            clouds.settings = settings.clone();
        }
    }
}
