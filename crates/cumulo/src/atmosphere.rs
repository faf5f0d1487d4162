//! The atmosphere (`[atmosphere]`): a planet's air of Rayleigh and Mie scattering and ozone
//! absorption over a spherical ground, after S. Hillaire, *A Scalable and Production Ready Sky
//! and Atmosphere Rendering Technique* (EGSR 2020), itself after Bruneton and Neyret (2008).
//! The sky per pixel comes from look-up tables the GPU builds (`passes/atmosphere.rs`) only when
//! the air, the sun or the eye's altitude changes; this module holds the settings, the values
//! the passes read, and the CPU's own integrals of the transmittance, which give the sun its
//! colour through the air.
//!
//! Units: kilometres inside the atmosphere (`meters_per_unit` maps world units onto them, the
//! planet's surface at `ground_height` world units of y); radiances in physical lighting's,
//! where the overhead sun at the ground gives the irradiance [`crate::daylight::NOON_SUN`].

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::daylight::{NIGHT_SKY, NOON_SUN};
use crate::error::SettingsError;
use crate::settings::{count_in, in_range, vec3_in};

/// `[atmosphere]`: the air the sky is drawn from. The defaults are Earth's, as Hillaire (2020)
/// tabulates them (the coefficients per kilometre at 680, 550 and 440 nm).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AtmosphereSettings {
    /// Draw the sky from the atmosphere, per pixel (else the sky is `sky.color`, or physical
    /// lighting's `sky_top`/`sky_bottom` gradient).
    pub enabled: bool,
    /// The planet's radius, km, in [100, 100000] (Earth 6360).
    pub planet_radius_km: f32,
    /// The atmosphere's thickness above the ground, km, in [1, 1000] (Earth 100).
    pub thickness_km: f32,
    /// Rayleigh scattering at sea level, per km, each in [0, 1] (Earth 0.005802, 0.013558,
    /// 0.0331).
    pub rayleigh_scattering: [f32; 3],
    /// The height over which the Rayleigh density falls by e, km, in [0.1, 100] (Earth 8).
    pub rayleigh_scale_height_km: f32,
    /// Mie (aerosol) scattering at sea level, per km, in [0, 1] (0.003996).
    pub mie_scattering: f32,
    /// Mie absorption at sea level, per km, in [0, 1] (0.000444: a single-scattering albedo of
    /// 0.9).
    pub mie_absorption: f32,
    /// The height over which the Mie density falls by e, km, in [0.1, 100] (1.2).
    pub mie_scale_height_km: f32,
    /// The aerosols' Henyey–Greenstein asymmetry, in [0, 0.99] (0.8: forward).
    pub mie_asymmetry: f32,
    /// Ozone absorption at its densest, per km, each in [0, 1] (0.00065, 0.001881, 0.000085).
    pub ozone_absorption: [f32; 3],
    /// The height of the ozone layer's densest point, km, in [0, 1000] (25).
    pub ozone_center_km: f32,
    /// The ozone layer's width (its density falls linearly to 0 at half of it either side),
    /// km, in [0.1, 1000] (30).
    pub ozone_width_km: f32,
    /// The ground's albedo, each in [0, 1] (0.3).
    pub ground_albedo: [f32; 3],
    /// Metres per world unit, in [0.001, 100000] (the sky presets' 100).
    pub meters_per_unit: f32,
    /// The world's y of the planet's surface, world units, in [-100000, 100000].
    pub ground_height: f32,
    /// The sun's limb darkening: its disc's rim is `1 - limb_darkening` as bright as its
    /// centre, in [0, 1] (0.6, the Sun's in the visible).
    pub limb_darkening: f32,
    /// Physical lighting's clouds seen through the air between the eye and them (dimmed, and
    /// the air's light added).
    pub aerial_perspective: bool,
    /// Light shafts: the sunlight the clouds' shadows (the shadow map, `shadows.enabled`) take
    /// from the air along each view ray, taken from the sky behind them, from the aerial
    /// perspective of the clouds and of the host's world (which then end at its depth).
    pub light_shafts: bool,
    /// The light shafts' resolution: target pixels per column of the aerial perspective volume
    /// they are built in, across and down, a whole number in [2, 64] (8: 160x90 columns at
    /// 1280x720; never fewer than 32 each way).
    pub shaft_pixels: u32,
}

