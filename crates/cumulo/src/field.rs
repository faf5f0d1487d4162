//! The cloud field of a whole sky: where clouds are over an area, of which type, how far along
//! their lives, as a deterministic function of the seed and the time. A
//! [`crate::Cloudscape`] draws it (docs/SKY.md).
//!
//! The field is periodic: a square of side `area` repeated, so a cloud the wind carries out of
//! one side comes back in at the other and nothing ever resets or shows a seam.
//! [`Field::clouds_at`] reports each cloud at its image nearest the viewer. The square is split
//! into cells; each cell holds as many slots as the coverage needs, and each slot lives a
//! sequence of clouds: a life of
//! random length around `lifetime` seconds, then a gap, born at a random point of its cell and
//! carried by the wind. The gaps are sized so that the share of the sky under cloud is
//! `coverage` on average. Through its life a cloud grows in (its billboards swell from 30% of
//! their size and its density rises from 0), matures, and dissolves, each over a quarter of the
//! life.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::SettingsError;
use crate::scene::Sphere;
use crate::settings::{count_in, in_range};
use crate::shape::KindShape;
use crate::weather::{WeatherMap, WeatherParams, WeatherSample};

/// The types of cloud in a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CloudType {
    /// Small fair-weather cumulus: about as tall as wide.
    Cumulus,
    /// Wide, flat stratocumulus.
    Stratocumulus,
    /// Towering cumulus: taller than wide.
    Towering,
}

impl CloudType {
    /// How the kind is built from billboards, and how its erosion grows with height
    /// (docs/SKY.md, "Shapes by kind"): a cumulus is a full body over its flat base with a
    /// rounded, turreted top; a towering cumulus a column with a dome; a stratocumulus a
    /// sheet of clumps with gaps between.
    pub fn shape(self) -> KindShape {
        match self {
            Self::Cumulus => KindShape {
                shoulder: 0.25,
                base_width: 0.85,
                core_radius: 0.55,
                rim_radius: 0.3,
                clumps: 1,
                base_erosion: 0.3,
            },
            Self::Stratocumulus => KindShape {
                shoulder: 0.55,
                base_width: 0.9,
                core_radius: 0.7,
                rim_radius: 0.45,
                clumps: 5,
                base_erosion: 0.6,
            },
            Self::Towering => KindShape {
                shoulder: 0.7,
                base_width: 0.8,
                core_radius: 0.6,
                rim_radius: 0.35,
                clumps: 1,
                base_erosion: 0.3,
            },
        }
    }

    /// Half extents (x, y, z) at maturity, in units of the field's cell.
    pub fn half_extent(self) -> Vec3 {
        match self {
            Self::Cumulus => Vec3::new(0.3, 0.25, 0.3),
            Self::Stratocumulus => Vec3::new(0.55, 0.2, 0.5),
            Self::Towering => Vec3::new(0.3, 0.6, 0.3),
        }
    }
}

/// The most cloud slots a field may hold (cells times slots per cell): `clouds_at` visits
/// each every frame.
pub const MAX_FIELD_SLOTS: u32 = 200_000;

/// The most clouds `field.max_visible` may draw in one frame.
pub const MAX_VISIBLE_CLOUDS: u32 = 1024;

/// The most hand-placed clouds.
pub const MAX_PLACED_CLOUDS: usize = 100_000;

/// A hand-placed cloud of a cloudscape (`[[field.placed]]`): mature and still.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlacedCloud {
    /// Its centre, world units, each in [-1e5, 1e5].
    pub centre: [f32; 3],
    /// Its half extents, world units, each in [0.5, 20].
    pub half_extent: [f32; 3],
    /// Its type.
    pub kind: CloudType,
    /// A seed for its billboards.
    pub seed: u64,
}

impl Default for PlacedCloud {
    fn default() -> Self {
        Self {
            centre: [0.0, 15.0, 0.0],
            half_extent: [4.0, 3.0, 4.0],
            kind: CloudType::Cumulus,
            seed: 1,
        }
    }
}

/// What a field is made from, and how a cloudscape draws it (`[field]`, `cloudscape.rs`).
/// World units are the renderer's: the sky presets take one unit for 100 m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldParams {
    /// Draw a cloudscape (a `Cloudscape`) instead of the one cloud of `[volume]` and
    /// `[billboards]`.
    pub enabled: bool,
    /// The field's seed.
    pub seed: u64,
    /// Side of the periodic square, world units, in [1, 12000].
    pub area: f32,
    /// Side of a cell, world units, in [area / 300, area]: a cumulus is about a third of it
    /// wide, and a cloud's half extents are at most 20 units.
    pub cell: f32,
    /// Height of the cloud layer's base, world units, in [-1e4, 1e4].
    pub altitude: f32,
    /// Share of the sky under cloud on average, in [0, 1] (0 clear, 1 overcast).
    pub coverage: f32,
    /// Weights of cumulus, stratocumulus and towering cumulus, each in [0, 1], not all 0.
    pub mix: [f32; 3],
    /// Wind over the ground (x, z), world units per second, each in [-1000, 1000].
    pub wind: [f32; 2],
    /// Mean life of a cloud, seconds, in [1, 1e6].
    pub lifetime: f32,
    /// Billboards of a cloud at full detail, in [4, 4096].
    pub billboards: u32,
    /// The most clouds drawn in a frame, those covering the most pixels, in [1, 1024]: a view
    /// over a whole region (a weather map seen from above) may hold hundreds, and those beyond
    /// the cap are not drawn (the sky then shows less cover than its coverage).
    pub max_visible: u32,
    /// Distant clouds with fewer billboards and coarser volumes (`cloudscape::lod_of`).
    pub lod: bool,
    /// The width on screen, in pixels, of a level's voxels at which a cloud changes to the
    /// next coarser level (half the resolution, half the billboards), in [0.1, 8]: at 1, no
    /// level is drawn with voxels wider than 2 pixels.
    pub lod_voxel_pixels: f32,
    /// The clouds shade each other: the sun's light reaching a cloud passes through every cloud
    /// between it and the sun (`sky_shadow.rs`), in both lightings.
    pub shade_each_other: bool,
    /// The clouds light each other, in physical lighting with the photons: the light a cloud
    /// scatters reaches the clouds beside it, one bounce (`cloud_light.rs`, docs/PHYSICAL.md).
    pub light_each_other: bool,
    /// Texels per side of the sky's shadow map (`shadows.enabled`; sky_shadow.rs), in
    /// [16, 4096] and the device's 2D texture limit: it spans `area / √2` each way from the eye,
    /// 0.55 world units a texel at the default area and 512; 4096² of `rgba32float` and its
    /// `rgba16float` sum are 384 MiB.
    pub shadow_resolution: u32,
    /// Hand-placed clouds, drawn with the field's (at most 100000).
    pub placed: Vec<PlacedCloud>,
    /// Where over the area the clouds are, of which kind and how tall (`weather.rs`,
    /// docs/SKY.md): even by default, gathered into groups by a procedural map, or painted.
    pub weather: WeatherParams,
}

