//! Time of day (`[daylight]`): the sun's direction from azimuth and elevation, or from the day
//! of the year, the local solar time and the latitude; the sun's colour through the air; the
//! sky's colour at the zenith and at the horizon; a night floor of moonlight so that no frame is
//! black. [`apply`] writes them into the settings the renderer draws (the sun's position, its
//! disc's colours, the paper's clear colour and light tint, physical lighting's sun irradiance
//! and sky radiances).
//!
//! Models, all analytic, no precomputation:
//! - the sun's declination: Cooper (1969), δ = 23.45° sin(360° (284 + n) / 365); the hour
//!   angle 15° per hour from solar noon;
//! - the direct sun's transmittance: the relative air mass of Kasten and Young (1989), and the
//!   optical depth of Rayleigh scattering (Leckner 1978, τ = 0.008735 λ^-4.08, λ in µm) plus
//!   aerosols by Ångström's law (exponent 1.3, turbidity coefficient β = 0.04608 T - 0.04586 from
//!   the turbidity T, as Preetham et al. 1999 relate them), at 680, 550 and 440 nm;
//! - the sky: Preetham, Shirley and Smits, "A Practical Analytic Model for Daylight" (SIGGRAPH
//!   1999): the zenith's luminance and chromaticity from the sun's zenith angle and the
//!   turbidity, and the Perez distribution for any direction; converted from CIE xyY to linear
//!   sRGB. The model holds for the sun above the horizon; below it the sky of the sun at the
//!   horizon fades with the sun's depth (twilight, about 6° for a tenfold drop) onto the night
//!   floor.
//!
//! World axes: y up, north along -z, east along +x.

use glam::Vec3;

use crate::settings::{DaylightSettings, Settings};

/// The sun's direction (unit, from the ground toward the sun) of an azimuth (degrees clockwise
/// from north) and an elevation (degrees above the horizon).
pub fn direction(azimuth_degrees: f32, elevation_degrees: f32) -> Vec3 {
    let (azimuth, elevation) = (azimuth_degrees.to_radians(), elevation_degrees.to_radians());
    let horizontal = elevation.cos();
    Vec3::new(
        horizontal * azimuth.sin(),
        elevation.sin(),
        -horizontal * azimuth.cos(),
    )
}

/// The sun's azimuth and elevation (degrees) at `latitude_degrees` on day `day_of_year` (1 to
/// 366) at `hour` local solar time (12 is solar noon).
pub fn sun_angles(latitude_degrees: f32, day_of_year: u32, hour: f32) -> (f32, f32) {
    let declination = (23.45f32.to_radians())
        * (std::f32::consts::TAU * (284.0 + day_of_year as f32) / 365.0).sin();
    let latitude = latitude_degrees.to_radians();
    let hour_angle = (15.0 * (hour - 12.0)).to_radians();
    // The sun in east, north, up.
    let east = -declination.cos() * hour_angle.sin();
    let north =
        declination.sin() * latitude.cos() - declination.cos() * latitude.sin() * hour_angle.cos();
    let up =
        declination.sin() * latitude.sin() + declination.cos() * latitude.cos() * hour_angle.cos();
    let elevation = up.clamp(-1.0, 1.0).asin().to_degrees();
    let azimuth = east.atan2(north).to_degrees().rem_euclid(360.0);
    (azimuth, elevation)
}

/// The sun's azimuth and elevation (degrees) that `daylight` asks for.
pub fn angles(daylight: &DaylightSettings) -> (f32, f32) {
    if daylight.from_calendar {
        sun_angles(
            daylight.latitude_degrees,
            daylight.day_of_year,
            daylight.hour,
        )
    } else {
        (daylight.azimuth_degrees, daylight.elevation_degrees)
    }
}

/// Wavelengths (µm) of the red, green and blue channels.
const WAVELENGTHS: [f32; 3] = [0.68, 0.55, 0.44];

/// The relative optical air mass toward a sun at `elevation_degrees` (Kasten and Young 1989);
/// below the horizon, that of the horizon.
pub fn air_mass(elevation_degrees: f32) -> f32 {
    let elevation = elevation_degrees.max(0.0);
    let zenith = 90.0 - elevation;
    1.0 / (zenith.to_radians().cos() + 0.50572 * (96.07995 - zenith).powf(-1.6364))
}

