//! The weather map of a cloud field (`[field.weather]`, docs/SKY.md, "The weather map"): a 2D
//! field over the field's periodic square that says, at each place, what share of the sky is
//! under cloud, of which kind the clouds are and how tall. A field reads it where each cloud is
//! born ([`crate::field::Field`]); without one, the whole area is alike.
//!
//! A map comes from one of three places:
//! - **procedural** (the default where `gathering` is above 0): the clouds gather into groups
//!   and lines at scales from `scale` down, the coverage a thresholded fractal noise (periodic
//!   gradient noise, each octave half the wavelength and `roughness` of the strength of the one
//!   before), its mean the field's `coverage`. Real cloud fields are organized this way, not
//!   scattered evenly: their outlines over many scales are those of the level sets of such a
//!   field (Lovejoy 1982; Cahalan and Joseph 1989), and the clouds' merging into groups is what
//!   makes a sky's outlines fractal.
//! - **an image** the user paints (PNG or EXR; 8- or 16-bit or float), read from bytes by
//!   [`WeatherMap::from_image`] (the library owns no files: the app and the viewer read
//!   `file`).
//! - **an array** a host hands in, [`WeatherMap::new`].
//!
//! Its channels, each in [0, 1]: the first the **coverage** (the share of the sky under cloud
//! there); the second, where there is one, the **kind** (0 stratocumulus, 0.5 cumulus, 1
//! towering cumulus; between two, each cloud is one of them in proportion); the third, where
//! there is one, the clouds' **height** (their half height times 2^(2h − 1): 0 halves it, 0.5
//! keeps the kind's, 1 doubles it). A fourth channel (an image's alpha) is not read. Without a
//! kind the clouds' kinds come from `field.mix`. The map spans the field's square: its first
//! row at z = −area/2 (north, up in a view from above), its first column at x = −area/2 (west),
//! and it repeats beyond as the field does. It moves with the wind: at time t the cloud at x
//! was placed by the map at x − wind·t.

use std::fmt;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::SettingsError;
use crate::settings::in_range;

/// The fewest texels on a side of a weather map.
pub const MIN_WEATHER_MAP_SIDE: u32 = 2;

/// The most texels on a side of a weather map (4096² texels of three channels: 192 MiB as
/// floats).
pub const MAX_WEATHER_MAP_SIDE: u32 = 4096;

/// The highest cloud base a map may hold, metres above the ground.
pub const MAX_BASE_METRES: f32 = 20_000.0;

/// Texels on a side of a procedural map.
const PROCEDURAL_SIDE: u32 = 256;

/// The coverage a procedural map reaches where clouds gather, for a field of mean `coverage`:
/// halfway from the mean to full.
pub(crate) fn gathered_coverage(coverage: f32) -> f32 {
    0.5 + 0.5 * coverage
}

/// `[field.weather]`: where the field's weather map comes from.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WeatherParams {
    /// A painted map, PNG or EXR (its channels in the module's docs, docs/SKY.md), or a NetCDF
    /// weather-model file (its cloud fraction, `netcdf.rs`, docs/DATA.md): the path relative to
    /// the settings file that names it. The app and the viewer read it into `map`; the library
    /// reads no files, so a host that sets `file` must load it ([`WeatherMap::from_image`],
    /// [`crate::netcdf::weather_map`]) and set `map`. Its coverage replaces `field.coverage`.
    pub file: Option<String>,
    /// How much the clouds gather into groups, in [0, 1]: 0 spreads them evenly over the area
    /// (at random), 1 puts them all where the procedural map's noise is high, between mixes
    /// the two. Not read with a `map`.
    pub gathering: f32,
    /// The largest scale over which clouds gather, world units, in [1, 12000]: the longest
    /// wavelength of the procedural map's noise.
    pub scale: f32,
    /// The procedural noise's strength at each octave as a share of the one before (half its
    /// wavelength), in [0.3, 0.9]: higher gives more ragged groups. 2^−0.65 ≈ 0.64 makes the
    /// level sets' outlines of dimension 1.35, as Lovejoy measured for clouds.
    pub roughness: f32,
    /// The names in a NetCDF weather `file` (`netcdf.rs`, docs/DATA.md): ERA5's by default.
    pub netcdf: crate::netcdf::NetcdfParams,
    /// The map a host or the app loaded (from `file` or an array); not part of a settings file.
    #[serde(skip)]
    pub map: Option<Arc<WeatherMap>>,
}

