//! Independent checks (issue 26): the GPU passes against what geometry and physics say, not
//! against `cumulo::reference` (the CPU port of the WGSL that `gpu_passes.rs` compares with).
//! Each expectation here is derived from the method's definition (SPEC.md) and first
//! principles: a sphere's volume and surface, a box filter's conservation of mass, and
//! Beer–Lambert through a uniform medium. Nothing here calls the port.

mod common;

use common::{assert_no_wgpu_errors, gpu, read_volume_levels, render};
use cumulo::headless::{render_and_read, render_frame_and_read, OffscreenTarget};
use cumulo::reference::VolumeLevel;
use cumulo::{Camera, Lighting, Renderer, Settings};
use glam::Vec3;

/// The volume's half size (a ±10 box) and resolution.
const HALF: f32 = 10.0;
const DIM: u32 = 32;

/// One spherical billboard of `radius` at the centre of a ±10, 32³ volume, a 256² light map,
/// the sun up and to the side.
fn one_sphere(radius: f32) -> Settings {
    let mut settings = Settings::default();
    settings.volume.position = [0.0; 3];
    settings.volume.bounds_min = [-HALF; 3];
    settings.volume.bounds_max = [HALF; 3];
    settings.volume.resolution = DIM;
    settings.volume.mip_levels = 4;
    settings.volume.light_map_resolution = 256;
    settings.billboards.count = 1;
    settings.billboards.offset_min = [0.0; 3];
    settings.billboards.offset_max = [0.0; 3];
    settings.billboards.radius_min = radius;
    settings.billboards.radius_max = radius;
    settings.billboards.extra.clear();
    settings.sun.position = [10.0, 18.0, -12.0];
    settings.sun.visible = false;
    settings.camera.position = [0.0, 2.0, 26.0];
    settings.camera.target = [0.0, 0.0, 0.0];
    // A pinhole camera: the paper's stretched framing off.
    settings.camera.paper_framing = false;
    settings.performance.automatic = false;
    settings
}

/// The voxel size and the world centre of voxel (x, y, z) of level 0.
fn voxel() -> f32 {
    2.0 * HALF / DIM as f32
}

fn centre_of(x: u32, y: u32, z: u32) -> Vec3 {
    (Vec3::new(x as f32, y as f32, z as f32) + 0.5) * voxel() - HALF
}

fn voxelized(settings: &Settings) -> Vec<VolumeLevel> {
    let gpu = gpu();
    let mut renderer = common::renderer(&gpu, settings);
    render(&gpu, &mut renderer, settings, 64, 36, 0.0);
    let levels = read_volume_levels(&gpu, &renderer);
    assert_no_wgpu_errors(&gpu);
    levels
}

/// Every voxel of level 0 with its centre.
fn voxels() -> impl Iterator<Item = (u32, u32, u32, Vec3)> {
    (0..DIM).flat_map(|z| {
        (0..DIM).flat_map(move |y| (0..DIM).map(move |x| (x, y, z, centre_of(x, y, z))))
    })
}

/// Pass 1 fills each sphere with "inside": a voxel whose cube lies wholly in the sphere (its
/// centre within R - v√3/2) must be inside, one whose cube lies wholly outside (centre beyond
/// R + v√3/2) must not be, and the count is the sphere's volume in voxels within what the
/// shell between the two allows. Radii 3, 5 and 7.
#[test]
fn one_sphere_fills_its_volume() {
    let half_diagonal = voxel() * 3f32.sqrt() / 2.0;
    for radius in [3.0f32, 5.0, 7.0] {
        let levels = voxelized(&one_sphere(radius));
        let level = &levels[0];
        assert_eq!(level.dim, DIM);
        let (mut count, mut missing, mut stray) = (0usize, 0usize, 0usize);
        for (x, y, z, centre) in voxels() {
            let inside = level.inside(x, y, z);
            count += usize::from(inside);
            let distance = centre.length();
            missing += usize::from(!inside && distance < radius - half_diagonal);
            stray += usize::from(inside && distance > radius + half_diagonal);
        }
        let volume = 4.0 / 3.0 * std::f64::consts::PI * f64::from(radius / voxel()).powi(3);
        eprintln!(
            "radius {radius}: {count} inside voxels, the sphere's volume {volume:.0} voxels \
             ({:+.1}%); {missing} inner voxels missing, {stray} outside the sphere",
            (count as f64 / volume - 1.0) * 100.0
        );
        assert_eq!(
            missing, 0,
            "radius {radius}: voxels wholly in the sphere not filled"
        );
        assert_eq!(
            stray, 0,
            "radius {radius}: voxels wholly outside the sphere filled"
        );
        // The count lies between the voxels wholly inside and those touching the sphere: the
        // volumes of the spheres of radius R ∓ v√3/2.
        let ball =
            |r: f32| 4.0 / 3.0 * std::f64::consts::PI * f64::from(r.max(0.0) / voxel()).powi(3);
        assert!(
            (ball(radius - half_diagonal)..=ball(radius + half_diagonal)).contains(&(count as f64)),
            "radius {radius}: {count} voxels, outside [{:.0}, {:.0}]",
            ball(radius - half_diagonal),
            ball(radius + half_diagonal)
        );
    }
}

