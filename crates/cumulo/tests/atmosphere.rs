//! The atmosphere (`[atmosphere]`, issue 29) against an independent reference: a CPU
//! integration written here, not a port of the WGSL tables. The light scattered once is
//! integrated along each view ray by quadrature (the sun's transmittance to every point by
//! quadrature too); every higher order, by Monte Carlo random walks through the same air
//! (free paths by delta tracking, the true Rayleigh and Henyey–Greenstein phases sampled at
//! every vertex, the Lambertian ground bouncing, the sun met by next-event estimation), so the
//! reference makes none of the tables' approximations (an isotropic phase for the orders past
//! the first, their geometric sum, the tables' resolution).

mod common;

use cumulo::atmosphere::AtmosphereSettings;
use cumulo::daylight::{NIGHT_SKY, NOON_SUN};
use cumulo::headless::{render_and_read, OffscreenTarget};
use cumulo::view::CameraMatrices;
use cumulo::{Camera, Renderer, Settings};
use glam::{DVec3, Vec3, Vec4};

use common::{gpu, linear_pixels};

/// The reference's air, in kilometres, from the settings' values alone.
struct Air {
    ground: f64,
    top: f64,
    rayleigh: DVec3,
    rayleigh_height: f64,
    mie: f64,
    mie_absorption: f64,
    mie_height: f64,
    g: f64,
    ozone: DVec3,
    ozone_center: f64,
    ozone_half_width: f64,
    albedo: DVec3,
}

impl Air {
    fn new(a: &AtmosphereSettings) -> Self {
        let v = |c: [f32; 3]| DVec3::new(c[0].into(), c[1].into(), c[2].into());
        Self {
            ground: a.planet_radius_km.into(),
            top: (a.planet_radius_km + a.thickness_km).into(),
            rayleigh: v(a.rayleigh_scattering),
            rayleigh_height: a.rayleigh_scale_height_km.into(),
            mie: a.mie_scattering.into(),
            mie_absorption: a.mie_absorption.into(),
            mie_height: a.mie_scale_height_km.into(),
            g: a.mie_asymmetry.into(),
            ozone: v(a.ozone_absorption),
            ozone_center: a.ozone_center_km.into(),
            ozone_half_width: (0.5 * a.ozone_width_km).into(),
            albedo: v(a.ground_albedo),
        }
    }

    /// Rayleigh's and Mie's scattering and the extinction, channel `c`, at point `p`.
    fn at(&self, p: DVec3, c: usize) -> (f64, f64, f64) {
        let h = (p.length() - self.ground).max(0.0);
        let rayleigh = self.rayleigh[c] * (-h / self.rayleigh_height).exp();
        let mie_density = (-h / self.mie_height).exp();
        let ozone = (1.0 - (h - self.ozone_center).abs() / self.ozone_half_width).max(0.0);
        let mie = self.mie * mie_density;
        let extinction =
            rayleigh + (self.mie + self.mie_absorption) * mie_density + self.ozone[c] * ozone;
        (rayleigh, mie, extinction)
    }

    /// The largest extinction anywhere, channel `c` (the ground's, plus the ozone's peak).
    fn majorant(&self, c: usize) -> f64 {
        self.rayleigh[c] + self.mie + self.mie_absorption + self.ozone[c]
    }

    /// Where a ray from `p` along unit `d` leaves the air (its distance), and whether it meets
    /// the ground there instead.
    fn exit(&self, p: DVec3, d: DVec3) -> (f64, bool) {
        let b = p.dot(d);
        let c = p.length_squared();
        let ground = b * b - c + self.ground * self.ground;
        if ground >= 0.0 {
            let t = -b - ground.sqrt();
            if t > 1e-9 {
                return (t, true);
            }
        }
        let top = (b * b - c + self.top * self.top).max(0.0);
        ((-b + top.sqrt()).max(0.0), false)
    }

    /// The transmittance from `p` along `d` out of the air, channel `c` (0 into the ground):
    /// the midpoint rule over 96 steps growing with the square of the distance.
    fn transmittance(&self, p: DVec3, d: DVec3, c: usize) -> f64 {
        let (length, ground) = self.exit(p, d);
        if ground {
            return 0.0;
        }
        const N: usize = 96;
        let mut depth = 0.0;
        for i in 0..N {
            let (a, b) = (
                (i as f64 / N as f64).powi(2),
                ((i + 1) as f64 / N as f64).powi(2),
            );
            let t = 0.5 * (a + b) * length;
            depth += self.at(p + d * t, c).2 * (b - a) * length;
        }
        (-depth).exp()
    }

    fn rayleigh_phase(cos: f64) -> f64 {
        3.0 / (16.0 * std::f64::consts::PI) * (1.0 + cos * cos)
    }

    fn mie_phase(&self, cos: f64) -> f64 {
        let g = self.g;
        let d = 1.0 + g * g - 2.0 * g * cos;
        (1.0 - g * g) / (4.0 * std::f64::consts::PI * d * d.sqrt())
    }
}

/// A small, fast, seeded generator (SplitMix64), so the reference is the same every run.
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A unit vector at cosine `cos` from `axis`, at azimuth `phi` about it.
fn around(axis: DVec3, cos: f64, phi: f64) -> DVec3 {
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let helper = if axis.x.abs() < 0.9 {
        DVec3::X
    } else {
        DVec3::Y
    };
    let u = axis.cross(helper).normalize();
    let v = axis.cross(u);
    (u * phi.cos() * sin + v * phi.sin() * sin + axis * cos).normalize()
}

/// A direction scattered from `d` by Rayleigh's phase (by rejection) or Henyey–Greenstein's.
fn scatter(air: &Air, d: DVec3, rayleigh: bool, random: &mut Random) -> DVec3 {
    let phi = 2.0 * std::f64::consts::PI * random.next();
    let cos = if rayleigh {
        loop {
            let cos = 2.0 * random.next() - 1.0;
            if random.next() * 2.0 <= 1.0 + cos * cos {
                break cos;
            }
        }
    } else {
        let g = air.g;
        let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * random.next());
        ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
    };
    around(d, cos, phi)
}

/// What a reference radiance is of: from `eye` along `view` (unit), under the sun toward `sun`
/// with irradiance `e` above the air, in channel `c`.
#[derive(Clone, Copy)]
struct Sight {
    eye: DVec3,
    view: DVec3,
    sun: DVec3,
    e: f64,
    c: usize,
}

/// The sky's radiance of `sight`: the first order by quadrature, the others by `walks` random
/// walks.
fn reference(air: &Air, sight: Sight, walks: usize, random: &mut Random) -> f64 {
    reference_to(air, sight, f64::INFINITY, walks, random)
}