impl Default for WeatherParams {
    fn default() -> Self {
        Self {
            file: None,
            gathering: 0.0,
            scale: 60.0,
            roughness: 0.64,
            netcdf: crate::netcdf::NetcdfParams::default(),
            map: None,
        }
    }
}

impl PartialEq for WeatherParams {
    /// The same values and the same map: one shared map is equal at once, without comparing
    /// its texels (the viewer compares its settings every frame).
    fn eq(&self, other: &Self) -> bool {
        let maps = match (&self.map, &other.map) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b) || a == b,
            (None, None) => true,
            _ => false,
        };
        maps && self.file == other.file
            && self.gathering == other.gathering
            && self.scale == other.scale
            && self.roughness == other.roughness
            && self.netcdf == other.netcdf
    }
}

impl WeatherParams {
    /// Refuses values out of range, naming the value and what is allowed.
    pub fn validate(&self) -> Result<(), SettingsError> {
        in_range("field.weather.gathering", self.gathering, 0.0, 1.0)?;
        in_range("field.weather.scale", self.scale, 1.0, 12_000.0)?;
        in_range("field.weather.roughness", self.roughness, 0.3, 0.9)?;
        Ok(())
    }

    /// Refuses a `file` no host loaded into `map` (a settings file may name one; a field is
    /// made only from what was loaded).
    pub fn check_loaded(&self) -> Result<(), SettingsError> {
        if let (Some(file), None) = (&self.file, &self.map) {
            return Err(SettingsError::OutOfRange {
                key: "field.weather.file".into(),
                value: format!("{file:?} (not loaded)"),
                allowed: "a map the host has loaded: the library reads no files, so a host \
                          that names one reads it with cumulo::weather::WeatherMap::from_image \
                          and sets field.weather.map (the cumulo app and viewer do)"
                    .into(),
            });
        }
        Ok(())
    }
}

/// What a weather map was refused for, naming it (`name`: a file's path, or "the array").
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WeatherMapError {
    /// Not an image this reads.
    #[error("weather map {name}: cannot read it as an image ({reason}); allowed: PNG or EXR")]
    Unreadable {
        /// The map's name.
        name: String,
        /// What the decoder said.
        reason: String,
    },
    /// A size no map may have.
    #[error(
        "weather map {name}: it is {width}x{height}; allowed: square (it spans the field's \
         square area), {MIN_WEATHER_MAP_SIDE} to {MAX_WEATHER_MAP_SIDE} texels a side"
    )]
    Size {
        /// The map's name.
        name: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// Channels no map has.
    #[error(
        "weather map {name}: {found}; allowed: 1 to 4 channels (coverage, kind, height; a \
         fourth is not read), as many values as texels times channels"
    )]
    Channels {
        /// The map's name.
        name: String,
        /// What it has.
        found: String,
    },
    /// A value that is not a number in [0, 1].
    #[error(
        "weather map {name}: texel ({x}, {y}) has {channel} = {value}; allowed: finite, in \
         [0, 1]"
    )]
    Value {
        /// The map's name.
        name: String,
        /// The texel's column.
        x: u32,
        /// The texel's row.
        y: u32,
        /// The channel's name.
        channel: &'static str,
        /// The value.
        value: f32,
    },
}

/// The channels' names, in order.
const CHANNELS: [&str; 3] = ["coverage", "kind", "height"];

/// A weather map: coverage, and where given kind and height, per texel over the field's square.
#[derive(Clone, PartialEq)]
pub struct WeatherMap {
    side: u32,
    /// The channels read (1 to 3).
    channels: usize,
    /// `channels` values a texel, row by row from the north-west corner.
    values: Vec<f32>,
    /// The clouds' extinction per texel, σt per metre, where the map has it.
    extinction: Option<Vec<f32>>,
    /// The clouds' base per texel, metres above the ground, where the map has it.
    base: Option<Vec<f32>>,
}

impl fmt::Debug for WeatherMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "WeatherMap({0}x{0}, {1})",
            self.side,
            CHANNELS[..self.channels].join(", ")
        )
    }
}