impl Default for FieldParams {
    fn default() -> Self {
        Self {
            enabled: false,
            seed: 1,
            area: 200.0,
            cell: 15.0,
            altitude: 12.0,
            coverage: 0.3,
            mix: [1.0, 0.3, 0.1],
            wind: [0.08, 0.03],
            lifetime: 900.0,
            billboards: 48,
            max_visible: 64,
            lod: true,
            lod_voxel_pixels: 1.0,
            shade_each_other: true,
            light_each_other: true,
            shadow_resolution: 512,
            placed: Vec::new(),
            weather: WeatherParams::default(),
        }
    }
}

impl FieldParams {
    /// Refuses values no field can come from, naming the value and what is allowed.
    pub fn validate(&self) -> Result<(), SettingsError> {
        // The settings' own range checks, with their messages.
        let range = in_range;
        let count = count_in;
        range("field.area", self.area, 1.0, 12_000.0)?;
        range(
            "field.cell",
            self.cell,
            self.area / 300.0,
            self.area.min(40.0),
        )?;
        range("field.altitude", self.altitude, -1e4, 1e4)?;
        range("field.coverage", self.coverage, 0.0, 1.0)?;
        for (i, weight) in self.mix.iter().enumerate() {
            range(&format!("field.mix[{i}]"), *weight, 0.0, 1.0)?;
        }
        if self.mix.iter().sum::<f32>() <= 0.0 {
            return Err(SettingsError::OutOfRange {
                key: "field.mix".into(),
                value: format!("{:?}", self.mix),
                allowed: "weights with at least one above 0".into(),
            });
        }
        range("field.wind[0]", self.wind[0], -1e3, 1e3)?;
        range("field.wind[1]", self.wind[1], -1e3, 1e3)?;
        range("field.lifetime", self.lifetime, 1.0, 1e6)?;
        range("field.lod_voxel_pixels", self.lod_voxel_pixels, 0.1, 8.0)?;
        count("field.billboards", self.billboards, 4, 4096)?;
        count("field.max_visible", self.max_visible, 1, MAX_VISIBLE_CLOUDS)?;
        count("field.shadow_resolution", self.shadow_resolution, 16, 4096)?;
        if self.placed.len() > MAX_PLACED_CLOUDS {
            return Err(SettingsError::OutOfRange {
                key: "field.placed".into(),
                value: format!("{} clouds", self.placed.len()),
                allowed: format!("at most {MAX_PLACED_CLOUDS} hand-placed clouds"),
            });
        }
        for (i, cloud) in self.placed.iter().enumerate() {
            for axis in 0..3 {
                range(
                    &format!("field.placed[{i}].centre[{axis}]"),
                    cloud.centre[axis],
                    -1e5,
                    1e5,
                )?;
                range(
                    &format!("field.placed[{i}].half_extent[{axis}]"),
                    cloud.half_extent[axis],
                    0.5,
                    20.0,
                )?;
            }
        }
        self.weather.validate()?;
        let slots = self.slot_count();
        if slots > u64::from(MAX_FIELD_SLOTS) {
            return Err(SettingsError::OutOfRange {
                key: "field.cell".into(),
                value: format!(
                    "{} (with field.area {} and field.coverage {}: {slots} cloud slots)",
                    self.cell, self.area, self.coverage
                ),
                allowed: format!(
                    "a cell large enough for at most {MAX_FIELD_SLOTS} cloud slots over the area"
                ),
            });
        }
        Ok(())
    }

    /// Cloud slots of the field: cells times the slots each needs for the coverage.
    pub fn slot_count(&self) -> u64 {
        let side = u64::from(self.cells_per_side());
        side * side * u64::from(slots_per_cell(most_density(self)).0)
    }

    fn cells_per_side(&self) -> u32 {
        (self.area / self.cell).round().max(1.0) as u32
    }
}

