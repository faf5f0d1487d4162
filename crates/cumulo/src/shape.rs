//! A cloud's shape beyond its billboards (`[shape]`): the flat base where it condenses, and how
//! the erosion changes from the base to the top. A sky's clouds get these from their kind
//! ([`KindShape`], `field.rs`); a single cloud from its settings (docs/SKY.md, "Shapes by
//! kind").
//!
//! Real cumulus condense at one height (the lifting condensation level): their bases are flat
//! and smooth, darker, and their tops and sides rounded and torn by turbulence. So below
//! `base` a cloud has no density at all (cut, not faded: both lightings), and the erosion of
//! physical lighting's extinction grid (`physical.erosion`, `physical.detail`) grows from
//! `base_erosion` of its strength at the base to all of it at the top.

use serde::{Deserialize, Serialize};

use crate::error::SettingsError;
use crate::settings::in_range;

/// `[shape]`: where a cloud's flat base lies, and how its erosion grows toward its top.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShapeSettings {
    /// Height of the flat base above the floor of the volume's box, as a share of the box's
    /// height, in [0, 0.9]: nothing of the cloud is drawn below it (its billboards' lower
    /// parts are cut off there). 0 cuts nothing: paper lighting's billboards keep what lies
    /// below the box, physical lighting's grid ends at the box.
    pub base: f32,
    /// Physical lighting: the erosion at the base as a share of the erosion at the top of the
    /// box, in [0, 1], growing linearly with height between: 1 erodes evenly; lower keeps the
    /// base full and smooth while the top and sides are torn.
    pub base_erosion: f32,
    /// Physical lighting: how far the body's outline is pushed in and out at the largest scale,
    /// as a share of `fractal_scale`, in [0, 1] (0: the outline the billboards give). Octaves
    /// of the noise's gradients displace the point the body is read at, from `fractal_scale`
    /// down to the extinction grid's spacing, each half the wavelength of the one before and
    /// `fractal_persistence` of its strength, so the outline is rough at every scale the grid
    /// resolves, as real clouds' are (docs/SKY.md).
    pub fractal: f32,
    /// The largest wavelength of the outline's roughness, world units, in [0.1, 1000].
    pub fractal_scale: f32,
    /// Each octave's strength as a share of the one before (twice its wavelength), in
    /// [0.3, 0.9]: higher is rougher at small scales (a more fractal outline).
    pub fractal_persistence: f32,
}

impl Default for ShapeSettings {
    fn default() -> Self {
        Self {
            base: 0.0,
            base_erosion: 1.0,
            fractal: 0.0,
            fractal_scale: 4.0,
            fractal_persistence: 0.65,
        }
    }
}

impl ShapeSettings {
    /// Refuses values out of range, naming the value and what is allowed.
    pub fn validate(&self) -> Result<(), SettingsError> {
        in_range("shape.base", self.base, 0.0, 0.9)?;
        in_range("shape.base_erosion", self.base_erosion, 0.0, 1.0)?;
        in_range("shape.fractal", self.fractal, 0.0, 1.0)?;
        in_range("shape.fractal_scale", self.fractal_scale, 0.1, 1000.0)?;
        in_range(
            "shape.fractal_persistence",
            self.fractal_persistence,
            0.3,
            0.9,
        )?;
        Ok(())
    }

    /// The base's height in the world and how the erosion grows, for a cloud whose box spans
    /// `floor` to `top` in y, as the shaders read them (`Frame::shape`): the height below
    /// which nothing is drawn ([`NO_CUT`] where `base` is 0, so billboards reaching out of the
    /// box keep their lower parts), the base's height, 1 / (top − base), and `base_erosion`.
    pub fn uniform(&self, floor: f32, top: f32) -> [f32; 4] {
        let base = floor + self.base * (top - floor);
        [
            if self.base > 0.0 { base } else { NO_CUT },
            base,
            1.0 / (top - base).max(1e-6),
            self.base_erosion,
        ]
    }

