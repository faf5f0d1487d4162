//! How close cumulo's figure presets look to the paper's figures (docs/FIDELITY.md).
//!
//! Each pixel of an image of a cloud over the paper's sky (51, 77, 128) is read as a grey `g`
//! laid over that sky with opacity `a`: a grey cloud pixel has `R = a g + (1 - a) 51` and
//! `B = a g + (1 - a) 128`, so `a = 1 - (B - R) / 77` and `g = (R - (1 - a) 51) / a`. An image's
//! look is the opacity-weighted grey `Σ a g / Σ a` and the mean opacity, over the pixels that
//! differ from the sky by more than 6 in some channel, leaving out the sun's disc and ring and
//! the paper's overlay text.

use std::path::Path;

use anyhow::{Context, Result};

/// The paper's sky as its 8-bit images store it.
pub const SKY: [u8; 3] = [51, 77, 128];

/// How far (in 8-bit steps, any channel) a pixel must be from the sky to count as cloud.
const SKY_TOLERANCE: u8 = 6;

/// A pixel rectangle `[x0, x1) x [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// Left edge, inclusive.
    pub x0: u32,
    /// Top edge, inclusive.
    pub y0: u32,
    /// Right edge, exclusive.
    pub x1: u32,
    /// Bottom edge, exclusive.
    pub y1: u32,
}

impl Rect {
    fn contains(&self, x: u32, y: u32) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&y)
    }
}

/// An image's look as grey over the sky.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Look {
    /// Opacity-weighted grey, 0 to 255.
    pub grey: f64,
    /// Mean opacity of the cloud's pixels, 0 to 1.
    pub opacity: f64,
    /// Pixels counted as cloud.
    pub pixels: usize,
}

/// An 8-bit RGBA image, rows top to bottom.
pub struct Image<'a> {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba: &'a [u8],
}

impl Image<'_> {
    fn rgb(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.width + x) * 4) as usize;
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2]]
    }
}

/// The look of `image`, leaving out the sun and the pixels inside `masked`.
pub fn measure(image: &Image<'_>, masked: &[Rect]) -> Look {
    let sun = sun_mask(image);
    let (mut weighted_grey, mut opacity_sum, mut pixels) = (0.0, 0.0, 0usize);
    for y in 0..image.height {
        for x in 0..image.width {
            if sun[(y * image.width + x) as usize] || masked.iter().any(|r| r.contains(x, y)) {
                continue;
            }
            let rgb = image.rgb(x, y);
            let near_sky = rgb
                .iter()
                .zip(SKY)
                .all(|(c, s)| c.abs_diff(s) <= SKY_TOLERANCE);
            if near_sky {
                continue;
            }
            let (r, b) = (f64::from(rgb[0]), f64::from(rgb[2]));
            let sky_r = f64::from(SKY[0]);
            let sky_gap = f64::from(SKY[2] - SKY[0]);
            let a = (1.0 - (b - r) / sky_gap).clamp(0.0, 1.0);
            pixels += 1;
            opacity_sum += a;
            if a > 1e-3 {
                // a * g, the grey's share of the pixel.
                weighted_grey += r - (1.0 - a) * sky_r;
            }
        }
    }
    Look {
        grey: if opacity_sum > 0.0 {
            weighted_grey / opacity_sum
        } else {
            0.0
        },
        opacity: opacity_sum / pixels.max(1) as f64,
        pixels,
    }
}

