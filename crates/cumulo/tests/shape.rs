//! Shapes by kind (issue 28, docs/SKY.md): a sky's clouds are built as their kind is, with a
//! flat base at the layer's condensation height. Measured on rendered frames, in both
//! lightings: the outline of a cumulus seen level from the side.

mod common;

use common::{assert_no_wgpu_errors, gpu};
use cumulo::field::{CloudType, PlacedCloud};
use cumulo::{Lighting, Settings};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 360;

/// A sky of one mature cloud of `kind`, placed as `scattered-cumulus`'s cumulus are (its base
/// on the layer at 12 units, its half extents a cumulus's in a 15-unit cell), seen level from
/// 60 units away with the eye at the base's height: the base is seen edge-on.
fn one_cloud(kind: CloudType, lighting: Lighting, seed: u64) -> Settings {
    let mut settings =
        common::octaves(cumulo::presets::preset("scattered-cumulus").expect("preset"));
    settings.lighting = lighting;
    let half_extent = kind.half_extent() * 15.0;
    settings.field.coverage = 0.0;
    settings.field.placed = vec![PlacedCloud {
        centre: [0.0, 12.0 + half_extent.y, 0.0],
        half_extent: half_extent.into(),
        kind,
        seed,
    }];
    settings.camera.position = [0.0, 12.0, 60.0];
    settings.camera.target = [0.0, 12.0, 0.0];
    settings.camera.fov_y_degrees = 24.0;
    settings
}

/// The cloud's pixels in a frame of `settings`: those differing from the same view without it.
fn cloud_mask(gpu: &cumulo::headless::GpuContext, settings: &Settings) -> Vec<bool> {
    let draw = |s: &Settings| {
        let mut renderer = common::renderer(gpu, s);
        common::render(gpu, &mut renderer, s, WIDTH, HEIGHT, 0.0)
    };
    let image = draw(settings);
    if let Ok(path) = std::env::var("CUMULO_SHAPE_DUMP") {
        let _ = image::RgbaImage::from_raw(WIDTH, HEIGHT, image.clone())
            .expect("an image")
            .save(format!(
                "{path}-{:?}-{}.png",
                settings.lighting, settings.field.placed[0].seed
            ));
    }
    let clear = draw(&common::without_clouds(settings));
    assert_no_wgpu_errors(gpu);
    common::cloud_pixels(&image, &clear)
}

/// The cloud's coverage (1 − transmittance) in a frame of `settings`, per pixel: the frame
/// drawn over a transparent background, its alpha.
fn coverage(gpu: &cumulo::headless::GpuContext, settings: &Settings) -> Vec<f32> {
    use cumulo::headless::{render_frame_and_read, OffscreenTarget};
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut renderer = common::renderer(gpu, settings);
    let target = OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, format).expect("target");
    let camera = cumulo::Camera::from(&settings.camera);
    let matrices = cumulo::CameraMatrices::from_camera(&camera, WIDTH as f32 / HEIGHT as f32);
    let straight = cumulo::Background::Transparent(cumulo::AlphaMode::Straight);
    let bytes =
        render_frame_and_read(gpu, &mut renderer, &target, matrices, 0.0, straight).expect("frame");
    assert_no_wgpu_errors(gpu);
    bytes
        .chunks_exact(4)
        .map(|p| f32::from(p[3]) / 255.0)
        .collect()
}

/// How soft a cloud's bottom and top edges are, pixels: over the middle 80% of its width,
/// for each column whose coverage reaches 0.3, the rows between where its coverage first
/// reaches a tenth of the column's largest and where it reaches nine tenths, from below and
/// from above; the medians. A base cut
/// flat is as sharp as its pixels; one faded in over its lowest rows is as soft as the fade
/// is tall.
fn edge_widths(coverage: &[f32]) -> (f64, f64) {
    let at = |x: u32, y: usize| coverage[y * WIDTH as usize + x as usize];
    let rows = HEIGHT as usize;
    let covered: Vec<u32> = (0..WIDTH)
        .filter(|&x| (0..rows).any(|y| at(x, y) >= 0.1))
        .collect();
    let (left, right) = (covered[0], covered[covered.len() - 1]);
    let margin = (right - left) / 10;
    let (mut bottoms, mut tops) = (Vec::new(), Vec::new());
    for x in left + margin..=right - margin {
        let most = (0..rows).map(|y| at(x, y)).fold(0.0, f32::max);
        if most < 0.3 {
            continue;
        }
        let from_below = |c: f32| (0..rows).rev().find(|&y| at(x, y) >= c * most);
        let from_above = |c: f32| (0..rows).find(|&y| at(x, y) >= c * most);
        if let (Some(a), Some(b)) = (from_below(0.1), from_below(0.9)) {
            bottoms.push((a - b) as f64);
        }
        if let (Some(a), Some(b)) = (from_above(0.1), from_above(0.9)) {
            tops.push((b - a) as f64);
        }
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    (median(bottoms), median(tops))
}

/// The spread (10th to 90th percentile, pixels) of a mask's bottom and top outlines over the
/// middle 80% of its width: for each column there, the lowest and the highest cloud pixel.
fn outline_spreads(mask: &[bool]) -> (f64, f64) {
    let column = |x: u32| (0..HEIGHT).filter(move |&y| mask[(y * WIDTH + x) as usize]);
    let covered: Vec<u32> = (0..WIDTH).filter(|&x| column(x).next().is_some()).collect();
    let (left, right) = (covered[0], covered[covered.len() - 1]);
    let margin = (right - left) / 10;
    let (mut bottoms, mut tops) = (Vec::new(), Vec::new());
    for x in left + margin..=right - margin {
        if let (Some(top), Some(bottom)) = (column(x).next(), column(x).next_back()) {
            tops.push(f64::from(top));
            bottoms.push(f64::from(bottom));
        }
    }
    let spread = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        at(0.9) - at(0.1)
    };
    (spread(bottoms), spread(tops))
}

