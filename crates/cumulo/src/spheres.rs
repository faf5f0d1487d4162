//! Sphere lists (issue 30, docs/DATA.md): a cloud's billboards from a file of spheres, the
//! paper's own representation of a cloud. The library reads no files: a host (the app, the
//! viewer, a page) hands the file's bytes to [`SphereList::parse`], and
//! [`SphereList::apply`] makes them the one cloud's billboards.
//!
//! Two formats, told apart by their first character that is not blank:
//!
//! - **CSV** (`x,y,z,radius` or `x,y,z,radius,density` a line): an optional header line naming
//!   the columns in any order (`x`, `y`, `z`, `radius` or `r`, and `density` if there is one),
//!   blank lines and lines starting with `#` skipped, commas, semicolons or blanks between the
//!   numbers.
//! - **JSON** (starting with `{` or `[`): `{"spheres": [{"centre": [x, y, z], "radius": r,
//!   "density": d}, …]}` or the bare array, `density` optional; `center` is read as `centre`.
//!
//! A sphere's density is its share of the cloud's, in (0, 1]: 1 (the cloud's own) where the
//! list has none.
//!
//! Each centre is the sphere's offset from the cloud's volume centre (`volume.position`), and
//! each radius is before `volume.fluffiness`, as the settings' `billboards.extra` are; both in
//! world units times `source.spheres_scale`. What [`SphereList::to_csv`] writes reads back the
//! same.

use std::sync::Arc;

use crate::error::SettingsError;
use crate::settings::{Billboard, Settings, MAX_BILLBOARDS};

/// The largest half extent of a cloud's volume box, world units (`volume.bounds_*`).
pub(crate) const MAX_HALF_EXTENT: f32 = 20.0;
/// The largest offset and radius of a billboard, world units (`billboards.extra`).
const MAX_OFFSET: f32 = 100.0;

/// Where a cloud's billboards come from (`[source]`, docs/DATA.md).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SourceSettings {
    /// A sphere list, CSV or JSON, relative to the settings file (the app reads it; a host
    /// hands its bytes to [`SphereList::parse`]): the one cloud's billboards.
    pub spheres: Option<String>,
    /// Multiplies the list's centres and radii into world units, in [1e-6, 1e6].
    pub spheres_scale: f32,
    /// The list read from `spheres`, set by [`SphereList::apply`] (not saved).
    #[serde(skip)]
    pub list: Option<Arc<SphereList>>,
    /// An OpenVDB file, relative to the settings file (the app reads it; a host hands its
    /// bytes to [`crate::vdb::DensityGrid::read`]): the one cloud, in physical lighting.
    pub vdb: Option<String>,
    /// The float grid of `vdb` to draw.
    pub vdb_grid: String,
    /// Multiplies the grid's world coordinates (the file's units) into world units, in
    /// [1e-6, 1e6]; unset, the grid is scaled so that its largest side is
    /// [`crate::vdb::FIT_SIDE`] world units (the size the presets' cameras frame).
    pub vdb_scale: Option<f32>,
    /// Centres the grid's box on the volume's position (else the file's origin is there).
    pub vdb_centred: bool,
    /// In paper lighting, the share of the grid's densest cell (of 32³ over its box) from
    /// which a cell is inside the cloud, in (0, 1]: the billboards are packed into those
    /// cells (`vdb/billboards.rs`).
    pub vdb_inside: f32,
    /// In paper lighting, the grid's billboards' summed volume over its inside's, in [1, 100]:
    /// about how many pass through each point of the inside (the default cloud's about 15).
    pub vdb_overlap: f32,
    /// The grid read from `vdb`, set by [`crate::vdb::DensityGrid::apply`] (not saved).
    #[serde(skip)]
    pub density: Option<Arc<crate::vdb::DensityGrid>>,
}

impl Default for SourceSettings {
    fn default() -> Self {
        Self {
            spheres: None,
            spheres_scale: 1.0,
            list: None,
            vdb: None,
            vdb_grid: "density".into(),
            vdb_scale: None,
            vdb_centred: true,
            vdb_inside: 0.1,
            vdb_overlap: 15.0,
            density: None,
        }
    }
}