/// The light the air scatters toward the eye of `sight` from its first `reach` km (at most to
/// where the ray leaves the air): the first order by quadrature, the others by `walks` random
/// walks whose first collision lies within that reach (the walks then go anywhere).
fn reference_to(air: &Air, sight: Sight, reach: f64, walks: usize, random: &mut Random) -> f64 {
    let Sight {
        eye,
        view,
        sun,
        e,
        c,
    } = sight;
    // Once scattered: 400 steps growing with the square of the distance, the optical depth
    // at each step's end kept for the walks.
    let length = air.exit(eye, view).0.min(reach);
    let cos = view.dot(sun);
    let (pr, pm) = (Air::rayleigh_phase(cos), air.mie_phase(cos));
    let mut once = 0.0;
    const N: usize = 400;
    let mut depths = vec![0.0; N + 1];
    let mut ends = vec![0.0; N + 1];
    for i in 0..N {
        let (a, b) = (
            (i as f64 / N as f64).powi(2),
            ((i + 1) as f64 / N as f64).powi(2),
        );
        let dt = (b - a) * length;
        let p = eye + view * (0.5 * (a + b) * length);
        let (rayleigh, mie, extinction) = air.at(p, c);
        let through = (-(depths[i] + 0.5 * extinction * dt)).exp();
        once += through * (rayleigh * pr + mie * pm) * air.transmittance(p, sun, c) * dt;
        depths[i + 1] = depths[i] + extinction * dt;
        ends[i + 1] = b * length;
    }
    // Scattered more often: walks from the eye whose first collision is forced onto the view
    // ray (drawn by its optical depth, weighted by the share of the light that collides); at
    // every vertex past the first the sun by next-event estimation.
    let total = depths[N];
    let collides = 1.0 - (-total).exp();
    let majorant = air.majorant(c);
    let mut more = 0.0;
    for _ in 0..walks {
        let tau = -(1.0 - random.next() * collides).ln();
        let i = depths.partition_point(|&d| d <= tau).clamp(1, N) - 1;
        let share = (tau - depths[i]) / (depths[i + 1] - depths[i]).max(1e-12);
        let t = ends[i] + share * (ends[i + 1] - ends[i]);
        let first = eye + view * t;
        let (rayleigh, mie, extinction) = air.at(first, c);
        let mut weight = collides * (rayleigh + mie) / extinction;
        let mut p = first;
        let mut d = scatter(
            air,
            view,
            random.next() < rayleigh / (rayleigh + mie),
            random,
        );
        loop {
            // The next real collision by delta tracking, or the ground, or out of the air.
            let (exit, ground) = air.exit(p, d);
            let mut t = 0.0;
            let collided = loop {
                t -= (1.0 - random.next()).ln() / majorant;
                if t >= exit {
                    break None;
                }
                let q = p + d * t;
                let (rayleigh, mie, extinction) = air.at(q, c);
                if random.next() * majorant < extinction {
                    break Some((q, rayleigh, mie, extinction));
                }
            };
            match collided {
                Some((q, rayleigh, mie, extinction)) => {
                    p = q;
                    weight *= (rayleigh + mie) / extinction;
                    let share = rayleigh / (rayleigh + mie);
                    let cos = d.dot(sun);
                    let phase =
                        share * Air::rayleigh_phase(cos) + (1.0 - share) * air.mie_phase(cos);
                    more += weight * phase * air.transmittance(p, sun, c);
                    d = scatter(air, d, random.next() < share, random);
                }
                None if ground => {
                    let up = (p + d * exit).normalize();
                    p = up * (air.ground + 1e-6);
                    let lit = up.dot(sun).max(0.0) * air.transmittance(p, sun, c);
                    more += weight * air.albedo[c] / std::f64::consts::PI * lit;
                    weight *= air.albedo[c];
                    let (u, phi) = (random.next(), 2.0 * std::f64::consts::PI * random.next());
                    d = around(up, u.sqrt(), phi);
                }
                None => break,
            }
            // Russian roulette once the weight is small.
            if weight < 0.1 {
                if random.next() < 0.5 {
                    break;
                }
                weight *= 2.0;
            }
        }
    }
    e * (once + more / walks.max(1) as f64)
}

/// Random walks per sample and channel (`CUMULO_ATMOSPHERE_WALKS` changes it): about 1% of
/// noise in a sample's radiance.
const WALKS: usize = 2000;

/// A sky with no clouds in physical lighting, the atmosphere on, the sun `elevation` degrees up
/// at azimuth 180° (south), its disc off; the eye 100 m above the ground.
fn sky(elevation: f32) -> Settings {
    let mut settings = cumulo::presets::preset("cumulus-physical").expect("preset");
    settings.billboards.count = 0;
    settings.billboards.extra.clear();
    settings.sun.visible = false;
    settings.daylight.enabled = true;
    settings.daylight.from_calendar = false;
    settings.daylight.azimuth_degrees = 180.0;
    settings.daylight.elevation_degrees = elevation;
    settings.atmosphere.enabled = true;
    settings.camera.position = [0.0, 1.0, 0.0];
    settings.camera.fov_y_degrees = 90.0;
    settings
}

/// The view directions of a 5x5 grid of pixels of a square `size` image seen by `camera`, with
/// their pixels' indices.
fn grid_directions(camera: &Camera, size: u32) -> Vec<(usize, Vec3)> {
    let matrices = CameraMatrices::from_camera(camera, 1.0);
    let world_from_clip = matrices.clip_from_world().inverse();
    let mut out = Vec::new();
    for j in 0..5u32 {
        for i in 0..5u32 {
            let (x, y) = (size * (2 * i + 1) / 10, size * (2 * j + 1) / 10);
            let ndc = [
                (x as f32 + 0.5) / size as f32 * 2.0 - 1.0,
                1.0 - (y as f32 + 0.5) / size as f32 * 2.0,
            ];
            let far = world_from_clip * Vec4::new(ndc[0], ndc[1], 1.0, 1.0);
            let direction = (far.truncate() / far.w - camera.position).normalize();
            out.push(((y * size + x) as usize, direction));
        }
    }
    out
}

/// A camera at `position` looking toward `azimuth` degrees at `elevation` degrees up, `fov`
/// degrees high.
fn looking(position: Vec3, azimuth: f32, elevation: f32, fov: f32) -> Camera {
    Camera {
        position,
        target: position + cumulo::daylight::direction(azimuth, elevation),
        fov_y_radians: fov.to_radians(),
        near: 0.1,
        far: 1000.0,
        paper_framing: false,
    }
}

/// A renderer of `settings` for `Rgba16Float` targets (linear radiance) and such a target of
/// `size` x `size`.
fn float_renderer(
    gpu: &cumulo::headless::GpuContext,
    settings: &Settings,
    size: u32,
) -> (Renderer, OffscreenTarget) {
    let format = wgpu::TextureFormat::Rgba16Float;
    let target = OffscreenTarget::new(&gpu.device, size, size, format).expect("target");
    let renderer = Renderer::new(&gpu.device, &gpu.queue, format, settings).expect("renderer");
    (renderer, target)
}

/// What one elevation's comparison measured: over the samples, each channel's mean relative
/// error and mean signed error (bias), and the luminance's.
#[derive(Debug)]
struct Comparison {
    samples: usize,
    channels: [f64; 3],
    channel_bias: [f64; 3],
    luminance: f64,
    luminance_bias: f64,
}