/// The pixels of the sun's disc and ring: each connected patch of yellowish pixels (blue more
/// than 8 below red: a grey over the blue sky never is) of at least 10 pixels, grown to the
/// ellipse of its bounding box, 15% and 3 pixels larger, which takes in the white disc inside
/// the ring and the ring's faint outer fade.
pub fn sun_mask(image: &Image<'_>) -> Vec<bool> {
    let (w, h) = (image.width as usize, image.height as usize);
    let yellow: Vec<bool> = (0..w * h)
        .map(|i| {
            let [r, _, b] = image.rgb((i % w) as u32, (i / w) as u32);
            i32::from(b) < i32::from(r) - 8
        })
        .collect();
    let mut seen = vec![false; w * h];
    let mut mask = vec![false; w * h];
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !yellow[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let (mut count, mut x0, mut x1, mut y0, mut y1) = (0usize, w, 0, h, 0);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            count += 1;
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            for (dx, dy) in [
                (-1i64, 0i64),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (1, 1),
                (-1, 1),
                (1, -1),
            ] {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    continue;
                }
                let n = ny as usize * w + nx as usize;
                if yellow[n] && !seen[n] {
                    seen[n] = true;
                    stack.push(n);
                }
            }
        }
        if count < 10 {
            continue;
        }
        let (cx, cy) = ((x0 + x1) as f64 / 2.0, (y0 + y1) as f64 / 2.0);
        let rx = (x1 - x0) as f64 / 2.0 * 1.15 + 3.0;
        let ry = (y1 - y0) as f64 / 2.0 * 1.15 + 3.0;
        // Only the ellipse's bounding box can hold its pixels.
        let span = |center: f64, radius: f64, size: usize| {
            let low = (center - radius).floor().max(0.0) as usize;
            let high = ((center + radius).ceil() as usize).min(size - 1);
            low..=high
        };
        for y in span(cy, ry, h) {
            for x in span(cx, rx, w) {
                let (dx, dy) = ((x as f64 - cx) / rx, (y as f64 - cy) / ry);
                if dx * dx + dy * dy <= 1.0 {
                    mask[y * w + x] = true;
                }
            }
        }
    }
    mask
}

/// One of the paper's result figures and the preset that renders it.
#[derive(Clone, Copy, Debug)]
pub struct Figure {
    /// The figure's number in the paper.
    pub number: u32,
    /// The preset of that figure.
    pub preset: &'static str,
    /// The figure's file in `shared/reference/`.
    pub file: &'static str,
    /// The parameter overlay's box in that file, masked from the measure.
    pub text: Option<Rect>,
    /// The paper's look, measured from `file` by [`measure`] (`cumulo fidelity --reference`
    /// measures it again).
    pub paper: (f64, f64),
    /// Whether the preset must come within [`GREY_GOAL`] and [`OPACITY_GOAL`] of the paper.
    pub goal: bool,
}

/// How close the opacity-weighted grey of a figure preset must be to the paper's.
pub const GREY_GOAL: f64 = 15.0;
/// How close its mean opacity must be to the paper's.
pub const OPACITY_GOAL: f64 = 0.10;

/// The paper's result figures with a cloud over its sky (7 is not among the reference images).
pub const FIGURES: [Figure; 5] = [
    Figure {
        number: 8,
        preset: "paper-fig8",
        file: "fig8-aligned-with-sun.png",
        text: Some(Rect {
            x0: 755,
            y0: 80,
            x1: 960,
            y1: 412,
        }),
        paper: (248.0, 0.50),
        goal: true,
    },
    Figure {
        number: 9,
        preset: "paper-fig9",
        file: "fig9-aligned-with-sun.png",
        text: Some(Rect {
            x0: 845,
            y0: 118,
            x1: 1075,
            y1: 450,
        }),
        paper: (249.0, 0.53),
        goal: true,
    },
    Figure {
        number: 10,
        preset: "paper-fig10",
        file: "fig10-alongside-sun.png",
        text: None,
        paper: (204.0, 0.60),
        goal: true,
    },
    Figure {
        number: 11,
        preset: "paper-fig11",
        file: "fig11-sun-occluded.png",
        text: None,
        paper: (149.0, 0.59),
        goal: false,
    },
    Figure {
        number: 12,
        preset: "paper-fig12",
        file: "fig12-aligned-with-sun.png",
        text: Some(Rect {
            x0: 1048,
            y0: 115,
            x1: 1248,
            y1: 447,
        }),
        paper: (232.0, 0.63),
        goal: true,
    },
];