impl SourceSettings {
    /// Refuses values no source may have, naming the key and what is allowed.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.spheres_scale.is_finite() && (1e-6..=1e6).contains(&self.spheres_scale)) {
            return Err(SettingsError::OutOfRange {
                key: "source.spheres_scale".into(),
                value: self.spheres_scale.to_string(),
                allowed: "a number in [1e-6, 1e6]".into(),
            });
        }
        if let Some(scale) = self
            .vdb_scale
            .filter(|s| !(s.is_finite() && (1e-6..=1e6).contains(s)))
        {
            return Err(SettingsError::OutOfRange {
                key: "source.vdb_scale".into(),
                value: scale.to_string(),
                allowed: "a number in [1e-6, 1e6]".into(),
            });
        }
        crate::settings::positive_at_most("source.vdb_inside", self.vdb_inside, 1.0)?;
        crate::settings::in_range("source.vdb_overlap", self.vdb_overlap, 1.0, 100.0)?;
        if let (Some(spheres), Some(vdb)) = (&self.spheres, &self.vdb) {
            return Err(SettingsError::OutOfRange {
                key: "source.vdb".into(),
                value: format!("{vdb:?} with source.spheres = {spheres:?}"),
                allowed: "one source of the cloud: a sphere list or a VDB grid".into(),
            });
        }
        Ok(())
    }

    /// Refuses a `spheres` or `vdb` file that no host read (a renderer is made only from what
    /// was read), by name, and a VDB grid in `settings` (whose source this is) that would be
    /// drawn in a sky.
    pub fn check_loaded(&self, settings: &Settings) -> Result<(), SettingsError> {
        let unread = |key: &str, file: &str, reader: &str| SettingsError::OutOfRange {
            key: key.into(),
            value: format!("{file:?}"),
            allowed: format!(
                "a file the host has read (the app reads it from the settings file's folder; a \
                 library host hands its bytes to {reader} and calls apply)"
            ),
        };
        if let (Some(file), None) = (&self.spheres, &self.list) {
            return Err(unread(
                "source.spheres",
                file,
                "cumulo::spheres::SphereList::parse",
            ));
        }
        if let (Some(file), None) = (&self.vdb, &self.density) {
            return Err(unread("source.vdb", file, "cumulo::vdb::DensityGrid::read"));
        }
        if let Some(file) = self.density.as_ref().and(self.vdb.as_ref()) {
            if settings.field.enabled {
                return Err(SettingsError::OutOfRange {
                    key: "source.vdb".into(),
                    value: format!("{file:?} with field.enabled = true"),
                    allowed: "a VDB grid drawn as one cloud (field.enabled = false)".into(),
                });
            }
        }
        Ok(())
    }
}

/// What a sphere list was refused for, naming it (`name`: a file's path).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SphereListError {
    /// Not a list this reads.
    #[error("sphere list {name}: {reason}; allowed: CSV (x,y,z,radius[,density] a line) or JSON ({{\"spheres\": [{{\"centre\": [x, y, z], \"radius\": r}}]}})")]
    Unreadable {
        /// The list's name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// One sphere that cannot be a billboard.
    #[error("sphere list {name}: {place}: {problem}")]
    Sphere {
        /// The list's name.
        name: String,
        /// Where: `line N` (CSV) or `sphere N` (JSON, from 0).
        place: String,
        /// What is wrong, and what is allowed.
        problem: String,
    },
    /// No spheres, or more than a cloud may have.
    #[error("sphere list {name}: {count} spheres; allowed: 1 to {MAX_BILLBOARDS}")]
    Count {
        /// The list's name.
        name: String,
        /// How many it has.
        count: usize,
    },
    /// The list does not fit a cloud's box or settings.
    #[error("sphere list {name}: {problem}")]
    Fit {
        /// The list's name.
        name: String,
        /// What does not fit, and what is allowed.
        problem: String,
    },
}

/// A cloud's spheres as a list read from a file: each an offset from the volume's centre and a
/// radius, in the file's units.
#[derive(Clone, Debug, PartialEq)]
pub struct SphereList {
    name: String,
    spheres: Vec<Billboard>,
}