/// The softest a physically lit cumulus's base edge may be, pixels at 640x360 in this view.
const BASE_EDGE_PIXELS: f64 = 2.0;

/// A cumulus seen level from the side has a flat base under a rounded top: over the middle 80%
/// of its width the spread of its bottom outline is at most a third of its top outline's (the
/// issue's bound; round puffs come near 1), for three clouds in each lighting, 640x360; and in
/// physical lighting the base is cut, not faded: its edge (coverage from a tenth to nine
/// tenths of the column's most, [`edge_widths`]) at most [`BASE_EDGE_PIXELS`]. Measured
/// (lavapipe): bottom / top 0.071 to 0.095 (physical), 0 to 0.211 (paper); edges 1 px at the
/// base and 8 at the top (physical; a base faded in over its lowest 15% reads 3, over 40% 6),
/// 13 to 32 px and 43 to 63 (paper, whose soft particles fade every edge: not held);
/// `CUMULO_SHAPE_DUMP=PREFIX` saves the frames.
#[test]
fn a_cumulus_has_a_flat_base_under_a_rounded_top() {
    let gpu = gpu();
    let mut failures = Vec::new();
    for lighting in [Lighting::Physical, Lighting::Paper] {
        for seed in [3, 8, 21] {
            let settings = one_cloud(CloudType::Cumulus, lighting, seed);
            let mask = cloud_mask(&gpu, &settings);
            let (bottom, top) = outline_spreads(&mask);
            let ratio = bottom / top.max(1.0);
            let (bottom_edge, top_edge) = edge_widths(&coverage(&gpu, &settings));
            eprintln!(
                "{lighting:?}, seed {seed}: bottom outline spread {bottom} px, top {top} px: \
                 {ratio:.3}; edges {bottom_edge} px at the base, {top_edge} px at the top"
            );
            if top < 10.0 || ratio > 1.0 / 3.0 {
                failures.push(format!("{lighting:?} seed {seed}: {bottom} / {top} px"));
            }
            // Cut, not faded (physical lighting, the sky presets' own): the base's edge at
            // most 2 pixels (the measured 1 and a pixel).
            let sharp = bottom_edge <= BASE_EDGE_PIXELS;
            if lighting == Lighting::Physical && !sharp {
                failures.push(format!(
                    "{lighting:?} seed {seed}: the base's edge {bottom_edge} px, the top's \
                     {top_edge} px (allowed at most {BASE_EDGE_PIXELS} px)"
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "not flat-based under a rounded top: {failures:?}"
    );
}

/// The connected components (4-neighbours) of `mask` (`side` pixels square) that do not touch
/// its border: each one's area and perimeter in pixels (its pixels' edges that face a pixel
/// outside the mask).
fn components(mask: &[bool], side: usize) -> Vec<(f64, f64)> {
    let mut label = vec![usize::MAX; mask.len()];
    let mut found = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || label[start] != usize::MAX {
            continue;
        }
        let id = found.len();
        let (mut area, mut perimeter, mut touches) = (0usize, 0usize, false);
        let mut stack = vec![start];
        label[start] = id;
        while let Some(i) = stack.pop() {
            area += 1;
            let (x, y) = (i % side, i / side);
            touches |= x == 0 || y == 0 || x == side - 1 || y == side - 1;
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < side).then(|| i + 1),
                (y > 0).then(|| i - side),
                (y + 1 < side).then(|| i + side),
            ];
            for n in neighbours {
                match n {
                    Some(n) if mask[n] => {
                        if label[n] == usize::MAX {
                            label[n] = id;
                            stack.push(n);
                        }
                    }
                    _ => perimeter += 1,
                }
            }
        }
        found.push((area as f64, perimeter as f64, touches));
    }
    found
        .into_iter()
        .filter(|&(_, _, touches)| !touches)
        .map(|(a, p, _)| (a, p))
        .collect()
}

/// The area–perimeter dimension D of clouds (Lovejoy 1982): perimeter ∝ area^(D/2), the slope
/// of a least-squares line through (ln area, ln perimeter), times 2. Also the decades of area
/// the clouds span.
fn area_perimeter_dimension(clouds: &[(f64, f64)]) -> (f64, f64) {
    let n = clouds.len() as f64;
    let (xs, ys): (Vec<f64>, Vec<f64>) = clouds.iter().map(|&(a, p)| (a.ln(), p.ln())).unzip();
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let (low, high) = clouds
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, h), &(a, _)| (l.min(a), h.max(a)));
    (2.0 * sxy / sxx, (high / low).log10())
}