impl Default for AtmosphereSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            planet_radius_km: 6360.0,
            thickness_km: 100.0,
            rayleigh_scattering: [0.005802, 0.013558, 0.0331],
            rayleigh_scale_height_km: 8.0,
            mie_scattering: 0.003996,
            mie_absorption: 0.000444,
            mie_scale_height_km: 1.2,
            mie_asymmetry: 0.8,
            ozone_absorption: [0.00065, 0.001881, 0.000085],
            ozone_center_km: 25.0,
            ozone_width_km: 30.0,
            ground_albedo: [0.3; 3],
            meters_per_unit: 100.0,
            ground_height: 0.0,
            limb_darkening: 0.6,
            aerial_perspective: true,
            light_shafts: true,
            shaft_pixels: 8,
        }
    }
}

impl AtmosphereSettings {
    /// Refuses a value out of its range, naming its key.
    pub fn validate(&self) -> Result<(), SettingsError> {
        in_range(
            "atmosphere.planet_radius_km",
            self.planet_radius_km,
            100.0,
            100_000.0,
        )?;
        in_range("atmosphere.thickness_km", self.thickness_km, 1.0, 1000.0)?;
        vec3_in(
            "atmosphere.rayleigh_scattering",
            self.rayleigh_scattering,
            0.0,
            1.0,
        )?;
        in_range(
            "atmosphere.rayleigh_scale_height_km",
            self.rayleigh_scale_height_km,
            0.1,
            100.0,
        )?;
        in_range("atmosphere.mie_scattering", self.mie_scattering, 0.0, 1.0)?;
        in_range("atmosphere.mie_absorption", self.mie_absorption, 0.0, 1.0)?;
        in_range(
            "atmosphere.mie_scale_height_km",
            self.mie_scale_height_km,
            0.1,
            100.0,
        )?;
        in_range("atmosphere.mie_asymmetry", self.mie_asymmetry, 0.0, 0.99)?;
        vec3_in(
            "atmosphere.ozone_absorption",
            self.ozone_absorption,
            0.0,
            1.0,
        )?;
        in_range(
            "atmosphere.ozone_center_km",
            self.ozone_center_km,
            0.0,
            1000.0,
        )?;
        in_range(
            "atmosphere.ozone_width_km",
            self.ozone_width_km,
            0.1,
            1000.0,
        )?;
        vec3_in("atmosphere.ground_albedo", self.ground_albedo, 0.0, 1.0)?;
        in_range(
            "atmosphere.meters_per_unit",
            self.meters_per_unit,
            0.001,
            100_000.0,
        )?;
        in_range(
            "atmosphere.ground_height",
            self.ground_height,
            -100_000.0,
            100_000.0,
        )?;
        in_range("atmosphere.limb_darkening", self.limb_darkening, 0.0, 1.0)?;
        count_in("atmosphere.shaft_pixels", self.shaft_pixels, 2, 64)?;
        Ok(())
    }

    /// The radius of the atmosphere's top, km.
    pub fn top_radius_km(&self) -> f32 {
        self.planet_radius_km + self.thickness_km
    }

    /// The altitude above the ground, km, of a world point at height `y` (at least 1 m: an eye
    /// below the ground sees the sky from it).
    pub fn altitude_km(&self, y: f32) -> f32 {
        ((y - self.ground_height) * self.meters_per_unit * 1e-3).max(1e-3)
    }

    /// Extinction per km at `altitude` km, per channel: Rayleigh, Mie's scattering and
    /// absorption, and ozone.
    pub fn extinction(&self, altitude: f32) -> Vec3 {
        let rayleigh = (-altitude / self.rayleigh_scale_height_km).exp();
        let mie = (-altitude / self.mie_scale_height_km).exp();
        let ozone =
            (1.0 - (altitude - self.ozone_center_km).abs() / (0.5 * self.ozone_width_km)).max(0.0);
        Vec3::from(self.rayleigh_scattering) * rayleigh
            + Vec3::splat(self.mie_scattering + self.mie_absorption) * mie
            + Vec3::from(self.ozone_absorption) * ozone
    }