impl SphereList {
    /// A list of `spheres` under `name`, refused where a sphere is not finite, a radius is not
    /// above 0, or the count is not 1 to `MAX_BILLBOARDS`.
    pub fn new(name: &str, spheres: Vec<Billboard>) -> Result<Self, SphereListError> {
        for (i, s) in spheres.iter().enumerate() {
            check_sphere(s).map_err(|problem| SphereListError::Sphere {
                name: name.into(),
                place: format!("sphere {i}"),
                problem,
            })?;
        }
        Self::counted(name, spheres)
    }

    /// A list of spheres each already checked, refused where the count is not 1 to
    /// `MAX_BILLBOARDS` (the parsers check each sphere as they read it, naming its line).
    fn counted(name: &str, spheres: Vec<Billboard>) -> Result<Self, SphereListError> {
        if spheres.is_empty() || spheres.len() > MAX_BILLBOARDS as usize {
            return Err(SphereListError::Count {
                name: name.into(),
                count: spheres.len(),
            });
        }
        Ok(Self {
            name: name.into(),
            spheres,
        })
    }

    /// Reads a CSV or JSON sphere list (the module's formats) from `bytes`; refused, naming
    /// `name` and the line or sphere, where it is neither or a sphere is not allowed.
    pub fn parse(name: &str, bytes: &[u8]) -> Result<Self, SphereListError> {
        let unreadable = |reason: String| SphereListError::Unreadable {
            name: name.into(),
            reason,
        };
        let text =
            std::str::from_utf8(bytes).map_err(|e| unreadable(format!("not UTF-8 text ({e})")))?;
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        match text.trim_start().chars().next() {
            None => Err(unreadable("the file is empty".into())),
            Some('{' | '[') => parse_json(name, text),
            Some(_) => parse_csv(name, text),
        }
    }

    /// The list's name (the file it was read from).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The spheres, in the file's units.
    pub fn spheres(&self) -> &[Billboard] {
        &self.spheres
    }

    /// `spheres` (a list's, or a cloud's `billboards.extra`) as CSV with its header, which
    /// [`SphereList::parse`] reads back the same (every number written with the digits that
    /// give back the same f32). The density column is written where a sphere's density is
    /// not 1.
    pub fn to_csv(spheres: &[Billboard]) -> String {
        let densities = spheres.iter().any(|s| s.density != 1.0);
        let mut text = String::from(if densities {
            "x,y,z,radius,density\n"
        } else {
            "x,y,z,radius\n"
        });
        for s in spheres {
            let [x, y, z] = s.offset;
            text.push_str(&format!("{x},{y},{z},{}", s.radius));
            if densities {
                text.push_str(&format!(",{}", s.density));
            }
            text.push('\n');
        }
        text
    }

    /// `spheres` as JSON (`{"spheres": [{"centre": [x, y, z], "radius": r}, …]}`, with
    /// `"density"` where a sphere's is not 1), which [`SphereList::parse`] reads back the same.
    pub fn to_json(spheres: &[Billboard]) -> String {
        let entries: Vec<String> = spheres
            .iter()
            .map(|s| {
                let [x, y, z] = s.offset;
                let density = if s.density != 1.0 {
                    format!(", \"density\": {}", s.density)
                } else {
                    String::new()
                };
                format!(
                    "  {{\"centre\": [{x}, {y}, {z}], \"radius\": {}{density}}}",
                    s.radius
                )
            })
            .collect();
        format!("{{\"spheres\": [\n{}\n]}}\n", entries.join(",\n"))
    }