/// What a weather map says at one place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeatherSample {
    /// The share of the sky under cloud, in [0, 1].
    pub coverage: f32,
    /// The kind, in [0, 1] (0 stratocumulus, 0.5 cumulus, 1 towering), where the map has one.
    pub kind: Option<f32>,
    /// The height, in [0, 1] (0.5 the kind's own), where the map has one.
    pub height: Option<f32>,
    /// The clouds' extinction there, σt per metre, where the map has it (a weather model's
    /// liquid and ice water, docs/DATA.md).
    pub extinction: Option<f32>,
    /// The clouds' base there, metres above the ground, where the map has it (a weather
    /// model's lowest cloudy level, docs/DATA.md).
    pub base: Option<f32>,
}

impl WeatherMap {
    /// A map of `side` x `side` texels of `channels` values each (1 to 4: coverage, kind,
    /// height, and a fourth not read), row by row from the north-west corner; refused, naming
    /// `name`, where the size or a value is not allowed.
    pub fn new(
        name: &str,
        (width, height): (u32, u32),
        channels: usize,
        values: &[f32],
    ) -> Result<Self, WeatherMapError> {
        check_size(name, (width, height))?;
        let texels = width as usize * height as usize;
        if !(1..=4).contains(&channels) || values.len() != texels * channels {
            return Err(WeatherMapError::Channels {
                name: name.into(),
                found: format!(
                    "{channels} channels and {} values for {width}x{height} texels",
                    values.len()
                ),
            });
        }
        let kept = channels.min(3);
        let mut read = Vec::with_capacity(texels * kept);
        for (i, texel) in values.chunks_exact(channels).enumerate() {
            for (c, &value) in texel[..kept].iter().enumerate() {
                if !(0.0..=1.0).contains(&value) {
                    return Err(WeatherMapError::Value {
                        name: name.into(),
                        x: i as u32 % width,
                        y: i as u32 / width,
                        channel: CHANNELS[c],
                        value,
                    });
                }
                read.push(value);
            }
        }
        Ok(Self {
            side: width,
            channels: kept,
            values: read,
            extinction: None,
            base: None,
        })
    }

    /// A map from an image file's bytes, PNG or EXR: 8- and 16-bit channels are read as
    /// shares of their largest value, float ones as they are. Grey is coverage alone; grey and
    /// alpha coverage and kind; RGB and RGBA coverage, kind and height (alpha not read). An
    /// EXR file is read as RGB(A): write the three channels. `name` (the file's path) names it
    /// in a refusal.
    pub fn from_image(name: &str, bytes: &[u8]) -> Result<Self, WeatherMapError> {
        let image = image::load_from_memory(bytes).map_err(|e| WeatherMapError::Unreadable {
            name: name.into(),
            reason: e.to_string(),
        })?;
        let size = (image.width(), image.height());
        let channels = usize::from(image.color().channel_count());
        // Refused before its texels are made floats.
        check_size(name, size)?;
        let values: Vec<f32> = match channels {
            1 => image.to_luma32f().into_raw(),
            2 => image.to_luma_alpha32f().into_raw(),
            3 => image.to_rgb32f().into_raw(),
            _ => image.to_rgba32f().into_raw(),
        };
        Self::new(name, size, channels, &values)
    }

    /// The procedural map of a field of mean `coverage` over a square of side `area`
    /// (`[field.weather]`'s `gathering`, `scale` and `roughness`; the field's seed): coverage
    /// alone, a mix of the mean everywhere and a thresholded fractal noise, its mean
    /// `coverage`.
    pub fn procedural(params: &WeatherParams, coverage: f32, area: f32, seed: u64) -> Self {
        let side = PROCEDURAL_SIDE;
        let noise = fractal_noise(
            side,
            (area / params.scale).round().max(1.0) as u32,
            params.roughness,
            seed,
        );
        let (mean, deviation) = mean_and_deviation(&noise);
        let z: Vec<f32> = noise.iter().map(|v| (v - mean) / deviation).collect();
        let high = gathered_coverage(coverage);
        // Where the noise is over `threshold` (softly, over ±half a deviation), the coverage is
        // `high`; the threshold is found so that the mean is `coverage`.
        let gathered = |threshold: f32, v: f32| {
            let x = ((v - threshold) + 0.5).clamp(0.0, 1.0);
            high * x * x * (3.0 - 2.0 * x)
        };
        let mean_at = |threshold: f32| {
            z.iter().map(|&v| gathered(threshold, v)).sum::<f32>() / z.len() as f32
        };
        let (mut low, mut top) = (-6.0f32, 6.0f32);
        for _ in 0..40 {
            let middle = 0.5 * (low + top);
            if mean_at(middle) > coverage {
                low = middle;
            } else {
                top = middle;
            }
        }
        let threshold = 0.5 * (low + top);
        let g = params.gathering;
        let values = z
            .iter()
            .map(|&v| ((1.0 - g) * coverage + g * gathered(threshold, v)).clamp(0.0, 1.0))
            .collect();
        Self {
            side,
            channels: 1,
            values,
            extinction: None,
            base: None,
        }
    }