    /// The transmittance from a point at `altitude` km toward the direction whose cosine with
    /// the local up is `mu`, to the atmosphere's top; 0 where the ray meets the ground. The
    /// optical depth is integrated by the midpoint rule over 256 steps.
    pub fn transmittance(&self, altitude: f32, mu: f32) -> Vec3 {
        let (ground, top) = (self.planet_radius_km, self.top_radius_km());
        let r = ground + altitude.max(0.0);
        let mu = mu.clamp(-1.0, 1.0);
        // The ray meets the ground where it points below the horizon of the ground sphere.
        let below = r * r * (mu * mu - 1.0) + ground * ground;
        if mu < 0.0 && below >= 0.0 {
            return Vec3::ZERO;
        }
        let discriminant = (r * r * (mu * mu - 1.0) + top * top).max(0.0);
        let length = (-r * mu + discriminant.sqrt()).max(0.0);
        const STEPS: usize = 256;
        let dt = length / STEPS as f32;
        let depth: Vec3 = (0..STEPS)
            .map(|i| {
                let t = (i as f32 + 0.5) * dt;
                let height = (r * r + t * t + 2.0 * r * mu * t).sqrt() - ground;
                self.extinction(height) * dt
            })
            .sum();
        (-depth).exp()
    }

    /// The sun's irradiance above the air, per channel: white-balanced, so that the sun
    /// straight overhead gives [`NOON_SUN`] in every channel at the ground (as a camera set to
    /// daylight sees it).
    pub fn sun_above_air(&self) -> Vec3 {
        Vec3::splat(NOON_SUN) / self.transmittance(0.0, 1.0).max(Vec3::splat(1e-6))
    }
}

/// The WGSL a host includes to see its world through the same air as the clouds:
/// `cumulo_aerial_perspective(volume, sampler, clip_from_world, eye, km_per_unit, world) ->
/// vec4f` (the air's light toward the eye, rgb, and its transmittance, a), reading
/// [`crate::Renderer::aerial_perspective`]'s volume.
pub const AERIAL_WGSL: &str = include_str!("aerial.wgsl");

/// The aerial perspective volume of the last frame (or preparation) and what a host needs to
/// read it with [`AERIAL_WGSL`].
#[derive(Clone, Copy, Debug)]
pub struct AerialPerspective<'a> {
    /// The `rgba16float` 3D texture (`TEXTURE_BINDING`, filterable: sample it linearly).
    pub texture: &'a wgpu::Texture,
    /// Its view.
    pub view: &'a wgpu::TextureView,
    /// The atmosphere's kilometres per world unit (`meters_per_unit / 1000`).
    pub km_per_unit: f32,
}

/// What the atmosphere's passes read (`atmosphere.wgsl`'s `Atmosphere`, same fields, same
/// order).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct AtmosphereUniforms {
    /// Rayleigh scattering per km (rgb), its scale height in km (w).
    pub rayleigh: [f32; 4],
    /// Mie scattering and absorption per km, its scale height in km, its asymmetry.
    pub mie: [f32; 4],
    /// Ozone absorption per km at its densest (rgb), the layer's centre in km (w).
    pub ozone: [f32; 4],
    /// The ground's albedo (rgb), the ozone layer's half width in km (w).
    pub ground_albedo: [f32; 4],
    /// The sun's irradiance above the air (rgb), the limb darkening (w).
    pub sun_above_air: [f32; 4],
    /// The planet's radius and the top's, km; km per world unit; the ground's world y.
    pub radii: [f32; 4],
    /// The eye's altitude, km; 1 where the atmosphere is drawn; the sun disc's angular
    /// radius (radians, 0: no disc); the clouds' altitude, km (where their ambient is seen
    /// from).
    pub eye: [f32; 4],
    /// The unit direction toward the sun (xyz); 1 where the light shafts are drawn (the sky
    /// takes the shadows' loss from the aerial perspective's pass).
    pub sun_direction: [f32; 4],
    /// The night's floor of sky radiance (rgb); 1 where the clouds are seen through the air
    /// (aerial perspective).
    pub night: [f32; 4],
}