    /// Makes the list the one cloud's billboards in `settings`: `billboards.count` 0 and
    /// `billboards.extra` the spheres times `source.spheres_scale`, the volume's box fitted
    /// around them (each sphere at its radius times `volume.fluffiness`, and a margin of a
    /// voxel), `source.spheres` set to the list's name. Refused, naming the list, where
    /// `settings` draw a sky (`field.enabled`: a list is one cloud's), or the scaled spheres do
    /// not fit a box of at most 20 units from the volume's centre or a billboard's bounds.
    pub fn apply(self: &Arc<Self>, settings: &mut Settings) -> Result<(), SphereListError> {
        let fit = |problem: String| SphereListError::Fit {
            name: self.name.clone(),
            problem,
        };
        if settings.field.enabled {
            return Err(fit(
                "a sphere list is one cloud's billboards, and these settings draw a sky \
                 (field.enabled = true); allowed: settings of one cloud"
                    .into(),
            ));
        }
        let scale = settings.source.spheres_scale;
        let scaled: Vec<Billboard> = self
            .spheres
            .iter()
            .map(|s| Billboard {
                offset: s.offset.map(|c| c * scale),
                radius: s.radius * scale,
                density: s.density,
            })
            .collect();
        let (mut low, mut high) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for (i, s) in scaled.iter().enumerate() {
            let too_far = s.offset.iter().any(|c| c.abs() > MAX_OFFSET);
            if too_far || s.radius > MAX_OFFSET {
                return Err(fit(format!(
                    "sphere {i} scaled by source.spheres_scale = {scale} is at {:?} with radius \
                     {}; allowed: offsets within ±{MAX_OFFSET} and radii at most {MAX_OFFSET} \
                     world units (change source.spheres_scale)",
                    s.offset, s.radius
                )));
            }
            let reach = s.radius * settings.volume.fluffiness;
            for axis in 0..3 {
                low[axis] = low[axis].min(s.offset[axis] - reach);
                high[axis] = high[axis].max(s.offset[axis] + reach);
            }
        }
        // A voxel's margin each side, so that the outermost spheres' edges are not cut.
        let resolution = settings.volume.resolution as f32;
        let axes = ["x", "y", "z"];
        for axis in 0..3 {
            let margin = (high[axis] - low[axis]) / (resolution - 2.0).max(1.0);
            low[axis] = (low[axis] - margin).min(-0.1);
            high[axis] = (high[axis] + margin).max(0.1);
            if low[axis] < -MAX_HALF_EXTENT || high[axis] > MAX_HALF_EXTENT {
                return Err(fit(format!(
                    "the spheres reach from {:.3} to {:.3} on {} from the volume's centre \
                     (scaled by source.spheres_scale = {scale}, radii by volume.fluffiness = \
                     {}); allowed: within ±{MAX_HALF_EXTENT} world units (a smaller \
                     source.spheres_scale, or centres nearer the origin)",
                    low[axis], high[axis], axes[axis], settings.volume.fluffiness
                )));
            }
        }
        settings.billboards.count = 0;
        settings.billboards.extra = scaled;
        settings.volume.bounds_min = low;
        settings.volume.bounds_max = high;
        settings.source.spheres = Some(self.name.clone());
        settings.source.list = Some(Arc::clone(self));
        settings.source.vdb = None;
        settings.source.density = None;
        Ok(())
    }
}

/// Why `s` cannot be a billboard, or nothing.
fn check_sphere(s: &Billboard) -> Result<(), String> {
    if let Some(axis) = (0..3).find(|&a| !s.offset[a].is_finite()) {
        return Err(format!(
            "centre {} = {}; allowed: a finite number",
            ["x", "y", "z"][axis],
            s.offset[axis]
        ));
    }
    if !(s.radius.is_finite() && s.radius > 0.0) {
        return Err(format!(
            "radius = {}; allowed: a finite number above 0",
            s.radius
        ));
    }
    if !(s.density.is_finite() && s.density > 0.0 && s.density <= 1.0) {
        return Err(format!(
            "density = {}; allowed: a number in (0, 1], the sphere's share of the cloud's \
             density",
            s.density
        ));
    }
    Ok(())
}

/// Where a CSV list's values are on its lines: the indices of x, y, z and radius, and of the
/// density if the list has one.
#[derive(Clone, Copy)]
struct CsvColumns {
    at: [usize; 4],
    density: Option<usize>,
}

impl CsvColumns {
    /// The columns of a list without a header: `count` (4 or 5) values a line, in the order
    /// x, y, z, radius, density.
    fn in_order(count: usize) -> Self {
        Self {
            at: [0, 1, 2, 3],
            density: (count == 5).then_some(4),
        }
    }