/// Pass 2 marks the sphere's surface seen from the light: each position-map point is the
/// sphere's point nearest the light along its texel's ray, on the light-facing hemisphere,
/// and marks its voxel and the voxels of the 8 points one voxel away along the diagonals. So
/// every lit voxel's centre lies within v + v√3/2 of that hemisphere (its distance from the
/// centre within that of R, and not behind the sphere's middle by more), and every point of
/// the hemisphere facing the light (more than 0.3 of the way from the rim to the pole) lies in
/// a lit voxel.
#[test]
fn one_sphere_is_lit_on_the_side_facing_the_light() {
    let radius = 6.0f32;
    let settings = one_sphere(radius);
    let to_sun = Vec3::from(settings.sun.position).normalize();
    let levels = voxelized(&settings);
    let level = &levels[0];
    let reach = voxel() * (1.0 + 3f32.sqrt() / 2.0);
    let (mut lit, mut off_surface, mut behind) = (0usize, 0usize, 0usize);
    for (x, y, z, centre) in voxels() {
        if level.lit(x, y, z) {
            lit += 1;
            off_surface += usize::from((centre.length() - radius).abs() > reach);
            behind += usize::from(centre.dot(to_sun) < -reach);
        }
    }
    // A Fibonacci lattice over the sphere: each point facing the light must be in a lit voxel.
    let (mut facing, mut unlit) = (0usize, 0usize);
    let n = 4000;
    for i in 0..n {
        let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
        let ring = (1.0 - y * y).sqrt();
        let angle = i as f32 * std::f32::consts::PI * (3.0 - 5f32.sqrt());
        let point = Vec3::new(ring * angle.cos(), y, ring * angle.sin()) * radius;
        if point.dot(to_sun) < 0.3 * radius {
            continue;
        }
        facing += 1;
        let index = ((point + HALF) / voxel())
            .floor()
            .as_uvec3()
            .min(glam::UVec3::splat(DIM - 1));
        unlit += usize::from(!level.lit(index.x, index.y, index.z));
    }
    eprintln!(
        "{lit} lit voxels: {off_surface} farther than {reach:.3} from the surface, {behind} \
         behind the sphere's middle; {unlit} of {facing} light-facing surface points unlit"
    );
    assert!(lit > 100, "only {lit} lit voxels");
    assert_eq!(off_surface, 0, "lit voxels away from the sphere's surface");
    assert_eq!(behind, 0, "lit voxels on the side away from the light");
    assert_eq!(unlit, 0, "light-facing surface points in unlit voxels");
}

