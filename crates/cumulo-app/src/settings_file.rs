//! Settings files as users write them: TOML that may start with `extends = "NAME"`, where NAME
//! is a built-in preset or another settings file, relative to the file that names it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use cumulo::presets::{self, Base};
use cumulo::Settings;

/// Reads and resolves the settings file at `path`.
pub fn load(path: &Path) -> Result<Settings> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read settings file {}", path.display()))?;
    let id = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    // Each file's `extends` is relative to that file's folder: keep the folder of the last
    // file found (the chain is resolved depth first, one file at a time).
    let mut folder = folder_of(path);
    let mut find = |name: &str| {
        let candidate = folder.join(name);
        if !candidate.is_file() {
            return None;
        }
        let found = std::fs::canonicalize(&candidate)
            .and_then(|full| Ok((std::fs::read_to_string(&full)?, full)))
            .map_err(|e| format!("cannot read {}: {e}", candidate.display()));
        Some(found.map(|(text, full)| {
            folder = folder_of(&full);
            Base {
                id: full.display().to_string(),
                text,
            }
        }))
    };
    let mut settings = presets::settings_from_toml(&text, &id.display().to_string(), &mut find)
        .with_context(|| format!("in settings file {}", path.display()))?;
    if let Some(file) = settings.field.weather.file.clone() {
        load_weather_map(&mut settings, &folder_of(path).join(file))
            .with_context(|| format!("in settings file {}", path.display()))?;
    }
    if let Some(file) = settings.source.spheres.clone() {
        load_spheres(&mut settings, &folder_of(path).join(file))
            .with_context(|| format!("in settings file {}", path.display()))?;
    }
    if let Some(file) = settings.source.vdb.clone() {
        load_vdb(&mut settings, &folder_of(path).join(file))
            .with_context(|| format!("in settings file {}", path.display()))?;
    }
    Ok(settings)
}

/// Reads the OpenVDB file at `path` (docs/DATA.md): its grid `source.vdb_grid` becomes the one
/// cloud, in physical lighting (paper lighting set after it draws the grid's billboards), the
/// volume's box the grid's; its path becomes `source.vdb`.
pub fn load_vdb(settings: &mut Settings, path: &Path) -> Result<()> {
    let start = std::time::Instant::now();
    let bytes =
        std::fs::read(path).with_context(|| format!("cannot read VDB file {}", path.display()))?;
    let name = path.display().to_string();
    let grid = std::sync::Arc::new(cumulo::vdb::DensityGrid::read(
        &name,
        &bytes,
        &settings.source.vdb_grid,
    )?);
    grid.apply(settings)?;
    // The extinction grid's cells, made here once so that the load's cost is told whole.
    let cells = settings.physical.density_resolution;
    grid.reduced(cells);
    let [x, y, z] = grid.dims();
    eprintln!(
        "cumulo: read grid {:?} of {name}: {x}x{y}x{z} voxels, {} active{}, {:.1} MiB in memory, \
         reduced to {cells}³ ({:.1} MiB on the GPU), in {:.0} ms",
        grid.grid,
        grid.active_voxels,
        if grid.half { ", half floats" } else { "" },
        grid.memory_bytes() as f64 / (1 << 20) as f64,
        f64::from(cells).powi(3) * 2.0 / f64::from(1 << 20),
        start.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}

/// Reads the sphere list at `path` (CSV or JSON, docs/DATA.md) into `settings`: the one
/// cloud's billboards, its box fitted around them; its path becomes `source.spheres`.
pub fn load_spheres(settings: &mut Settings, path: &Path) -> Result<()> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read sphere list {}", path.display()))?;
    let list = cumulo::spheres::SphereList::parse(&path.display().to_string(), &bytes)?;
    std::sync::Arc::new(list).apply(settings)?;
    Ok(())
}

/// Reads the weather map at `path` (PNG or EXR, docs/SKY.md, or NetCDF, docs/DATA.md) into
/// `settings`' field: its path becomes `field.weather.file`, its texels `field.weather.map`.
pub fn load_weather_map(settings: &mut Settings, path: &Path) -> Result<()> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read weather map {}", path.display()))?;
    let name = path.display().to_string();
    cumulo::netcdf::apply_weather_file(settings, &name, &bytes).map_err(anyhow::Error::msg)
}

fn folder_of(path: &Path) -> PathBuf {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}