/// Measures a PNG file, leaving out `text`.
pub fn measure_file(path: &Path, text: Option<Rect>) -> Result<Look> {
    let image = image::open(path)
        .with_context(|| format!("cannot read the image {}", path.display()))?
        .to_rgba8();
    let (width, height) = image.dimensions();
    let masked: Vec<Rect> = text.into_iter().collect();
    Ok(measure(
        &Image {
            width,
            height,
            rgba: image.as_raw(),
        },
        &masked,
    ))
}

/// Whether `ours` is within the goals of `paper`.
pub fn within_goal(paper: (f64, f64), ours: &Look) -> bool {
    (ours.grey - paper.0).abs() <= GREY_GOAL && (ours.opacity - paper.1).abs() <= OPACITY_GOAL
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w x h` sky with a disc of grey `g` and opacity `a` laid over it.
    fn cloud_over_sky(w: u32, h: u32, g: f64, a: f64) -> Vec<u8> {
        let mut rgba = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let inside = (f64::from(x) - 40.0).powi(2) + (f64::from(y) - 30.0).powi(2) < 400.0;
                let over = |sky: u8| {
                    if inside {
                        (a * g + (1.0 - a) * f64::from(sky)).round() as u8
                    } else {
                        sky
                    }
                };
                rgba.extend([over(SKY[0]), over(SKY[1]), over(SKY[2]), 255]);
            }
        }
        rgba
    }

    #[test]
    fn a_grey_over_the_sky_measures_as_that_grey_and_opacity() {
        let rgba = cloud_over_sky(100, 60, 230.0, 0.6);
        let image = Image {
            width: 100,
            height: 60,
            rgba: &rgba,
        };
        let look = measure(&image, &[]);
        assert!((look.grey - 230.0).abs() < 1.5, "{look:?}");
        assert!((look.opacity - 0.6).abs() < 0.01, "{look:?}");
        assert!((1200..=1300).contains(&look.pixels), "{look:?}");
        // Masking the disc's half leaves half the pixels, with the same look.
        let half = measure(
            &image,
            &[Rect {
                x0: 0,
                y0: 0,
                x1: 40,
                y1: 60,
            }],
        );
        assert!(half.pixels * 2 <= look.pixels + 50, "{half:?}");
        assert!((half.grey - 230.0).abs() < 1.5);
        // A plain sky has no cloud.
        let sky = cloud_over_sky(100, 60, 230.0, 0.0);
        let none = measure(
            &Image {
                width: 100,
                height: 60,
                rgba: &sky,
            },
            &[],
        );
        assert_eq!(none.pixels, 0);
    }

    #[test]
    fn the_sun_disc_and_its_ring_are_left_out() {
        let (w, h) = (120u32, 80u32);
        let mut rgba = cloud_over_sky(w, h, 200.0, 0.5);
        // A white disc of radius 6 at (90, 20) in a yellow ring out to radius 10.
        for y in 0..h {
            for x in 0..w {
                let d = ((f64::from(x) - 90.0).powi(2) + (f64::from(y) - 20.0).powi(2)).sqrt();
                let i = ((y * w + x) * 4) as usize;
                if d < 6.0 {
                    rgba[i..i + 3].copy_from_slice(&[255, 255, 255]);
                } else if d < 10.0 {
                    rgba[i..i + 3].copy_from_slice(&[230, 230, 40]);
                }
            }
        }
        let image = Image {
            width: w,
            height: h,
            rgba: &rgba,
        };
        let look = measure(&image, &[]);
        assert!((look.grey - 200.0).abs() < 1.5, "the sun counted: {look:?}");
        assert!((look.opacity - 0.5).abs() < 0.01, "{look:?}");
    }
}