impl AtmosphereUniforms {
    /// The values of `settings` for an eye at world height `eye_y` and clouds at `clouds_y`,
    /// the sun toward `sun_direction` (unit) with a disc of `sun_radius` radians (0 for none).
    pub fn new(
        settings: &AtmosphereSettings,
        [eye_y, clouds_y]: [f32; 2],
        sun_direction: Vec3,
        sun_radius: f32,
    ) -> Self {
        let s = settings;
        let rgb = |c: [f32; 3], w: f32| [c[0], c[1], c[2], w];
        Self {
            rayleigh: rgb(s.rayleigh_scattering, s.rayleigh_scale_height_km),
            mie: [
                s.mie_scattering,
                s.mie_absorption,
                s.mie_scale_height_km,
                s.mie_asymmetry,
            ],
            ozone: rgb(s.ozone_absorption, s.ozone_center_km),
            ground_albedo: rgb(s.ground_albedo, 0.5 * s.ozone_width_km),
            sun_above_air: rgb(s.sun_above_air().to_array(), s.limb_darkening),
            radii: [
                s.planet_radius_km,
                s.top_radius_km(),
                s.meters_per_unit * 1e-3,
                s.ground_height,
            ],
            eye: [
                s.altitude_km(eye_y),
                if s.enabled { 1.0 } else { 0.0 },
                sun_radius,
                s.altitude_km(clouds_y),
            ],
            sun_direction: rgb(
                sun_direction.normalize_or(Vec3::Y).to_array(),
                if s.light_shafts { 1.0 } else { 0.0 },
            ),
            night: rgb(NIGHT_SKY, if s.aerial_perspective { 1.0 } else { 0.0 }),
        }
    }