/// The direct sun's transmittance through the air, per channel, at `elevation_degrees` and
/// `turbidity`.
pub fn sun_transmittance(elevation_degrees: f32, turbidity: f32) -> [f32; 3] {
    let mass = air_mass(elevation_degrees);
    let beta = (0.04608 * turbidity - 0.04586).max(0.0);
    WAVELENGTHS.map(|lambda| {
        let rayleigh = 0.008735 * lambda.powf(-4.08);
        let aerosol = beta * lambda.powf(-1.3);
        (-(rayleigh + aerosol) * mass).exp()
    })
}

/// Perez et al.'s distribution coefficients A..E of Preetham et al. for luminance Y and the
/// chromaticities x and y, linear in the turbidity.
fn perez_coefficients(turbidity: f32) -> [[f32; 5]; 3] {
    let t = turbidity;
    [
        [
            0.1787 * t - 1.4630,
            -0.3554 * t + 0.4275,
            -0.0227 * t + 5.3251,
            0.1206 * t - 2.5771,
            -0.0670 * t + 0.3703,
        ],
        [
            -0.0193 * t - 0.2592,
            -0.0665 * t + 0.0008,
            -0.0004 * t + 0.2125,
            -0.0641 * t - 0.8989,
            -0.0033 * t + 0.0452,
        ],
        [
            -0.0167 * t - 0.2608,
            -0.0950 * t + 0.0092,
            -0.0079 * t + 0.2102,
            -0.0441 * t - 1.6537,
            -0.0109 * t + 0.0529,
        ],
    ]
}

fn perez(c: &[f32; 5], theta: f32, gamma: f32) -> f32 {
    (1.0 + c[0] * (c[1] / theta.cos().max(0.01)).exp())
        * (1.0 + c[2] * (c[3] * gamma).exp() + c[4] * gamma.cos().powi(2))
}

/// The sky's colour (linear sRGB, the luminance in kcd/m²) in direction `view` (unit, y up)
/// under a sun in direction `sun` with its elevation at least 0 (Preetham et al. 1999).
fn preetham(view: Vec3, sun: Vec3, turbidity: f32) -> Vec3 {
    let t = turbidity;
    let sun_zenith = sun.y.clamp(0.0, 1.0).acos();
    let chi = (4.0 / 9.0 - t / 120.0) * (std::f32::consts::PI - 2.0 * sun_zenith);
    let zenith_luminance = ((4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192).max(0.0);
    let s = sun_zenith;
    let (s2, s3) = (s * s, s * s * s);
    let zenith_x = t * t * (0.00166 * s3 - 0.00375 * s2 + 0.00209 * s)
        + t * (-0.02903 * s3 + 0.06377 * s2 - 0.03202 * s + 0.00394)
        + (0.11693 * s3 - 0.21196 * s2 + 0.06052 * s + 0.25886);
    let zenith_y = t * t * (0.00275 * s3 - 0.00610 * s2 + 0.00317 * s)
        + t * (-0.04214 * s3 + 0.08970 * s2 - 0.04153 * s + 0.00516)
        + (0.15346 * s3 - 0.26756 * s2 + 0.06670 * s + 0.26688);
    let view = Vec3::new(view.x, view.y.max(0.001), view.z).normalize();
    let theta = view.y.acos();
    let gamma = view.dot(sun).clamp(-1.0, 1.0).acos();
    let [cy, cx, cyy] = perez_coefficients(t);
    let ratio = |c: &[f32; 5]| perez(c, theta, gamma) / perez(c, 0.0, sun_zenith);
    let luminance = zenith_luminance * ratio(&cy);
    let x = zenith_x * ratio(&cx);
    let y = (zenith_y * ratio(&cyy)).max(1e-4);
    // CIE xyY to XYZ to linear sRGB (D65).
    let big_x = x * luminance / y;
    let big_z = (1.0 - x - y) * luminance / y;
    let rgb = Vec3::new(
        3.2406 * big_x - 1.5372 * luminance - 0.4986 * big_z,
        -0.9689 * big_x + 1.8758 * luminance + 0.0415 * big_z,
        0.0557 * big_x - 0.2040 * luminance + 1.0570 * big_z,
    );
    rgb.max(Vec3::ZERO)
}

/// The light of one moment: the sun's direction and its colours, and the sky's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Daylight {
    /// Unit direction toward the sun (may point below the horizon).
    pub sun_direction: Vec3,
    /// The sun's elevation, degrees.
    pub elevation_degrees: f32,
    /// The direct sun's colour, linear, white-balanced: 1 for the sun at the zenith (0 below
    /// the horizon).
    pub sun_color: Vec3,
    /// The sky's radiance straight up, linear, in units where the overhead sun's irradiance is
    /// `NOON_SUN` (physical lighting's).
    pub sky_zenith: Vec3,
    /// The sky's radiance at the horizon, averaged over the azimuth, same units.
    pub sky_horizon: Vec3,
}