/// A box filter conserves mass: each level's sum of every channel, times the 8^k voxels a
/// texel of level k stands for, is level 0's sum, up to the 8-bit rounding of the texels it
/// stores (at most one step for each fractional texel of each level on the way down).
#[test]
fn the_mip_chain_keeps_the_volume_s_mass() {
    let levels = voxelized(&one_sphere(5.0));
    assert_eq!(levels.len(), 4);
    for channel in 0..3 {
        let mass = |level: &VolumeLevel| -> f64 {
            let texels = level.texels.chunks_exact(4).map(|t| f64::from(t[channel]));
            texels.sum::<f64>() * 8f64.powi((DIM / level.dim).trailing_zeros() as i32)
        };
        let base = mass(&levels[0]);
        assert!(base > 0.0, "channel {channel} is empty");
        let mut allowed = 0.0;
        for (k, level) in levels.iter().enumerate().skip(1) {
            let fractional = level
                .texels
                .chunks_exact(4)
                .filter(|t| t[channel] % 255 != 0)
                .count();
            allowed += fractional as f64 * 8f64.powi(k as i32);
            let drift = mass(level) - base;
            eprintln!(
                "channel {channel}, level {k}: mass {:.0} against {base:.0} ({:+.3}%), allowed \
                 ±{allowed:.0}",
                mass(level),
                drift / base * 100.0
            );
            assert!(
                drift.abs() <= allowed,
                "channel {channel}, level {k}: the mass moved by {drift:.0} (allowed ±{allowed:.0})"
            );
        }
    }
}

/// The rays of pixel (x, y) of a `width`x`height` image of `camera`, on an n x n grid inside
/// the pixel: a pinhole camera built here from its position, target, up and field of view.
fn pixel_rays(camera: &Camera, width: u32, height: u32, x: u32, y: u32, n: u32) -> Vec<Vec3> {
    let forward = (camera.target - camera.position).normalize();
    let right = forward.cross(Vec3::Y).normalize();
    let up = right.cross(forward);
    let tan_y = (camera.fov_y_radians / 2.0).tan();
    let tan_x = tan_y * width as f32 / height as f32;
    let mut rays = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let u = (x as f32 + (i as f32 + 0.5) / n as f32) / width as f32 * 2.0 - 1.0;
            let v = 1.0 - (y as f32 + (j as f32 + 0.5) / n as f32) / height as f32 * 2.0;
            rays.push((forward + right * u * tan_x + up * v * tan_y).normalize());
        }
    }
    rays
}

/// The length of the ray from `origin` along `direction` inside the box [-h, h]³ (slabs).
fn chord_in_box(origin: Vec3, direction: Vec3, h: f32) -> f32 {
    let (mut near, mut far) = (0.0f32, f32::INFINITY);
    for axis in 0..3 {
        let (o, d) = (origin[axis], direction[axis]);
        if d.abs() < 1e-9 {
            if o.abs() > h {
                return 0.0;
            }
            continue;
        }
        let (a, b) = ((-h - o) / d, (h - o) / d);
        near = near.max(a.min(b));
        far = far.min(a.max(b));
    }
    (far - near).max(0.0)
}

