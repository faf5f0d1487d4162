//! `cumulo view`: the viewer library (`cumulo-viewer`) in a native window, with its files on
//! disk. The panels, cameras and clock are the library's; this shell opens the window, says
//! what happened when the device is lost, and reads and writes files.

use std::path::Path;
use std::sync::Arc;

use anyhow::{anyhow, Result};
use cumulo::Settings;
use cumulo_viewer::{device_was_lost, Platform, ViewerApp, ViewerOptions};
use eframe::{egui, egui_wgpu, wgpu};

use crate::output::write_atomically;

/// Whether a window can be opened here: an X11 or Wayland display is named.
pub fn display_available() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|name| std::env::var_os(name).is_some_and(|v| !v.is_empty()))
}

/// Files on disk: Save writes the path in the file field atomically, Load reads it (with
/// `extends` resolved against the file's folder).
#[derive(Default)]
struct Files {
    opened: Option<(String, Result<Settings, String>)>,
    spheres: Option<(String, Result<cumulo::spheres::SphereList, String>)>,
    vdb: Option<(String, Result<Vec<u8>, String>)>,
    weather: Option<(String, Result<Vec<u8>, String>)>,
}

impl Platform for Files {
    fn save(&mut self, name: &str, bytes: &[u8]) -> Result<String, String> {
        let path = Path::new(name);
        write_atomically(path, |writer| {
            std::io::Write::write_all(writer, bytes).map_err(anyhow::Error::from)
        })
        .map(|()| format!("wrote {}", path.display()))
        .map_err(|e| format!("{e:#}"))
    }

    fn open_settings_file(&mut self, name: &str) {
        if cumulo_viewer::is_vdb_file(name) {
            let bytes =
                std::fs::read(name).map_err(|e| format!("cannot read VDB file {name}: {e}"));
            self.vdb = Some((name.to_string(), bytes));
            return;
        }
        if cumulo_viewer::is_weather_file(name) {
            let bytes =
                std::fs::read(name).map_err(|e| format!("cannot read weather file {name}: {e}"));
            self.weather = Some((name.to_string(), bytes));
            return;
        }
        if cumulo_viewer::is_sphere_list(name) {
            let list = std::fs::read(name)
                .map_err(|e| format!("cannot read sphere list {name}: {e}"))
                .and_then(|bytes| {
                    cumulo::spheres::SphereList::parse(name, &bytes).map_err(|e| e.to_string())
                });
            self.spheres = Some((name.to_string(), list));
            return;
        }
        let loaded = crate::settings_file::load(Path::new(name)).map_err(|e| format!("{e:#}"));
        self.opened = Some((name.to_string(), loaded));
    }

    fn take_settings_file(&mut self) -> Option<(String, Result<Settings, String>)> {
        self.opened.take()
    }

    fn take_sphere_list(
        &mut self,
    ) -> Option<(String, Result<cumulo::spheres::SphereList, String>)> {
        self.spheres.take()
    }

    fn take_vdb_file(&mut self) -> Option<(String, Result<Vec<u8>, String>)> {
        self.vdb.take()
    }

    fn take_weather_file(&mut self) -> Option<(String, Result<Vec<u8>, String>)> {
        self.weather.take()
    }
}