/// Physical lighting's sun irradiance for the sun overhead in clean air: the default
/// `physical.sun_irradiance` is about this.
pub const NOON_SUN: f32 = 7.0;
/// The sky's Preetham luminance (kcd/m²) that becomes 1 in physical lighting's units.
const SKY_SCALE: f32 = 1.0 / 20.0;
/// The night's sky radiance (moonlight and airglow, a deep blue), physical units.
pub const NIGHT_SKY: [f32; 3] = [0.004, 0.006, 0.012];
/// How far below the horizon, in degrees, the twilight sky falls by a factor e.
const TWILIGHT_DEGREES: f32 = 2.6;

/// The light of `daylight`'s moment.
pub fn daylight(daylight: &DaylightSettings) -> Daylight {
    let (azimuth, elevation) = angles(daylight);
    let sun_direction = direction(azimuth, elevation);
    let turbidity = daylight.turbidity;
    // The sun's disc fades out as it sets: half of it at the horizon, none at -0.5°. Its
    // colour is white-balanced to the overhead sun's (as a camera set to daylight is): white
    // at the zenith, yellower, orange and red toward the horizon.
    let above = ((elevation + 0.5) / 1.0).clamp(0.0, 1.0);
    let overhead = Vec3::from(sun_transmittance(90.0, turbidity));
    let sun_color = Vec3::from(sun_transmittance(elevation, turbidity)) / overhead * above;
    // The sky of the sun at or above the horizon, dimmed below it.
    let lit = direction(azimuth, elevation.max(0.0));
    let twilight = if elevation < 0.0 {
        (elevation / TWILIGHT_DEGREES).exp()
    } else {
        1.0
    };
    let night = Vec3::from(NIGHT_SKY);
    let sky = |view: Vec3| preetham(view, lit, turbidity) * SKY_SCALE * twilight + night;
    let sky_zenith = sky(Vec3::Y);
    let horizon_elevation = 5f32.to_radians();
    let sky_horizon = (0..8)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 8.0;
            sky(Vec3::new(
                a.sin() * horizon_elevation.cos(),
                horizon_elevation.sin(),
                a.cos() * horizon_elevation.cos(),
            ))
        })
        .sum::<Vec3>()
        / 8.0;
    Daylight {
        sun_direction,
        elevation_degrees: elevation,
        sun_color,
        sky_zenith,
        sky_horizon,
    }
}

/// Luminance of a linear sRGB colour.
fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// The illuminance of a horizontal surface under `light`, in physical lighting's units: the
/// sun's irradiance times the sine of its elevation, plus π times the sky's mean radiance.
pub fn illuminance(light: &Daylight) -> f32 {
    let sun = luminance(light.sun_color) * NOON_SUN * light.elevation_degrees.to_radians().sin();
    let sky = luminance((light.sky_zenith + light.sky_horizon) * 0.5) * std::f32::consts::PI;
    sun.max(0.0) + sky
}

/// The factor the exposure is multiplied by under `light` (`daylight.auto_exposure`), as an
/// eye or a camera adapts: the noon illuminance over this one, to the power 0.5 (a partial
/// adaptation, so that dusk stays darker than day and night darker than dusk), within [0.5, 20].
pub fn exposure_factor(light: &Daylight) -> f32 {
    let noon = daylight(&DaylightSettings {
        enabled: true,
        elevation_degrees: 60.0,
        ..DaylightSettings::default()
    });
    (illuminance(&noon) / illuminance(light).max(1e-6))
        .powf(0.5)
        .clamp(0.5, 20.0)
}