    /// The outline's roughness as the density pass reads it (`Frame::shape_fractal`): the
    /// largest octave's displacement in world units, its wavelength, the persistence, and the
    /// finest wavelength drawn (`spacing`, the extinction grid's).
    pub fn fractal_uniform(&self, spacing: f32) -> [f32; 4] {
        [
            self.fractal * self.fractal_scale,
            self.fractal_scale,
            self.fractal_persistence,
            spacing,
        ]
    }
}

/// The cut's height where a cloud has no flat base.
pub const NO_CUT: f32 = -3.0e38;

/// How a kind of cloud is built from billboards: its outline from the base up, and the size of
/// its billboards. Heights `h` run from 0 at the base to 1 at the top; widths are shares of
/// the cloud's half extents.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KindShape {
    /// Up to this height the outline is its full width (the body above the flat base).
    pub shoulder: f32,
    /// The outline's width at the base, as a share of the full width.
    pub base_width: f32,
    /// The radius of a billboard at the core, as a share of the cloud's smallest half extent.
    pub core_radius: f32,
    /// The radius of a billboard at the outline, as a share of the cloud's smallest half
    /// extent: smaller than the core's, they make the rounded turrets of the top and sides.
    pub rim_radius: f32,
    /// Billboards gather in this many clumps (1: one body); between clumps the sheet has gaps.
    pub clumps: u32,
    /// Physical lighting's erosion at the base, as a share of the top's (`shape.base_erosion`).
    pub base_erosion: f32,
}

impl KindShape {
    /// The outline's half width at height `h` in [0, 1], as a share of the full half width:
    /// `base_width` at the base widening to 1 at a tenth of the height, full up to `shoulder`,
    /// then a dome (a quarter ellipse) closing at the top.
    pub fn width_at(&self, h: f32) -> f32 {
        let h = h.clamp(0.0, 1.0);
        if h < 0.1 {
            self.base_width + (1.0 - self.base_width) * h / 0.1
        } else if h <= self.shoulder {
            1.0
        } else {
            let x = (h - self.shoulder) / (1.0 - self.shoulder).max(1e-6);
            (1.0 - x * x).max(0.0).sqrt()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_base_lies_where_its_share_of_the_box_says() {
        let shape = ShapeSettings {
            base: 0.25,
            base_erosion: 0.4,
            ..Default::default()
        };
        let [cut, base, inverse, erosion] = shape.uniform(10.0, 18.0);
        assert_eq!((cut, base), (12.0, 12.0));
        assert!((inverse - 1.0 / 6.0).abs() < 1e-6);
        assert_eq!(erosion, 0.4);
        let [cut, base, _, _] = ShapeSettings::default().uniform(10.0, 18.0);
        assert_eq!((cut, base), (NO_CUT, 10.0), "no base: nothing cut");
        for bad in [
            ShapeSettings {
                base: 0.95,
                ..Default::default()
            },
            ShapeSettings {
                base_erosion: -0.1,
                ..Default::default()
            },
            ShapeSettings {
                base: f32::NAN,
                ..Default::default()
            },
            ShapeSettings {
                fractal: 1.5,
                ..Default::default()
            },
            ShapeSettings {
                fractal_persistence: 0.95,
                ..Default::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn an_outline_is_full_at_the_shoulder_and_closes_at_the_top() {
        let shape = KindShape {
            shoulder: 0.4,
            base_width: 0.8,
            core_radius: 0.5,
            rim_radius: 0.3,
            clumps: 1,
            base_erosion: 0.3,
        };
        assert!((shape.width_at(0.0) - 0.8).abs() < 1e-6);
        assert_eq!(shape.width_at(0.1), 1.0);
        assert_eq!(shape.width_at(0.4), 1.0);
        assert!(shape.width_at(0.7) < 1.0 && shape.width_at(0.7) > shape.width_at(0.9));
        assert_eq!(shape.width_at(1.0), 0.0);
    }
}