/// Physical lighting through a uniform medium: a sphere larger than the box fills every voxel,
/// with no erosion and no detail the box holds one extinction σ, and a pixel's coverage is
/// Beer–Lambert's 1 - exp(-σ L) over the chord L of the ray through its centre. Compared where
/// that holds across the pixel (16 rays in it agree within 0.02: the box's silhouette edges,
/// where one ray stands for a pixel that is half in, are left out). Measured (lavapipe): mean
/// 0.0002 and 0.0003, worst 0.0004 and 0.0006, the 16-bit float target's rounding; the bounds
/// (0.003, 0.01) are ten times that and more, while a march 5% short of the chord is off by
/// 0.01 to 0.05.
#[test]
fn a_uniform_box_covers_as_beer_lambert_says() {
    let (width, height) = (96u32, 54u32);
    let gpu = gpu();
    for (eye, sigma) in [([5.0f32, 8.0, 28.0], 0.08f32), ([-30.0, -6.0, 12.0], 0.2)] {
        // The coverage alone: the scattering does not change it.
        let mut settings = common::octaves(one_sphere(30.0));
        settings.lighting = Lighting::Physical;
        settings.physical.extinction = sigma;
        settings.physical.erosion = 0.0;
        settings.physical.detail = 0.0;
        settings.camera.position = eye;
        let format = wgpu::TextureFormat::Rgba16Float;
        let target = OffscreenTarget::new(&gpu.device, width, height, format).expect("target");
        let mut renderer =
            Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
        let camera = Camera::from(&settings.camera);
        let bytes = render_and_read(&gpu, &mut renderer, &target, &camera, 0.0).expect("render");
        let coverage = common::linear_pixels(&bytes);
        assert_no_wgpu_errors(&gpu);
        let (mut sum, mut worst, mut pixels) = (0.0f64, 0.0f64, 0usize);
        for y in 0..height {
            for x in 0..width {
                let beer_lambert =
                    |d: Vec3| 1.0 - (-sigma * chord_in_box(camera.position, d, HALF)).exp();
                let across: Vec<f32> = pixel_rays(&camera, width, height, x, y, 4)
                    .into_iter()
                    .map(beer_lambert)
                    .collect();
                let spread = across.iter().fold(0.0f32, |m, &c| m.max(c))
                    - across.iter().fold(1.0f32, |m, &c| m.min(c));
                let expected = beer_lambert(pixel_rays(&camera, width, height, x, y, 1)[0]);
                if expected < 0.01 || spread > 0.02 {
                    continue;
                }
                let ours = coverage[(y * width + x) as usize][3];
                let error = f64::from((ours - expected).abs());
                sum += error;
                worst = worst.max(error);
                pixels += 1;
            }
        }
        let mean = sum / pixels.max(1) as f64;
        eprintln!(
            "eye {eye:?}, σ {sigma}: over {pixels} pixels of the box, coverage against \
             Beer–Lambert mean |error| {mean:.4}, worst {worst:.4}"
        );
        assert!(pixels > 500, "the box covers {pixels} pixels");
        assert!(
            mean < 0.003 && worst < 0.01,
            "eye {eye:?}: coverage off Beer–Lambert by {mean:.4} on average, {worst:.4} at worst"
        );
    }
}

/// One fog case: the texel every point of the noise holds (gradient x, y, z, density), the
/// octaves and their persistence, the opacity, and whether the fog volume sums the octaves.
struct FogCase {
    texel: [f32; 4],
    octaves: u32,
    persistence: f32,
    opacity: f32,
    fog_volume: bool,
}