/// `settings` with its sun and sky taken from `[daylight]` where it is enabled: the sun placed
/// `daylight.sun_distance` from the volume's centre toward the sun, its disc's colours, the
/// paper's clear colour (the zenith's sky, exposed and tone-mapped),
/// physical lighting's irradiance, sky radiances and (with `auto_exposure`) exposure.
pub fn apply(settings: &Settings) -> Settings {
    let mut out = settings.clone();
    let day = &settings.daylight;
    if !day.enabled {
        return out;
    }
    let light = light_of(settings);
    let centre = Vec3::from(settings.volume.position);
    let offset = light.sun_direction * day.sun_distance;
    out.sun.position = (centre + offset).to_array();
    let disc = chroma(light.sun_color);
    out.sun.inner_color = disc.to_array();
    out.sun.outer_color = (disc * Vec3::new(1.0, 0.85, 0.5)).to_array();
    out.sun.visible &= light.elevation_degrees > -0.5;
    out.physical.sun_irradiance = (light.sun_color * NOON_SUN).to_array();
    out.physical.sky_top = light.sky_zenith.to_array();
    out.physical.sky_bottom = light.sky_horizon.to_array();
    let factor = if day.auto_exposure {
        exposure_factor(&light)
    } else {
        1.0
    };
    out.physical.exposure = (settings.physical.exposure * factor).min(1000.0);
    // Paper lighting's clear colour: the zenith's sky as a display colour.
    let exposed = light.sky_zenith * out.physical.exposure * 2.0;
    out.sky.color = (exposed / (Vec3::ONE + exposed)).powf(1.0 / 2.2).to_array();
    out
}

/// The light of `settings`' moment ([`daylight`]); with `[atmosphere]` enabled, the sun's
/// colour at the cloud (at the height of the volume's centre) through the atmosphere's air
/// instead of the air-mass model, white-balanced as [`Daylight::sun_color`] is (the sun above
/// the air is [`crate::atmosphere::AtmosphereSettings::sun_above_air`]); 0 where the planet hides
/// the sun.
fn light_of(settings: &Settings) -> Daylight {
    let mut light = daylight(&settings.daylight);
    let air = &settings.atmosphere;
    if air.enabled {
        let altitude = air.altitude_km(settings.volume.position[1]);
        light.sun_color =
            air.sun_above_air() * air.transmittance(altitude, light.sun_direction.y) / NOON_SUN;
    }
    light
}

/// A colour scaled so that its largest channel is 1 (black stays black).
fn chroma(c: Vec3) -> Vec3 {
    let largest = c.max_element();
    if largest <= 1e-9 {
        Vec3::ZERO
    } else {
        (c / largest).min(Vec3::ONE)
    }
}

