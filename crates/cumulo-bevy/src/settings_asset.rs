//! cumulo settings as a Bevy asset: a `.toml` file (the viewer's format, `extends` included)
//! loaded through the `AssetServer`, applied to the cameras that name it, and applied again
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
use bevy::asset::{AssetLoader, LoadContext};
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
}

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
        _context: &mut LoadContext<'_>,
    ) -> Result<CloudSettings, CloudSettingsError> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        let text = std::str::from_utf8(&bytes)?;
        Ok(CloudSettings(cumulo::Settings::from_toml_str(text)?))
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