/// Opens the viewer in a window of `window_size` points on an adapter of `backends`, and
/// returns when the window closes.
pub fn run(
    backends: wgpu::Backends,
    window_size: (u32, u32),
    options: ViewerOptions,
) -> Result<()> {
    let setup = egui_wgpu::WgpuSetupCreateNew {
        device_descriptor: Arc::new(cumulo_viewer::device_descriptor),
        instance_descriptor: wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
        },
        ..egui_wgpu::WgpuSetupCreateNew::without_display_handle()
    };
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("cumulo")
            .with_inner_size([window_size.0 as f32, window_size.1 as f32]),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: egui_wgpu::WgpuConfiguration {
            surface: cumulo_viewer::surface_config(options.vsync),
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
            ..Default::default()
        },
        ..Default::default()
    };
    // egui-wgpu panics when it paints on a lost device; catch that, and say what happened.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        if !device_was_lost() {
            eprintln!("cumulo: internal error in the viewer: {info}");
        }
    }));
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        eframe::run_native(
            "cumulo",
            native,
            Box::new(move |cc| {
                let app = ViewerApp::new(cc, options, Box::<Files>::default())
                    .map_err(|e| format!("{e:#}"))?;
                Ok(Box::new(app))
            }),
        )
    }));
    std::panic::set_hook(default_hook);
    if device_was_lost() {
        return Err(anyhow!(
            "the GPU device was lost (driver reset, GPU removed or out of memory); the viewer closed"
        ));
    }
    match outcome {
        Ok(result) => result.map_err(|e| anyhow!("the viewer could not run: {e}")),
        Err(_) => Err(anyhow!(
            "the viewer stopped on an internal error (see above)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_load_resolve_extends_refuse_bad_ones_and_save_atomically() {
        let dir = tempfile::tempdir().expect("tempdir");
        let base = dir.path().join("base.toml");
        std::fs::write(&base, "extends = \"paper-fig9\"\n[noise]\nopacity = 2.0\n").expect("write");
        let mine = dir.path().join("mine.toml");
        std::fs::write(&mine, "extends = \"base.toml\"\n[noise]\noctaves = 6\n").expect("write");
        let mut files = Files::default();
        files.open_settings_file(&mine.display().to_string());
        let (_, loaded) = files.take_settings_file().expect("arrived");
        let settings = loaded.expect("valid");
        assert_eq!((settings.noise.opacity, settings.noise.octaves), (2.0, 6));
        assert!(files.take_settings_file().is_none(), "taken once");

        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, "[noise]\noctaves = 99\n").expect("write");
        files.open_settings_file(&bad.display().to_string());
        let (_, refused) = files.take_settings_file().expect("arrived");
        let error = refused.expect_err("refused");
        assert!(error.contains("noise.octaves"), "{error}");

        let saved = dir.path().join("saved.toml");
        let text = settings.to_toml_string();
        let done = files
            .save(&saved.display().to_string(), text.as_bytes())
            .expect("saved");
        assert!(done.contains("saved.toml"), "{done}");
        assert_eq!(std::fs::read_to_string(&saved).expect("read"), text);
        let missing = dir.path().join("missing/x.toml");
        assert!(files.save(&missing.display().to_string(), b"x").is_err());
    }

    /// Load of a NetCDF name (`.nc`) hands its bytes to the viewer as a weather file, not
    /// settings, a sphere list or a VDB grid; what arrives makes a sky's weather map through
    /// the library (the front's 0.1 west and 0.8 east); a missing file arrives as a refusal
    /// naming it. (The viewer's refusal for settings of one cloud has no test of its own.)
    #[test]
    fn files_load_weather_files_and_refuse_missing_ones_by_name() {
        let dir = tempfile::tempdir().expect("tempdir");
        let front = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../cumulo/tests/weather/front-nc4.nc"
        );
        let good = dir.path().join("Front.NC");
        std::fs::copy(front, &good).expect("copy");
        let mut files = Files::default();
        files.open_settings_file(&good.display().to_string());
        assert!(files.take_settings_file().is_none(), "not a settings file");
        assert!(files.take_sphere_list().is_none(), "not a sphere list");
        assert!(files.take_vdb_file().is_none(), "not a VDB file");
        let (name, bytes) = files.take_weather_file().expect("arrived");
        assert!(name.ends_with("Front.NC"));
        let bytes = bytes.expect("read");
        let mut sky = cumulo::presets::preset("scattered-cumulus").expect("preset");
        cumulo::netcdf::apply_weather_file(&mut sky, &name, &bytes).expect("a weather map");
        let map = sky.field.weather.map.as_ref().expect("the map");
        let (west, east) = (map.sample(0.1, 0.5).coverage, map.sample(0.9, 0.5).coverage);
        assert!(
            (west - 0.1).abs() < 1e-4 && (east - 0.8).abs() < 1e-4,
            "{west} {east}"
        );
        assert_eq!(sky.field.weather.file.as_deref(), Some(name.as_str()));
        assert!(files.take_weather_file().is_none(), "taken once");
        let gone = dir.path().join("gone.nc").display().to_string();
        files.open_settings_file(&gone);
        let (_, refused) = files.take_weather_file().expect("arrived");
        let error = refused.expect_err("refused");
        assert!(
            error.contains("cannot read weather file") && error.contains("gone.nc"),
            "{error}"
        );
    }

    /// Load of a `.vdb` name hands its bytes to the viewer, not settings nor a sphere list;
    /// a missing file arrives as a refusal naming it.
    #[test]
    fn files_load_vdb_files_and_refuse_missing_ones_by_name() {
        let dir = tempfile::tempdir().expect("tempdir");
        let grid = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../cumulo/tests/vdb/sphere.vdb"
        );
        let good = dir.path().join("Cloud.VDB");
        std::fs::copy(grid, &good).expect("copy");
        let mut files = Files::default();
        files.open_settings_file(&good.display().to_string());
        assert!(files.take_settings_file().is_none(), "not a settings file");
        assert!(files.take_sphere_list().is_none(), "not a sphere list");
        let (name, bytes) = files.take_vdb_file().expect("arrived");
        assert!(name.ends_with("Cloud.VDB"));
        let bytes = bytes.expect("read");
        assert!(cumulo::vdb::is_vdb(&bytes));
        assert!(files.take_vdb_file().is_none(), "taken once");
        let gone = dir.path().join("gone.vdb").display().to_string();
        files.open_settings_file(&gone);
        let (_, refused) = files.take_vdb_file().expect("arrived");
        let error = refused.expect_err("refused");
        assert!(
            error.contains("cannot read VDB file") && error.contains("gone.vdb"),
            "{error}"
        );
    }

    /// Load of a `.csv` or `.json` name reads a sphere list, not settings: a good one arrives
    /// as its spheres (once), a bad or missing one as a refusal naming the file; the settings
    /// inbox stays empty. The CSV the viewer's Save writes of a cloud's billboards reads back
    /// as them.
    #[test]
    fn files_load_sphere_lists_and_refuse_bad_ones_by_name() {
        let dir = tempfile::tempdir().expect("tempdir");
        let settings = cumulo::presets::preset("paper-fig9").expect("preset");
        let billboards = cumulo::scene::billboards(&settings);
        let good = dir.path().join("cloud.CSV");
        std::fs::write(&good, cumulo::spheres::SphereList::to_csv(&billboards)).expect("write");
        let bad = dir.path().join("bad.json");
        std::fs::write(&bad, "{\"spheres\": [{\"radius\": 1}]}").expect("write");
        let gone = dir.path().join("gone.csv");
        let mut files = Files::default();
        files.open_settings_file(&good.display().to_string());
        assert!(files.take_settings_file().is_none(), "not a settings file");
        let (name, list) = files.take_sphere_list().expect("arrived");
        assert!(name.ends_with("cloud.CSV"));
        assert_eq!(list.expect("valid").spheres(), billboards.as_slice());
        assert!(files.take_sphere_list().is_none(), "taken once");
        for (path, words) in [
            (&bad, ["bad.json", "no centre"]),
            (&gone, ["gone.csv", "cannot read"]),
        ] {
            files.open_settings_file(&path.display().to_string());
            let (_, refused) = files.take_sphere_list().expect("arrived");
            let error = refused.expect_err("refused");
            assert!(words.iter().all(|w| error.contains(w)), "{error}");
        }
    }
}