/// Pass 4's soft-particle fog through a constant noise field against its closed form (SPEC.md
/// §3: per sample, opacity += |density| (1 - |u|²) with u the sample's place in the unit
/// sphere; light from the up component of normalize(gradient + û); alpha = opacity * opacity
/// setting / (n - 1), times the billboard's edge 1 - 2|uv - 1/2|). With the noise's repeat
/// equal to the sphere's radius, u walks the chord; every octave reads the same texel, so the
/// summed density is D = d (1 - p^K) / (1 - p). Over m samples evenly spaced from entry to exit
/// of a chord of half length L (unit sphere), Σ (L² - x²) / (m - 1) = (2/3) L² m (m - 2) /
/// (m - 1)², so alpha = D O (2/3) L² m (m-2)/(m-1)² (1 - |corner|), the corner being where the
/// pixel's ray meets the camera-facing billboard (in radii). Along the middle row every ray is
/// level with the centre, so û has no up component and the grey is min_color + color_scale *
/// (½ + ½ up(G)) m / (m - 1), up(G) = G_y / |G + û| with û ⟂ y: G_y / √(1 + G_y²) for G = (0,
/// G_y, 0). Cone trace off (the light is 1), no wind, no daylight. Measured (lavapipe and GL
/// alike): alpha mean 0.0000 and 0.0001, worst 0.0001 and 0.0005 (the float target's rounding);
/// grey worst 0.0004 and 0.0007. The bounds (0.002 mean, 0.005 worst, 0.003 grey) are four
/// times the worst and more, while dividing by m instead of m - 1 is off by 0.005 on average
/// (0.02 at worst, grey 0.03), the opacity weighted by 1 - h² alone (the chord left out) by
/// 0.03, the octaves summed without the persistence by 0.11, and the light without the
/// gradient by 0.22 in grey.
#[test]
fn the_fog_of_a_constant_noise_is_its_closed_form() {
    let (width, height) = (160u32, 91u32);
    let (radius, steps) = (6.0f32, 8u32);
    let cases = [
        FogCase {
            texel: [0.0, 0.0, 0.0, 0.25],
            octaves: 1,
            persistence: 0.5,
            opacity: 1.0,
            fog_volume: false,
        },
        FogCase {
            texel: [0.0, 1.0, 0.0, -0.3],
            octaves: 3,
            persistence: 0.5,
            opacity: 2.0,
            fog_volume: true,
        },
    ];
    for case in cases {
        let mut settings = one_sphere(radius);
        settings.cone_trace.enabled = false;
        settings.noise.resolution = 4;
        settings.noise.seed = 4242;
        settings.noise.scale = radius;
        settings.noise.min_steps = steps;
        settings.noise.max_steps = steps;
        settings.noise.wind = [0.0; 3];
        settings.noise.octaves = case.octaves;
        settings.noise.persistence = case.persistence;
        settings.noise.opacity = case.opacity;
        settings.performance.fog_volume = case.fog_volume;
        settings.camera.position = [0.0, 0.0, 18.0];
        let gpu = gpu();
        let format = wgpu::TextureFormat::Rgba16Float;
        let pipelines = cumulo::Pipelines::new(&gpu.device, format).expect("pipelines");
        let noise = cumulo::noise::NoiseVolume::uniform(4, case.texel);
        let stored = noise.texel(0, 0, 0);
        pipelines
            .register_noise(&gpu.device, &gpu.queue, settings.noise.seed, noise)
            .expect("a 4³ noise volume");
        let mut renderer = Renderer::with_pipelines(&gpu.device, &gpu.queue, &pipelines, &settings)
            .expect("renderer");
        let target = OffscreenTarget::new(&gpu.device, width, height, format).expect("target");
        let camera = Camera::from(&settings.camera);
        let matrices = cumulo::CameraMatrices::from_camera(&camera, width as f32 / height as f32);
        let straight = cumulo::Background::Transparent(cumulo::AlphaMode::Straight);
        let bytes = render_frame_and_read(&gpu, &mut renderer, &target, matrices, 0.0, straight)
            .expect("frame");
        let pixels = common::linear_pixels(&bytes);
        assert_no_wgpu_errors(&gpu);
        assert!(
            renderer.noise().is_some_and(|n| n.texel(1, 2, 3) == stored),
            "the renderer samples the registered volume"
        );

        let sum = |x: f32| {
            (0..case.octaves)
                .map(|k| x * case.persistence.powi(k as i32))
                .sum::<f32>()
        };
        let density = sum(stored[3]).abs();
        let gradient_up = sum(stored[1]);
        let m = steps as f32;
        let per_chord =
            case.opacity * density * (2.0 / 3.0) * m * (m - 2.0) / ((m - 1.0) * (m - 1.0));
        let up = gradient_up / (1.0 + gradient_up * gradient_up).sqrt();
        let grey = settings.noise.min_color
            + settings.noise.color_scale * (0.5 + 0.5 * up).clamp(0.0, 1.0) * m / (m - 1.0);
        let forward = (camera.target - camera.position).normalize();
        let right = forward.cross(Vec3::Y).normalize();
        let billboard_up = right.cross(forward);
        let (mut alpha_sum, mut alpha_worst, mut compared) = (0.0f64, 0.0f64, 0usize);
        let (mut grey_worst, mut grey_compared) = (0.0f64, 0usize);
        let mut outside = 0.0f32;
        for y in 0..height {
            for x in 0..width {
                let ray = pixel_rays(&camera, width, height, x, y, 1)[0];
                let eye = camera.position;
                let t = (-eye).dot(forward) / ray.dot(forward);
                let on_plane = eye + ray * t;
                let corner = Vec3::new(on_plane.dot(right), on_plane.dot(billboard_up), 0.0)
                    .length()
                    / radius;
                let b = eye.dot(ray);
                let half_chord_squared =
                    (b * b - (eye.dot(eye) - radius * radius)) / (radius * radius);
                let ours = pixels[(y * width + x) as usize];
                if corner >= 1.0 || half_chord_squared <= 0.0 {
                    outside = outside.max(ours[3]);
                    continue;
                }
                if corner > 0.97 || half_chord_squared < 0.01 {
                    continue;
                }
                let alpha = (per_chord * half_chord_squared).clamp(0.0, 1.0) * (1.0 - corner);
                let error = f64::from((ours[3] - alpha).abs());
                alpha_sum += error;
                alpha_worst = alpha_worst.max(error);
                compared += 1;
                if y == height / 2 && ours[3] > 0.05 {
                    grey_worst = grey_worst.max(f64::from((ours[0] - grey).abs()));
                    grey_compared += 1;
                }
            }
        }
        let alpha_mean = alpha_sum / compared.max(1) as f64;
        eprintln!(
            "texel {:?}, {} octaves, fog volume {}: alpha against the closed form over \
             {compared} pixels mean |error| {alpha_mean:.4}, worst {alpha_worst:.4}; grey \
             {grey:.4} on the middle row ({grey_compared} pixels) worst {grey_worst:.4}; \
             outside the billboard at most {outside:.4}",
            case.texel, case.octaves, case.fog_volume
        );
        assert!(
            compared > 2000 && grey_compared > 30,
            "{compared} / {grey_compared} pixels"
        );
        assert!(
            alpha_mean < 0.002 && alpha_worst < 0.005,
            "alpha off the closed form by {alpha_mean:.4} on average, {alpha_worst:.4} at worst"
        );
        assert!(grey_worst < 0.003, "grey off {grey:.4} by {grey_worst:.4}");
        assert!(outside == 0.0, "alpha {outside} outside the billboard");
    }
}

