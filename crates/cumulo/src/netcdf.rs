//! Weather-model fields as a sky's weather map (issue 30, docs/DATA.md): a NetCDF file (classic
//! or NetCDF-4, read by the pure-Rust `netcdf-reader`, so the web build keeps it) with the
//! fraction of cloud cover per model level on a latitude-longitude grid becomes the map's
//! coverage over the field's square. The library reads no files: a host hands the bytes to
//! [`weather_map`].
//!
//! Each column's cover from its levels' fractions is the maximum-random overlap of Geleyn and
//! Hollingsworth (1979), as ERA5's own total cloud cover: the layers of a run of cloudy levels
//! overlap as much as they can (the run covers its largest fraction), and runs parted by a
//! clear level overlap at random (`1 − Π(1 − run)`).
//!
//! Where the file gives its levels' heights or pressures (the `level` coordinate, its `units`),
//! each column's cloud depth (from the bottom of its lowest cloudy level to the top of its
//! highest, each level reaching half way to its neighbours) becomes the map's kind and height
//! ([`kind_of_depth`], [`height_of_depth`]); pressures are turned into heights by the U.S.
//! Standard Atmosphere 1976's troposphere (`z = 44330.8 m × (1 − (p / 1013.25 hPa)^0.190263)`).

use serde::{Deserialize, Serialize};

use crate::weather::WeatherMap;

/// The largest side of the map a file makes, texels (a finer grid is sampled down).
const MAX_SIDE: usize = 1024;

/// What a NetCDF weather file holds, by name (`[field.weather.netcdf]`): ERA5's names by
/// default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetcdfParams {
    /// The fraction of cloud cover per level, in [0, 1] (ERA5: `cc`), over (time, level,
    /// latitude, longitude), (level, latitude, longitude) or (latitude, longitude); the first
    /// time is read.
    pub cloud_fraction: String,
    /// The latitude coordinate, degrees north (ERA5: `latitude`). A projected grid needs no
    /// name: where the fraction's last two dimensions have coordinates of the CF standard names
    /// `projection_y_coordinate` and `projection_x_coordinate`, those are its axes (north and
    /// east).
    pub latitude: String,
    /// The longitude coordinate, degrees east (ERA5: `longitude`).
    pub longitude: String,
    /// The region the field's square spans: west, south, east, north, in the grid's
    /// coordinates (degrees; a projected grid's y and x in their own units, kilometres or
    /// metres); empty for the file's whole grid (its points the centres of its cells, as
    /// ERA5's are). Its first row is the north, its first column the west, as the weather
    /// map's.
    pub region: Vec<f32>,
    /// The level coordinate (ERA5: `level`, pressure in millibars). Where the file has it, each
    /// column's cloud depth sets the map's kind and height; without it, coverage alone.
    pub level: String,
    /// The level coordinate's units, where its `units` attribute is missing or wrong: `hPa`
    /// (also `millibars`, `mbar`), `Pa`, `m` or `km`; empty to read the attribute.
    pub level_units: String,
    /// The cloud fraction from which a level counts as cloudy for the column's depth, in
    /// (0, 1].
    pub cloudy: f32,
    /// Where the file has its levels, each place's clouds stand on its lowest cloudy level's
    /// bottom (metres above the ground, `atmosphere.meters_per_unit` a world unit), not on
    /// `field.altitude`.
    pub base_from_levels: bool,
    /// Liquid water per level, over the cloud fraction's dimensions (ERA5: `clwc`, specific
    /// cloud liquid water content in kg kg**-1; also kg m**-3 or g m**-3 by its `units`): where
    /// the file has it, the clouds' extinction.
    pub liquid_water: String,
    /// Ice water per level, as `liquid_water` (ERA5: `ciwc`).
    pub ice_water: String,
    /// The cloud droplets' effective radius, µm, in [1, 100].
    pub liquid_radius_um: f32,
    /// The ice crystals' effective radius, µm, in [1, 300].
    pub ice_radius_um: f32,
}

impl Default for NetcdfParams {
    fn default() -> Self {
        Self {
            cloud_fraction: "cc".into(),
            latitude: "latitude".into(),
            longitude: "longitude".into(),
            region: Vec::new(),
            level: "level".into(),
            level_units: String::new(),
            cloudy: 0.05,
            base_from_levels: true,
            liquid_water: "clwc".into(),
            ice_water: "ciwc".into(),
            liquid_radius_um: 10.0,
            ice_radius_um: 30.0,
        }
    }
}

/// What a NetCDF weather file was refused for, naming it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetcdfError {
    /// Not a NetCDF file this reads, or a damaged one.
    #[error("weather file {name}: {reason}; allowed: NetCDF classic or NetCDF-4")]
    Unreadable {
        /// The file's name.
        name: String,
        /// What the reader said.
        reason: String,
    },
    /// A variable the settings name is not in the file.
    #[error("weather file {name}: no variable {variable:?} ({key}); the file has: {present}")]
    Missing {
        /// The file's name.
        name: String,
        /// The variable asked for.
        variable: String,
        /// The settings key that names it.
        key: &'static str,
        /// The variables the file has.
        present: String,
    },
    /// A variable of a shape or values that cannot be used.
    #[error("weather file {name}: {problem}")]
    Content {
        /// The file's name.
        name: String,
        /// What is wrong, and what is allowed.
        problem: String,
    },
}

/// Whether `bytes` start as a NetCDF file does (classic `CDF`, or NetCDF-4's HDF5 signature).
pub fn is_netcdf(bytes: &[u8]) -> bool {
    bytes.starts_with(b"CDF") || bytes.starts_with(b"\x89HDF\r\n\x1a\n")
}

/// Makes the file `name`'s bytes the sky's weather map in `settings`
/// (`field.weather.map`, and `field.weather.file` its name): a NetCDF file ([`weather_map`],
/// with `field.weather.netcdf`'s names) or an image (PNG or EXR, [`WeatherMap::from_image`]),
/// told apart by their first bytes. Refused, naming the file, where it reads as neither.
pub fn apply_weather_file(
    settings: &mut crate::settings::Settings,
    name: &str,
    bytes: &[u8],
) -> Result<(), String> {
    let map = if is_netcdf(bytes) {
        weather_map(name, bytes, &settings.field.weather.netcdf).map_err(|e| e.to_string())?
    } else {
        WeatherMap::from_image(name, bytes).map_err(|e| e.to_string())?
    };
    settings.field.weather.file = Some(name.to_string());
    settings.field.weather.map = Some(std::sync::Arc::new(map));
    Ok(())
}

/// A column's cover from its levels' cloud fractions, top to bottom or bottom to top (the
/// same): maximum overlap within a run of cloudy levels, random between runs.
pub fn column_cover(fractions: impl IntoIterator<Item = f32>) -> f32 {
    let (mut clear, mut run) = (1.0f32, 0.0f32);
    for f in fractions {
        if f > 0.0 {
            run = run.max(f);
        } else {
            clear *= 1.0 - run;
            run = 0.0;
        }
    }
    1.0 - clear * (1.0 - run)
}

/// The height of a pressure level in the U.S. Standard Atmosphere 1976's troposphere, metres.
fn standard_height(hpa: f64) -> f64 {
    44_330.8 * (1.0 - (hpa / 1013.25).powf(0.190_263))
}