    /// Whether what was built for `self` serves `other` too: the transmittance and multiple
    /// scattering tables depend on the air alone (`.0`); the sky's view on the eye's altitude
    /// and the sun too (`.1`); the clouds' ambient on their altitude and the sun (`.2`).
    pub fn same_tables(&self, other: &Self) -> (bool, bool, bool) {
        let air = self.rayleigh == other.rayleigh
            && self.mie == other.mie
            && self.ozone == other.ozone
            && self.ground_albedo == other.ground_albedo
            && self.sun_above_air == other.sun_above_air
            && self.radii[..2] == other.radii[..2]
            && self.night == other.night;
        let sun = self.sun_direction[..3] == other.sun_direction[..3];
        let view = air && sun && self.eye[0] == other.eye[0];
        let ambient = air && sun && self.eye[3] == other.eye[3];
        (air, view, ambient)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vertical optical depth of each constituent is its sea-level coefficient times its
    /// scale height (an exponential's integral; the top at 100 km cuts e^-12.5 of Rayleigh's),
    /// and the ozone layer's is its peak times half its width: the quadrature against those.
    #[test]
    fn the_zenith_transmittance_is_the_columns_closed_form() {
        let air = AtmosphereSettings::default();
        let column = |c: f32, h: f32| c * h * (1.0 - (-air.thickness_km / h).exp());
        let depth = Vec3::from(air.rayleigh_scattering.map(|c| column(c, 8.0)))
            + Vec3::splat(column(air.mie_scattering + air.mie_absorption, 1.2))
            + Vec3::from(air.ozone_absorption) * 15.0;
        let expected = (-depth).exp();
        let got = air.transmittance(0.0, 1.0);
        for c in 0..3 {
            let error = (got[c] - expected[c]).abs() / expected[c];
            assert!(
                error < 1e-4,
                "channel {c}: {} against {}",
                got[c],
                expected[c]
            );
        }
        // Earth's air transmits 0.94 of the red and 0.76 of the blue straight up.
        assert!(expected.x > 0.92 && expected.z < 0.8, "{expected}");
    }

    /// A ray below the ground's horizon meets the ground; one just above it passes.
    #[test]
    fn a_ray_into_the_ground_transmits_nothing() {
        let air = AtmosphereSettings::default();
        assert_eq!(air.transmittance(1.0, -0.5), Vec3::ZERO);
        // From 1 km the ground's horizon lies 1.01° below the level.
        assert_eq!(
            air.transmittance(1.0, (-1.1f32).to_radians().sin()),
            Vec3::ZERO
        );
        assert!(air.transmittance(1.0, (-0.9f32).to_radians().sin()).x > 0.0);
    }

    /// White balance: the overhead sun at the ground is `NOON_SUN` in every channel; lower, it
    /// reddens.
    #[test]
    fn the_sun_above_the_air_is_white_at_noon_and_reddens_below() {
        let air = AtmosphereSettings::default();
        let top = air.sun_above_air();
        let noon = top * air.transmittance(0.0, 1.0);
        assert!((noon - Vec3::splat(NOON_SUN)).abs().max_element() < 1e-3);
        let low = top * air.transmittance(0.0, 5f32.to_radians().sin());
        assert!(low.x / low.z > 3.0, "{low}");
    }

    /// Every value out of its range, or not a number, is refused naming its key, through the
    /// settings' own validation too; an unknown key in a settings file by its name.
    #[test]
    fn values_out_of_range_are_refused_by_name() {
        type Change = fn(&mut AtmosphereSettings);
        let cases: [(&str, Change); 20] = [
            ("atmosphere.planet_radius_km", |a| a.planet_radius_km = 10.0),
            ("atmosphere.thickness_km", |a| a.thickness_km = 0.5),
            ("atmosphere.rayleigh_scattering.z", |a| {
                a.rayleigh_scattering[2] = f32::NAN
            }),
            ("atmosphere.rayleigh_scattering.x", |a| {
                a.rayleigh_scattering[0] = -0.1
            }),
            ("atmosphere.rayleigh_scale_height_km", |a| {
                a.rayleigh_scale_height_km = 0.0
            }),
            ("atmosphere.mie_scattering", |a| a.mie_scattering = 2.0),
            ("atmosphere.mie_absorption", |a| a.mie_absorption = -1.0),
            ("atmosphere.mie_scale_height_km", |a| {
                a.mie_scale_height_km = f32::INFINITY
            }),
            ("atmosphere.mie_asymmetry", |a| a.mie_asymmetry = 1.0),
            ("atmosphere.ozone_absorption.y", |a| {
                a.ozone_absorption[1] = 5.0
            }),
            ("atmosphere.ozone_center_km", |a| a.ozone_center_km = -1.0),
            ("atmosphere.ozone_width_km", |a| a.ozone_width_km = 0.0),
            ("atmosphere.ground_albedo.x", |a| a.ground_albedo[0] = 1.5),
            ("atmosphere.meters_per_unit", |a| a.meters_per_unit = 0.0),
            ("atmosphere.meters_per_unit", |a| a.meters_per_unit = 1e9),
            ("atmosphere.ground_height", |a| a.ground_height = 1e6),
            ("atmosphere.limb_darkening", |a| a.limb_darkening = 1.5),
            ("atmosphere.limb_darkening", |a| a.limb_darkening = f32::NAN),
            ("atmosphere.shaft_pixels", |a| a.shaft_pixels = 1),
            ("atmosphere.shaft_pixels", |a| a.shaft_pixels = 65),
        ];
        for (key, change) in cases {
            let mut air = AtmosphereSettings::default();
            change(&mut air);
            let message = air.validate().expect_err(key).to_string();
            assert!(message.contains(key), "{message}");
            let settings = crate::settings::Settings {
                atmosphere: air,
                ..Default::default()
            };
            let message = settings.validate().expect_err(key).to_string();
            assert!(message.contains(key), "{message}");
        }
        AtmosphereSettings::default()
            .validate()
            .expect("Earth's air");
        let error = crate::presets::settings_from_toml(
            "[atmosphere]\nenabled = true\nhaze = 3.0\n",
            "test.toml",
            &mut |_| None,
        )
        .expect_err("an unknown key");
        assert!(error.to_string().contains("haze"), "{error}");
    }
}