/// Pass 3's cone trace (SPEC.md §2) through a body that fills the volume: a sphere of radius
/// 30 around the ±10 box makes every voxel "inside" and none lit (its light-facing surface lies
/// outside the box), so every mip level is 1 in blue and 0 in red everywhere, and the volume's
/// clamp-to-edge sampler carries that past the box. Each of the N samples then reads
/// `cone.body`, weighted i / (N down_scaling), so every voxel's trace is exactly
/// body (N + 1) / (2 down_scaling), whatever the cone's angle or its heights. Read back from
/// the light volume (the trace at every voxel centre, `r16float`). The paper's trace counts lit
/// voxels rather than attenuating, so this closed form stands where Beer–Lambert would for an
/// attenuating march (that one is checked on physical lighting's march above). Measured
/// (lavapipe): every voxel exactly on it (4.25 and 0.75 are exact in f16); bound 0.004, two f16
/// steps at 4, while the trace one sample short is 0.5 off and the body counted as lit 4.25.
#[test]
fn the_cone_trace_through_a_uniform_body_is_its_closed_form() {
    for (steps, body, down) in [(16u32, 0.5f32, 1.0f32), (11, 0.25, 2.0)] {
        let mut settings = one_sphere(30.0);
        settings.cone_trace.steps = steps;
        settings.cone_trace.body = body;
        settings.cone_trace.down_scaling = down;
        settings.performance.light_volume = true;
        let gpu = gpu();
        let mut renderer = common::renderer(&gpu, &settings);
        render(&gpu, &mut renderer, &settings, 64, 36, 0.0);
        let levels = read_volume_levels(&gpu, &renderer);
        let lit = levels[0]
            .texels
            .chunks_exact(4)
            .filter(|t| t[0] > 0)
            .count();
        let inside = levels[0]
            .texels
            .chunks_exact(4)
            .filter(|t| t[1] > 0)
            .count();
        assert_eq!(lit, 0, "no voxel lit");
        assert_eq!(inside, (DIM * DIM * DIM) as usize, "every voxel inside");
        let bytes = gpu.read_texture(renderer.light_volume_texture().expect("one cloud"), 0);
        assert_no_wgpu_errors(&gpu);
        let expected = body * (steps as f32 + 1.0) / (2.0 * down);
        let worst = bytes
            .chunks_exact(2)
            .map(|b| (half::f16::from_le_bytes([b[0], b[1]]).to_f32() - expected).abs())
            .fold(0.0f32, f32::max);
        eprintln!(
            "{steps} steps, body {body}, down scaling {down}: every trace within {worst:.5} of \
             {expected:.4}"
        );
        assert!(worst < 0.004, "a trace {worst} off {expected}");
    }
}