/// The typical depths of the kinds, metres: a stratocumulus sheet's few hundred metres, a
/// fair-weather cumulus's kilometre and a half, a towering cumulus's five (the WMO's
/// International Cloud Atlas gives sheets under a kilometre, cumulus mediocris about as deep as
/// wide, congestus and towering cumulus several kilometres).
const KIND_DEPTHS: [f64; 3] = [500.0, 1500.0, 5000.0];

/// The weather map's kind (0 stratocumulus, 0.5 cumulus, 1 towering) of a column of cloud
/// `depth` metres deep: 0 up to 1 km, 0.5 from 2 to 3 km, 1 from 6 km, linear between.
pub fn kind_of_depth(depth: f64) -> f32 {
    let ramp = |from: f64, to: f64| ((depth - from) / (to - from)).clamp(0.0, 1.0);
    (0.5 * ramp(1000.0, 2000.0) + 0.5 * ramp(3000.0, 6000.0)) as f32
}

/// The weather map's height (its clouds' height is their kind's × 2^(2h − 1)) of a column of
/// cloud `depth` metres deep and kind `kind`: `depth` over the kind's typical depth
/// ([`KIND_DEPTHS`], weighted as the field weighs the kinds), clamped to [0, 1] (half to twice).
pub fn height_of_depth(depth: f64, kind: f32) -> f32 {
    let k = f64::from(kind);
    let typical = if k < 0.5 {
        KIND_DEPTHS[0] * (1.0 - 2.0 * k) + KIND_DEPTHS[1] * 2.0 * k
    } else {
        KIND_DEPTHS[1] * (2.0 - 2.0 * k) + KIND_DEPTHS[2] * (2.0 * k - 1.0)
    };
    (0.5 + 0.5 * (depth / typical).log2()).clamp(0.0, 1.0) as f32
}

/// Liquid water's density, kg m⁻³.
const WATER_DENSITY: f64 = 1000.0;
/// Ice's density, kg m⁻³.
const ICE_DENSITY: f64 = 917.0;
/// The specific gas constant of dry air, J kg⁻¹ K⁻¹.
const DRY_AIR: f64 = 287.05;

/// The extinction, σt per metre, of water `content` kg m⁻³ in drops or crystals of effective
/// radius `radius` metres and density `density` kg m⁻³: β = 3·content / (2·density·radius)
/// (geometric optics, an extinction efficiency of 2: Stephens 1978, "Radiation profiles in
/// extended water clouds. II", J. Atmos. Sci. 35).
pub fn extinction_of_water(content: f64, radius: f64, density: f64) -> f64 {
    3.0 * content / (2.0 * density * radius)
}

/// The standard atmosphere's air density at `height` metres (U.S. Standard Atmosphere 1976:
/// its pressure and its temperature, 288.15 K less 6.5 K a kilometre, 216.65 K above 11 km).
fn standard_air_density(height: f64) -> f64 {
    let pressure = 101_325.0 * (1.0 - height / 44_330.8).max(0.0).powf(1.0 / 0.190_263);
    let temperature = (288.15 - 0.0065 * height).max(216.65);
    pressure / (DRY_AIR * temperature)
}

/// The heights of `levels` in metres, from their values in `units`, or why they cannot be.
fn level_heights(levels: &[f64], units: &str) -> Result<Vec<f64>, String> {
    let unit = units.trim().to_ascii_lowercase();
    let height = |f: &dyn Fn(f64) -> f64| levels.iter().map(|&v| f(v)).collect::<Vec<f64>>();
    let heights = match unit.as_str() {
        "hpa" | "millibars" | "millibar" | "mbar" | "mb" => height(&standard_height),
        "pa" => height(&|p| standard_height(p / 100.0)),
        "m" | "meters" | "metres" | "meter" | "metre" => height(&|z| z),
        "km" | "kilometers" | "kilometres" => height(&|z| z * 1000.0),
        other => {
            return Err(format!(
                "units {other:?}; allowed: hPa (millibars, mbar), Pa, m or km (set \
                 field.weather.netcdf.level_units where the file's are missing or wrong)"
            ))
        }
    };
    if heights.iter().any(|h| !h.is_finite()) || levels.iter().any(|l| !l.is_finite()) {
        return Err("values that are not finite heights".into());
    }
    let mut sorted = heights.clone();
    sorted.sort_by(f64::total_cmp);
    if sorted.windows(2).any(|w| w[1] <= w[0]) {
        return Err("two levels at the same height".into());
    }
    Ok(heights)
}

/// Each column's clouds' extinction, σt per metre, from the file's liquid and ice water (those
/// of the two it has; `None` for neither): at each level of at least `cloudy` fraction, the
/// in-cloud water (the grid's mean over the fraction) as extinction, averaged over the cloudy
/// levels' spans. Specific contents (kg kg**-1) are made densities with the standard
/// atmosphere's air at the level's height.
#[allow(clippy::too_many_arguments)]
fn water_extinction(
    file: &netcdf_reader::NcFile,
    variables: &[netcdf_reader::NcVariable],
    params: &NetcdfParams,
    heights: &[f64],
    spans: &[(f64, f64)],
    levels: usize,
    plane: usize,
    fractions: &[f64],
) -> Result<Option<Vec<f64>>, String> {
    let radius_ok = |r: f32, most: f32| (1.0..=most).contains(&r);
    if !radius_ok(params.liquid_radius_um, 100.0) || !radius_ok(params.ice_radius_um, 300.0) {
        return Err(format!(
            "field.weather.netcdf.liquid_radius_um = {} and ice_radius_um = {}; allowed: [1, \
             100] and [1, 300] µm",
            params.liquid_radius_um, params.ice_radius_um
        ));
    }
    let kinds = [
        (&params.liquid_water, params.liquid_radius_um, WATER_DENSITY),
        (&params.ice_water, params.ice_radius_um, ICE_DENSITY),
    ];
    let mut sum = vec![0.0f64; levels * plane];
    let mut any = false;
    for (variable, radius_um, density) in kinds {
        let Some(found) = variables.iter().find(|v| v.name() == variable.as_str()) else {
            continue;
        };
        let units = found
            .attribute("units")
            .and_then(|a| a.value.as_string())
            .unwrap_or_default();
        let per_kg_of_air = match units.trim() {
            "kg kg**-1" | "kg kg-1" | "kg/kg" | "1" | "" => true,
            "kg m**-3" | "kg m-3" | "kg/m3" | "kg/m^3" => false,
            "g m**-3" | "g m-3" | "g/m3" | "g/m^3" => false,
            other => {
                return Err(format!(
                    "{variable} is in {other:?}; allowed: kg kg**-1 (specific), kg m**-3 or g \
                     m**-3"
                ))
            }
        };
        let grams = units.trim().starts_with('g');
        let (values, step) =
            decoded(file, found).map_err(|e| format!("{variable} could not be read ({e})"))?;
        if values.len() < levels * plane {
            return Err(format!(
                "{variable} has {} values, the cloud fraction {} a time",
                values.len(),
                levels * plane
            ));
        }
        let radius = f64::from(radius_um) * 1e-6;
        for (at, &q) in values[..levels * plane].iter().enumerate() {
            // A packed content may read a step below 0.
            if !(q.is_finite() && q >= -step) {
                return Err(format!(
                    "{variable} at level {} is {q}; allowed: finite, at least 0",
                    at / plane
                ));
            }
            let q = q.max(0.0);
            let content = if per_kg_of_air {
                q * standard_air_density(heights[at / plane])
            } else if grams {
                q * 1e-3
            } else {
                q
            };
            sum[at] += extinction_of_water(content, radius, density);
        }
        any = true;
    }
    if !any {
        return Ok(None);
    }
    Ok(Some(
        (0..plane)
            .map(|i| {
                let (mut weighted, mut depth) = (0.0, 0.0);
                for level in 0..levels {
                    let f = fractions[level * plane + i];
                    if f as f32 >= params.cloudy {
                        let thickness = spans[level].1 - spans[level].0;
                        weighted += sum[level * plane + i] / f * thickness;
                        depth += thickness;
                    }
                }
                if depth > 0.0 {
                    weighted / depth
                } else {
                    0.0
                }
            })
            .collect(),
    ))
}