    fn count(&self) -> usize {
        4 + usize::from(self.density.is_some())
    }
}

/// The columns a CSV list's header names, in the order of its lines.
fn csv_columns(name: &str, line: usize, header: &[&str]) -> Result<CsvColumns, SphereListError> {
    let refuse = |problem: String| SphereListError::Sphere {
        name: name.into(),
        place: format!("line {line}"),
        problem,
    };
    let mut at = [usize::MAX; 5];
    for (i, column) in header.iter().enumerate() {
        let slot = match column.to_ascii_lowercase().as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            "radius" | "r" => 3,
            "density" => 4,
            other => {
                return Err(refuse(format!(
                    "a column named {other:?}; allowed columns: x, y, z, radius (or r), and \
                     density"
                )))
            }
        };
        if at[slot] != usize::MAX {
            return Err(refuse(format!("the column {column:?} twice")));
        }
        at[slot] = i;
    }
    let density = (at[4] != usize::MAX).then_some(at[4]);
    let columns = CsvColumns {
        at: [at[0], at[1], at[2], at[3]],
        density,
    };
    if columns.at.contains(&usize::MAX) || header.len() != columns.count() {
        return Err(refuse(format!(
            "the header names {header:?}; allowed: the columns x, y, z, radius and optionally \
             density, in any order"
        )));
    }
    Ok(columns)
}

fn parse_csv(name: &str, text: &str) -> Result<SphereList, SphereListError> {
    let mut columns: Option<CsvColumns> = None;
    let mut spheres = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = trimmed
            .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
            .filter(|f| !f.is_empty())
            .collect();
        let numeric = fields.iter().all(|f| f.parse::<f32>().is_ok());
        if !numeric && spheres.is_empty() && columns.is_none() {
            columns = Some(csv_columns(name, line, &fields)?);
            continue;
        }
        let refuse = |problem: String| SphereListError::Sphere {
            name: name.into(),
            place: format!("line {line}"),
            problem,
        };
        // Without a header, the first sphere's line says whether there is a density.
        if columns.is_none() && (fields.len() == 4 || fields.len() == 5) {
            columns = Some(CsvColumns::in_order(fields.len()));
        }
        let order = columns.unwrap_or(CsvColumns::in_order(4));
        let allowed = if order.density.is_some() {
            "five numbers, x, y, z, radius and density"
        } else {
            "four numbers, x, y, z and radius (and a fifth, the density, on every line)"
        };
        if fields.len() != order.count() {
            return Err(refuse(format!(
                "{} values ({trimmed:?}); allowed: {allowed}",
                fields.len()
            )));
        }
        let number = |i: usize| {
            fields[i].parse::<f32>().map_err(|_| {
                refuse(format!(
                    "{:?} is not a number; allowed: {allowed}",
                    fields[i]
                ))
            })
        };
        let values = [
            number(order.at[0])?,
            number(order.at[1])?,
            number(order.at[2])?,
            number(order.at[3])?,
        ];
        let sphere = Billboard {
            offset: [values[0], values[1], values[2]],
            radius: values[3],
            density: order.density.map(number).transpose()?.unwrap_or(1.0),
        };
        check_sphere(&sphere).map_err(refuse)?;
        spheres.push(sphere);
        if spheres.len() > MAX_BILLBOARDS as usize {
            return Err(SphereListError::Count {
                name: name.into(),
                count: spheres.len(),
            });
        }
    }
    SphereList::counted(name, spheres)
}