    /// Texels on a side.
    pub fn side(&self) -> u32 {
        self.side
    }

    /// The map with the clouds' extinction per texel (σt per metre, row by row as the map's
    /// texels), or why it cannot have it: a value per texel, each finite and at least 0.
    pub fn with_extinction(mut self, extinction: Vec<f32>) -> Result<Self, String> {
        let texels = (self.side as usize).pow(2);
        if extinction.len() != texels {
            return Err(format!(
                "{} extinctions for {texels} texels",
                extinction.len()
            ));
        }
        if let Some(bad) = extinction.iter().find(|e| !(e.is_finite() && **e >= 0.0)) {
            return Err(format!(
                "an extinction of {bad}; allowed: finite, at least 0"
            ));
        }
        self.extinction = Some(extinction);
        Ok(self)
    }

    /// The map with the clouds' base per texel (metres above the ground, row by row as the
    /// map's texels), or why it cannot have it: a value per texel, each finite and in
    /// [0, 20000].
    pub fn with_base(mut self, base: Vec<f32>) -> Result<Self, String> {
        let texels = (self.side as usize).pow(2);
        if base.len() != texels {
            return Err(format!("{} bases for {texels} texels", base.len()));
        }
        if let Some(bad) = base
            .iter()
            .find(|b| !(b.is_finite() && (0.0..=MAX_BASE_METRES).contains(*b)))
        {
            return Err(format!(
                "a cloud base of {bad} m; allowed: finite, in [0, {MAX_BASE_METRES}]"
            ));
        }
        self.base = Some(base);
        Ok(self)
    }

    /// Each texel's coverage, row by row.
    pub fn coverage(&self) -> impl Iterator<Item = f32> + '_ {
        self.values.iter().step_by(self.channels).copied()
    }

    /// What the map says at each texel, row by row.
    pub fn texels(&self) -> impl Iterator<Item = WeatherSample> + '_ {
        self.values
            .chunks_exact(self.channels)
            .enumerate()
            .map(|(i, t)| WeatherSample {
                coverage: t[0],
                kind: t.get(1).copied(),
                height: t.get(2).copied(),
                extinction: self.extinction.as_ref().map(|e| e[i]),
                base: self.base.as_ref().map(|b| b[i]),
            })
    }

    /// The map at `(u, v)`, shares of the square from its north-west corner (repeating beyond
    /// [0, 1)), between its texels' centres bilinearly.
    pub fn sample(&self, u: f32, v: f32) -> WeatherSample {
        let n = self.side as f32;
        let (x, y) = (u * n - 0.5, v * n - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let wrap = |i: f32| (i.rem_euclid(n)) as usize;
        let (x0, x1, y0, y1) = (wrap(x0), wrap(x0 + 1.0), wrap(y0), wrap(y0 + 1.0));
        let side = self.side as usize;
        let bilinear = |at: &dyn Fn(usize, usize) -> f32| {
            let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
            let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
            top * (1.0 - fy) + bottom * fy
        };
        let value = |c: usize| bilinear(&|x, y| self.values[(y * side + x) * self.channels + c]);
        WeatherSample {
            coverage: value(0),
            kind: (self.channels >= 2).then(|| value(1)),
            height: (self.channels >= 3).then(|| value(2)),
            extinction: self
                .extinction
                .as_ref()
                .map(|e| bilinear(&|x, y| e[y * side + x])),
            base: self
                .base
                .as_ref()
                .map(|b| bilinear(&|x, y| b[y * side + x])),
        }
    }
}

/// Refuses a map that is not square or has under 2 or over 4096 texels a side.
fn check_size(name: &str, (width, height): (u32, u32)) -> Result<(), WeatherMapError> {
    if width != height || !(MIN_WEATHER_MAP_SIDE..=MAX_WEATHER_MAP_SIDE).contains(&width) {
        return Err(WeatherMapError::Size {
            name: name.into(),
            width,
            height,
        });
    }
    Ok(())
}