/// One cloud of the field at one moment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldCloud {
    /// Which cloud: its slot and its life's number there (the same across frames).
    pub id: (u32, u64),
    /// Its type.
    pub kind: CloudType,
    /// Its centre, world units (the image of the periodic field nearest the viewer).
    pub centre: Vec3,
    /// Half extents at maturity, world units.
    pub half_extent: Vec3,
    /// The billboards' size as a share of their size at maturity, in [0.3, 1].
    pub growth: f32,
    /// Its density as a share of a mature cloud's, in [0, 1].
    pub density: f32,
    /// Its extinction at maturity, σt per metre, where the weather map gives it (else the
    /// field's `physical.extinction`).
    pub extinction: Option<f32>,
    /// Its base's height above the ground, metres, where the weather map gives it: the
    /// cloudscape stands it there ([`crate::cloudscape::Cloudscape::clouds_at`]); else its
    /// base is at the field's altitude, as `centre` has it.
    pub base: Option<f32>,
    /// A seed for its billboards.
    pub seed: u64,
}

/// A seeded, periodic field of clouds.
#[derive(Clone, Debug)]
pub struct Field {
    params: FieldParams,
    /// Slots per cell: as many as the coverage needs with each busy at most all the time.
    slots_per_cell: u32,
    /// The share of each slot's time that holds a cloud (life over life plus gap).
    active_share: f32,
    /// The weather map (the host's, or the procedural one where clouds gather); `None`: the
    /// area is alike, every slot's cloud is kept.
    weather: Option<std::sync::Arc<WeatherMap>>,
    /// Clouds per cell's area at the map's most, which `slots_per_cell` and `active_share`
    /// provide: a cloud is kept where the map needs that share of it.
    most_density: f32,
}