fn parse_json(name: &str, text: &str) -> Result<SphereList, SphereListError> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| SphereListError::Unreadable {
            name: name.into(),
            reason: format!("not valid JSON ({e})"),
        })?;
    let unreadable = |reason: &str| SphereListError::Unreadable {
        name: name.into(),
        reason: reason.into(),
    };
    let list = match &value {
        serde_json::Value::Array(list) => list,
        serde_json::Value::Object(object) => match object.get("spheres") {
            Some(serde_json::Value::Array(list)) => list,
            Some(_) => return Err(unreadable("\"spheres\" is not an array")),
            None => return Err(unreadable("a JSON object without \"spheres\"")),
        },
        _ => return Err(unreadable("JSON that is neither an object nor an array")),
    };
    if list.len() > MAX_BILLBOARDS as usize {
        return Err(SphereListError::Count {
            name: name.into(),
            count: list.len(),
        });
    }
    let mut spheres = Vec::with_capacity(list.len());
    for (i, entry) in list.iter().enumerate() {
        let refuse = |problem: String| SphereListError::Sphere {
            name: name.into(),
            place: format!("sphere {i}"),
            problem,
        };
        let allowed = "allowed: {\"centre\": [x, y, z], \"radius\": r, \"density\": d}, density \
                       optional";
        let serde_json::Value::Object(object) = entry else {
            return Err(refuse(format!("{entry} is not an object; {allowed}")));
        };
        for key in object.keys() {
            match key.as_str() {
                "centre" | "center" | "radius" | "density" => {}
                other => {
                    return Err(refuse(format!(
                        "the key {other:?}; allowed keys: centre (or center), radius, density"
                    )))
                }
            }
        }
        let centre = object.get("centre").or_else(|| object.get("center"));
        let number = |v: &serde_json::Value| v.as_f64().map(|x| x as f32);
        let offset = match centre {
            Some(serde_json::Value::Array(c)) if c.len() == 3 => {
                let xyz: Vec<f32> = c.iter().filter_map(number).collect();
                if xyz.len() != 3 {
                    return Err(refuse(format!(
                        "centre {c:?} is not three numbers; {allowed}"
                    )));
                }
                [xyz[0], xyz[1], xyz[2]]
            }
            Some(other) => {
                return Err(refuse(format!(
                    "centre {other} is not three numbers; {allowed}"
                )))
            }
            None => return Err(refuse(format!("no centre; {allowed}"))),
        };
        let radius = match object.get("radius") {
            Some(r) => {
                number(r).ok_or_else(|| refuse(format!("radius {r} is not a number; {allowed}")))?
            }
            None => return Err(refuse(format!("no radius; {allowed}"))),
        };
        let density = match object.get("density") {
            Some(d) => number(d)
                .ok_or_else(|| refuse(format!("density {d} is not a number; {allowed}")))?,
            None => 1.0,
        };
        let sphere = Billboard {
            offset,
            radius,
            density,
        };
        check_sphere(&sphere).map_err(refuse)?;
        spheres.push(sphere);
    }
    SphereList::counted(name, spheres)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(offset: [f32; 3], radius: f32) -> Billboard {
        Billboard {
            offset,
            radius,
            density: 1.0,
        }
    }

    fn refused(name: &str, text: &str) -> String {
        SphereList::parse(name, text.as_bytes())
            .expect_err("refused")
            .to_string()
    }

    /// CSV with and without a header (columns in any order, comments, blank lines, commas,
    /// semicolons or blanks) and JSON (an object or the bare array, centre or center) read the
    /// same spheres, and what `to_csv` writes reads back exactly.
    #[test]
    fn csv_and_json_lists_read_the_same_spheres() {
        let expected = vec![
            sphere([1.0, -2.5, 3.0], 0.75),
            sphere([0.0, 0.5, -1e-3], 2.0),
        ];
        let lists = [
            "1,-2.5,3,0.75\n0,0.5,-0.001,2\n",
            "# spheres\nx, y, z, radius\n\n1, -2.5, 3, 0.75\n0 0.5 -0.001 2\n",
            "radius;z;x;y\n0.75;3;1;-2.5\n2;-0.001;0;0.5\n",
            "{\"spheres\": [{\"centre\": [1, -2.5, 3], \"radius\": 0.75},\
             {\"center\": [0, 0.5, -0.001], \"radius\": 2}]}",
            "[{\"centre\": [1, -2.5, 3], \"radius\": 0.75}, {\"centre\": [0, 0.5, -1e-3], \
             \"radius\": 2}]",
        ];
        for text in lists {
            let list = SphereList::parse("list", text.as_bytes()).expect(text);
            assert_eq!(list.spheres(), expected.as_slice(), "{text}");
        }
        let odd = vec![
            sphere([0.1, 1.0 / 3.0, -7.25e-5], 1e-3),
            sphere([99.9, 0.0, 1e6], 3.5),
        ];
        let mut thin = odd.clone();
        thin[1].density = 1.0 / 7.0;
        for spheres in [odd, thin] {
            for written in [SphereList::to_csv(&spheres), SphereList::to_json(&spheres)] {
                let read = SphereList::parse("written", written.as_bytes()).expect(&written);
                assert_eq!(read.spheres(), spheres.as_slice(), "{written}");
            }
        }
        // A list of the cloud's own density writes no density.
        assert!(!SphereList::to_csv(&expected).contains("density"));
    }

    /// A density column or key (in any place, CSV with or without a header, JSON) gives each
    /// sphere its density; a sphere without one in JSON takes 1.
    #[test]
    fn a_density_per_sphere_is_read_where_the_list_has_one() {
        let mut expected = vec![
            sphere([1.0, -2.5, 3.0], 0.75),
            sphere([0.0, 0.5, -1e-3], 2.0),
        ];
        expected[0].density = 0.25;
        let lists = [
            "1,-2.5,3,0.75,0.25\n0,0.5,-0.001,2,1\n",
            "density,x,y,z,r\n0.25,1,-2.5,3,0.75\n1,0,0.5,-0.001,2\n",
            "[{\"centre\": [1, -2.5, 3], \"radius\": 0.75, \"density\": 0.25}, \
             {\"centre\": [0, 0.5, -1e-3], \"radius\": 2}]",
        ];
        for text in lists {
            let list = SphereList::parse("list", text.as_bytes()).expect(text);
            assert_eq!(list.spheres(), expected.as_slice(), "{text}");
        }
        let mut settings = Settings::default();
        Arc::new(SphereList::new("d.csv", expected.clone()).expect("valid"))
            .apply(&mut settings)
            .expect("fits");
        settings.validate().expect("valid settings");
        let densities: Vec<f32> = crate::scene::cloud_spheres(&settings)
            .iter()
            .map(|s| s.density)
            .collect();
        assert_eq!(densities, [0.25, 1.0]);
    }

    /// Each bad list is refused with its name, the line or sphere, and what is allowed.
    #[test]
    fn bad_lists_are_refused_naming_the_file_the_place_and_what_is_allowed() {
        let cases: [(&str, &[&str]); 18] = [
            ("", &["a.csv", "empty"]),
            ("1,2,3\n", &["a.csv", "line 1", "3 values", "four numbers"]),
            ("1,2,3,4\n1,2,x,4\n", &["line 2", "\"x\" is not a number"]),
            ("1,2,3,-1\n", &["line 1", "radius = -1", "above 0"]),
            ("1,2,3,0\n", &["line 1", "radius = 0"]),
            ("1,NaN,3,1\n", &["line 1", "centre y = NaN", "finite"]),
            ("1,2,inf,1\n", &["centre z = inf"]),
            (
                "x,y,z,radius,density\n1,2,3,1,0\n",
                &["line 2", "density = 0", "(0, 1]"],
            ),
            ("1,2,3,1,1.5\n", &["line 1", "density = 1.5", "(0, 1]"]),
            (
                "1,2,3,4\n1,2,3,4,0.5\n",
                &["line 2", "5 values", "on every line"],
            ),
            (
                "1,2,3,4,0.5\n1,2,3,4\n",
                &["line 2", "4 values", "five numbers"],
            ),
            (
                "x,y,w,radius\n1,2,3,4\n",
                &["column named \"w\"", "x, y, z, radius"],
            ),
            ("# nothing\n", &["0 spheres", "1 to 100000"]),
            ("{\"spheres\": 3}", &["\"spheres\" is not an array"]),
            (
                "{\"spheres\": [{\"centre\": [1, 2], \"radius\": 1}]}",
                &["sphere 0", "three"],
            ),
            ("[{\"centre\": [1, 2, 3]}]", &["sphere 0", "no radius"]),
            (
                "[{\"centre\": [1, 2, 3], \"radius\": 1, \"density\": \"thick\"}]",
                &["sphere 0", "density \"thick\" is not a number"],
            ),
            (
                "[{\"centre\": [1, 2, 3], \"radius\": 1, \"density\": -0.5}]",
                &["sphere 0", "density = -0.5"],
            ),
        ];
        for (text, words) in cases {
            let message = refused("a.csv", text);
            for word in words {
                assert!(
                    message.contains(word),
                    "{text:?}: {message:?} lacks {word:?}"
                );
            }
        }
        assert!(refused("b.json", "{\"spheres\": [").contains("not valid JSON"));
        let binary = SphereList::parse("c.vdb", &[0x20, 0xff, 0xfe, 0x00]).expect_err("binary");
        assert!(binary.to_string().contains("c.vdb") && binary.to_string().contains("UTF-8"));
        let many = "1,1,1,1\n".repeat(MAX_BILLBOARDS as usize + 1);
        assert!(refused("big.csv", &many).contains("100001 spheres"));
    }

    /// Applied, a list becomes the cloud's billboards (scaled by `source.spheres_scale`) in a
    /// box that holds every sphere's reach and no more than a voxel's margin beyond it;
    /// refused where the scaled spheres reach past 20 units or the settings draw a sky; a
    /// `source.spheres` no host read is refused by name.
    #[test]
    fn a_list_becomes_the_clouds_billboards_in_a_box_that_holds_them() {
        let list = Arc::new(
            SphereList::new(
                "cloud.csv",
                vec![sphere([-3.0, 0.0, 1.0], 1.0), sphere([4.0, 2.0, -1.0], 2.0)],
            )
            .expect("valid"),
        );
        let mut settings = Settings::default();
        settings.source.spheres_scale = 2.0;
        list.apply(&mut settings).expect("fits");
        settings.validate().expect("valid settings");
        assert_eq!(settings.billboards.count, 0);
        assert_eq!(settings.billboards.extra[1], sphere([8.0, 4.0, -2.0], 4.0));
        // The spheres' reach at twice their centres and radii, each radius times the fluffiness.
        let f = settings.volume.fluffiness;
        let scaled = [([-6.0, 0.0, 2.0], 2.0 * f), ([8.0, 4.0, -2.0], 4.0 * f)];
        let reach = |axis: usize, side: f32| {
            scaled
                .iter()
                .map(|(c, r): &([f32; 3], f32)| c[axis] + side * r)
                .fold(-side * f32::INFINITY, |a, b| {
                    if side > 0.0 {
                        a.max(b)
                    } else {
                        a.min(b)
                    }
                })
        };
        for axis in 0..3 {
            let (reach_low, reach_high) = (reach(axis, -1.0), reach(axis, 1.0));
            let (low, high) = (
                settings.volume.bounds_min[axis],
                settings.volume.bounds_max[axis],
            );
            let voxel = (high - low) / settings.volume.resolution as f32;
            assert!(
                low <= reach_low && low >= reach_low - 2.0 * voxel,
                "{axis}: {low}"
            );
            assert!(
                high >= reach_high && high <= reach_high + 2.0 * voxel,
                "{axis}: {high}"
            );
        }
        assert_eq!(settings.source.spheres.as_deref(), Some("cloud.csv"));

        settings.source.spheres_scale = 4.0;
        let message = list.apply(&mut settings).expect_err("too big").to_string();
        assert!(
            message.contains("cloud.csv") && message.contains("±20"),
            "{message}"
        );

        let mut sky = Settings::default();
        sky.field.enabled = true;
        let message = list.apply(&mut sky).expect_err("a sky").to_string();
        assert!(message.contains("field.enabled"), "{message}");

        let mut unread = Settings::default();
        unread.source.spheres = Some("nowhere.csv".into());
        unread.validate().expect("a name alone is valid settings");
        let message = unread
            .source
            .check_loaded(&unread)
            .expect_err("not read")
            .to_string();
        assert!(message.contains("source.spheres") && message.contains("nowhere.csv"));
    }
}