/// Each level's bottom and top, metres: half way to its neighbours (as far beyond the lowest and
/// the highest as to the level next to them).
fn level_spans(heights: &[f64]) -> Vec<(f64, f64)> {
    let mut order: Vec<usize> = (0..heights.len()).collect();
    order.sort_by(|&a, &b| heights[a].total_cmp(&heights[b]));
    let mut spans = vec![(0.0, 0.0); heights.len()];
    for (rank, &i) in order.iter().enumerate() {
        let below = rank.checked_sub(1).map(|r| heights[order[r]]);
        let above = order.get(rank + 1).map(|&j| heights[j]);
        let h = heights[i];
        let half_down = below
            .or(above.map(|a| 2.0 * h - a))
            .map_or(0.0, |b| 0.5 * (h - b));
        let half_up = above
            .or(below.map(|b| 2.0 * h - b))
            .map_or(0.0, |a| 0.5 * (a - h));
        spans[i] = (h - half_down, h + half_up);
    }
    spans
}

/// A variable's values as CF decodes them (`scale_factor` and `add_offset` applied), and what
/// they may be off by: a packed variable's step (its `scale_factor`), else 0. Values the file
/// declares missing (`_FillValue`, `missing_value`, outside `valid_min`, `valid_max` or
/// `valid_range`) read as 0, no cloud and no water: ERA5's levels below the ground, another
/// model's points outside its domain. A NaN the file does not declare missing stays NaN, and
/// the checks refuse it.
fn decoded(
    file: &netcdf_reader::NcFile,
    variable: &netcdf_reader::NcVariable,
) -> Result<(Vec<f64>, f64), netcdf_reader::Error> {
    let name = variable.name();
    let raw = file.read_variable_as_f64(name)?;
    let masked = file.read_variable_unpacked_masked(name)?;
    let number = |key: &str| variable.attribute(key).and_then(|a| a.value.as_f64());
    let nan_declared = [number("_FillValue"), number("missing_value")]
        .into_iter()
        .flatten()
        .any(f64::is_nan);
    let values = raw
        .iter()
        .zip(masked.iter())
        .map(|(&raw, &value)| {
            let declared = !raw.is_nan() || nan_declared;
            if value.is_nan() && declared {
                0.0
            } else {
                value
            }
        })
        .collect();
    Ok((values, number("scale_factor").map_or(0.0, f64::abs)))
}

/// A coordinate variable's values, as CF decodes them.
fn coordinate(file: &netcdf_reader::NcFile, name: &str) -> Result<Vec<f64>, netcdf_reader::Error> {
    Ok(file.read_variable_unpacked(name)?.iter().copied().collect())
}