/// Fields pooled per preset.
const SEEDS: u64 = 3;

/// The least area of a cloud counted, pixels: about 7x7, an outline of at least 28 pixel
/// edges. Below it an outline is a few pixel steps, and the wisps of dissolving clouds (a few
/// pixels over coverage 0.5) read as ragged as the largest groups.
const SMALLEST: f64 = 50.0;

/// Seen from straight above, a sky's cloud outlines are fractal as real ones are: their
/// perimeters grow with their areas as area^(D/2), D within 1.35 ± 0.10 (Lovejoy, Science 216,
/// 1982: 1.35 ± 0.05 from 1 to 10⁶ km²), over at least a decade of area, for the sky presets
/// of cumulus. The clouds are those of coverage over a half, of at least `SMALLEST` pixels, not
/// cut by the frame's edge, 800 pixels over the field's area, pooled over three fields of each
/// preset (its seed and the next two). `CUMULO_SHAPE_DUMP=PREFIX` saves the coverage seen from
/// above.
///
/// Measured (lavapipe, the presets as shipped, gathered by the weather map since 2026-12-24):
/// 1.399 (`scattered-cumulus`, 74 clouds over 2.09 decades), 1.300 (`fair-weather`, 58 over
/// 2.82), 1.303 (`sunset`, 70 over 2.64). With the clouds even (`CUMULO_SHAPE_GATHERING=0`)
/// they read 1.238, 1.001 and 1.213 (a tenth of the sky seldom merges): the groups' merged
/// outlines are what raise D. Nine 800² frames, about 100 s here; docs/SKY.md.
#[test]
fn cloud_outlines_from_above_are_fractal() {
    let gpu = gpu();
    let mut failures = Vec::new();
    // `CUMULO_SHAPE_GATHERING=G` measures the presets with `field.weather.gathering = G`.
    let gathering: Option<f32> = std::env::var("CUMULO_SHAPE_GATHERING").ok().map(|g| {
        g.parse()
            .expect("CUMULO_SHAPE_GATHERING: a number in [0, 1]")
    });
    let names = std::env::var("CUMULO_SHAPE_PRESETS")
        .unwrap_or_else(|_| "scattered-cumulus,fair-weather,sunset".into());
    for name in names.split(',') {
        let preset = common::octaves(cumulo::presets::preset(name).expect("preset"));
        // Three fields of the preset (its seed and the next two), their clouds pooled.
        let mut everything: Vec<(f64, f64)> = Vec::new();
        let mut covered = 0.0;
        for seed in 0..SEEDS {
            let mut settings = preset.clone();
            settings.lighting = Lighting::Physical;
            settings.field.max_visible = 256;
            settings.field.seed += seed;
            if let Some(gathering) = gathering {
                settings.field.weather.gathering = gathering;
            }
            let side = 800;
            let coverage = common::top_down_coverage(&gpu, &settings, settings.field.area, side);
            let mask: Vec<bool> = coverage.iter().map(|&c| c > 0.5).collect();
            if let Ok(path) = std::env::var("CUMULO_SHAPE_DUMP") {
                let grey: Vec<u8> = coverage
                    .iter()
                    .map(|&c| (c.clamp(0.0, 1.0) * 255.0) as u8)
                    .collect();
                let _ = image::GrayImage::from_raw(side, side, grey)
                    .expect("an image")
                    .save(format!("{path}-above-{name}-{}.png", settings.field.seed));
            }
            everything.extend(components(&mask, side as usize));
            covered += mask.iter().filter(|&&m| m).count() as f64 / mask.len() as f64;
        }
        let clouds: Vec<(f64, f64)> = everything
            .iter()
            .copied()
            .filter(|&(area, _)| area >= SMALLEST)
            .collect();
        let (d, decades) = area_perimeter_dimension(&clouds);
        eprintln!(
            "{name}: {} clouds over {decades:.2} decades of area, D = {d:.3} ({:.1}% covered)",
            clouds.len(),
            covered * 100.0 / f64::from(SEEDS as u32)
        );
        let all: Vec<_> = everything
            .iter()
            .copied()
            .filter(|&(a, _)| a >= 12.0)
            .collect();
        eprintln!(
            "  (with the clouds of 12 to {SMALLEST} pixels too: D = {:.3})",
            area_perimeter_dimension(&all).0
        );
        if decades < 1.0 || !(1.25..=1.45).contains(&d) {
            failures.push(format!("{name}: D {d:.3} over {decades:.2} decades"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