/// The colour paper lighting's clouds are multiplied by: white without `[daylight]`; with it,
/// the sun's hue (its largest channel 1) while the sun is up, fading below the horizon (from
/// 2° up to 4° down) to the night's: a third of grey half tinted by the sky's hue.
pub fn paper_tint(settings: &Settings) -> [f32; 3] {
    if !settings.daylight.enabled {
        return [1.0; 3];
    }
    let light = light_of(settings);
    let up = ((light.elevation_degrees + 4.0) / 6.0).clamp(0.0, 1.0);
    let up = up * up * (3.0 - 2.0 * up);
    let night = (chroma(light.sky_zenith) + Vec3::ONE) / 6.0;
    (chroma(light.sun_color) * up + night * (1.0 - up)).to_array()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At 45°N on the June solstice the morning sun stands north of east (it rises in the
    /// north-east and crosses due east at about half past seven, solar time): azimuth 75° to
    /// 90° at 7:00, and the afternoon mirrors the morning about the meridian.
    #[test]
    fn the_summer_morning_sun_stands_north_of_east() {
        let (morning, high) = sun_angles(45.0, 172, 7.0);
        assert!((75.0..90.0).contains(&morning), "azimuth {morning} at 7:00");
        assert!((20.0..35.0).contains(&high), "elevation {high} at 7:00");
        let (evening, low) = sun_angles(45.0, 172, 17.0);
        assert!(
            (morning + evening - 360.0).abs() < 0.1,
            "{morning} and {evening}"
        );
        assert!((high - low).abs() < 0.1);
    }

    /// A horizontal surface under a uniform sky of radiance L receives π L (the cosine-weighted
    /// hemisphere), and under the sun E sin(elevation) more: the sun below the horizon leaves
    /// the sky's part alone.
    #[test]
    fn illuminance_is_pi_times_a_uniform_sky_plus_the_sun_on_the_ground() {
        let sky = Vec3::new(0.3, 0.4, 0.6);
        let night = Daylight {
            sun_direction: Vec3::new(0.0, -0.5, 0.866),
            elevation_degrees: -30.0,
            sun_color: Vec3::ZERO,
            sky_zenith: sky,
            sky_horizon: sky,
        };
        let expected = luminance(sky) * std::f32::consts::PI;
        assert!(
            (illuminance(&night) - expected).abs() < 1e-5,
            "{}",
            illuminance(&night)
        );
        let day = Daylight {
            sun_direction: Vec3::new(0.0, 0.5, 0.866),
            elevation_degrees: 30.0,
            sun_color: Vec3::ONE,
            ..night
        };
        let with_sun = expected + NOON_SUN * 0.5;
        assert!(
            (illuminance(&day) - with_sun).abs() < 1e-4,
            "{}",
            illuminance(&day)
        );
    }

    /// The sun's disc under `apply`: its inner colour the sun's chroma, its outer rim the same
    /// dimmed toward orange (red kept, green 0.85, blue 0.5 of it).
    #[test]
    fn the_sun_s_disc_rim_is_its_colour_toward_orange() {
        let mut settings = Settings::default();
        settings.daylight.enabled = true;
        settings.daylight.elevation_degrees = 20.0;
        let out = apply(&settings);
        let (inner, outer) = (out.sun.inner_color, out.sun.outer_color);
        for (channel, factor) in [1.0f32, 0.85, 0.5].into_iter().enumerate() {
            assert!(
                (outer[channel] - inner[channel] * factor).abs() < 1e-5,
                "channel {channel}: rim {outer:?} against the disc {inner:?}"
            );
        }
    }

    #[test]
    fn the_sun_stands_south_at_noon_and_rises_in_the_east() {
        // Latitude 45° north at the equinox (day 80, declination about 0).
        let (azimuth, elevation) = sun_angles(45.0, 80, 12.0);
        assert!((azimuth - 180.0).abs() < 0.5, "{azimuth}");
        assert!((elevation - 45.0).abs() < 1.0, "{elevation}");
        let (morning, low) = sun_angles(45.0, 80, 6.5);
        assert!((60.0..120.0).contains(&morning), "{morning}");
        assert!(low.abs() < 6.0, "{low}");
        let (evening, _) = sun_angles(45.0, 80, 17.5);
        assert!((240.0..300.0).contains(&evening), "{evening}");
        // Midsummer noon at 45°N: 90 - 45 + 23.45.
        let (_, summer) = sun_angles(45.0, 172, 12.0);
        assert!((summer - 68.45).abs() < 0.5, "{summer}");
        // Midnight is below the horizon.
        assert!(sun_angles(45.0, 172, 0.0).1 < 0.0);
        let d = direction(90.0, 0.0);
        assert!((d - Vec3::X).length() < 1e-6, "east is +x: {d}");
        assert!(
            (direction(0.0, 0.0) + Vec3::Z).length() < 1e-6,
            "north is -z"
        );
    }

    /// With the atmosphere, the sun at a cloud comes through its air: white overhead at the
    /// ground, redder toward the horizon, less red for a cloud higher up (less air to cross),
    /// gone where the planet hides it; at 5° up on the ground its red over blue within 5% of
    /// the air-mass model's (Kasten and Young's air mass, Leckner's Rayleigh depth, aerosols of
    /// the same optical depth; measured 1.8% apart): a second, published anchor for the
    /// transmittance.
    #[test]
    fn the_atmosphere_colours_the_sun_at_each_cloud() {
        let mut settings = Settings::default();
        settings.daylight.enabled = true;
        settings.atmosphere.enabled = true;
        let at = |elevation: f32, height: f32| {
            let mut s = settings.clone();
            s.daylight.elevation_degrees = elevation;
            s.volume.position[1] = height;
            Vec3::from(apply(&s).physical.sun_irradiance) / NOON_SUN
        };
        let noon = at(90.0, 0.0);
        assert!((noon - Vec3::ONE).abs().max_element() < 1e-3, "{noon}");
        let low = at(5.0, 0.0);
        let (red_low, red_high) = (low.x / low.z, at(5.0, 30.0).x / at(5.0, 30.0).z);
        assert!(red_low > 2.0 && red_high < red_low, "{red_low} {red_high}");
        // 3 km up the sun is still above the planet's edge at -1.5°; at the ground it is not.
        assert_eq!(at(-1.5, 0.0), Vec3::ZERO);
        assert!(at(-1.5, 30.0).x > 0.0);
        // The air-mass model with aerosols of the atmosphere's optical depth at 550 nm (Mie's
        // 0.004 / km over its 1.2 km: Ångström's beta 0.0024, Preetham's turbidity 1.05).
        let mie = settings.atmosphere.mie_scattering + settings.atmosphere.mie_absorption;
        let beta = mie * settings.atmosphere.mie_scale_height_km * 0.55f32.powf(1.3);
        let turbidity = (beta + 0.04586) / 0.04608;
        let air_mass = Vec3::from(sun_transmittance(5.0, turbidity))
            / Vec3::from(sun_transmittance(90.0, turbidity));
        let kasten = air_mass.x / air_mass.z;
        println!("red/blue at 5°: atmosphere {red_low:.3}, air mass {kasten:.3} (turbidity {turbidity:.3})");
        assert!(
            (red_low / kasten - 1.0).abs() < 0.05,
            "{red_low} against {kasten}"
        );
    }

    #[test]
    fn the_sun_reddens_monotonically_toward_the_horizon() {
        let mut last = f32::MAX;
        let mut last_green = f32::MAX;
        for elevation in (0..=90).rev().step_by(5) {
            let [r, g, b] = sun_transmittance(elevation as f32, 3.0);
            let redness = r / b;
            assert!(
                redness >= last - 1e-6 || last == f32::MAX,
                "red/blue fell at {elevation}°"
            );
            assert!(g <= last_green + 1e-6, "green rose toward the horizon");
            assert!(
                r >= g && g >= b,
                "red, green, blue in that order at {elevation}°"
            );
            last = redness;
            last_green = g;
        }
        let [r, g, b] = sun_transmittance(2.0, 3.0);
        assert!(r > 2.0 * b, "a low sun is red: {r} {g} {b}");
    }

    #[test]
    fn the_noon_sky_is_blue_and_brighter_than_the_night() {
        let mut day = DaylightSettings {
            enabled: true,
            elevation_degrees: 60.0,
            ..DaylightSettings::default()
        };
        let noon = daylight(&day);
        assert!(
            noon.sky_zenith.z > noon.sky_zenith.x,
            "{:?}",
            noon.sky_zenith
        );
        assert!(noon.sky_zenith.max_element() > 0.05);
        day.elevation_degrees = -30.0;
        let night = daylight(&day);
        assert_eq!(night.sun_color, Vec3::ZERO);
        assert!(
            night.sky_zenith.min_element() > 0.0,
            "the night is not black"
        );
        assert!(night.sky_zenith.max_element() < noon.sky_zenith.max_element() / 10.0);
        // Adapted, the night is still darker than the day, but shown.
        assert!(exposure_factor(&night) > 5.0 && exposure_factor(&noon) < 1.01);
        assert!(
            illuminance(&night) * exposure_factor(&night)
                < illuminance(&noon) * exposure_factor(&noon)
        );
    }

    /// Preetham's sky has the shape measured skies have (Perez et al. 1993): brightest around
    /// the sun, darkest about 90° from it, brighter toward the horizon than at the zenith under
    /// a high sun in clear air, and its zenith brighter the higher the sun; hazier air is
    /// whiter (its blue over red falls).
    #[test]
    fn the_sky_is_brightest_by_the_sun_and_darkest_away_from_it() {
        for turbidity in [2.0f32, 3.0, 6.0] {
            let sun = direction(180.0, 40.0);
            let at = |azimuth: f32, elevation: f32| {
                luminance(preetham(direction(azimuth, elevation), sun, turbidity))
            };
            let near_sun = at(180.0, 45.0);
            let away = at(0.0, 50.0);
            let opposite_low = at(0.0, 20.0);
            assert!(
                near_sun > 2.0 * away && near_sun > 2.0 * opposite_low,
                "T {turbidity}: by the sun {near_sun}, 90° away {away}, opposite {opposite_low}"
            );
            let (horizon, zenith) = (at(90.0, 3.0), at(0.0, 90.0));
            if turbidity <= 3.0 {
                assert!(
                    horizon > zenith,
                    "T {turbidity}: horizon {horizon}, zenith {zenith}"
                );
            }
        }
        let mut last = 0.0;
        for elevation in [5.0f32, 15.0, 30.0, 50.0, 70.0] {
            let zenith = luminance(preetham(Vec3::Y, direction(180.0, elevation), 3.0));
            assert!(
                zenith > last,
                "the zenith darkened as the sun rose to {elevation}°"
            );
            last = zenith;
        }
        let blueness = |t: f32| {
            let c = preetham(direction(0.0, 60.0), direction(180.0, 40.0), t);
            c.z / c.x
        };
        assert!(blueness(2.0) > blueness(4.0) && blueness(4.0) > blueness(8.0));
    }

    /// `apply` puts the sun `sun_distance` from the volume's centre toward the sun, gives
    /// physical lighting the sun's colour at `NOON_SUN` and the sky's two radiances, scales the
    /// exposure by the adaptation only with `auto_exposure`, and leaves everything alone off.
    #[test]
    fn apply_places_the_sun_and_hands_on_the_light() {
        let mut settings = Settings::default();
        settings.volume.position = [10.0, -5.0, 3.0];
        settings.physical.exposure = 1.5;
        assert_eq!(apply(&settings), settings, "off: unchanged");
        settings.daylight = DaylightSettings {
            enabled: true,
            azimuth_degrees: 120.0,
            elevation_degrees: 25.0,
            sun_distance: 400.0,
            auto_exposure: false,
            ..DaylightSettings::default()
        };
        let light = daylight(&settings.daylight);
        let out = apply(&settings);
        let offset = Vec3::from(out.sun.position) - Vec3::from(settings.volume.position);
        assert!((offset.length() - 400.0).abs() < 1e-2, "{offset}");
        assert!(offset.normalize().abs_diff_eq(light.sun_direction, 1e-5));
        let irradiance = Vec3::from(out.physical.sun_irradiance);
        assert!(irradiance.abs_diff_eq(light.sun_color * NOON_SUN, 1e-5));
        assert_eq!(Vec3::from(out.physical.sky_top), light.sky_zenith);
        assert_eq!(Vec3::from(out.physical.sky_bottom), light.sky_horizon);
        assert_eq!(
            out.physical.exposure, 1.5,
            "no adaptation without auto_exposure"
        );
        assert_eq!(Vec3::from(out.sun.inner_color).max_element(), 1.0);
        settings.daylight.auto_exposure = true;
        let adapted = apply(&settings);
        let factor = exposure_factor(&light);
        assert!((adapted.physical.exposure - 1.5 * factor).abs() < 1e-4 * factor);
        // The paper's clear colour: the zenith, exposed and tone-mapped (x / (1 + x), then
        // display gamma 2.2), in (0, 1).
        let color = Vec3::from(adapted.sky.color);
        let exposed = light.sky_zenith * adapted.physical.exposure * 2.0;
        let tone_mapped = (exposed / (Vec3::ONE + exposed)).powf(1.0 / 2.2);
        assert!(
            color.abs_diff_eq(tone_mapped, 1e-5),
            "{color} vs {tone_mapped}"
        );
        assert!(
            color.min_element() > 0.0 && color.max_element() < 1.0,
            "{color}"
        );
        assert!(color.z > color.x, "a blue clear colour by day: {color}");
        // The sun below the horizon hides its disc.
        settings.daylight.elevation_degrees = -5.0;
        settings.sun.visible = true;
        assert!(!apply(&settings).sun.visible);
    }

    /// Paper lighting's tint: white without `[daylight]`; the sun's hue by day (largest channel
    /// 1); the night's grey by night; in between during the twilight.
    #[test]
    fn the_paper_tint_follows_the_sun_into_the_night() {
        let mut settings = Settings::default();
        assert_eq!(paper_tint(&settings), [1.0; 3]);
        settings.daylight.enabled = true;
        let tint_at = |settings: &mut Settings, elevation: f32| {
            settings.daylight.elevation_degrees = elevation;
            Vec3::from(paper_tint(settings))
        };
        let day = tint_at(&mut settings, 40.0);
        let sun = daylight(&settings.daylight).sun_color;
        assert!(
            day.abs_diff_eq(sun / sun.max_element(), 1e-5),
            "{day} {sun}"
        );
        let night = tint_at(&mut settings, -10.0);
        let sky = daylight(&settings.daylight).sky_zenith;
        let expected = (sky / sky.max_element() + Vec3::ONE) / 6.0;
        assert!(night.abs_diff_eq(expected, 1e-5), "{night} {expected}");
        let dusk = tint_at(&mut settings, 1.0);
        assert!(
            dusk.max_element() < day.max_element() && dusk.max_element() > night.max_element(),
            "{dusk}"
        );
    }

    /// The light at a few moments, pinned as computed on 2026-12-20 (to 1e-4 relative). These
    /// values come from the code itself: they prove nothing about the model (the tests above
    /// and the renders' checks do), they catch any change to its numbers.
    #[test]
    fn the_light_of_a_few_moments_is_as_pinned() {
        for (elevation, turbidity, pinned) in PINNED {
            let light = daylight(&DaylightSettings {
                enabled: true,
                elevation_degrees: elevation,
                azimuth_degrees: 150.0,
                turbidity,
                ..DaylightSettings::default()
            });
            let got = [light.sun_color, light.sky_zenith, light.sky_horizon];
            for (what, (g, p)) in ["sun", "zenith", "horizon"]
                .iter()
                .zip(got.iter().zip(pinned))
            {
                let p = Vec3::from(p);
                assert!(
                    (*g - p).abs().max_element() <= 1e-4 * p.max_element().max(1e-3),
                    "{elevation}°, T {turbidity}: {what} {g:?}, pinned {p:?}"
                );
            }
        }
    }

    /// (elevation, turbidity, [sun colour, zenith, horizon]).
    const PINNED: [(f32, f32, [[f32; 3]; 3]); 6] = [
        (
            60.0,
            2.5,
            [
                [0.976_127_4, 0.962_019_9, 0.932_860_8],
                [0.285_743_6, 0.418_151_7, 0.773_696_7],
                [0.506_179_7, 0.527_130_2, 0.632_917_4],
            ],
        ),
        (
            60.0,
            6.0,
            [
                [0.936_840_7, 0.911_332_1, 0.867_757_2],
                [0.798_145_1, 1.132_887_7, 1.793_079_3],
                [0.621_702_7, 0.561_812_4, 0.538_880_4],
            ],
        ),
        (
            20.0,
            3.0,
            [
                [0.690_386_9, 0.563_769, 0.373_456_2],
                [0.130_023_6, 0.207_297, 0.370_604_8],
                [0.554_986_6, 0.462_668_8, 0.391_282_7],
            ],
        ),
        (
            5.0,
            3.0,
            [
                [0.163_421_1, 0.060_689_01, 0.008_102_867],
                [0.090_268_76, 0.124_333, 0.177_374_6],
                [0.432_458_6, 0.330_953_3, 0.166_881_8],
            ],
        ),
        (
            0.5,
            4.0,
            [
                [0.000_270_2, 5.131_243e-6, 2.592_515e-9],
                [0.070_114_19, 0.090_409_91, 0.115_315_97],
                [0.238_694, 0.165_394_5, 0.068_532_005],
            ],
        ),
        (
            -3.0,
            3.0,
            [
                [0.0, 0.0, 0.0],
                [0.026_456_557, 0.034_830_58, 0.047_521_025],
                [0.113_507_47, 0.086_842_33, 0.040_058_434],
            ],
        ),
    ];
}