/// A hash of the seed and a few numbers into [0, 1) (SplitMix64).
pub(crate) fn unit(seed: u64, a: u64, b: u64, c: u64) -> f32 {
    let mut z = seed
        ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ b.wrapping_mul(0xBF58_476D_1CE4_E5B9)
        ^ c.wrapping_mul(0x94D0_49BB_1331_11EB);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

/// The life envelope at `phase` in [0, 1] of a life: grows over the first quarter, dissolves
/// over the last, smoothly.
fn envelope(phase: f32) -> f32 {
    let rise = (phase / 0.25).clamp(0.0, 1.0);
    let fall = ((1.0 - phase) / 0.25).clamp(0.0, 1.0);
    let smooth = |x: f32| x * x * (3.0 - 2.0 * x);
    smooth(rise).min(smooth(fall))
}

/// The mean of [`envelope`] over a life.
const ENVELOPE_MEAN: f32 = 0.75;

/// The mean footprint of a cloud (its ellipse at maturity) as a share of a cell, for kinds of
/// `weights` (cumulus, stratocumulus, towering).
fn footprint(weights: [f32; 3]) -> f32 {
    let total: f32 = weights.iter().sum::<f32>().max(1e-6);
    [
        CloudType::Cumulus,
        CloudType::Stratocumulus,
        CloudType::Towering,
    ]
    .iter()
    .zip(weights)
    .map(|(kind, w)| {
        let e = kind.half_extent();
        w / total * std::f32::consts::PI * e.x * e.z
    })
    .sum()
}

/// Clouds a cell's area needs for a share `coverage` of it under cloud, of kinds of mean
/// `footprint`.
fn density(coverage: f32, footprint: f32) -> f32 {
    // Clouds placed at random overlap: a share c of the sky under cloud needs footprints
    // summing to -ln(1 - c) of it (as for discs placed independently).
    let summed = -(1.0 - coverage.clamp(0.0, 0.98)).ln();
    summed / (footprint.max(1e-6) * ENVELOPE_MEAN)
}

/// The weights of the kinds (cumulus, stratocumulus, towering) at a weather map's kind `k`:
/// 0 stratocumulus, 0.5 cumulus, 1 towering, in proportion between.
fn kind_weights(k: f32) -> [f32; 3] {
    if k < 0.5 {
        [2.0 * k, 1.0 - 2.0 * k, 0.0]
    } else {
        [2.0 - 2.0 * k, 0.0, 2.0 * k - 1.0]
    }
}

/// Clouds a cell's area needs where the weather map reads `here`: for its coverage, of the
/// kinds it gives there (or the field's `mix`).
fn density_at(here: &WeatherSample, mix: [f32; 3]) -> f32 {
    density(
        here.coverage,
        footprint(here.kind.map_or(mix, kind_weights)),
    )
}

/// The most clouds per cell's area the field needs anywhere: at its mean coverage over an
/// even area, or at the weather map's most.
fn most_density(params: &FieldParams) -> f32 {
    let weather = &params.weather;
    match &weather.map {
        Some(map) => map
            .texels()
            .map(|here| density_at(&here, params.mix))
            .fold(0.0, f32::max),
        None => {
            let g = weather.gathering;
            let c = params.coverage;
            density(
                (1.0 - g) * c + g * crate::weather::gathered_coverage(c),
                footprint(params.mix),
            )
        }
    }
}

/// Slots per cell for a most density of `needed` clouds per cell's area, each slot busy at
/// most all the time, and the share of each slot's time that holds a cloud.
fn slots_per_cell(needed: f32) -> (u32, f32) {
    let slots = needed.ceil().clamp(1.0, 1e6) as u32;
    (slots, (needed / slots as f32).clamp(0.0, 1.0))
}

impl Field {
    /// A field of `params`, refused where they are out of range.
    pub fn new(params: &FieldParams) -> Result<Self, SettingsError> {
        params.validate()?;
        params.weather.check_loaded()?;
        let most_density = most_density(params);
        let (slots_per_cell, active_share) = slots_per_cell(most_density);
        let weather = &params.weather;
        let weather = weather.map.clone().or_else(|| {
            (weather.gathering > 0.0).then(|| {
                std::sync::Arc::new(WeatherMap::procedural(
                    weather,
                    params.coverage,
                    params.area,
                    params.seed,
                ))
            })
        });
        Ok(Self {
            params: params.clone(),
            slots_per_cell,
            active_share,
            weather,
            most_density,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &FieldParams {
        &self.params
    }

    /// The share of each slot's time that holds a cloud.
    pub fn active_share(&self) -> f32 {
        self.active_share
    }

    /// Every cloud alive at `time` seconds, at its periodic image nearest `viewer` (x, z).
    pub fn clouds_at(&self, time: f32, viewer: Vec3) -> Vec<FieldCloud> {
        let p = &self.params;
        let side = p.cells_per_side();
        let cell = p.area / side as f32;
        let wind = Vec2::from(p.wind);
        let mut clouds = Vec::new();
        if self.active_share <= 0.0 {
            return clouds;
        }
        let time = f64::from(time);
        for slot in 0..side * side * self.slots_per_cell {
            let s = u64::from(slot);
            // The slot's lives repeat every `period` (a life, then a gap), offset at random.
            let life = f64::from(p.lifetime) * f64::from(0.6 + 0.8 * unit(p.seed, s, 0, 1));
            let period = life / f64::from(self.active_share);
            let offset = period * f64::from(unit(p.seed, s, 0, 2));
            let since = time + offset;
            let number = since.div_euclid(period);
            let into = since - number * period;
            if into >= life {
                continue;
            }
            let n = number as i64 as u64;
            let phase = (into / life) as f32;
            let value = envelope(phase);
            let in_layer = slot % (side * side);
            let (cx, cz) = (in_layer % side, in_layer / side);
            let born = Vec2::new(
                (cx as f32 + unit(p.seed, s, n, 3)) * cell - 0.5 * p.area,
                (cz as f32 + unit(p.seed, s, n, 4)) * cell - 0.5 * p.area,
            );
            let mut kind = None;
            let mut height = 1.0;
            let mut extinction = None;
            let mut base = None;
            if let Some(map) = &self.weather {
                // The map moves with the wind: read where the cloud was born, in the wind's
                // frame (its place less the wind times its birth's time), the same all its life.
                let birth = time - into;
                let at = |b: f32, w: f32| {
                    ((f64::from(b) - f64::from(w) * birth) / f64::from(p.area) + 0.5)
                        .rem_euclid(1.0) as f32
                };
                let here = map.sample(at(born.x, wind.x), at(born.y, wind.y));
                if unit(p.seed, s, n, 8) * self.most_density >= density_at(&here, p.mix) {
                    continue;
                }
                kind = here
                    .kind
                    .map(|k| pick(kind_weights(k), unit(p.seed, s, n, 5)));
                height = here.height.map_or(1.0, |h| (2.0 * h - 1.0).exp2());
                extinction = here.extinction;
                base = here.base;
            }
            let drifted = born + wind * into as f32;
            // The periodic image nearest the viewer.
            let relative = drifted - Vec2::new(viewer.x, viewer.z);
            let wrapped = relative - (relative / p.area).round() * p.area;
            let position = Vec2::new(viewer.x, viewer.z) + wrapped;
            let kind = kind.unwrap_or_else(|| pick(p.mix, unit(p.seed, s, n, 5)));
            let half_extent = kind.half_extent()
                * cell
                * (0.8 + 0.4 * unit(p.seed, s, n, 6))
                * Vec3::new(1.0, height, 1.0);
            clouds.push(FieldCloud {
                id: (slot, n),
                kind,
                centre: Vec3::new(position.x, p.altitude + half_extent.y, position.y),
                half_extent,
                growth: 0.3 + 0.7 * value,
                density: value,
                extinction,
                base,
                seed: p.seed ^ (s << 32) ^ n.wrapping_mul(0x2545_F491_4F6C_DD1D),
            });
        }
        clouds
    }
}

/// The kind of weights `w` (cumulus, stratocumulus, towering) at `u` in [0, 1).
fn pick(w: [f32; 3], u: f32) -> CloudType {
    let total: f32 = w.iter().sum();
    let x = u * total;
    if x < w[0] {
        CloudType::Cumulus
    } else if x < w[0] + w[1] {
        CloudType::Stratocumulus
    } else {
        CloudType::Towering
    }
}

/// How many billboards a cloud needs for its shape, of `count` for a cumulus: billboards are
/// sized by the smallest extent, so a wide, flat cloud needs more of them to fill its volume
/// (in [1/2, 4] times `count`).
pub fn billboard_count(cloud: &FieldCloud, count: u32) -> u32 {
    let fill = |e: Vec3| e.x * e.y * e.z / e.min_element().powi(3);
    let ratio = fill(cloud.half_extent) / fill(CloudType::Cumulus.half_extent());
    ((count as f32 * ratio.clamp(0.5, 4.0)).round() as u32).max(4)
}

/// The billboards of a field cloud: `count` spheres inside its kind's outline
/// ([`CloudType::shape`]), sized by its growth. Their centres lie within 0.75 of its half
/// extents across and above its centre, down to its base below (the box,
/// [`crate::cloudscape::half_box`], reaches below the base), and their radii are at most 0.8 of
/// its smallest one. Heights are spread as the outline's area is, from the base (where the
/// lowest spheres are cut in half by `[shape]`, so the base is flat and full) to seven eighths
/// of the height; the billboards at the outline are smaller than those of the core, as the
/// turrets of a cumulus top are; a kind with clumps gathers them around that many points of its
/// footprint, leaving gaps between.
pub fn billboards(cloud: &FieldCloud, count: u32) -> Vec<Sphere> {
    let e = cloud.half_extent;
    let smallest = e.min_element();
    let shape = cloud.kind.shape();
    let u = |i: u64, k: u64| unit(cloud.seed, i, k, 7);
    // The clumps' centres over the footprint (a disc of radius 1), away from its rim; none for
    // a kind of one body.
    let clump_count = if shape.clumps > 1 { shape.clumps } else { 0 };
    let clumps: Vec<Vec2> = (0..u64::from(clump_count))
        .map(|k| {
            let (r, a) = (
                u(1_000 + k, 0).sqrt() * 0.7,
                u(1_000 + k, 1) * std::f32::consts::TAU,
            );
            Vec2::new(r * a.cos(), r * a.sin())
        })
        .collect();
    (0..u64::from(count))
        .map(|i| {
            // The height, spread as the outline's area (of eight tries, the first kept).
            let mut height = 0.5;
            for attempt in 0..8 {
                height = 0.875 * u(i, 10 + attempt);
                let width = shape.width_at(height);
                if u(i, 20 + attempt) <= width * width {
                    break;
                }
            }
            let width = shape.width_at(height).max(0.15);
            // A point of the footprint at this height: in a disc around its clump.
            let (r, a) = (u(i, 2).sqrt(), u(i, 3) * std::f32::consts::TAU);
            let mut flat = Vec2::new(r * a.cos(), r * a.sin());
            if !clumps.is_empty() {
                flat = clumps[(i % clumps.len() as u64) as usize] + flat * 0.4;
            }
            if flat.length() > 1.0 {
                flat /= flat.length();
            }
            flat *= width;
            // How far out, 0 at the core: the distance from the axis (in shares of the full
            // width) or, above the shoulder, the height into the dome, whichever is more.
            let dome = ((height - shape.shoulder) / (1.0 - shape.shoulder)).max(0.0);
            let outer = flat.length().max(dome).min(1.0);
            let share = shape.core_radius + (shape.rim_radius - shape.core_radius) * outer * outer;
            let offset = Vec3::new(
                flat.x * 0.75 * e.x,
                (2.0 * height - 1.0) * e.y,
                flat.y * 0.75 * e.z,
            );
            Sphere {
                center: cloud.centre + offset,
                radius: smallest * share.min(0.8) * cloud.growth,
                density: 1.0,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A field keeps the parameters it was made from, and its clouds' billboards follow their
    /// kind's outline: every centre inside the outline's width at its height, within 0.75 of
    /// the half extents across and above the centre and down to the base below, the lowest
    /// reaching below the base (which `[shape]` cuts flat there), the highest centres past half
    /// the half height, and the top narrower than the body.
    #[test]
    fn a_field_keeps_its_parameters_and_its_clouds_follow_their_kinds_outline() {
        let field = Field::new(&params()).expect("valid");
        assert_eq!(field.params(), &params());
        let cloud = field.clouds_at(500.0, Vec3::ZERO)[0];
        for kind in [
            CloudType::Cumulus,
            CloudType::Stratocumulus,
            CloudType::Towering,
        ] {
            let cloud = FieldCloud {
                kind,
                half_extent: kind.half_extent() * 15.0,
                growth: 1.0,
                ..cloud
            };
            let shape = kind.shape();
            let e = cloud.half_extent;
            let spheres = billboards(&cloud, 400);
            let base = cloud.centre.y - e.y;
            for s in &spheres {
                let d = (s.center - cloud.centre) / e;
                let h = (d.y + 1.0) / 2.0;
                let across = Vec2::new(d.x, d.z).length() / 0.75;
                assert!((-1.0 - 1e-4..=0.75 + 1e-4).contains(&d.y), "{kind:?}: {d}");
                assert!(
                    across <= shape.width_at(h).max(0.15) + 1e-4,
                    "{kind:?}: {across} out at height {h}"
                );
            }
            let lowest = spheres
                .iter()
                .map(|s| s.center.y - s.radius)
                .fold(f32::INFINITY, f32::min);
            assert!(
                lowest < base,
                "{kind:?}: nothing reaches the base ({lowest} over {base})"
            );
            let rise = |s: &Sphere| (s.center.y - cloud.centre.y) / e.y;
            let highest = spheres.iter().map(rise).fold(f32::NEG_INFINITY, f32::max);
            assert!(
                highest > 0.5,
                "{kind:?}: the top reaches only {highest} half heights"
            );
            let spread = |low: f32, high: f32| {
                let layer: Vec<f32> = spheres
                    .iter()
                    .filter(|s| (low..high).contains(&((rise(s) + 1.0) / 2.0)))
                    .map(|s| {
                        Vec2::new(s.center.x - cloud.centre.x, s.center.z - cloud.centre.z).length()
                    })
                    .collect();
                layer.iter().copied().fold(0.0, f32::max)
            };
            assert!(
                spread(0.8, 0.875) < spread(0.15, shape.shoulder),
                "{kind:?}: the top is as wide as the body"
            );
        }
    }

    /// Each cloud is drawn at its periodic image nearest the viewer: wherever the viewer
    /// stands, however many periods from the origin, every cloud lies within half the area of
    /// it on x and on z, and the viewer one period over sees the same clouds moved by a period.
    #[test]
    fn clouds_are_at_their_image_nearest_the_viewer() {
        let field = Field::new(&params()).expect("valid");
        let area = field.params.area;
        let here = field.clouds_at(300.0, Vec3::ZERO);
        for viewer in [
            Vec3::new(3.7 * area, 40.0, -2.2 * area),
            Vec3::new(-0.45 * area, 0.0, 0.3 * area),
        ] {
            let clouds = field.clouds_at(300.0, viewer);
            assert_eq!(clouds.len(), here.len(), "the same clouds alive");
            for c in &clouds {
                for (axis, (at, seen)) in [(c.centre.x, viewer.x), (c.centre.z, viewer.z)]
                    .into_iter()
                    .enumerate()
                {
                    assert!(
                        (at - seen).abs() <= 0.5 * area + 1e-2,
                        "cloud {:?} at {at} on axis {axis}, the viewer at {seen}: more than half \
                         the area {area} away",
                        c.id
                    );
                }
                let home = here.iter().find(|h| h.id == c.id).expect("the same cloud");
                let moved = (c.centre - home.centre) / area;
                for step in [moved.x, moved.z] {
                    assert!(
                        (step - step.round()).abs() < 1e-3,
                        "moved by {moved}, not whole periods"
                    );
                }
            }
        }
    }

    /// A field cloud's billboards are sized by its smallest half extent: each radius between
    /// its kind's rim and core shares of it times the growth, the larger toward the middle;
    /// the count follows the shape's fill (volume over the smallest extent cubed), not its size: a cumulus scaled up
    /// keeps its count, one stretched to twice the width doubles it, within [1/2, 4] times.
    #[test]
    fn billboards_are_sized_by_the_smallest_extent_and_counted_by_the_fill() {
        let field = Field::new(&params()).expect("valid");
        let cloud = FieldCloud {
            growth: 0.8,
            kind: CloudType::Cumulus,
            ..field.clouds_at(500.0, Vec3::ZERO)[0]
        };
        let smallest = cloud.half_extent.min_element();
        let shape = cloud.kind.shape();
        let spheres = billboards(&cloud, 200);
        for s in &spheres {
            let (low, high) = (
                shape.rim_radius * smallest * 0.8,
                shape.core_radius * smallest * 0.8,
            );
            assert!(
                (low - 1e-4..=high + 1e-4).contains(&s.radius),
                "radius {} outside [{low}, {high}]",
                s.radius
            );
        }
        let (inner, outer): (Vec<&Sphere>, Vec<&Sphere>) = spheres
            .iter()
            .partition(|s| ((s.center - cloud.centre) / cloud.half_extent).length() < 0.3);
        let mean = |v: &[&Sphere]| v.iter().map(|s| s.radius).sum::<f32>() / v.len() as f32;
        assert!(mean(&inner) > mean(&outer), "not larger toward the middle");
        let shaped = |half_extent: Vec3| FieldCloud {
            half_extent,
            ..cloud
        };
        let cumulus = CloudType::Cumulus.half_extent();
        assert_eq!(billboard_count(&shaped(cumulus * 7.0), 40), 40);
        let wide = cumulus * Vec3::new(2.0, 1.0, 1.0);
        assert_eq!(billboard_count(&shaped(wide), 40), 80);
        let sheet = cumulus * Vec3::new(9.0, 1.0, 9.0);
        assert_eq!(billboard_count(&shaped(sheet), 40), 160, "at most 4 times");
        assert_eq!(billboard_count(&shaped(cumulus), 1), 4, "at least 4");
    }

    /// The field's slots: its cells (area over cell, per side, squared) times the slots a cell
    /// needs; twice the area per side, four times the slots.
    #[test]
    fn the_slots_are_the_cells_times_the_slots_a_cell_needs() {
        let p = params();
        let per_cell = u64::from(slots_per_cell(most_density(&p)).0);
        assert!(per_cell >= 1);
        assert_eq!(p.slot_count(), 20 * 20 * per_cell);
        let wider = FieldParams {
            area: 200.0,
            ..p.clone()
        };
        assert_eq!(wider.slot_count(), 4 * p.slot_count());
    }

    /// The field's clouds stand on the field's altitude: each one's base (centre minus its
    /// vertical half extent) at `altitude`.
    #[test]
    fn field_clouds_stand_on_the_altitude() {
        let mut p = params();
        p.altitude = 37.0;
        let field = Field::new(&p).expect("valid");
        let clouds = field.clouds_at(900.0, Vec3::ZERO);
        assert!(!clouds.is_empty());
        for c in clouds {
            let base = c.centre.y - c.half_extent.y;
            assert!((base - 37.0).abs() < 1e-3, "a base at {base}");
        }
    }

    /// The hash behind every random choice of the field is uniform on [0, 1): over 40000
    /// values of consecutive slots, each tenth holds 10% within 0.6 points (five standard
    /// deviations of a uniform count) and the mean is 0.5 within 0.01; another seed or another
    /// number gives other values.
    #[test]
    fn the_field_s_hash_is_uniform() {
        let n = 40_000u64;
        let mut tenths = [0u32; 10];
        let mut sum = 0.0f64;
        for slot in 0..n {
            let u = unit(7, slot, 0, 1);
            assert!((0.0..1.0).contains(&u), "{u}");
            tenths[(u * 10.0) as usize] += 1;
            sum += f64::from(u);
        }
        for (i, &count) in tenths.iter().enumerate() {
            let share = f64::from(count) / n as f64;
            assert!((share - 0.1).abs() < 0.006, "tenth {i}: {share}");
        }
        assert!(
            (sum / n as f64 - 0.5).abs() < 0.01,
            "mean {}",
            sum / n as f64
        );
        assert_ne!(unit(7, 3, 0, 1), unit(8, 3, 0, 1));
        assert_ne!(unit(7, 3, 0, 1), unit(7, 3, 1, 1));
        assert_ne!(unit(7, 3, 0, 1), unit(7, 3, 0, 2));
    }

    fn params() -> FieldParams {
        FieldParams {
            area: 100.0,
            cell: 5.0,
            wind: [0.08, 0.03],
            ..FieldParams::default()
        }
    }

    #[test]
    fn the_same_seed_and_time_give_the_same_field() {
        let field = Field::new(&params()).expect("valid");
        let a = field.clouds_at(1234.5, Vec3::ZERO);
        assert!(!a.is_empty());
        assert_eq!(a, field.clouds_at(1234.5, Vec3::ZERO));
        let other = Field::new(&FieldParams {
            seed: 2,
            ..params()
        })
        .expect("valid");
        assert_ne!(a, other.clouds_at(1234.5, Vec3::ZERO));
    }

    /// Between two times every cloud alive at both has moved by the wind times the time, in
    /// the periodic field: no teleport, no reset, also across the wrap.
    #[test]
    fn clouds_drift_with_the_wind_across_the_wrap() {
        let p = params();
        let field = Field::new(&p).expect("valid");
        let wind = Vec2::from(p.wind);
        let mut checked = 0;
        let mut wrapped = 0;
        for step in 0..200 {
            let (t0, t1) = (step as f32 * 30.0, step as f32 * 30.0 + 7.5);
            let before = field.clouds_at(t0, Vec3::ZERO);
            let after = field.clouds_at(t1, Vec3::ZERO);
            for a in &before {
                let Some(b) = after.iter().find(|b| b.id == a.id) else {
                    continue;
                };
                let moved = Vec2::new(b.centre.x - a.centre.x, b.centre.z - a.centre.z);
                let periodic = moved - (moved / p.area).round() * p.area;
                assert!(
                    (periodic - wind * 7.5).length() < 1e-3,
                    "cloud {:?} moved {moved} for {}",
                    a.id,
                    wind * 7.5
                );
                wrapped += usize::from((moved - periodic).length() > 1.0);
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
        assert!(wrapped > 0, "no cloud crossed the wrap in the test");
    }

    /// Over an hour, each cloud's size and density change by little from second to second,
    /// and the share of the sky under cloud stays near the coverage.
    #[test]
    fn clouds_form_and_fade_smoothly_and_keep_the_coverage() {
        for coverage in [0.1, 0.3, 0.6, 0.9] {
            let p = FieldParams {
                coverage,
                ..params()
            };
            let field = Field::new(&p).expect("valid");
            // Each cloud's density and size (its half extent times its growth) by id.
            let by_id = |clouds: &[FieldCloud]| {
                clouds
                    .iter()
                    .map(|c| (c.id, (c.density, c.half_extent * c.growth)))
                    .collect::<std::collections::HashMap<_, _>>()
            };
            let mut previous = by_id(&field.clouds_at(0.0, Vec3::ZERO));
            let mut shares = Vec::new();
            let (mut born, mut gone) = (0, 0);
            for second in 1..=3600 {
                let now = by_id(&field.clouds_at(second as f32, Vec3::ZERO));
                // Across the step both ways: a cloud born this second starts from nothing, one
                // gone since the last had faded to nothing.
                for id in now.keys().chain(previous.keys()) {
                    let nothing = (0.0, Vec3::ZERO);
                    let (before, before_size) = previous.get(id).copied().unwrap_or(nothing);
                    let (after, after_size) = now.get(id).copied().unwrap_or(nothing);
                    born += usize::from(!previous.contains_key(id));
                    gone += usize::from(!now.contains_key(id));
                    let change = (after - before).abs();
                    assert!(
                        change < 0.02,
                        "cloud {id:?} changed by {change} ({before} to {after})"
                    );
                    if before > 0.0 && after > 0.0 {
                        let grown = (after_size - before_size).abs().max_element();
                        let size = before_size.max_element().max(1e-6);
                        assert!(
                            grown < 0.02 * size,
                            "cloud {id:?} changed size by {grown} of {size}"
                        );
                    }
                }
                if second % 600 == 0 {
                    shares.push(covered_share(
                        &p,
                        &field.clouds_at(second as f32, Vec3::ZERO),
                    ));
                }
                previous = now;
            }
            assert!(
                born > 0 && gone > 0,
                "coverage {coverage}: {born} born, {gone} gone in an hour"
            );
            let mean = shares.iter().sum::<f32>() / shares.len() as f32;
            // Measured: 0.104, 0.308, 0.610 and 0.905 for 0.1, 0.3, 0.6 and 0.9 (at most 4% off);
            // the bound 10% of the coverage.
            assert!(
                (mean - coverage).abs() < 0.1 * coverage,
                "coverage {coverage}: the sky was {mean:.3} under cloud ({shares:.3?})"
            );
        }
    }

    /// The share of the field's ground under at least one cloud's footprint (its ellipse
    /// scaled by its density), on a 100x100 grid.
    fn covered_share(p: &FieldParams, clouds: &[FieldCloud]) -> f32 {
        covered_share_within(p, clouds, |_, _| true)
    }

    /// The share of the ground at (x, z) where `within` holds under at least one cloud's
    /// footprint, on a 100x100 grid over the field.
    fn covered_share_within(
        p: &FieldParams,
        clouds: &[FieldCloud],
        within: impl Fn(f32, f32) -> bool,
    ) -> f32 {
        let n = 100;
        let (mut covered, mut counted) = (0, 0);
        for i in 0..n {
            for j in 0..n {
                let x = (i as f32 + 0.5) / n as f32 * p.area - 0.5 * p.area;
                let z = (j as f32 + 0.5) / n as f32 * p.area - 0.5 * p.area;
                if !within(x, z) {
                    continue;
                }
                counted += 1;
                let under = clouds.iter().any(|c| {
                    let mut d = Vec2::new(x - c.centre.x, z - c.centre.z);
                    d -= (d / p.area).round() * p.area;
                    let r = Vec2::new(c.half_extent.x, c.half_extent.z) * c.density.sqrt();
                    r.min_element() > 0.0 && (d / r).length_squared() <= 1.0
                });
                covered += usize::from(under);
            }
        }
        covered as f32 / counted.max(1) as f32
    }

    /// A painted weather map (a front): the west half's coverage 0.1 and its clouds
    /// stratocumulus, the east half's 0.8 and towering cumulus; the south half's clouds twice
    /// as tall as their kind. Over an hour with no wind each half's share under cloud is its
    /// map's, and every cloud away from the halves' borders is of its half's kind and height;
    /// with a wind, the same holds of the map moved by the wind.
    #[test]
    fn a_weather_map_sets_the_coverage_kind_and_height_where_it_says() {
        let side = 64;
        let values: Vec<f32> = (0..side * side)
            .flat_map(|i| {
                let (x, y) = (i % side, i / side);
                let east = x >= side / 2;
                let south = y >= side / 2;
                [
                    if east { 0.8 } else { 0.1 },
                    if east { 1.0 } else { 0.0 },
                    if south { 1.0 } else { 0.5 },
                ]
            })
            .collect();
        let map = WeatherMap::new("the front", (side, side), 3, &values).expect("allowed");
        for wind in [[0.0, 0.0], [0.5, 0.2]] {
            let p = FieldParams {
                wind,
                weather: WeatherParams {
                    map: Some(std::sync::Arc::new(map.clone())),
                    ..WeatherParams::default()
                },
                ..params()
            };
            let field = Field::new(&p).expect("valid");
            let half = 0.5 * p.area;
            let (mut west, mut east) = (Vec::new(), Vec::new());
            let mut checked = 0;
            for minute in (10..=60).step_by(10) {
                let time = minute as f32 * 60.0;
                let clouds = field.clouds_at(time, Vec3::ZERO);
                // Where the map that placed a cloud now at x lies: x less the wind's travel.
                let placed = |x: f32, z: f32| {
                    let wrap = |v: f32| (v + half).rem_euclid(p.area) - half;
                    (wrap(x - wind[0] * time), wrap(z - wind[1] * time))
                };
                // Away from the borders of the map's halves (at 0 and ±half on each axis).
                let inside = |v: f32| (0.1 * half..0.9 * half).contains(&v.abs());
                for c in &clouds {
                    let (x, z) = placed(c.centre.x, c.centre.z);
                    if !(inside(x) && inside(z)) {
                        continue;
                    }
                    let want = if x > 0.0 {
                        CloudType::Towering
                    } else {
                        CloudType::Stratocumulus
                    };
                    assert_eq!(c.kind, want, "a cloud placed at ({x}, {z})");
                    let tall = c.half_extent.y
                        / c.half_extent.x
                        / (want.half_extent().y / want.half_extent().x);
                    let height = if z > 0.0 { 2.0 } else { 1.0 };
                    assert!((tall - height).abs() < 1e-3, "placed at ({x}, {z}): {tall}");
                    checked += 1;
                }
                west.push(covered_share_within(&p, &clouds, |x, z| {
                    let (x, _) = placed(x, z);
                    x < 0.0 && inside(x)
                }));
                east.push(covered_share_within(&p, &clouds, |x, z| {
                    let (x, _) = placed(x, z);
                    x > 0.0 && inside(x)
                }));
            }
            assert!(checked > 100, "only {checked} clouds checked");
            let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
            let (west, east) = (mean(&west), mean(&east));
            eprintln!("wind {wind:?}: west {west:.3}, east {east:.3}");
            assert!((west - 0.1).abs() < 0.03, "wind {wind:?}: the west {west}");
            assert!((east - 0.8).abs() < 0.08, "wind {wind:?}: the east {east}");
        }
    }

    #[test]
    fn a_clear_sky_has_no_clouds_and_bad_values_are_refused() {
        let clear = Field::new(&FieldParams {
            coverage: 0.0,
            ..params()
        })
        .expect("valid");
        assert!(clear.clouds_at(100.0, Vec3::ZERO).is_empty());
        for (bad, key) in [
            (
                FieldParams {
                    coverage: 1.5,
                    ..params()
                },
                "field.coverage",
            ),
            (
                FieldParams {
                    coverage: f32::NAN,
                    ..params()
                },
                "field.coverage",
            ),
            (
                FieldParams {
                    mix: [0.0; 3],
                    ..params()
                },
                "field.mix",
            ),
            (
                FieldParams {
                    area: 10_000.0,
                    cell: 30.0,
                    ..params()
                },
                "field.cell",
            ),
            (
                FieldParams {
                    max_visible: 0,
                    ..params()
                },
                "field.max_visible",
            ),
            (
                FieldParams {
                    placed: vec![PlacedCloud {
                        half_extent: [30.0, 1.0, 1.0],
                        ..PlacedCloud::default()
                    }],
                    ..params()
                },
                "field.placed[0].half_extent[0]",
            ),
        ] {
            let message = Field::new(&bad).expect_err("refused").to_string();
            assert!(message.contains(key), "{message}");
        }
    }

    #[test]
    fn billboards_fill_the_cloud_and_swell_with_it() {
        let field = Field::new(&params()).expect("valid");
        let cloud = field.clouds_at(500.0, Vec3::ZERO)[0];
        let spheres = billboards(&cloud, 64);
        assert_eq!(spheres.len(), 64);
        for s in &spheres {
            let d = (s.center - cloud.centre) / cloud.half_extent;
            assert!(d.x.abs().max(d.z.abs()) <= 0.75 + 1e-4, "{d}");
            assert!((-1.0 - 1e-4..=0.75 + 1e-4).contains(&d.y), "{d}");
            assert!(s.radius > 0.0);
        }
        let young = FieldCloud {
            growth: 0.3,
            ..cloud
        };
        let grown = FieldCloud {
            growth: 1.0,
            ..cloud
        };
        let size = |c: &FieldCloud| billboards(c, 64).iter().map(|s| s.radius).sum::<f32>();
        assert!((size(&grown) / size(&young) - 1.0 / 0.3).abs() < 1e-3);
    }
}