/// The weather map of a NetCDF file's cloud fraction (module docs): coverage, and kind and
/// height where the file gives its levels' heights, over the region `params` gives (or the
/// file's grid), sampled bilinearly onto a square map of the grid's larger side (at most
/// 1024). Values are read as CF decodes them (packed shorts unpacked, declared missing values
/// as no cloud). Refused, naming `name`, where the file does not read, lacks a variable
/// (listing those it has), has the wrong dimensions, holds a fraction that is not a finite
/// number in [0, 1], levels whose units or values are not heights, or a region off its grid.
pub fn weather_map(
    name: &str,
    bytes: &[u8],
    params: &NetcdfParams,
) -> Result<WeatherMap, NetcdfError> {
    let unreadable = |e: netcdf_reader::Error| NetcdfError::Unreadable {
        name: name.into(),
        reason: e.to_string(),
    };
    let content = |problem: String| NetcdfError::Content {
        name: name.into(),
        problem,
    };
    if !is_netcdf(bytes) {
        return Err(NetcdfError::Unreadable {
            name: name.into(),
            reason: "it does not start as a NetCDF file".into(),
        });
    }
    let file = netcdf_reader::NcFile::from_bytes(bytes).map_err(unreadable)?;
    let variables = file.variables().map_err(unreadable)?;
    let present = || {
        variables
            .iter()
            .map(|v| v.name().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let find = |variable: &str, key: &'static str| {
        variables
            .iter()
            .find(|v| v.name() == variable)
            .ok_or_else(|| NetcdfError::Missing {
                name: name.into(),
                variable: variable.into(),
                key,
                present: present(),
            })
    };
    let fraction = find(
        &params.cloud_fraction,
        "field.weather.netcdf.cloud_fraction",
    )?;
    let dims: Vec<(String, usize)> = fraction
        .dimensions()
        .iter()
        .map(|d| (d.name.clone(), d.size as usize))
        .collect();
    let n = dims.len();
    // The grid's axes: latitude and longitude by their names, or a projected grid's y and x
    // (the fraction's last two dimensions, their coordinates of the CF standard names
    // projection_y_coordinate and projection_x_coordinate; 2D latitudes beside them are only
    // auxiliary).
    let standard_name = |dim: &str| {
        variables
            .iter()
            .find(|v| v.name() == dim)
            .and_then(|v| v.attribute("standard_name"))
            .and_then(|a| a.value.as_string())
            .unwrap_or_default()
    };
    let projected = (2..=4).contains(&n)
        && standard_name(&dims[n - 2].0) == "projection_y_coordinate"
        && standard_name(&dims[n - 1].0) == "projection_x_coordinate";
    // Or the fraction's last two dimensions' coordinates say they are latitude and longitude
    // (CF's standard names, or units of degrees north and east), whatever their names.
    let units_of = |dim: &str| {
        variables
            .iter()
            .find(|v| v.name() == dim)
            .and_then(|v| v.attribute("units"))
            .and_then(|a| a.value.as_string())
            .unwrap_or_default()
    };
    let says = |dim: &str, standard: &str, units: &[&str]| {
        standard_name(dim) == standard || units.contains(&units_of(dim).trim())
    };
    let named = |dim: &str| variables.iter().any(|v| v.name() == dim);
    let geographic = (2..=4).contains(&n)
        && !(dims[n - 2].0 == params.latitude && dims[n - 1].0 == params.longitude)
        && named(&dims[n - 2].0)
        && named(&dims[n - 1].0)
        && says(
            &dims[n - 2].0,
            "latitude",
            &["degrees_north", "degree_north", "degrees_N"],
        )
        && says(
            &dims[n - 1].0,
            "longitude",
            &["degrees_east", "degree_east", "degrees_E"],
        );
    let (north_axis, east_axis) = if projected || geographic {
        (dims[n - 2].0.clone(), dims[n - 1].0.clone())
    } else {
        find(&params.latitude, "field.weather.netcdf.latitude")?;
        find(&params.longitude, "field.weather.netcdf.longitude")?;
        (params.latitude.clone(), params.longitude.clone())
    };
    if !(2..=4).contains(&n) || dims[n - 2].0 != north_axis || dims[n - 1].0 != east_axis {
        return Err(content(format!(
            "{} has the dimensions {dims:?}; allowed: ([time,] [level,] {}, {}), or a \
             projected grid's (y, x) of the CF standard names projection_y_coordinate and \
             projection_x_coordinate",
            params.cloud_fraction, params.latitude, params.longitude
        )));
    }
    let (rows, columns) = (dims[n - 2].1, dims[n - 1].1);
    let levels = if n >= 3 { dims[n - 3].1 } else { 1 };
    if rows < 2 || columns < 2 || levels == 0 {
        return Err(content(format!(
            "{} has {rows} {north_axis} points, {columns} {east_axis} points and {levels} \
             levels; allowed: at least 2 of each axis",
            params.cloud_fraction
        )));
    }
    let read = |variable: &str| coordinate(&file, variable).map_err(unreadable);
    let (values, step) = decoded(&file, fraction).map_err(unreadable)?;
    let latitudes: Vec<f64> = read(&north_axis)?;
    let longitudes: Vec<f64> = read(&east_axis)?;
    if latitudes.len() != rows || longitudes.len() != columns {
        return Err(content(format!(
            "{} and {} have {} and {} values, the grid {rows} x {columns}",
            north_axis,
            east_axis,
            latitudes.len(),
            longitudes.len()
        )));
    }
    let monotonic = |v: &[f64]| {
        v.iter().all(|x| x.is_finite())
            && (v.windows(2).all(|w| w[1] > w[0]) || v.windows(2).all(|w| w[1] < w[0]))
    };
    for (axis, v) in [(&north_axis, &latitudes), (&east_axis, &longitudes)] {
        if !monotonic(v) {
            return Err(content(format!(
                "{axis} is not finite and strictly increasing or decreasing"
            )));
        }
    }
    // The first time's levels: every fraction checked (a packed one within its step, and a
    // float's rounding, of [0, 1], then clamped), then each column's cover.
    let plane = rows * columns;
    if values.len() < levels * plane {
        return Err(content(format!(
            "{} has {} values, fewer than its dimensions' {}",
            params.cloud_fraction,
            values.len(),
            levels * plane
        )));
    }
    let slack = step + 1e-6;
    let first: Vec<f64> = values[..levels * plane].to_vec();
    if let Some(at) = first
        .iter()
        .position(|v| !(v.is_finite() && (-slack..=1.0 + slack).contains(v)))
    {
        let (level, row, col) = (at / plane, at % plane / columns, at % columns);
        return Err(content(format!(
            "{} at level {level}, {} {}, {} {} is {}; allowed: a finite number in [0, 1]",
            params.cloud_fraction,
            north_axis,
            latitudes[row],
            east_axis,
            longitudes[col],
            first[at]
        )));
    }
    let first: Vec<f64> = first.iter().map(|v| v.clamp(0.0, 1.0)).collect();
    let first = first.as_slice();
    let cover: Vec<f32> = (0..plane)
        .map(|i| column_cover((0..levels).map(|level| first[level * plane + i] as f32)))
        .collect();
    // Each column's kind and height from its cloud depth, where the file has its levels, and
    // its clouds' extinction where it has their water.
    let mut extinction: Option<Vec<f64>> = None;
    // The levels' coordinate: the one the settings name, else the fraction's level dimension's
    // own (ERA5 from the Climate Data Store since 2024 calls it `pressure_level`).
    let level_variable = variables
        .iter()
        .find(|v| v.name() == params.level)
        .or_else(|| {
            (n >= 3)
                .then(|| variables.iter().find(|v| v.name() == dims[n - 3].0))
                .flatten()
        });
    let shape: Option<Vec<[f32; 3]>> = match level_variable.filter(|_| n >= 3) {
        None => None,
        Some(variable) => {
            let units = if params.level_units.is_empty() {
                variable
                    .attribute("units")
                    .and_then(|a| a.value.as_string())
                    .unwrap_or_default()
            } else {
                params.level_units.clone()
            };
            let level_name = variable.name();
            let values: Vec<f64> = read(level_name)?;
            if values.len() != levels {
                return Err(content(format!(
                    "{level_name} has {} values, {} {levels} levels",
                    values.len(),
                    params.cloud_fraction
                )));
            }
            let heights = level_heights(&values, &units)
                .map_err(|why| content(format!("the levels {level_name}: {why}")))?;
            if !(params.cloudy > 0.0 && params.cloudy <= 1.0) {
                return Err(content(format!(
                    "field.weather.netcdf.cloudy = {}; allowed: (0, 1]",
                    params.cloudy
                )));
            }
            let spans = level_spans(&heights);
            extinction = water_extinction(
                &file, variables, params, &heights, &spans, levels, plane, first,
            )
            .map_err(content)?;
            Some(
                (0..plane)
                    .map(|i| {
                        let cloudy = (0..levels)
                            .filter(|&level| first[level * plane + i] as f32 >= params.cloudy);
                        let (bottom, top) = cloudy.fold((f64::MAX, f64::MIN), |(b, t), level| {
                            (b.min(spans[level].0), t.max(spans[level].1))
                        });
                        if top < bottom {
                            return [0.5, 0.5, f32::NAN];
                        }
                        let kind = kind_of_depth(top - bottom);
                        [
                            kind,
                            height_of_depth(top - bottom, kind),
                            bottom.max(0.0) as f32,
                        ]
                    })
                    .collect(),
            )
        }
    };
    let region = match params.region.as_slice() {
        [] => {
            // The grid's points as the centres of its cells: half a spacing beyond the first
            // and the last, so that a map of the grid's size has a texel at every point.
            let span = |v: &[f64]| {
                let (low, high) = (
                    v.iter().copied().fold(f64::MAX, f64::min),
                    v.iter().copied().fold(f64::MIN, f64::max),
                );
                let half = 0.5 * (high - low) / (v.len() - 1) as f64;
                (low - half, high + half)
            };
            let ((west, east), (south, north)) = (span(&longitudes), span(&latitudes));
            [west, south, east, north]
        }
        &[west, south, east, north] => [west, south, east, north].map(f64::from),
        other => {
            return Err(content(format!(
                "field.weather.netcdf.region = {other:?}; allowed: [west, south, east, north] \
                 in the grid's coordinates (degrees, or a projected grid's own units), or [] \
                 for the file's grid"
            )))
        }
    };
    let [west, south, east, north] = region;
    if !(west < east && south < north) {
        return Err(content(format!(
            "field.weather.netcdf.region = {region:?}; allowed: west < east and south < north"
        )));
    }
    // A grid whose longitudes go all the way round (a spacing apart, 0 to 359.75 as ERA5's)
    // wraps: a region across its seam (the prime meridian for 0 to 360) reads both sides.
    let extent = |v: &[f64]| {
        let (low, high) = (v[0].min(v[v.len() - 1]), v[0].max(v[v.len() - 1]));
        let half = 0.5 * (high - low) / (v.len() - 1) as f64;
        (low, high, half)
    };
    let (lon_low, lon_high, lon_half) = extent(&longitudes);
    let wraps = !projected
        && longitudes[columns - 1] > longitudes[0]
        && (lon_high - lon_low + 2.0 * lon_half - 360.0).abs() < lon_half;
    let (lat_low, lat_high, lat_half) = extent(&latitudes);
    let off_east = !wraps && (east <= lon_low - lon_half || west >= lon_high + lon_half);
    if off_east || north <= lat_low - lat_half || south >= lat_high + lat_half {
        return Err(content(format!(
            "field.weather.netcdf.region = {region:?} lies off the grid, whose {east_axis} run \
             from {lon_low} to {lon_high} and {north_axis} from {lat_low} to {lat_high}; \
             allowed: a region that overlaps it, in its coordinates"
        )));
    }
    // The map: its first row at the north, its first column at the west, each texel centre
    // read between the grid's points bilinearly (clamped at the grid's edges).
    let side = rows.max(columns).clamp(2, MAX_SIDE);
    // The fractional grid index of each texel centre along an axis, from `from` to `to`.
    let along = |v: &[f64], from: f64, to: f64| -> Vec<f64> {
        (0..side)
            .map(|k| fractional_index(v, from + (to - from) * (k as f64 + 0.5) / side as f64))
            .collect()
    };
    let row_at = along(&latitudes, north, south);
    let column_at: Vec<f64> = if wraps {
        // Each texel's longitude taken round into the grid's turn; past its last point, the
        // way to its first point one turn on (the seam's cell).
        (0..side)
            .map(|k| {
                let x = west + (east - west) * (k as f64 + 0.5) / side as f64;
                let x = lon_low + (x - lon_low).rem_euclid(360.0);
                if x > lon_high {
                    let t = (x - lon_high) / (lon_low + 360.0 - lon_high);
                    (columns - 1) as f64 + t.min(1.0 - 1e-9)
                } else {
                    fractional_index(&longitudes, x)
                }
            })
            .collect()
    } else {
        along(&longitudes, west, east)
    };
    let channels = if shape.is_some() { 3 } else { 1 };
    let mut map = Vec::with_capacity(side * side * channels);
    let mut texel_extinction = Vec::new();
    let mut texel_base = Vec::new();
    // A clear column's base: the mean of the cloudy ones' (a map's clear texel reads it, so
    // that reading between it and a cloudy one keeps a cloud's base).
    let mean_base = shape.as_ref().map(|shape| {
        let bases: Vec<f64> = shape
            .iter()
            .filter(|s| s[2].is_finite())
            .map(|s| f64::from(s[2]))
            .collect();
        match bases.len() {
            0 => 0.0,
            count => (bases.iter().sum::<f64>() / count as f64) as f32,
        }
    });
    for &r in &row_at {
        let (r0, tr) = (r.floor() as usize, (r - r.floor()) as f32);
        let r1 = (r0 + 1).min(rows - 1);
        for &c in &column_at {
            let (c0, tc) = (c.floor() as usize, (c - c.floor()) as f32);
            let c1 = if wraps {
                (c0 + 1) % columns
            } else {
                (c0 + 1).min(columns - 1)
            };
            let corners = [
                (r0 * columns + c0, (1.0 - tr) * (1.0 - tc)),
                (r0 * columns + c1, (1.0 - tr) * tc),
                (r1 * columns + c0, tr * (1.0 - tc)),
                (r1 * columns + c1, tr * tc),
            ];
            let coverage: f32 = corners.iter().map(|&(i, w)| w * cover[i]).sum();
            map.push(coverage.clamp(0.0, 1.0));
            if let Some(shape) = &shape {
                // Kind and height weighted by the corners' cover too: a clear column next to
                // a towering one does not make it half as tall.
                let weight = coverage;
                let blended: [f32; 2] = std::array::from_fn(|channel| {
                    if weight > 0.0 {
                        corners
                            .iter()
                            .map(|&(i, w)| w * cover[i] * shape[i][channel])
                            .sum::<f32>()
                            / weight
                    } else {
                        0.5
                    }
                });
                map.extend(blended.map(|v| v.clamp(0.0, 1.0)));
                // The base weighted by the cloudy corners' cover alone.
                let (mut sum, mut total) = (0.0f64, 0.0f64);
                for &(i, w) in &corners {
                    if shape[i][2].is_finite() {
                        let weight = f64::from(w * cover[i]);
                        sum += weight * f64::from(shape[i][2]);
                        total += weight;
                    }
                }
                let base = if total > 0.0 {
                    (sum / total) as f32
                } else {
                    mean_base.unwrap_or(0.0)
                };
                texel_base.push(base);
            }
            if let Some(extinction) = &extinction {
                // Weighted by cover as the kind: the clouds' own extinction, not the area's.
                let value = if coverage > 0.0 {
                    corners
                        .iter()
                        .map(|&(i, w)| f64::from(w * cover[i]) * extinction[i])
                        .sum::<f64>()
                        / f64::from(coverage)
                } else {
                    0.0
                };
                texel_extinction.push(value as f32);
            }
        }
    }
    let mut map = WeatherMap::new(name, (side as u32, side as u32), channels, &map)
        .map_err(|e| content(e.to_string()))?;
    if shape.is_some() && params.base_from_levels {
        map = map.with_base(texel_base).map_err(content)?;
    }
    if extinction.is_none() {
        return Ok(map);
    }
    map.with_extinction(texel_extinction).map_err(content)
}

/// The fractional index of `x` along the strictly monotonic coordinate `v` (at least two
/// values), clamped to its ends.
fn fractional_index(v: &[f64], x: f64) -> f64 {
    let last = v.len() - 1;
    let ascending = v[last] > v[0];
    let at = |i: usize| if ascending { v[i] } else { v[last - i] };
    let x = x.clamp(at(0), at(last));
    let mut i = 0;
    while i + 1 < last && at(i + 1) < x {
        i += 1;
    }
    let f = i as f64 + ((x - at(i)) / (at(i + 1) - at(i))).clamp(0.0, 1.0);
    if ascending {
        f
    } else {
        last as f64 - f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str) -> Vec<u8> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/weather/");
        std::fs::read(format!("{path}{name}")).expect("a test file (tools/netcdf_test_files.py)")
    }

    /// The mean coverage of the map's texels whose centres lie in `columns` (shares of the
    /// width from the west).
    fn mean(map: &WeatherMap, columns: std::ops::Range<f32>) -> f32 {
        let side = map.side() as usize;
        let (mut sum, mut n) = (0.0, 0);
        for (i, c) in map.coverage().enumerate() {
            if columns.contains(&(((i % side) as f32 + 0.5) / side as f32)) {
                sum += c;
                n += 1;
            }
        }
        sum / n as f32
    }

    /// netCDF4-python's front (cloud fraction 0.1 on the west half, 0.8 on the east, on one
    /// level of three), classic and NetCDF-4: the map's coverage is 0.1 and 0.8 away from the
    /// border between, the same from either format, and a region of the east half alone is
    /// 0.8 all over.
    #[test]
    fn a_front_reads_as_its_coverage_from_either_format() {
        let params = NetcdfParams::default();
        let classic =
            weather_map("front-classic.nc", &file("front-classic.nc"), &params).expect("classic");
        let nc4 = weather_map("front-nc4.nc", &file("front-nc4.nc"), &params).expect("nc4");
        assert_eq!(classic, nc4);
        let (west, east) = (mean(&classic, 0.0..0.4), mean(&classic, 0.6..1.0));
        assert!(
            (west - 0.1).abs() < 1e-4 && (east - 0.8).abs() < 1e-4,
            "{west} {east}"
        );
        let east_only = NetcdfParams {
            region: vec![3.0, 43.0, 10.0, 50.0],
            ..params
        };
        let map = weather_map("front-nc4.nc", &file("front-nc4.nc"), &east_only).expect("east");
        let all = mean(&map, 0.0..1.0);
        assert!((all - 0.8).abs() < 1e-4, "{all}");
    }

    /// A projected grid (netCDF4-python's projected.nc: the front over y and x in kilometres of
    /// a Lambert conformal conic mapping, CF's standard names, 2D latitudes and longitudes
    /// beside them) reads by its axes with the default settings: the front's west 0.1 and east
    /// 0.8, the two northernmost rows of the east (the file's last: its y runs south to north)
    /// at the map's top, 0.3; a region in kilometres picks the east's south, 0.8.
    #[test]
    fn a_projected_grid_reads_by_its_axes() {
        let params = NetcdfParams::default();
        let map = weather_map("projected.nc", &file("projected.nc"), &params).expect("reads");
        let at = |u: f32, v: f32| map.sample(u, v).coverage;
        for (u, v, want) in [
            (0.2, 0.5, 0.1),
            (0.2, 0.05, 0.1),
            (0.8, 0.9, 0.8),
            (0.8, 0.55, 0.8),
            (0.8, 0.05, 0.3),
            (0.8, 0.12, 0.3),
        ] {
            let got = at(u, v);
            assert!(
                (got - want).abs() < 1e-4,
                "at ({u}, {v}): {got}, the file {want}"
            );
        }
        let south_east = NetcdfParams {
            region: vec![5.0, 100.0, 17.5, 110.0],
            ..params
        };
        let map = weather_map("projected.nc", &file("projected.nc"), &south_east).expect("east");
        let all = mean(&map, 0.0..1.0);
        assert!((all - 0.8).abs() < 1e-4, "{all}");
    }

    /// Layers overlap as ERA5's cover assumes: two adjacent cloudy levels (0.3, 0.5) cover 0.5,
    /// the same parted by a clear level 1 − 0.7 · 0.5 = 0.65; read from a file and alone.
    #[test]
    fn layers_overlap_maximally_when_adjacent_and_at_random_when_parted() {
        assert!((column_cover([0.0, 0.3, 0.5, 0.0]) - 0.5).abs() < 1e-6);
        assert!((column_cover([0.3, 0.0, 0.5, 0.0]) - 0.65).abs() < 1e-6);
        assert_eq!(column_cover([0.0; 3]), 0.0);
        let map = weather_map("overlap.nc", &file("overlap.nc"), &NetcdfParams::default())
            .expect("overlap");
        let (west, east) = (mean(&map, 0.0..0.5), mean(&map, 0.5..1.0));
        assert!(
            (west - 0.5).abs() < 1e-4 && (east - 0.65).abs() < 1e-4,
            "{west} {east}"
        );
    }

    /// Bad files and settings are refused naming the file and what is wrong: not NetCDF, cut
    /// short, a missing variable (listing those there), a NaN (naming where), a bad region.
    #[test]
    fn bad_weather_files_are_refused_by_name() {
        let params = NetcdfParams::default();
        let refused = |name: &str, bytes: &[u8], params: &NetcdfParams| {
            weather_map(name, bytes, params)
                .expect_err("refused")
                .to_string()
        };
        let front = file("front-nc4.nc");
        let cases: Vec<(String, Vec<&str>)> = vec![
            (
                refused("a.png", b"\x89PNG\r\n", &params),
                vec!["a.png", "NetCDF"],
            ),
            (
                refused("cut.nc", &front[..front.len() / 2], &params),
                vec!["cut.nc", "NetCDF"],
            ),
            (
                refused(
                    "front-nc4.nc",
                    &front,
                    &NetcdfParams {
                        cloud_fraction: "tcc".into(),
                        ..params.clone()
                    },
                ),
                vec![
                    "\"tcc\"",
                    "cloud_fraction",
                    "latitude, longitude, level, cc",
                ],
            ),
            (
                refused("nan.nc", &file("nan.nc"), &params),
                vec!["nan.nc", "NaN", "level 1"],
            ),
            (
                refused(
                    "front-nc4.nc",
                    &front,
                    &NetcdfParams {
                        region: vec![10.0, 43.0, 3.0, 50.0],
                        ..params.clone()
                    },
                ),
                vec!["region", "west < east"],
            ),
        ];
        for (message, words) in cases {
            for word in words {
                assert!(message.contains(word), "{message:?} lacks {word:?}");
            }
        }
    }

    /// netCDF4-python's clouds of two depths (tools/netcdf_test_files.py, seven pressure levels
    /// in millibars): the west half's sheet at 925 hPa reads as stratocumulus, the east half's
    /// tower from 850 to 400 hPa as towering cumulus, each height the depth over its kind's
    /// typical depth; the field then draws those kinds there. The depths here come from this
    /// test's own reading of the levels: from half way to the level below the lowest cloudy
    /// one to half way to the level above the highest, heights by the standard atmosphere.
    #[test]
    fn the_levels_give_each_column_its_kind_and_height() {
        let map = weather_map("depth.nc", &file("depth.nc"), &NetcdfParams::default())
            .expect("depth.nc reads");
        let metres = |hpa: f64| 44_330.8 * (1.0 - (hpa / 1013.25f64).powf(0.190_263));
        let (z300, z400, z850, z925) = (metres(300.0), metres(400.0), metres(850.0), metres(925.0));
        let west_depth = z850 - z925; // half way down and half way up from 925
        let east_depth = 0.5 * (z300 + z400) - 0.5 * (z850 + z925);
        let expected_height = |depth: f64, typical: f64| {
            (0.5 + 0.5 * (depth / typical).log2()).clamp(0.0, 1.0) as f32
        };
        for (u, depth, kind, typical) in [
            (0.2, west_depth, 0.0, 500.0),
            (0.8, east_depth, 1.0, 5000.0),
        ] {
            let here = map.sample(u, 0.5);
            let (k, h) = (here.kind.expect("a kind"), here.height.expect("a height"));
            assert!(
                (k - kind).abs() < 1e-4,
                "at u = {u}: kind {k} for {depth:.0} m"
            );
            let want = expected_height(depth, typical);
            assert!(
                (h - want).abs() < 1e-3,
                "at u = {u}: height {h}, {want} for {depth:.0} m"
            );
            assert!(
                (here.coverage - 0.6).abs() < 1e-4,
                "at u = {u}: coverage {}",
                here.coverage
            );
        }
        // The field places the kinds where the map says (away from the border between halves).
        let params = crate::field::FieldParams {
            enabled: true,
            coverage: 0.5,
            weather: crate::weather::WeatherParams {
                map: Some(std::sync::Arc::new(map)),
                ..Default::default()
            },
            ..Default::default()
        };
        let field = crate::field::Field::new(&params).expect("a field");
        let half = 0.5 * params.area;
        let (mut west, mut east) = (0, 0);
        for cloud in field.clouds_at(0.0, glam::Vec3::ZERO) {
            let x = cloud.centre.x;
            if !(0.1 * half..0.9 * half).contains(&x.abs()) {
                continue;
            }
            let want = if x > 0.0 {
                east += 1;
                crate::field::CloudType::Towering
            } else {
                west += 1;
                crate::field::CloudType::Stratocumulus
            };
            assert_eq!(cloud.kind, want, "a cloud at x = {x}");
        }
        assert!(
            west > 5 && east > 5,
            "{west} clouds in the west, {east} in the east"
        );
    }

    /// Each place's clouds stand on its lowest cloudy level: depth.nc's west sheet at 925 hPa
    /// (its lowest level) reaching down as far as half way up to 850 hPa, its east tower from
    /// half way between 925 and 850 hPa, heights by this test's own standard atmosphere; the cloudscape stands
    /// each cloud there (`meters_per_unit` metres a world unit above the ground), its base
    /// within a millimetre of the map's, and with `base_from_levels = false` on the field's
    /// altitude. A clear place reads the cloudy ones' mean.
    #[test]
    fn the_lowest_cloudy_level_gives_each_place_its_base() {
        let map = weather_map("depth.nc", &file("depth.nc"), &NetcdfParams::default())
            .expect("depth.nc reads");
        let metres = |hpa: f64| 44_330.8 * (1.0 - (hpa / 1013.25f64).powf(0.190_263));
        let west = metres(925.0) - 0.5 * (metres(850.0) - metres(925.0));
        let east = 0.5 * (metres(925.0) + metres(850.0));
        for (u, want) in [(0.2, west), (0.8, east)] {
            let base = map.sample(u, 0.5).base.expect("a base");
            assert!(
                (f64::from(base) - want).abs() < 0.5,
                "at u = {u}: base {base} m, {want:.1} m from the levels"
            );
        }
        assert!(west > 300.0 && east > west + 300.0, "{west} and {east}");
        let mut settings = crate::Settings::default();
        settings.field.enabled = true;
        settings.field.coverage = 0.5;
        settings.field.weather.map = Some(std::sync::Arc::new(map.clone()));
        settings.atmosphere.meters_per_unit = 50.0;
        settings.atmosphere.ground_height = -3.0;
        let sky = crate::cloudscape::Cloudscape::new(&settings).expect("a sky");
        let clouds: Vec<_> = sky
            .clouds_at(0.0, glam::Vec3::ZERO)
            .into_iter()
            .filter(|c| c.id.0 != u32::MAX)
            .collect();
        assert!(clouds.len() > 10, "{} clouds", clouds.len());
        let area = settings.field.area;
        for cloud in &clouds {
            let u = (cloud.centre.x / area + 0.5).rem_euclid(1.0);
            let v = (cloud.centre.z / area + 0.5).rem_euclid(1.0);
            let base = cloud.base.expect("a base from the map");
            let stands = cloud.centre.y - cloud.half_extent.y;
            let want = -3.0 + base / 50.0;
            assert!(
                (stands - want).abs() < 1e-3,
                "a cloud at u = {u:.2}, v = {v:.2} stands at {stands}, its base {want}"
            );
        }
        // The east's clouds stand higher than the west's (away from the border).
        let mean_base = |east: bool| {
            let sides: Vec<f32> = clouds
                .iter()
                .filter(|c| (0.1 * area * 0.5..0.9 * area * 0.5).contains(&c.centre.x.abs()))
                .filter(|c| (c.centre.x > 0.0) == east)
                .map(|c| c.centre.y - c.half_extent.y)
                .collect();
            sides.iter().sum::<f32>() / sides.len().max(1) as f32
        };
        let (w, e) = (mean_base(false), mean_base(true));
        assert!(
            (f64::from(w) - (-3.0 + west / 50.0)).abs() < 0.5
                && (f64::from(e) - (-3.0 + east / 50.0)).abs() < 0.5,
            "the west's clouds stand at {w}, the east's at {e}"
        );
        // Without the levels' base, every cloud stands on the field's altitude.
        let params = NetcdfParams {
            base_from_levels: false,
            ..NetcdfParams::default()
        };
        let flat = weather_map("depth.nc", &file("depth.nc"), &params).expect("reads");
        assert!(flat.sample(0.5, 0.5).base.is_none());
        settings.field.weather.map = Some(std::sync::Arc::new(flat));
        let sky = crate::cloudscape::Cloudscape::new(&settings).expect("a sky");
        for cloud in sky.clouds_at(0.0, glam::Vec3::ZERO) {
            let stands = cloud.centre.y - cloud.half_extent.y;
            assert!(
                cloud.id.0 == u32::MAX || (stands - settings.field.altitude).abs() < 1e-3,
                "stands at {stands}"
            );
        }
        // A map's clear texel reads the mean of the cloudy ones' bases.
        let texels: Vec<_> = map.texels().collect();
        let clear = texels.iter().find(|t| t.coverage == 0.0);
        if let Some(clear) = clear {
            let base = clear.base.expect("a base");
            assert!(base > 0.0 && base < east as f32 + 1.0, "{base}");
        }
    }

    /// Levels in units that are not heights or pressures are refused, naming the units and the
    /// setting that overrides them; the setting's own units are used when given.
    #[test]
    fn levels_in_unknown_units_are_refused_by_name() {
        let params = NetcdfParams {
            level_units: "furlongs".into(),
            ..NetcdfParams::default()
        };
        let error = weather_map("depth.nc", &file("depth.nc"), &params).expect_err("refused");
        let message = error.to_string();
        assert!(
            message.contains("depth.nc")
                && message.contains("furlongs")
                && message.contains("level_units"),
            "{message}"
        );
        // Read as metres instead, the levels 300 to 925 are a few hundred metres apart, and
        // the tower's is under a kilometre deep: no longer towering.
        let params = NetcdfParams {
            level_units: "m".into(),
            ..NetcdfParams::default()
        };
        let map = weather_map("depth.nc", &file("depth.nc"), &params).expect("metres");
        let kind = map.sample(0.8, 0.5).kind.expect("a kind");
        assert!(kind < 0.01, "kind {kind}");
    }

    /// ERA5 as the Climate Data Store wrote it before 2024 (netCDF4-python's era5-packed.nc:
    /// classic 64-bit offset, cc and clwc packed as shorts with scale_factor and add_offset,
    /// fill value −32767, a global grid of 5 degrees, longitudes 0 to 355): unpacked, a region
    /// across the prime meridian reads the front on both sides of the seam, 0.1 in the west
    /// (340 to 355 degrees east) and 0.8 in the east (0 to 20) within a packing step, the
    /// east's extinction Stephens' for 2e-4 kg kg⁻¹ in cloud at 700 hPa (the test's own
    /// standard atmosphere) within 10⁻³; and a region off the grid's latitudes is refused
    /// naming the grid's range.
    #[test]
    fn an_era5_file_packed_as_the_cds_wrote_it_reads_across_the_prime_meridian() {
        let params = NetcdfParams {
            region: vec![-20.0, 30.0, 20.0, 60.0],
            ..NetcdfParams::default()
        };
        let bytes = file("era5-packed.nc");
        let map = weather_map("era5-packed.nc", &bytes, &params).expect("reads");
        let (west, east) = (mean(&map, 0.05..0.35), mean(&map, 0.55..0.95));
        assert!(
            (west - 0.1).abs() < 1e-4 && (east - 0.8).abs() < 1e-4,
            "west {west}, east {east}"
        );
        let metres = |hpa: f64| 44_330.8 * (1.0 - (hpa / 1013.25f64).powf(0.190_263));
        let air = |hpa: f64| hpa * 100.0 / (287.05 * (288.15 - 0.0065 * metres(hpa)));
        let want = 3.0 * 2e-4 * air(700.0) / (2.0 * 1000.0 * 10e-6);
        let got = f64::from(map.sample(0.75, 0.5).extinction.expect("an extinction"));
        assert!((got / want - 1.0).abs() < 1e-3, "{got} per metre, {want}");
        // The default region, the whole globe: the front in its place, 340 to 20 degrees east
        // at the map's two ends.
        let globe = weather_map("era5-packed.nc", &bytes, &NetcdfParams::default()).expect("globe");
        let at = |lon: f32, lat: f32| {
            let u = (lon + 2.5) / 360.0;
            let v = (92.5 - lat) / 185.0;
            globe.sample(u, v).coverage
        };
        for (lon, lat, want) in [(350.0, 45.0, 0.1), (10.0, 45.0, 0.8), (180.0, 45.0, 0.0)] {
            let got = at(lon, lat);
            assert!(
                (got - want).abs() < 1e-4,
                "at {lon} E, {lat} N: {got}, the file {want}"
            );
        }
        let off = NetcdfParams {
            region: vec![0.0, 95.0, 10.0, 99.0],
            ..NetcdfParams::default()
        };
        let message = weather_map("era5-packed.nc", &bytes, &off)
            .expect_err("off the grid")
            .to_string();
        for word in ["era5-packed.nc", "off the grid", "latitude", "-90 to 90"] {
            assert!(message.contains(word), "{message:?} lacks {word:?}");
        }
    }

    /// The front over dimensions named lat, lon and plev (netCDF4-python's lat-lon.nc, the
    /// latitudes south to north, the levels in pascals): the default settings (which name
    /// latitude, longitude and level) read the axes by their units and the levels by the
    /// fraction's dimension, and the map is the front's, texel for texel.
    #[test]
    fn latitude_and_longitude_are_found_by_their_units_whatever_their_names() {
        let params = NetcdfParams::default();
        let named = weather_map("lat-lon.nc", &file("lat-lon.nc"), &params).expect("reads");
        let front = weather_map("front-nc4.nc", &file("front-nc4.nc"), &params).expect("front");
        for v in [0.1f32, 0.5, 0.9] {
            for u in [0.05f32, 0.3, 0.7, 0.95] {
                let (a, b) = (named.sample(u, v), front.sample(u, v));
                assert!(
                    (a.coverage - b.coverage).abs() < 1e-6,
                    "at ({u}, {v}): {a:?} {b:?}"
                );
                assert_eq!((a.kind, a.height), (b.kind, b.height), "at ({u}, {v})");
            }
        }
    }

    /// ERA5 as the Climate Data Store writes it since 2024 (netCDF4-python's era5-cds.nc:
    /// NetCDF-4, zlib-compressed floats, dimensions valid_time and pressure_level, the levels
    /// from the ground up, a fill value of NaN over the west at 300 hPa): with the default
    /// settings (which name `level`) the levels are found as the fraction's level dimension's
    /// coordinate, the missing values read as no cloud, and the map is depth.nc's, texel for
    /// texel.
    #[test]
    fn era5_as_the_cds_writes_it_since_2024_reads_with_the_default_settings() {
        let params = NetcdfParams::default();
        let cds = weather_map("era5-cds.nc", &file("era5-cds.nc"), &params).expect("reads");
        let depth = weather_map("depth.nc", &file("depth.nc"), &params).expect("depth.nc");
        assert_eq!(cds.side(), depth.side());
        let mut checked = 0;
        for v in [0.1f32, 0.5, 0.9] {
            for u in [0.05f32, 0.2, 0.45, 0.55, 0.8, 0.95] {
                let (a, b) = (cds.sample(u, v), depth.sample(u, v));
                assert_eq!(a, b, "at ({u}, {v})");
                checked += usize::from(a.kind.is_some());
            }
        }
        assert_eq!(checked, 18, "the levels were not read");
    }

    /// ERA5's specific cloud liquid water in netCDF4-python's depth file (in cloud 1e-4 kg/kg
    /// in the west's sheet, 2e-4 in the east's tower): each column's extinction is Stephens'
    /// β = 3·LWC / (2·ρw·r_eff) at 10 µm, the water made a density with the standard
    /// atmosphere's air at each level (this test's own: the ideal gas at 288.15 K less 6.5 K a
    /// kilometre), averaged over the cloudy levels' spans; the field's clouds there take it,
    /// in world units (`meters_per_unit`), times their life's density.
    #[test]
    fn liquid_water_gives_the_clouds_their_extinction() {
        let params = NetcdfParams::default();
        let map = weather_map("depth.nc", &file("depth.nc"), &params).expect("depth.nc reads");
        let metres = |hpa: f64| 44_330.8 * (1.0 - (hpa / 1013.25f64).powf(0.190_263));
        let air = |hpa: f64| hpa * 100.0 / (287.05 * (288.15 - 0.0065 * metres(hpa)));
        let beta = |q: f64, hpa: f64| 3.0 * q * air(hpa) / (2.0 * 1000.0 * 10e-6);
        let west = beta(1e-4, 925.0);
        // The tower's levels, each over its span (half way to its neighbours).
        let levels = [300.0, 400.0, 500.0, 600.0, 700.0, 850.0, 925.0].map(metres);
        let (mut weighted, mut depth) = (0.0, 0.0);
        for (k, hpa) in [400.0, 500.0, 600.0, 700.0, 850.0].into_iter().enumerate() {
            let i = k + 1;
            let span = 0.5 * (levels[i - 1] - levels[i + 1]);
            weighted += beta(2e-4, hpa) * span;
            depth += span;
        }
        let east = weighted / depth;
        for (u, want) in [(0.2, west), (0.8, east)] {
            let got = f64::from(map.sample(u, 0.5).extinction.expect("an extinction"));
            assert!(
                (got / want - 1.0).abs() < 1e-4,
                "at u = {u}: {got} per metre, {want}"
            );
        }
        // Twice the water in thinner air: more extinction, not twice as much.
        assert!(
            east > 1.2 * west && west > 0.01,
            "west {west}, east {east} per metre"
        );

        let mut settings = crate::presets::preset("scattered-cumulus").expect("preset");
        settings.field.weather.map = Some(std::sync::Arc::new(map));
        let scape = crate::cloudscape::Cloudscape::new(&settings).expect("a sky");
        let per_unit = f64::from(settings.atmosphere.meters_per_unit);
        let mut checked = 0;
        for cloud in scape.clouds_at(0.0, glam::Vec3::ZERO) {
            let Some(per_metre) = cloud.extinction else {
                continue;
            };
            let half_box = crate::cloudscape::half_box(&cloud);
            let drawn = crate::cloudscape::cloud_settings(&settings, &cloud, half_box, 0.0)
                .physical
                .extinction;
            let want = (f64::from(per_metre) * per_unit).min(100.0) * f64::from(cloud.density);
            assert!(
                (f64::from(drawn) - want).abs() < 1e-4 * want.max(1.0),
                "{drawn} vs {want}"
            );
            checked += 1;
        }
        assert!(checked > 10, "{checked} clouds took the map's extinction");
    }
}