/// The sky of `settings` rendered at 50+ directions (four views around the compass, 25° up,
/// each 90° wide; the sky above 2° and more than 20° from the sun) against the reference with
/// `walks` walks per sample and channel; the night's floor taken off the rendered sky (a
/// constant it adds for moonlight and airglow).
fn compare(gpu: &cumulo::headless::GpuContext, settings: &Settings, walks: usize) -> Comparison {
    let size = 40;
    let (mut renderer, target) = float_renderer(gpu, settings, size);
    let air = Air::new(&settings.atmosphere);
    let eye_y = settings.camera.position[1];
    let altitude = f64::from(settings.atmosphere.altitude_km(eye_y));
    let eye = DVec3::new(0.0, air.ground + altitude, 0.0);
    let (azimuth, elevation) = cumulo::daylight::angles(&settings.daylight);
    let sun_world = cumulo::daylight::direction(azimuth, elevation);
    let sun = sun_world.as_dvec3();
    // The sun above the air: white where it stands overhead, as the renderer's is.
    let ground = DVec3::new(0.0, air.ground, 0.0);
    let e = [0, 1, 2].map(|c| f64::from(NOON_SUN) / air.transmittance(ground, DVec3::Y, c));
    let mut samples = Vec::new();
    for look in [0.0f32, 90.0, 180.0, 270.0] {
        let position = Vec3::new(0.0, eye_y, 0.0);
        let camera = looking(position, look, 25.0, 90.0);
        let pixels = linear_pixels(
            &render_and_read(gpu, &mut renderer, &target, &camera, 0.0).expect("frame"),
        );
        for (index, direction) in grid_directions(&camera, size) {
            if direction.y > 0.035 && direction.dot(sun_world) < 0.94 {
                samples.push((pixels[index], direction));
            }
        }
    }
    common::assert_no_wgpu_errors(gpu);
    // The reference of every sample and channel, on two threads.
    let seed = u64::from(elevation.to_bits());
    let references: Vec<[f64; 3]> = std::thread::scope(|scope| {
        let halves: Vec<_> = samples
            .chunks(samples.len().div_ceil(2))
            .enumerate()
            .map(|(half, chunk)| {
                let air = &air;
                scope.spawn(move || {
                    let mut random = Random(seed * 2 + half as u64);
                    chunk
                        .iter()
                        .map(|(_, direction)| {
                            let view = direction.as_dvec3();
                            [0, 1, 2].map(|c| {
                                let sight = Sight {
                                    eye,
                                    view,
                                    sun,
                                    e: e[c],
                                    c,
                                };
                                reference(air, sight, walks, &mut random)
                            })
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        halves
            .into_iter()
            .flat_map(|h| h.join().expect("reference thread"))
            .collect()
    });
    let luminance = |c: [f64; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    let n = samples.len() as f64;
    let mut out = Comparison {
        samples: samples.len(),
        channels: [0.0; 3],
        channel_bias: [0.0; 3],
        luminance: 0.0,
        luminance_bias: 0.0,
    };
    for ((pixel, _), expected) in samples.iter().zip(&references) {
        let got = [0, 1, 2].map(|c| f64::from(pixel[c] - NIGHT_SKY[c]));
        for c in 0..3 {
            let relative = (got[c] - expected[c]) / expected[c];
            out.channels[c] += relative.abs() / n;
            out.channel_bias[c] += relative / n;
        }
        let relative = (luminance(got) - luminance(*expected)) / luminance(*expected);
        out.luminance += relative.abs() / n;
        out.luminance_bias += relative / n;
    }
    out
}

/// Sky radiance at 50+ directions for the sun 60°, 20°, 5°, 0° and 4° below the horizon,
/// against the reference: the luminance within 5% mean relative error and ±5% bias at each
/// elevation (issue 29's bound); each channel within its measured error plus a margin.
#[test]
fn the_sky_matches_a_brute_force_integration_of_the_same_air() {
    let gpu = gpu();
    // (elevation, walks per sample as a multiple of WALKS, each channel's bound)
    // Measured on lavapipe (r, g, b): 60° 0.051 0.040 0.020, 20° 0.025 0.022 0.015, 5° 0.013
    // 0.014 0.021, 0° 0.009 0.012 0.020, -4° 0.014 0.020 0.038; the bounds about 30% above
    // (at least half a point). The luminance measured 0.037, 0.019, 0.013, 0.011, 0.015.
    let cases = [
        (60.0f32, 1, [0.065, 0.053, 0.027]),
        (20.0, 1, [0.033, 0.029, 0.020]),
        (5.0, 1, [0.018, 0.019, 0.027]),
        (0.0, 2, [0.014, 0.017, 0.026]),
        (-4.0, 8, [0.019, 0.026, 0.049]),
    ];
    let mut failures = Vec::new();
    for (elevation, walks, bounds) in cases {
        let c = compare(&gpu, &sky(elevation), walks * WALKS);
        println!(
            "sun {elevation:5.1}°, {} directions: luminance {:.4} (bias {:+.4}); \
             r {:.4} g {:.4} b {:.4} (bias {:+.4} {:+.4} {:+.4})",
            c.samples,
            c.luminance,
            c.luminance_bias,
            c.channels[0],
            c.channels[1],
            c.channels[2],
            c.channel_bias[0],
            c.channel_bias[1],
            c.channel_bias[2]
        );
        assert!(c.samples >= 50, "{} directions", c.samples);
        if c.luminance > 0.05 || c.luminance_bias.abs() > 0.05 {
            failures.push(format!("sun {elevation}°: luminance {c:?}"));
        }
        for (k, (error, bound)) in c.channels.iter().zip(bounds).enumerate() {
            if *error > bound {
                failures.push(format!("sun {elevation}°: channel {k} {c:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The transmittance table against the reference's own quadrature of the same air, at every
/// texel: within 1% where it passes more than 1/1000 (issue 29's bound; a half float's step is
/// 1/2048 of a value). The texels' rays are the table's definition (Bruneton 2017): x the
/// distance to the top between its least and most at the texel's radius, y the distance to the
/// ground's horizon, both from the first texel's centre to the last's.
#[test]
fn the_transmittance_table_matches_the_quadrature() {
    let gpu = gpu();
    let settings = sky(30.0);
    let (mut renderer, target) = float_renderer(&gpu, &settings, 16);
    render_and_read(
        &gpu,
        &mut renderer,
        &target,
        &Camera::from(&settings.camera),
        0.0,
    )
    .expect("frame");
    let table = renderer.atmosphere_tables()[0];
    let (width, height) = (table.width() as usize, table.height() as usize);
    let texels = linear_pixels(&gpu.read_texture(table, 0));
    common::assert_no_wgpu_errors(&gpu);
    let air = Air::new(&settings.atmosphere);
    let h = (air.top * air.top - air.ground * air.ground).sqrt();
    let (mut worst, mut sum, mut counted) = (0.0f64, 0.0, 0);
    for j in 0..height {
        for i in 0..width {
            let x_mu = i as f64 / (width - 1) as f64;
            let x_r = j as f64 / (height - 1) as f64;
            let rho = h * x_r;
            let r = (rho * rho + air.ground * air.ground).sqrt();
            let (d_min, d_max) = (air.top - r, rho + h);
            let d = d_min + x_mu * (d_max - d_min);
            let mu = if d > 0.0 {
                ((h * h - rho * rho - d * d) / (2.0 * r * d)).clamp(-1.0, 1.0)
            } else {
                1.0
            };
            let p = DVec3::new(0.0, r, 0.0);
            let direction = DVec3::new((1.0 - mu * mu).max(0.0).sqrt(), mu, 0.0);
            for (c, got) in texels[j * width + i][..3].iter().enumerate() {
                let expected = air.transmittance(p, direction, c);
                if expected < 1e-3 {
                    continue;
                }
                let got = f64::from(*got);
                let error = (got - expected).abs() / expected;
                worst = worst.max(error);
                sum += error;
                counted += 1;
            }
        }
    }
    println!(
        "transmittance table: {counted} texel channels over 1/1000, mean relative error {:.5}, \
         worst {worst:.5}",
        sum / counted as f64
    );
    assert!(counted > width * height, "{counted} texel channels counted");
    assert!(worst < 0.01, "worst relative error {worst:.5}");
}

/// The eye above the air (200 km up) and the sun under the horizon both draw: from space the
/// sky above the planet's limb is black but for the night's floor and the lit air and ground
/// below it are bright; after sunset (the sun 10° under) the sky is dim but not black, brightest
/// toward the sun; every value finite.
#[test]
fn space_and_night_draw() {
    let gpu = gpu();
    let size = 32;
    let read = |settings: &Settings, camera: &Camera| {
        let (mut renderer, target) = float_renderer(&gpu, settings, size);
        let pixels = linear_pixels(
            &render_and_read(&gpu, &mut renderer, &target, camera, 0.0).expect("frame"),
        );
        common::assert_no_wgpu_errors(&gpu);
        assert!(pixels.iter().flatten().all(|v| v.is_finite()), "finite");
        pixels
    };
    let luminance = |p: [f32; 4]| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    // From 200 km, looking level toward the sun (60° up): the limb lies 14° below the level.
    let mut space = sky(60.0);
    space.camera.position = [0.0, 2000.0, 0.0];
    let eye = Vec3::new(0.0, 2000.0, 0.0);
    let camera = looking(eye, 180.0, -14.0, 60.0);
    let pixels = read(&space, &camera);
    let row = |y: u32| luminance(pixels[(y * size + size / 2) as usize]);
    let (above, below) = (row(1), row(size - 2));
    let night = luminance([NIGHT_SKY[0], NIGHT_SKY[1], NIGHT_SKY[2], 0.0]);
    println!("from space: above the limb {above:.5}, below {below:.5} (night floor {night:.5})");
    assert!((above - night).abs() < 1e-3, "space is black: {above}");
    assert!(below > 20.0 * night, "the lit planet: {below}");
    // After sunset: level views toward and away from the sun.
    let dusk = sky(-10.0);
    let level = |azimuth: f32| {
        let position = Vec3::new(0.0, 1.0, 0.0);
        let camera = looking(position, azimuth, 10.0, 30.0);
        luminance(read(&dusk, &camera)[(size * size / 2 + size / 2) as usize])
    };
    let (toward, away) = (level(180.0), level(0.0));
    println!("the sun 10° under: toward it {toward:.5}, away {away:.5}");
    assert!(toward >= night && away >= night, "not black");
    assert!(toward > away, "brightest toward the sun");
}

/// The aerial perspective volume against the reference: the air's light toward the eye and its
/// transmittance from the eye to the slices ending 10.1 km and 32 km away (slices 9 and 16 of
/// 32), through 9 of its columns above the horizon (the sun 20° up, the view 5° up and 90° from
/// it, the eye 100 m up): within 5% in luminance each (issue 29's bound, at 10 and 30 km), the
/// transmittance within 1%.
#[test]
fn the_aerial_perspective_matches_the_reference() {
    use cumulo::passes::atmosphere::{AERIAL_DISTANCE_KM, AERIAL_SIZE};
    let gpu = gpu();
    let settings = sky(20.0);
    let (mut renderer, target) = float_renderer(&gpu, &settings, 16);
    let position = Vec3::new(0.0, 1.0, 0.0);
    let camera = looking(position, 90.0, 5.0, 60.0);
    render_and_read(&gpu, &mut renderer, &target, &camera, 0.0).expect("frame");
    let volume = renderer.atmosphere_tables()[4];
    let texels = linear_pixels(&gpu.read_texture(volume, 0));
    common::assert_no_wgpu_errors(&gpu);
    let n = AERIAL_SIZE as usize;
    let air = Air::new(&settings.atmosphere);
    let eye = DVec3::new(
        0.0,
        air.ground + f64::from(settings.atmosphere.altitude_km(1.0)),
        0.0,
    );
    let sun = cumulo::daylight::direction(180.0, 20.0).as_dvec3();
    let ground = DVec3::new(0.0, air.ground, 0.0);
    let e = [0, 1, 2].map(|c| f64::from(NOON_SUN) / air.transmittance(ground, DVec3::Y, c));
    // The square target's aspect is 1, as the volume's columns are the screen's.
    let matrices = CameraMatrices::from_camera(&camera, 1.0);
    let world_from_clip = matrices.clip_from_world().inverse();
    let luminance = |c: [f64; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    let mut random = Random(29);
    let mut worst = [0.0f64; 2];
    // Columns whose rays stay above the ground's horizon to 32 km (the lowest 4° up).
    for (i, j) in [
        (4, 4),
        (16, 4),
        (27, 4),
        (4, 10),
        (16, 10),
        (27, 10),
        (4, 16),
        (16, 16),
        (27, 16),
    ] {
        let ndc = [
            (i as f32 + 0.5) / n as f32 * 2.0 - 1.0,
            1.0 - (j as f32 + 0.5) / n as f32 * 2.0,
        ];
        let far = world_from_clip * Vec4::new(ndc[0], ndc[1], 1.0, 1.0);
        let view = (far.truncate() / far.w - position).normalize().as_dvec3();
        for slice in [8usize, 15] {
            let reach = f64::from(AERIAL_DISTANCE_KM) * ((slice + 1) as f64 / n as f64).powi(2);
            let texel = texels[(slice * n + j) * n + i];
            let expected = [0, 1, 2].map(|c| {
                let sight = Sight {
                    eye,
                    view,
                    sun,
                    e: e[c],
                    c,
                };
                reference_to(&air, sight, reach, 2 * WALKS, &mut random)
            });
            // The transmittance over the reach, the mean of the channels', by quadrature.
            let through = (0..3)
                .map(|c| {
                    let steps = 400;
                    let depth: f64 = (0..steps)
                        .map(|k| {
                            let t = (k as f64 + 0.5) / steps as f64 * reach;
                            air.at(eye + view * t, c).2 * reach / steps as f64
                        })
                        .sum();
                    (-depth).exp()
                })
                .sum::<f64>()
                / 3.0;
            let got = [0, 1, 2].map(|c| f64::from(texel[c]));
            let light_error = (luminance(got) / luminance(expected) - 1.0).abs();
            let through_error = (f64::from(texel[3]) / through - 1.0).abs();
            println!(
                "column ({i}, {j}) to {reach:.1} km: light {:.5} against {:.5} ({light_error:.4}), \
                 transmittance {:.4} against {through:.4}",
                luminance(got),
                luminance(expected),
                texel[3]
            );
            worst[0] = worst[0].max(light_error);
            worst[1] = worst[1].max(through_error);
        }
    }
    assert!(worst[0] < 0.05, "the air's light off by {:.4}", worst[0]);
    assert!(worst[1] < 0.01, "the transmittance off by {:.4}", worst[1]);
}

/// The aerial perspective as the clouds get it (`atmosphere_aerial` in the march): a small
/// physical cloud 15 km away (one world unit for 15 m) drawn into a premultiplied layer with
/// and without aerial perspective; each pixel it covers (coverage over 0.3) against the cloud
/// without it seen through the volume's air at the cloud's distance, `L T + (1 - T_cloud) S`,
/// the volume read back and sampled trilinearly where the march samples it. Mean luminance
/// within 1%, and the air visibly there (the cloud at least 3% changed). The cloud read 1 km
/// nearer or farther is 2.2% to 2.5% off: the check sees the depth too.
#[test]
fn the_clouds_are_seen_through_the_air() {
    let gpu = gpu();
    // A dark cloud (its droplets absorbing most light): the air's own light is then most of
    // what the eye gets from it, so the depth it is read at shows (a white cloud is close to
    // the haze's own colour, and a lookup one slice off read 0.49% from it).
    let settings = far_cloud_scene(cumulo::Lighting::Physical);
    let size = 48;
    let (plain, _) = far_cloud_layer(&gpu, &settings, false, size);
    let (seen, FarAir { volume, .. }) = far_cloud_layer(&gpu, &settings, true, size);
    common::assert_no_wgpu_errors(&gpu);
    let sample = |u: f32, v: f32, km: f32| sample_volume(&volume, u, v, km);
    let km = Vec3::from(settings.volume.position).distance(Vec3::from(settings.camera.position))
        * settings.atmosphere.meters_per_unit
        * 1e-3;
    let luminance = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let (mut error, mut changed, mut count) = (0.0f32, 0.0f32, 0usize);
    for (i, (p, q)) in plain.iter().zip(&seen).enumerate() {
        if p[3] < 0.3 {
            continue;
        }
        let (x, y) = ((i % size as usize) as f32, (i / size as usize) as f32);
        let air = sample((x + 0.5) / size as f32, (y + 0.5) / size as f32, km);
        let expected = Vec3::new(p[0], p[1], p[2]) * air.w + p[3] * air.truncate();
        let got = Vec3::new(q[0], q[1], q[2]);
        error += (luminance(got) / luminance(expected) - 1.0).abs();
        changed += (luminance(got) / luminance(Vec3::new(p[0], p[1], p[2])) - 1.0).abs();
        count += 1;
    }
    let (error, changed) = (error / count as f32, changed / count as f32);
    println!("{count} cloud pixels at {km:.1} km: {error:.4} from the expected air, changed by {changed:.4}");
    assert!(count > 100, "{count} cloud pixels");
    // Measured 0.0019 (438 pixels, changed by 0.94; 1 km off in depth 0.022 to 0.025): the
    // bound between.
    assert!(error < 0.01, "{error:.4} from L T + (1 - T) S");
    assert!(changed > 0.03, "the air changed the cloud by {changed:.4}");
}

/// The light shafts' scene: one physical cloud 1.5 km up (one world unit for 100 m), the sun
/// 15° up in the south behind it, a hazy day's aerosols (`mie_scattering` 0.02 per km), the
/// eye 100 m up 4 km north of the cloud and 1.2 km aside, looking south, 12° up, 70° wide:
/// its rays on the right pass under the cloud through the shadow the cloud casts into the
/// air, those on the left miss it. `shaft_pixels` 2 on a
/// 32x32 target gives the volume 32 columns, one per pixel (its centre the pixel's).
fn shaft_scene() -> Settings {
    let mut settings =
        common::octaves(cumulo::presets::preset("cumulus-physical").expect("preset"));
    settings.sun.visible = false;
    settings.daylight.enabled = true;
    settings.daylight.from_calendar = false;
    settings.daylight.azimuth_degrees = 180.0;
    settings.daylight.elevation_degrees = 15.0;
    settings.atmosphere.enabled = true;
    settings.atmosphere.mie_scattering = 0.02;
    settings.atmosphere.shaft_pixels = 2;
    settings.volume.position = [0.0, 15.0, 0.0];
    settings.camera.position = [-12.0, 1.0, -40.0];
    settings.camera.target = [-12.0, 1.0 + 40.0 * 12f32.to_radians().tan(), 0.0];
    settings.camera.fov_y_degrees = 70.0;
    settings.camera.far = 2000.0;
    settings
}

/// The share of the sunlight that reaches world point `world` past the clouds, as the light
/// shafts read it: the shadow map's lookup (`cumulo::shadow::transmittance`), 1 off the map,
/// faded to 1 over its edge's `SHAFT_EDGE`.
fn sunlit(map: &[[f32; 4]], size: u32, map_from_world: glam::Mat4, world: Vec3) -> f64 {
    let p = map_from_world.transform_point3(world);
    let edge = p.x.min(1.0 - p.x).min(p.y).min(1.0 - p.y);
    if edge <= 0.0 {
        return 1.0;
    }
    let through = cumulo::shadow::transmittance(map, size, map_from_world, world);
    let fade = (edge / cumulo::passes::atmosphere::SHAFT_EDGE).min(1.0);
    f64::from(1.0 + (through - 1.0) * fade)
}

/// What the clouds' shadows take from the light the air scatters once toward the eye along
/// `sight` from its first `reach` km (at most 128 km, the volume's reach, or to where the ray
/// leaves the air): the first order integrated as `reference_to` does (the midpoint rule over
/// 800 steps growing with the square of the distance, the sun's transmittance by quadrature),
/// each point's sunlight scaled by what the shadow map lets through, `sunlit(world point)`.
/// The eye's world position is `world_eye`, `units_per_km` world units a kilometre.
fn shadow_loss(
    air: &Air,
    sight: &Sight,
    reach: f64,
    world_eye: Vec3,
    units_per_km: f64,
    sunlit: &dyn Fn(Vec3) -> f64,
) -> f64 {
    let Sight {
        eye,
        view,
        sun,
        e,
        c,
    } = *sight;
    let length = air.exit(eye, view).0.min(reach).min(128.0);
    let cos = view.dot(sun);
    let (pr, pm) = (Air::rayleigh_phase(cos), air.mie_phase(cos));
    const N: usize = 800;
    let (mut depth, mut lost) = (0.0, 0.0);
    for i in 0..N {
        let (a, b) = (
            (i as f64 / N as f64).powi(2),
            ((i + 1) as f64 / N as f64).powi(2),
        );
        let dt = (b - a) * length;
        let t = 0.5 * (a + b) * length;
        let p = eye + view * t;
        let (rayleigh, mie, extinction) = air.at(p, c);
        let world = world_eye + (view * (t * units_per_km)).as_vec3();
        let shadow = 1.0 - sunlit(world);
        if shadow > 1e-6 {
            let through = (-(depth + 0.5 * extinction * dt)).exp();
            lost +=
                through * (rayleigh * pr + mie * pm) * air.transmittance(p, sun, c) * shadow * dt;
        }
        depth += extinction * dt;
    }
    e * lost
}

/// What the shafts' checks share: the reference air of the scene, the eye in it, the sun, the
/// sun above the air per channel and the view's rays per pixel of a 32x32 target.
struct ShaftSight {
    air: Air,
    eye: DVec3,
    world_eye: Vec3,
    sun: DVec3,
    e: [f64; 3],
    units_per_km: f64,
    rays: Vec<DVec3>,
}

impl ShaftSight {
    fn new(settings: &Settings, matrices: &CameraMatrices, size: u32) -> Self {
        let air = Air::new(&settings.atmosphere);
        let world_eye = Vec3::from(settings.camera.position);
        let altitude = f64::from(settings.atmosphere.altitude_km(world_eye.y));
        let ground = DVec3::new(0.0, air.ground, 0.0);
        let e = [0, 1, 2].map(|c| f64::from(NOON_SUN) / air.transmittance(ground, DVec3::Y, c));
        let (azimuth, elevation) = cumulo::daylight::angles(&settings.daylight);
        let world_from_clip = matrices.clip_from_world().inverse();
        let rays = (0..size * size)
            .map(|i| {
                let (x, y) = ((i % size) as f32, (i / size) as f32);
                let ndc = [
                    (x + 0.5) / size as f32 * 2.0 - 1.0,
                    1.0 - (y + 0.5) / size as f32 * 2.0,
                ];
                let far = world_from_clip * Vec4::new(ndc[0], ndc[1], 1.0, 1.0);
                (far.truncate() / far.w - world_eye).normalize().as_dvec3()
            })
            .collect();
        Self {
            eye: DVec3::new(0.0, air.ground + altitude, 0.0),
            air,
            world_eye,
            sun: cumulo::daylight::direction(azimuth, elevation).as_dvec3(),
            e,
            units_per_km: 1e3 / f64::from(settings.atmosphere.meters_per_unit),
            rays,
        }
    }

    /// The shadows' loss along pixel `i`'s ray from its first `reach` km, per channel.
    fn loss(&self, i: usize, reach: f64, sunlit: &dyn Fn(Vec3) -> f64) -> [f64; 3] {
        [0, 1, 2].map(|c| {
            let sight = Sight {
                eye: self.eye,
                view: self.rays[i],
                sun: self.sun,
                e: self.e[c],
                c,
            };
            shadow_loss(
                &self.air,
                &sight,
                reach,
                self.world_eye,
                self.units_per_km,
                sunlit,
            )
        })
    }
}

fn luminance(c: [f64; 3]) -> f64 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// The cloud's shadow map as the renderer made it for its last frame: its texels, side and
/// `map_from_world`.
fn shadow_map(
    gpu: &cumulo::headless::GpuContext,
    renderer: &Renderer,
) -> (Vec<[f32; 4]>, u32, glam::Mat4) {
    let shadow = renderer.cloud_shadow().expect("the cloud's shadow map");
    let bytes = gpu.read_texture(shadow.texture, 0);
    let texels = bytemuck::cast_slice::<u8, f32>(&bytes)
        .chunks_exact(4)
        .map(|t| [t[0], t[1], t[2], t[3]])
        .collect();
    (texels, shadow.texture.width(), shadow.map_from_world)
}

/// Light shafts (issue 29): a cloud between the sun and the eye shadows the air under it,
/// and the sky seen through that air loses the light the shadowed air would have scattered.
/// The sky without the shafts less the sky with them, at every pixel the cloud does not cover
/// (coverage under 0.001), against the CPU march of the same shadow map (read back) through
/// the reference air: where the shafts take at least a tenth of the most they take anywhere,
/// the luminance within 3% mean relative error (measured 1.3% over 153 pixels); where the
/// march finds no shadow (under 0.1% of that most), the sky unchanged (within 0.5% of its own
/// luminance; measured 0.21%, the half floats' step).
#[test]
fn the_light_shafts_match_a_march_through_the_shadow_map() {
    use cumulo::headless::render_frame_and_read;
    use cumulo::view::{AlphaMode, Background};
    let gpu = gpu();
    let settings = shaft_scene();
    let size = 32;
    let camera = Camera::from(&settings.camera);
    let matrices = CameraMatrices::from_camera(&camera, 1.0);
    let frame = |shafts: bool, background: Background| {
        let mut s = settings.clone();
        s.atmosphere.light_shafts = shafts;
        let (mut renderer, target) = float_renderer(&gpu, &s, size);
        let bytes = render_frame_and_read(&gpu, &mut renderer, &target, matrices, 0.0, background)
            .expect("frame");
        (linear_pixels(&bytes), renderer)
    };
    let (with, renderer) = frame(true, Background::Sky);
    let (without, _) = frame(false, Background::Sky);
    let (layer, _) = frame(true, Background::Transparent(AlphaMode::Premultiplied));
    let (map, map_size, map_from_world) = shadow_map(&gpu, &renderer);
    common::assert_no_wgpu_errors(&gpu);
    let sight = ShaftSight::new(&settings, &matrices, size);
    let lit = |world: Vec3| sunlit(&map, map_size, map_from_world, world);
    let sky: Vec<usize> = (0..(size * size) as usize)
        .filter(|&i| layer[i][3] < 1e-3)
        .collect();
    let expected: Vec<f64> = sky
        .iter()
        .map(|&i| luminance(sight.loss(i, f64::INFINITY, &lit)))
        .collect();
    let most = expected.iter().copied().fold(0.0, f64::max);
    let (mut error, mut shafts, mut worst_unshadowed, mut unshadowed) = (0.0, 0, 0.0f64, 0);
    for (&i, &expected) in sky.iter().zip(&expected) {
        let got = luminance([0, 1, 2].map(|c| f64::from(without[i][c] - with[i][c])));
        let sky_luminance = luminance([0, 1, 2].map(|c| f64::from(without[i][c])));
        if expected >= 0.1 * most {
            error += (got / expected - 1.0).abs();
            shafts += 1;
        } else if expected < 1e-3 * most {
            worst_unshadowed = worst_unshadowed.max(got.abs() / sky_luminance);
            unshadowed += 1;
        }
    }
    let error = error / shafts.max(1) as f64;
    let deepest = sky[expected.iter().position(|&e| e == most).unwrap_or(0)];
    println!(
        "{} sky pixels; the most the shadows take {most:.5} (the sky {:.5} there); {shafts} \
         in the shafts: {error:.4} mean relative error; {unshadowed} unshadowed: changed by at \
         most {worst_unshadowed:.5}",
        sky.len(),
        luminance([0, 1, 2].map(|c| f64::from(without[deepest][c])))
    );
    assert!(shafts >= 40, "{shafts} pixels in the shafts");
    assert!(unshadowed >= 20, "{unshadowed} pixels out of the shadow");
    // Measured 1.3%; the bound leaves room for another driver's rounding (without the view's
    // transmittance on the shadows' loss, the sky read 5.0% off).
    assert!(error < 0.03, "the shafts off by {error:.4}");
    assert!(
        worst_unshadowed < 0.005,
        "the sky out of the shadow changed by {worst_unshadowed:.5}"
    );
}

/// A host's wall seen through cumulo's air: a plane across the whole view at view depth
/// `depth`, drawn black and seen through `cumulo_aerial_perspective` (the shipped
/// `AERIAL_WGSL`) reading the renderer's volume, into `target` (`Rgba16Float`), its depth
/// into `depth_texture` (`Depth32Float`).
fn draw_hazy_wall(
    gpu: &cumulo::headless::GpuContext,
    renderer: &Renderer,
    encoder: &mut wgpu::CommandEncoder,
    matrices: &CameraMatrices,
    (target, depth_texture): (&wgpu::TextureView, &wgpu::TextureView),
    depth: f32,
) {
    use wgpu::util::DeviceExt;
    let device = &gpu.device;
    let aerial = renderer
        .aerial_perspective()
        .expect("the aerial perspective volume");
    let source = format!(
        "{}
         struct Host {{ clip_from_world: mat4x4f, eye: vec4f }}
         @group(0) @binding(0) var<uniform> host: Host;
         @group(0) @binding(1) var volume: texture_3d<f32>;
         @group(0) @binding(2) var volume_sampler: sampler;
         struct Out {{ @builtin(position) clip: vec4f, @location(0) world: vec3f }}
         @vertex fn vs(@location(0) p: vec3f) -> Out {{
             return Out(host.clip_from_world * vec4f(p, 1.0), p);
         }}
         @fragment fn fs(in: Out) -> @location(0) vec4f {{
             let air = cumulo_aerial_perspective(volume, volume_sampler, host.clip_from_world,
                 host.eye.xyz, host.eye.w, in.world);
             return vec4f(vec3f(0.0) * air.a + air.rgb, 1.0);
         }}",
        cumulo::atmosphere::AERIAL_WGSL
    );
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("Host::hazy_wall"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("Host::hazy_wall"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 12,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3],
            })],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::TextureFormat::Rgba16Float.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let clip_from_world = matrices.clip_from_world();
    let mut values = clip_from_world.to_cols_array().to_vec();
    values.extend(matrices.position().extend(aerial.km_per_unit).to_array());
    let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("Host::hazy_wall_uniforms"),
        contents: bytemuck::cast_slice(&values),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("Host::hazy_wall"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(aerial.view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ],
    });
    // The plane at the view depth, over NDC [-1.5, 1.5]².
    let p = matrices.clip_from_view * Vec4::new(0.0, 0.0, -depth, 1.0);
    let z = p.z / p.w;
    let world_from_clip = clip_from_world.inverse();
    let at = |x: f32, y: f32| {
        world_from_clip
            .project_point3(Vec3::new(x, y, z))
            .to_array()
    };
    let (a, b, c, d) = (at(-1.5, -1.5), at(1.5, -1.5), at(1.5, 1.5), at(-1.5, 1.5));
    let corners = [a, b, c, a, c, d];
    let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("Host::hazy_wall_vertices"),
        contents: bytemuck::cast_slice(&corners.concat()),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("Host::hazy_wall"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth_texture,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    pass.set_pipeline(&pipeline);
    pass.set_bind_group(0, &group, &[]);
    pass.set_vertex_buffer(0, vertices.slice(..));
    pass.draw(0..6, 0..1);
}

/// A shaft ends at the host's depth (issue 29): a host draws a black wall across the view
/// 2 km away (its view depth 20 units), seen through cumulo's air (`cumulo_aerial_perspective`
/// between `prepare_view` and `render_frame`, as docs/INTEGRATION.md does), in the shafts'
/// scene, with its depth handed to the frame. The wall without the shafts less the wall with
/// them, per pixel where the shadows take at least a tenth of the most they take before it,
/// against the CPU march of the shadow map stopped at the wall: within 5% mean relative error
/// (measured 3.3%: the volume is read between two of its slices there); and the march not
/// stopped at the wall (through the shadow behind it as well) at least 20% off (measured 34%),
/// so the check tells the two apart.
#[test]
fn a_shaft_ends_at_the_hosts_depth() {
    use cumulo::view::{Background, DepthEncoding, FrameInputs, SceneDepth, Target};
    let gpu = gpu();
    let settings = shaft_scene();
    let size = 32;
    let camera = Camera::from(&settings.camera);
    let matrices = CameraMatrices::from_camera(&camera, 1.0);
    let wall = 20.0;
    let texture = |format, usage| {
        gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("Host::texture"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
            view_formats: &[],
        })
    };
    let frame = |shafts: bool| {
        let mut s = settings.clone();
        s.atmosphere.light_shafts = shafts;
        let format = wgpu::TextureFormat::Rgba16Float;
        let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, &s).expect("renderer");
        let target = texture(format, wgpu::TextureUsages::COPY_SRC);
        let depth = texture(
            wgpu::TextureFormat::Depth32Float,
            wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let (target_view, depth_view) = (
            target.create_view(&Default::default()),
            depth.create_view(&Default::default()),
        );
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        renderer
            .prepare_view(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &matrices,
                (size, size),
                0.0,
            )
            .expect("prepare_view");
        draw_hazy_wall(
            &gpu,
            &renderer,
            &mut encoder,
            &matrices,
            (&target_view, &depth_view),
            wall,
        );
        let inputs = FrameInputs {
            target: Target {
                view: &target_view,
                width: size,
                height: size,
            },
            camera: matrices,
            time: 0.0,
            scene_depth: Some(SceneDepth {
                texture: &depth,
                encoding: DepthEncoding::Projected,
            }),
            background: Background::Sky,
        };
        renderer
            .render_frame(&gpu.device, &gpu.queue, &mut encoder, &inputs)
            .expect("frame");
        gpu.queue.submit([encoder.finish()]);
        let pixels = linear_pixels(&gpu.read_texture(&target, 0));
        (pixels, renderer)
    };
    let (with, renderer) = frame(true);
    let (without, _) = frame(false);
    let (map, map_size, map_from_world) = shadow_map(&gpu, &renderer);
    common::assert_no_wgpu_errors(&gpu);
    let sight = ShaftSight::new(&settings, &matrices, size);
    let lit = |world: Vec3| sunlit(&map, map_size, map_from_world, world);
    let forward = matrices.forward().as_dvec3();
    let km_per_unit = f64::from(settings.atmosphere.meters_per_unit) * 1e-3;
    let n = (size * size) as usize;
    let to_wall: Vec<f64> = (0..n)
        .map(|i| wall as f64 / sight.rays[i].dot(forward) * km_per_unit)
        .collect();
    let stopped: Vec<f64> = (0..n)
        .map(|i| luminance(sight.loss(i, to_wall[i], &lit)))
        .collect();
    let most = stopped.iter().copied().fold(0.0, f64::max);
    let (mut error, mut beyond, mut count) = (0.0, 0.0, 0);
    for i in 0..n {
        if stopped[i] < 0.1 * most {
            continue;
        }
        let got = luminance([0, 1, 2].map(|c| f64::from(without[i][c] - with[i][c])));
        let through = luminance(sight.loss(i, f64::INFINITY, &lit));
        error += (got / stopped[i] - 1.0).abs();
        beyond += (got / through - 1.0).abs();
        count += 1;
    }
    let (error, beyond) = (error / count.max(1) as f64, beyond / count.max(1) as f64);
    println!(
        "{count} wall pixels in the shafts (the most the shadows take before the wall \
         {most:.5}): {error:.4} from the march stopped at the wall, {beyond:.4} from the march \
         through it"
    );
    assert!(count >= 40, "{count} wall pixels in the shafts");
    assert!(error < 0.05, "the shafts before the wall off by {error:.4}");
    assert!(
        beyond > 0.2,
        "the shafts behind the wall are {beyond:.4} from it"
    );
}

/// The 32x32x32 aerial perspective volume read back (`texels`) at screen share (u, v) and
/// distance `km`, trilinearly, as the march and the billboards sample it.
fn sample_volume(texels: &[[f32; 4]], u: f32, v: f32, km: f32) -> Vec4 {
    use cumulo::passes::atmosphere::{AERIAL_DISTANCE_KM, AERIAL_SIZE};
    let n = AERIAL_SIZE as f32;
    let w = (km / AERIAL_DISTANCE_KM).sqrt() * n;
    // Texel k of the depth holds the end of slice k, where w = k + 1.
    let at = [u * n - 0.5, v * n - 0.5, w - 1.0].map(|x| x.clamp(0.0, n - 1.0));
    let base = at.map(|x| (x.floor() as usize).min(AERIAL_SIZE as usize - 2));
    let f = [0, 1, 2].map(|a| at[a] - base[a] as f32);
    let mut out = Vec4::ZERO;
    for corner in 0..8 {
        let o = [corner & 1, (corner >> 1) & 1, corner >> 2];
        let weight: f32 = (0..3)
            .map(|a| if o[a] == 1 { f[a] } else { 1.0 - f[a] })
            .product();
        let n = AERIAL_SIZE as usize;
        let texel = texels[((base[2] + o[2]) * n + base[1] + o[1]) * n + base[0] + o[0]];
        out += Vec4::from(texel) * weight;
    }
    out
}

/// The aerial perspective volume read back after a frame, and the exposure the frame drew with.
struct FarAir {
    volume: Vec<[f32; 4]>,
    exposure: f32,
}

/// `settings` (with `aerial_perspective` as given) drawn into a premultiplied `Rgba16Float`
/// layer `size` square: its pixels, and the air it was drawn through.
fn far_cloud_layer(
    gpu: &cumulo::headless::GpuContext,
    settings: &Settings,
    aerial: bool,
    size: u32,
) -> (Vec<[f32; 4]>, FarAir) {
    use cumulo::headless::render_frame_and_read;
    use cumulo::view::{AlphaMode, Background};
    let mut s = settings.clone();
    s.atmosphere.aerial_perspective = aerial;
    let (mut renderer, target) = float_renderer(gpu, &s, size);
    let camera = Camera::from(&s.camera);
    let matrices = CameraMatrices::from_camera(&camera, 1.0);
    let background = Background::Transparent(AlphaMode::Premultiplied);
    let bytes = render_frame_and_read(gpu, &mut renderer, &target, matrices, 0.0, background)
        .expect("frame");
    let air = FarAir {
        volume: linear_pixels(&gpu.read_texture(renderer.atmosphere_tables()[4], 0)),
        exposure: renderer.effective_settings().physical.exposure,
    };
    (linear_pixels(&bytes), air)
}

/// A dark cloud 15 km away seen through the air (the scene of `the_clouds_are_seen_through_the_air`).
fn far_cloud_scene(lighting: cumulo::Lighting) -> Settings {
    let mut settings =
        common::octaves(cumulo::presets::preset("cumulus-physical").expect("preset"));
    settings.lighting = lighting;
    settings.sun.visible = false;
    settings.physical.albedo = 0.2;
    settings.daylight.enabled = true;
    settings.daylight.elevation_degrees = 30.0;
    settings.atmosphere.enabled = true;
    settings.atmosphere.meters_per_unit = 15.0;
    settings.volume.position = [0.0, 133.0, -1000.0];
    settings.camera.position = [0.0, 1.0, 0.0];
    settings.camera.target = settings.volume.position;
    settings.camera.fov_y_degrees = 2.0;
    settings.camera.far = 5000.0;
    settings
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

fn aces(x: f32) -> f32 {
    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// Paper lighting's clouds seen through the air (issue 29): the same far cloud drawn with the
/// paper's lighting into a premultiplied layer with and without aerial perspective. Paper
/// lighting is display-referred, so its colour is faded, in display-linear light, toward the
/// haze's own display colour (the air's light over its opacity, exposed and tone-mapped with
/// ACES as the sky is) by the air's opacity: each covered pixel (coverage over 0.3) against
/// the plain cloud faded so with the volume read back at the cloud's centre (the cloud is 300 m
/// deep at 15 km): mean luminance within 0.5%, and the air visibly there (the colour changed by
/// over 5% of its length).
#[test]
fn paper_clouds_are_seen_through_the_air() {
    let gpu = gpu();
    let mut settings = far_cloud_scene(cumulo::Lighting::Paper);
    // Every billboard the same colour (the sun's tint; no noise, no cone trace), so that the
    // blend of the faded billboards is the faded blend: with them on, the mix of sRGB-encoded
    // colours, each faded in linear light, read 4.1% from the pixel's mix faded.
    settings.noise.enabled = false;
    settings.cone_trace.enabled = false;
    // A low sun: the cloud's tint orange, far from the haze's blue-white.
    settings.daylight.elevation_degrees = 6.0;
    let size = 48;
    let (plain, _) = far_cloud_layer(&gpu, &settings, false, size);
    let (seen, FarAir { volume, exposure }) = far_cloud_layer(&gpu, &settings, true, size);
    common::assert_no_wgpu_errors(&gpu);
    assert_eq!(settings.physical.tone_map, cumulo::settings::ToneMap::Aces);
    let km = Vec3::from(settings.volume.position).distance(Vec3::from(settings.camera.position))
        * settings.atmosphere.meters_per_unit
        * 1e-3;
    let luminance = |c: [f32; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    let (mut error, mut changed, mut count) = (0.0f32, 0.0f32, 0usize);
    for (i, (p, q)) in plain.iter().zip(&seen).enumerate() {
        if p[3] < 0.3 || q[3] < 0.3 {
            continue;
        }
        let (x, y) = ((i % size as usize) as f32, (i / size as usize) as f32);
        let air = sample_volume(
            &volume,
            (x + 0.5) / size as f32,
            (y + 0.5) / size as f32,
            km,
        );
        let opacity = 1.0 - air.w;
        // The layer holds display values (sRGB-encoded) premultiplied by coverage.
        let expected = [0, 1, 2].map(|c| {
            let haze = aces(air[c] / opacity * exposure);
            let plain = srgb_to_linear(p[c] / p[3]);
            linear_to_srgb(plain * air.w + opacity * haze)
        });
        let got = [0, 1, 2].map(|c| q[c] / q[3]);
        let before = [0, 1, 2].map(|c| p[c] / p[3]);
        error += (luminance(got) / luminance(expected) - 1.0).abs();
        changed += Vec3::from(got).distance(Vec3::from(before)) / Vec3::from(before).length();
        count += 1;
    }
    let (error, changed) = (error / count as f32, changed / count as f32);
    println!("{count} paper cloud pixels at {km:.1} km: {error:.4} from the faded colour, changed by {changed:.4}");
    assert!(count > 100, "{count} cloud pixels");
    // Measured 0.0002; the bound leaves room for another driver's rounding.
    assert!(error < 0.005, "{error:.4} from the faded colour");
    assert!(changed > 0.05, "the air changed the cloud by {changed:.4}");
}