fn mean_and_deviation(values: &[f32]) -> (f32, f32) {
    let n = values.len() as f64;
    let mean = values.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let variance = values
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    (mean as f32, (variance.sqrt() as f32).max(1e-6))
}

/// `side`² samples of periodic fractal gradient noise over one period: the first octave's
/// lattice `cells` to a side, each next one twice as fine and `roughness` as strong, down to
/// two texels a cell.
fn fractal_noise(side: u32, cells: u32, roughness: f32, seed: u64) -> Vec<f32> {
    let mut out = vec![0.0f32; (side * side) as usize];
    let (mut cells, mut amplitude, mut octave) = (cells.min(side / 2), 1.0f32, 0u32);
    while cells <= side / 2 {
        let gradients: Vec<(f32, f32)> = (0..cells * cells)
            .map(|i| {
                // The field's hash, salted for the map's lattice.
                let a = crate::field::unit(
                    seed ^ 0xC10D_5EED,
                    u64::from(octave),
                    u64::from(i % cells),
                    u64::from(i / cells),
                ) * std::f32::consts::TAU;
                (a.cos(), a.sin())
            })
            .collect();
        let gradient = |x: u32, y: u32| gradients[((y % cells) * cells + x % cells) as usize];
        let fade = |t: f32| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
        for j in 0..side {
            for i in 0..side {
                let (x, y) = (
                    (i as f32 + 0.5) * cells as f32 / side as f32,
                    (j as f32 + 0.5) * cells as f32 / side as f32,
                );
                let (cx, cy) = (x.floor() as u32, y.floor() as u32);
                let (fx, fy) = (x - cx as f32, y - cy as f32);
                let dot = |dx: u32, dy: u32| {
                    let g = gradient(cx + dx, cy + dy);
                    g.0 * (fx - dx as f32) + g.1 * (fy - dy as f32)
                };
                let (u, v) = (fade(fx), fade(fy));
                let top = dot(0, 0) + (dot(1, 0) - dot(0, 0)) * u;
                let bottom = dot(0, 1) + (dot(1, 1) - dot(0, 1)) * u;
                out[(j * side + i) as usize] += amplitude * (top + (bottom - top) * v);
            }
        }
        cells *= 2;
        amplitude *= roughness;
        octave += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(e: WeatherMapError) -> String {
        e.to_string()
    }

    /// An array's map reads back what it was given, between texels bilinearly and repeating
    /// beyond the square; each bad array is refused naming what is wrong and what is allowed.
    #[test]
    fn an_array_map_reads_back_its_values_and_bad_arrays_are_refused() {
        // 2x2, coverage and kind: north-west 0, north-east 1, south-west 0.5, south-east 0.5.
        let map = WeatherMap::new(
            "the array",
            (2, 2),
            2,
            &[0.0, 0.1, 1.0, 0.2, 0.5, 0.3, 0.5, 0.4],
        )
        .expect("allowed");
        let at = |u, v| map.sample(u, v);
        assert_eq!(at(0.25, 0.25).coverage, 0.0);
        assert_eq!(at(0.75, 0.25).coverage, 1.0);
        assert!(
            (at(0.5, 0.25).coverage - 0.5).abs() < 1e-6,
            "halfway between"
        );
        assert!(
            (at(0.0, 0.25).coverage - 0.5).abs() < 1e-6,
            "wrapped: between east and west"
        );
        assert_eq!(at(1.25, -0.75), at(0.25, 0.25), "repeats");
        assert!((at(0.25, 0.75).kind.expect("kind") - 0.3).abs() < 1e-6);
        assert_eq!(at(0.25, 0.25).height, None);

        let refused = |size, channels, values: &[f32]| {
            message(WeatherMap::new("the array", size, channels, values).expect_err("refused"))
        };
        let m = refused((2, 3), 1, &[0.0; 6]);
        assert!(m.contains("2x3") && m.contains("square"), "{m}");
        let m = refused((1, 1), 1, &[0.0]);
        assert!(m.contains("2 to 4096"), "{m}");
        let m = refused((5000, 5000), 1, &[]);
        assert!(m.contains("5000x5000"), "{m}");
        let m = refused((2, 2), 5, &[0.0; 20]);
        assert!(m.contains("5 channels") && m.contains("1 to 4"), "{m}");
        let m = refused((2, 2), 1, &[0.0; 3]);
        assert!(m.contains("3 values"), "{m}");
        // Three channels of 2x2 texels, all 0 but one value.
        let one = |at: usize, value: f32| {
            let mut values = [0.0; 12];
            values[at] = value;
            values
        };
        let m = refused((2, 2), 3, &one(4, f32::NAN));
        assert!(
            m.contains("texel (1, 0)") && m.contains("kind = NaN"),
            "{m}"
        );
        let m = refused((2, 2), 1, &[0.0, 0.0, 0.0, 1.5]);
        assert!(
            m.contains("texel (1, 1)") && m.contains("coverage = 1.5"),
            "{m}"
        );
        let m = refused((2, 2), 3, &one(2, -0.1));
        assert!(
            m.contains("texel (0, 0)") && m.contains("height = -0.1"),
            "{m}"
        );
        let m = refused((2, 2), 3, &one(11, f32::INFINITY));
        assert!(
            m.contains("texel (1, 1)") && m.contains("height = inf"),
            "{m}"
        );
        // A fourth channel is not read, whatever it holds.
        let map = WeatherMap::new("the array", (2, 2), 4, &[0.5, 0.5, 0.5, 7.0].repeat(4))
            .expect("a fourth channel is not read");
        assert_eq!(map.sample(0.3, 0.3).height, Some(0.5));
    }

    /// Images of every allowed depth and channel count are read as shares of their largest
    /// value, and what is not an image, a truncated file, a non-square image and a float image
    /// with a value that is not finite are refused naming the file.
    #[test]
    fn images_are_read_at_every_depth_and_bad_ones_are_refused() {
        use image::{DynamicImage, ImageFormat};
        let encode = |image: DynamicImage, format: ImageFormat| {
            let mut bytes = std::io::Cursor::new(Vec::new());
            image.write_to(&mut bytes, format).expect("encode");
            bytes.into_inner()
        };
        let grey8 = image::GrayImage::from_fn(4, 4, |x, _| image::Luma([(x * 85) as u8]));
        let map = WeatherMap::from_image("grey.png", &encode(grey8.into(), ImageFormat::Png))
            .expect("8-bit grey");
        assert!(map.texels().all(|t| t.kind.is_none()));
        let covers: Vec<f32> = map.coverage().take(4).collect();
        assert_eq!(covers, vec![0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]);

        let rgb16 = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(8, 8, |x, y| {
            image::Rgb([65535, (x * 9362) as u16, (y * 9362) as u16])
        });
        let map = WeatherMap::from_image("rgb16.png", &encode(rgb16.into(), ImageFormat::Png))
            .expect("16-bit RGB");
        let s = map.sample(0.5 / 8.0, 7.5 / 8.0);
        assert_eq!(s.coverage, 1.0);
        assert_eq!(s.kind, Some(0.0));
        assert!((s.height.expect("height") - 65534.0 / 65535.0).abs() < 1e-6);

        let rgba = image::RgbaImage::from_pixel(4, 4, image::Rgba([255, 128, 0, 3]));
        let map = WeatherMap::from_image("rgba.png", &encode(rgba.into(), ImageFormat::Png))
            .expect("8-bit RGBA, alpha not read");
        assert_eq!(map.sample(0.5, 0.5).height, Some(0.0));

        let float = image::Rgb32FImage::from_pixel(4, 4, image::Rgb([0.25, 0.5, 0.75]));
        let exr = encode(float.into(), ImageFormat::OpenExr);
        let map = WeatherMap::from_image("float.exr", &exr).expect("float EXR");
        assert_eq!(map.sample(0.1, 0.9).coverage, 0.25);

        let m = message(WeatherMap::from_image("notes.txt", b"cumulus").expect_err("not an image"));
        assert!(m.contains("notes.txt") && m.contains("PNG or EXR"), "{m}");
        let m = message(WeatherMap::from_image("cut.exr", &exr[..exr.len() / 2]).expect_err("cut"));
        assert!(m.contains("cut.exr") && m.contains("cannot read"), "{m}");
        let wide = image::GrayImage::new(8, 4);
        let m = message(
            WeatherMap::from_image("wide.png", &encode(wide.into(), ImageFormat::Png))
                .expect_err("not square"),
        );
        assert!(m.contains("wide.png") && m.contains("8x4"), "{m}");
        let mut nan = image::Rgb32FImage::from_pixel(4, 4, image::Rgb([0.5, 0.5, 0.5]));
        nan.put_pixel(2, 1, image::Rgb([0.5, 0.5, f32::NAN]));
        let m = message(
            WeatherMap::from_image("nan.exr", &encode(nan.into(), ImageFormat::OpenExr))
                .expect_err("not finite"),
        );
        assert!(
            m.contains("nan.exr") && m.contains("texel (2, 1)") && m.contains("height = NaN"),
            "{m}"
        );
    }

    /// The procedural map's mean is the field's coverage (within half a percent) at every
    /// gathering; with none it is even, with full gathering it reaches the gathered coverage
    /// in places and is near 0 in others; the same seed gives the same map, another another.
    #[test]
    fn the_procedural_map_keeps_the_mean_coverage_and_gathers_the_clouds() {
        for coverage in [0.12, 0.3, 0.9] {
            for gathering in [0.0, 0.5, 1.0] {
                let params = WeatherParams {
                    gathering,
                    ..WeatherParams::default()
                };
                let map = WeatherMap::procedural(&params, coverage, 200.0, 7);
                let values: Vec<f32> = map.coverage().collect();
                let mean = values.iter().sum::<f32>() / values.len() as f32;
                assert!(
                    (mean - coverage).abs() < 0.005,
                    "coverage {coverage}, gathering {gathering}: mean {mean}"
                );
                let (low, high) = values
                    .iter()
                    .fold((1.0f32, 0.0f32), |(l, h), &v| (l.min(v), h.max(v)));
                if gathering == 0.0 {
                    assert!(high - low < 1e-6, "even: {low} to {high}");
                } else if gathering == 1.0 {
                    assert!(low < 0.01, "coverage {coverage}: the least {low}");
                    assert!(
                        high > gathered_coverage(coverage) - 0.01,
                        "coverage {coverage}: the most {high}"
                    );
                }
            }
        }
        let params = WeatherParams {
            gathering: 1.0,
            ..WeatherParams::default()
        };
        assert_eq!(
            WeatherMap::procedural(&params, 0.3, 200.0, 7),
            WeatherMap::procedural(&params, 0.3, 200.0, 7)
        );
        assert_ne!(
            WeatherMap::procedural(&params, 0.3, 200.0, 7),
            WeatherMap::procedural(&params, 0.3, 200.0, 8)
        );
    }

    /// Weather settings are equal where their values and maps are: the same shared map, or two
    /// maps of the same texels; not where one map differs or only one has a map.
    #[test]
    fn weather_settings_compare_their_maps() {
        let map = |v: f32| Arc::new(WeatherMap::new("the array", (2, 2), 1, &[v; 4]).expect("ok"));
        let with = |m: Option<Arc<WeatherMap>>| WeatherParams {
            map: m,
            ..WeatherParams::default()
        };
        let shared = map(0.5);
        assert_eq!(with(Some(shared.clone())), with(Some(shared)));
        assert_eq!(with(Some(map(0.5))), with(Some(map(0.5))));
        assert_ne!(with(Some(map(0.5))), with(Some(map(0.25))));
        assert_ne!(with(Some(map(0.5))), with(None));
        assert_ne!(
            with(None),
            WeatherParams {
                gathering: 0.5,
                ..with(None)
            }
        );
    }

    /// A settings file may name a `file`; a field of one no host loaded is refused, naming the
    /// key and what to do, and with its map set it is allowed; each value's range is refused by
    /// name.
    #[test]
    fn weather_settings_are_checked() {
        let mut params = WeatherParams {
            file: Some("front.png".into()),
            ..WeatherParams::default()
        };
        params.validate().expect("a settings file may name a file");
        let m = params.check_loaded().expect_err("not loaded").to_string();
        assert!(
            m.contains("field.weather.file") && m.contains("front.png"),
            "{m}"
        );
        params.map = Some(Arc::new(
            WeatherMap::new("the array", (2, 2), 1, &[0.5; 4]).expect("allowed"),
        ));
        params.check_loaded().expect("loaded");
        for (key, change) in [
            (
                "gathering",
                WeatherParams {
                    gathering: 1.5,
                    ..WeatherParams::default()
                },
            ),
            (
                "scale",
                WeatherParams {
                    scale: 0.5,
                    ..WeatherParams::default()
                },
            ),
            (
                "roughness",
                WeatherParams {
                    roughness: 0.95,
                    ..WeatherParams::default()
                },
            ),
        ] {
            let m = change.validate().expect_err("out of range").to_string();
            assert!(m.contains(&format!("field.weather.{key}")), "{m}");
        }
    }
}
