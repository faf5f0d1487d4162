//! Research prototype (issue 27): multiple scattering computed on the lighting grid by
//! flux-limited diffusion (Koerner et al. 2014), on the CPU, against the path-traced scenes.
//! The GPU makes the extinction grid and the single-scattering lighting grid; this solves the
//! diffusion for the orders above the first and marches the view on the CPU.
//!
//! ```sh
//! cargo run --release -p cumulo --example ms_prototype -- [--scenes a,b] [key=value ...]
//! #   mode=0: the octave model (the GPU's lighting grid through the CPU port), as a check
//! #   mode=1: flux-limited diffusion, cascaded Jacobi 8³ → 64³ (iterations=N at the finest,
//! #           doubled per coarser level; limiter=0|1, similarity=0|1, p1=0|1)
//! #   mode=2: Monte Carlo random walks from every point of an iterations³ grid
//! #           (MS_PATHS paths a point; p1=0|1)
//! #   mode=3: the same walks from the camera (a path tracer on the grids), every 4th pixel
//! #   mode=4: photons through every cloud, their tracks in an iterations³ grid (MS_PHOTONS;
//! #           p1=0|1, p2=0|1: the radiance's second moment, its band of the phase too)
//! # MS_VACUUM=σ: cells of σt' below σ are vacuum (mode 1); MS_DEBUG=1 prints ∫φ per level
//! # the walks' sky at each collision: the six interpolated transmittances evenly (default),
//! #   MS_LOBE_SKY=1 (through the GPU's lobes; MS_LOG_SKY=1: from interpolated optical
//! #   depths), MS_EXACT_SKY=1 (one phase-drawn direction, marched)
//! # MS_SKY_IN_GRID=1: the sky's own light at each grid point in the grid's J (mode 2), and
//! #   MS_ALL_POINTS=1 walks from empty points too; MS_MAX_BOUNCES=n; MS_EXACT_SUN=1
//! # MS_BLUR=1: a 3³ box filter of the walks' grid
//! # the best so far: MS_EXACT_SKY=1 MS_SKY_IN_GRID=1 MS_ALL_POINTS=1 mode=2 iterations=32 p1=1
//! ```
//!
//! Findings of 2026-12-20 are in docs/PHYSICAL.md, "Computed multiple scattering: first
//! trials". Not part of the renderer.

#[path = "../tests/physical_scenes/mod.rs"]
mod physical_scenes;

use cumulo::headless::{render_frame_and_read, GpuContext, OffscreenTarget};
use cumulo::reference::{physical_march, view_ray_ndc, PhysicalGrids};
use cumulo::uniforms::FrameUniforms;
use cumulo::{AlphaMode, Background, Camera, CameraMatrices, Renderer, Settings};
use glam::{Vec2, Vec3, Vec4};
use physical_scenes::{luminance, reference, FIT, FRESH, HEIGHT, HELD_OUT, WIDTH};
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug)]
struct Knobs {
    /// Iterations at the finest level (coarser levels get more).
    iterations: u32,
    /// Use the flux limiter (else classical diffusion).
    limiter: bool,
    /// Weight of the P1 (flux) term in the view's in-scattering.
    p1: f32,
    /// Weight of the P2 (second moment) term, mode 4.
    p2: f32,
    /// Use the similarity relation (σt' = σt (1 - g albedo)) for the diffusion.
    similarity: bool,
    /// Scale on the computed multiple scattering (1: none).
    scale: f32,
    /// 0: the octave model (the GPU's, through the port), 1: diffusion.
    mode: u32,
}

/// One cloud's solve: φ (rgb) per grid point and the flux direction per point.
struct Solved {
    grids: PhysicalGrids,
    phi: Vec<Vec3>,
    flux: Vec<Vec3>,
    /// The radiance's second moment over φ (xx, yy, zz, xy, xz, yz; trace 1), mode 4 only.
    second: Vec<[f32; 6]>,
}

/// Cells of less optical depth (σt' h) than this are vacuum: φ = 0, light leaving into them
/// does not return.
const VACUUM: f32 = 0.01;

/// σt' below which a cell is vacuum: `MS_VACUUM` per world unit if set, else VACUUM / h.
fn vacuum(h: f32) -> f32 {
    std::env::var("MS_VACUUM")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(VACUUM / h)
}

fn idx(r: usize, x: usize, y: usize, z: usize) -> usize {
    (z * r + y) * r + x
}

/// Levermore–Pomraning: D from σt', φ and |∇φ| (per world unit).
fn diffusion_coefficient(sigma: f32, phi: f32, grad: f32, limiter: bool) -> f32 {
    if !limiter {
        return 1.0 / (3.0 * sigma.max(1e-4));
    }
    let x = grad / (sigma * phi).max(1e-12);
    if x < 1e-3 {
        return 1.0 / (3.0 * sigma.max(1e-6));
    }
    let lambda_x = 1.0 / x.tanh() - 1.0 / x; // λ(x) x
    lambda_x * phi / grad.max(1e-12)
}

/// Solves −∇·(D∇φ) + σa φ = S on a grid of `r`³ points of spacing `h`, Marshak boundaries at
/// the box, from `phi` (the initial guess), Jacobi with D lagged.
#[allow(clippy::too_many_arguments)]
fn relax(
    r: usize,
    h: f32,
    sigma_t: &[f32],
    sigma_a: &[f32],
    source: &[Vec3],
    phi: &mut Vec<Vec3>,
    iterations: u32,
    limiter: bool,
) {
    let lum = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let mut next = phi.clone();
    let mut d = vec![0.0f32; r * r * r];
    for _ in 0..iterations {
        // D per point from the current φ (central differences, luminance).
        for z in 0..r {
            for y in 0..r {
                for x in 0..r {
                    let i = idx(r, x, y, z);
                    let at = |x: usize, y: usize, z: usize| lum(phi[idx(r, x, y, z)]);
                    let g = |a: f32, b: f32, span: f32| (a - b) / (span * h);
                    let (xm, xp) = (x.saturating_sub(1), (x + 1).min(r - 1));
                    let (ym, yp) = (y.saturating_sub(1), (y + 1).min(r - 1));
                    let (zm, zp) = (z.saturating_sub(1), (z + 1).min(r - 1));
                    let grad = Vec3::new(
                        g(at(xp, y, z), at(xm, y, z), (xp - xm).max(1) as f32),
                        g(at(x, yp, z), at(x, ym, z), (yp - ym).max(1) as f32),
                        g(at(x, y, zp), at(x, y, zm), (zp - zm).max(1) as f32),
                    )
                    .length();
                    d[i] = diffusion_coefficient(sigma_t[i], lum(phi[i]), grad, limiter);
                }
            }
        }
        for z in 0..r {
            for y in 0..r {
                for x in 0..r {
                    let i = idx(r, x, y, z);
                    if sigma_t[i] < vacuum(h) {
                        next[i] = Vec3::ZERO;
                        continue;
                    }
                    let mut numerator = source[i];
                    let mut denominator = sigma_a[i];
                    // Marshak at a face to vacuum: F = φ_face / 2, in series with the half
                    // cell from the centre: F = φ_i / (h / (2 D_i) + 2).
                    let marshak = 1.0 / (h * (h / (2.0 * d[i]) + 2.0));
                    let neighbours = [
                        (x > 0).then(|| idx(r, x - 1, y, z)),
                        (x + 1 < r).then(|| idx(r, x + 1, y, z)),
                        (y > 0).then(|| idx(r, x, y - 1, z)),
                        (y + 1 < r).then(|| idx(r, x, y + 1, z)),
                        (z > 0).then(|| idx(r, x, y, z - 1)),
                        (z + 1 < r).then(|| idx(r, x, y, z + 1)),
                    ];
                    for n in neighbours {
                        match n.filter(|&j| sigma_t[j] >= vacuum(h)) {
                            Some(j) => {
                                let face = 2.0 * d[i] * d[j] / (d[i] + d[j]).max(1e-12);
                                numerator += phi[j] * (face / (h * h));
                                denominator += face / (h * h);
                            }
                            None => denominator += marshak,
                        }
                    }
                    next[i] = numerator / denominator.max(1e-12);
                }
            }
        }
        std::mem::swap(phi, &mut next);
    }
}

/// Halves a grid (mean of 2³).
fn restrict<T: Copy + std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T>>(
    r: usize,
    v: &[T],
) -> Vec<T> {
    let h = r / 2;
    let mut out = Vec::with_capacity(h * h * h);
    for z in 0..h {
        for y in 0..h {
            for x in 0..h {
                let mut s = v[idx(r, 2 * x, 2 * y, 2 * z)] * 0.0;
                for c in 0..8 {
                    s = s + v[idx(r, 2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + (c >> 2))];
                }
                out.push(s * 0.125);
            }
        }
    }
    out
}

/// Doubles a grid (nearest: each point's value to its 8 children).
fn prolong(r: usize, v: &[Vec3]) -> Vec<Vec3> {
    let f = 2 * r;
    let mut out = vec![Vec3::ZERO; f * f * f];
    for z in 0..f {
        for y in 0..f {
            for x in 0..f {
                out[idx(f, x, y, z)] = v[idx(r, x / 2, y / 2, z / 2)];
            }
        }
    }
    out
}

fn solve(settings: &Settings, grids: PhysicalGrids, knobs: &Knobs) -> Solved {
    let r = grids.resolution as usize;
    let n = r * r * r;
    let p = &settings.physical;
    let albedo = p.albedo;
    let g = p.forward_weight * p.forward_g + (1.0 - p.forward_weight) * p.back_g;
    let extent = grids.bounds_max - grids.bounds_min;
    let h = extent.x / r as f32;
    let sun = Vec3::from(p.sun_irradiance);
    let (top, bottom) = (Vec3::from(p.sky_top), Vec3::from(p.sky_bottom));
    let mut sigma_t = vec![0.0f32; n];
    let mut sigma_a = vec![0.0f32; n];
    let mut source = vec![Vec3::ZERO; n];
    for i in 0..n {
        let st = grids.density[i];
        let sun_part = grids.lighting[i];
        let sky_part = grids.lighting[i + n];
        let tau_sun = sun_part[0];
        // +x, -x, +y, -y, +z, -z transmittances (single scattering: exp(-τ_k)).
        let m = [
            sky_part[0],
            sky_part[1],
            sky_part[2],
            sky_part[3],
            sun_part[2],
            sun_part[3],
        ];
        let colours = [bottom, bottom, top, bottom, bottom, bottom];
        let sky: Vec3 = m.iter().zip(colours).map(|(&t, c)| c * t).sum::<Vec3>() * (4.0 * PI / 6.0);
        let reduced = sun * (-tau_sun).exp() + sky;
        let ss = albedo * st;
        source[i] = reduced * ss;
        let reduced_t = if knobs.similarity {
            st * (1.0 - g * albedo)
        } else {
            st
        };
        sigma_t[i] = reduced_t;
        sigma_a[i] = st * (1.0 - albedo);
    }
    // Cascade: 8³ → 16³ → 32³ → r³.
    let mut levels = vec![(r, sigma_t.clone(), sigma_a.clone(), source.clone())];
    while levels.last().map_or(0, |l| l.0) > 8 {
        let (lr, st, sa, s) = levels.last().expect("a level");
        let lr = *lr;
        levels.push((lr / 2, restrict(lr, st), restrict(lr, sa), restrict(lr, s)));
    }
    let mut phi: Vec<Vec3> = vec![Vec3::ZERO; 8 * 8 * 8];
    let coarsest = levels.len() - 1;
    for (k, (lr, st, sa, s)) in levels.iter().enumerate().rev() {
        if phi.len() != lr * lr * lr {
            phi = prolong(lr / 2, &phi);
        }
        let lh = extent.x / *lr as f32;
        let iterations = knobs.iterations * (1 << (k.min(coarsest))) as u32;
        relax(*lr, lh, st, sa, s, &mut phi, iterations, knobs.limiter);
        if std::env::var("MS_DEBUG").is_ok() {
            let total: f32 = phi.iter().map(|c| c.y).sum::<f32>() * lh * lh * lh;
            eprintln!("    level {lr}³: {iterations} iterations, ∫φ {total:.3}");
        }
    }
    // The flux direction, -D∇φ / φ, luminance.
    let lum = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let mut flux = vec![Vec3::ZERO; n];
    for z in 0..r {
        for y in 0..r {
            for x in 0..r {
                let i = idx(r, x, y, z);
                let at = |x: usize, y: usize, z: usize| lum(phi[idx(r, x, y, z)]);
                let (xm, xp) = (x.saturating_sub(1), (x + 1).min(r - 1));
                let (ym, yp) = (y.saturating_sub(1), (y + 1).min(r - 1));
                let (zm, zp) = (z.saturating_sub(1), (z + 1).min(r - 1));
                let grad = Vec3::new(
                    (at(xp, y, z) - at(xm, y, z)) / ((xp - xm).max(1) as f32 * h),
                    (at(x, yp, z) - at(x, ym, z)) / ((yp - ym).max(1) as f32 * h),
                    (at(x, y, zp) - at(x, y, zm)) / ((zp - zm).max(1) as f32 * h),
                );
                let phi_l = lum(phi[i]).max(1e-9);
                let d = diffusion_coefficient(sigma_t[i], phi_l, grad.length(), knobs.limiter);
                flux[i] = (-d * grad / phi_l).clamp_length_max(1.0);
            }
        }
    }
    Solved {
        grids,
        phi,
        flux,
        second: Vec::new(),
    }
}

/// Monte Carlo (mode 2): at every point of a `res`³ grid over the box, `paths` random walks
/// through the extinction grid; each collision adds albedo^k times the single scattering there
/// (the sun through the τ_sun grid, the sky through the six transmittances), so the mean is the
/// in-scattered radiance of the orders above the first, averaged over directions (J_ms), and
/// the mean of the first direction times it the P1 term.
fn solve_mc(
    settings: &Settings,
    grids: PhysicalGrids,
    res: usize,
    paths: u32,
    u: &FrameUniforms,
    camera: &[(usize, Vec3, Vec3)],
) -> (Solved, Vec<(usize, Vec3)>) {
    let p = &settings.physical;
    let r = grids.resolution as usize;
    let n = r * r * r;
    let albedo = p.albedo;
    let sun = Vec3::from(p.sun_irradiance);
    let (top, bottom) = (Vec3::from(p.sky_top), Vec3::from(p.sky_bottom));
    let light = Vec4::from(u.light_direction).truncate();
    let lo = grids.bounds_min;
    let extent = grids.bounds_max - grids.bounds_min;
    let h = extent.x / r as f32;
    let sigma_at = |x: Vec3| -> f32 {
        let uvw = (x - lo) / extent;
        trilinear(r, uvw, |a, b, c| grids.density[idx(r, a, b, c)])
    };
    let exact_sun = std::env::var("MS_EXACT_SUN").is_ok();
    let single_at = |x: Vec3, toward: Vec3| -> Vec3 {
        let uvw = (x - lo) / extent;
        let lit = trilinear(r, uvw, |a, b, c| {
            Vec4::from(grids.lighting[idx(r, a, b, c)])
        });
        let sky4 = trilinear(r, uvw, |a, b, c| {
            Vec4::from(grids.lighting[idx(r, a, b, c) + n])
        });
        let m = [sky4.x, sky4.y, sky4.z, sky4.w, lit.z, lit.w];
        let colours = [bottom, bottom, top, bottom, bottom, bottom];
        let sky: Vec3 = m.iter().zip(colours).map(|(&t, col)| col * t).sum::<Vec3>() / 6.0;
        let cos = light.dot(toward);
        let phase =
            p.forward_weight * hg(p.forward_g, cos) + (1.0 - p.forward_weight) * hg(p.back_g, cos);
        let tau_sun = if exact_sun {
            // Marched toward the sun through the trilinear grid, out of the box.
            let step = h * 0.25;
            let (mut tau, mut t) = (0.0, 0.5 * step);
            loop {
                let q = x - light * t;
                let uvw = (q - lo) / extent;
                if uvw.cmplt(Vec3::ZERO).any() || uvw.cmpgt(Vec3::ONE).any() {
                    break tau;
                }
                tau += trilinear(r, uvw, |a, b, c| grids.density[idx(r, a, b, c)]) * step;
                t += step;
            }
        } else {
            lit.x
        };
        sun * phase * (-tau_sun).exp() + sky
    };
    let exact_sky = std::env::var("MS_EXACT_SKY").is_ok();
    let lobe_sky = std::env::var("MS_LOBE_SKY").is_ok();
    // The GPU's `sky_scattering` (one order) at x for a path going along `dir`.
    let log_sky = std::env::var("MS_LOG_SKY").is_ok();
    let depth = |t: f32| -(t.max(1e-7)).ln();
    let sky_lobes = |x: Vec3, dir: Vec3| -> Vec3 {
        let uvw = (x - lo) / extent;
        let (lit, sky4) = if log_sky {
            // Interpolate the optical depths, then take the transmittance.
            let lit = trilinear(r, uvw, |a, b, c| {
                let t = grids.lighting[idx(r, a, b, c)];
                Vec4::new(t[0], t[1], depth(t[2]), depth(t[3]))
            });
            let sky = trilinear(r, uvw, |a, b, c| {
                let t = grids.lighting[idx(r, a, b, c) + n];
                Vec4::new(depth(t[0]), depth(t[1]), depth(t[2]), depth(t[3]))
            });
            let e = |v: f32| (-v).exp();
            (
                Vec4::new(lit.x, lit.y, e(lit.z), e(lit.w)),
                Vec4::new(e(sky.x), e(sky.y), e(sky.z), e(sky.w)),
            )
        } else {
            (
                trilinear(r, uvw, |a, b, c| {
                    Vec4::from(grids.lighting[idx(r, a, b, c)])
                }),
                trilinear(r, uvw, |a, b, c| {
                    Vec4::from(grids.lighting[idx(r, a, b, c) + n])
                }),
            )
        };
        sky_through_lobes(p, [sky4.x, sky4.y, sky4.z, sky4.w, lit.z, lit.w], dir)
    };
    let sun_only = |x: Vec3, toward: Vec3| -> Vec3 {
        let uvw = (x - lo) / extent;
        let lit = trilinear(r, uvw, |a, b, c| {
            Vec4::from(grids.lighting[idx(r, a, b, c)])
        });
        let cos = light.dot(toward);
        let phase =
            p.forward_weight * hg(p.forward_g, cos) + (1.0 - p.forward_weight) * hg(p.back_g, cos);
        sun * phase * (-lit.x).exp()
    };
    let inside = |x: Vec3| {
        let uvw = (x - lo) / extent;
        uvw.cmpge(Vec3::ZERO).all() && uvw.cmple(Vec3::ONE).all()
    };
    // Free flight from x along d: the collision point, or None out of the box.
    let step = h * 0.5;
    let flight = |x: Vec3, d: Vec3, rng: &mut cumulo::scene::SeededRng| -> Option<Vec3> {
        let target = -(1.0 - rng.next_unit().min(0.999_999)).ln();
        let mut tau = 0.0;
        let mut t = 0.0;
        let mut prev = sigma_at(x);
        loop {
            let q = x + d * (t + step);
            if !inside(q) {
                return None;
            }
            let now = sigma_at(q);
            let add = 0.5 * (prev + now) * step;
            if tau + add >= target {
                let f = (target - tau) / add.max(1e-9);
                return Some(x + d * (t + f * step));
            }
            tau += add;
            t += step;
            prev = now;
        }
    };
    let uniform_dir = |rng: &mut cumulo::scene::SeededRng| {
        let z = 2.0 * rng.next_unit() - 1.0;
        let a = 2.0 * PI * rng.next_unit();
        let s = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(s * a.cos(), s * a.sin(), z)
    };
    let scatter = |d: Vec3, rng: &mut cumulo::scene::SeededRng| scatter_two_lobes(p, d, rng);
    // Mode 3: the same walks from the camera (a path tracer on the grids, with the grids'
    // sun and sky for next-event estimation), for the pixels asked.
    let walk = |start: Vec3, first: Vec3, rng: &mut cumulo::scene::SeededRng| -> Option<Vec3> {
        let mut d = first;
        let mut at = start;
        let mut weight = 1.0f32;
        let mut contribution = Vec3::ZERO;
        let most: u32 = std::env::var("MS_MAX_BOUNCES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(256);
        for bounce in 0..most {
            let Some(y) = flight(at, d, rng) else {
                if bounce == 0 {
                    return None;
                }
                break;
            };
            weight *= albedo;
            if lobe_sky {
                contribution += weight * (sun_only(y, -d) + sky_lobes(y, d));
            } else if exact_sky {
                // The sun as before, the sky by one phase sample: light travelling along w
                // toward -d, w drawn from the phase about -d, its transmittance marched.
                let w = scatter(-d, rng);
                let (mut tau, mut t) = (0.0f32, 0.5 * h * 0.5);
                let transmittance = loop {
                    let q = y - w * t;
                    if !inside(q) {
                        break (-tau).exp();
                    }
                    tau += sigma_at(q) * h * 0.5;
                    t += h * 0.5;
                };
                contribution += weight * (sun_only(y, -d) + top * transmittance);
            } else {
                contribution += weight * single_at(y, -d);
            }
            if bounce > 4 {
                if rng.next_unit() > 0.9 {
                    break;
                }
                weight /= 0.9;
            }
            d = scatter(d, rng);
            at = y;
        }
        Some(contribution)
    };
    let mut traced = Vec::new();
    let mut rng = cumulo::scene::SeededRng::new(99);
    for &(pixel, eye, dir) in camera {
        let span = cumulo::reference::ray_box_span(lo, grids.bounds_max, eye, dir);
        let mut sum = Vec3::ZERO;
        if span.y > span.x.max(0.0) {
            let start = eye + dir * (span.x.max(0.0) + 1e-4);
            for _ in 0..paths {
                sum += walk(start, dir, &mut rng).unwrap_or(top);
            }
            sum /= paths as f32;
        } else {
            sum = top;
        }
        traced.push((pixel, sum));
    }
    if !camera.is_empty() {
        return (
            Solved {
                grids,
                phi: Vec::new(),
                flux: Vec::new(),
                second: Vec::new(),
            },
            traced,
        );
    }
    let sky_in_grid = std::env::var("MS_SKY_IN_GRID").is_ok();
    let m = res * res * res;
    let mut phi = vec![Vec3::ZERO; m];
    let mut flux = vec![Vec3::ZERO; m];
    use std::sync::Mutex;
    let out = Mutex::new((&mut phi, &mut flux));
    std::thread::scope(|scope| {
        let threads = 2;
        for tid in 0..threads {
            let out = &out;
            let walk = &walk;
            let uniform_dir = &uniform_dir;
            let inside = &inside;
            let sigma_at = &sigma_at;
            scope.spawn(move || {
                let mut rng = cumulo::scene::SeededRng::new(1234 + tid as u64);
                let mut local = Vec::new();
                for i in (tid..m).step_by(threads) {
                    let (x, y, z) = (i % res, (i / res) % res, i / (res * res));
                    let centre =
                        lo + (Vec3::new(x as f32, y as f32, z as f32) + 0.5) / res as f32 * extent;
                    if sigma_at(centre) <= 1e-4 && std::env::var("MS_ALL_POINTS").is_err() {
                        local.push((i, Vec3::ZERO, Vec3::ZERO));
                        continue;
                    }
                    let (mut sum, mut fsum) = (Vec3::ZERO, Vec3::ZERO);
                    for _ in 0..paths {
                        let first = uniform_dir(&mut rng);
                        let mut contribution = walk(centre, first, &mut rng).unwrap_or(Vec3::ZERO);
                        if sky_in_grid {
                            // The sky's own light at the point, arriving from `first`.
                            let (mut tau, mut t) = (0.0f32, 0.5 * h * 0.5);
                            let transmittance = loop {
                                let q = centre + first * t;
                                if !inside(q) || tau > 12.0 {
                                    break (-tau).exp();
                                }
                                tau += sigma_at(q) * h * 0.5;
                                t += h * 0.5;
                            };
                            contribution += top * transmittance;
                        }
                        sum += contribution;
                        // Light from `first` travels along -first.
                        fsum += -first * contribution.dot(Vec3::new(0.2126, 0.7152, 0.0722));
                    }
                    local.push((i, sum / paths as f32, fsum / paths as f32));
                }
                let mut guard = out.lock().expect("lock");
                for (i, a, b) in local {
                    guard.0[i] = a;
                    guard.1[i] = b;
                }
            });
        }
    });
    // MS_BLUR=1: a 3³ box filter over the grid (the walks' noise against its detail).
    if std::env::var("MS_BLUR").is_ok() {
        let blur = |v: &[Vec3]| -> Vec<Vec3> {
            let mut out = vec![Vec3::ZERO; m];
            for z in 0..res {
                for y in 0..res {
                    for x in 0..res {
                        let (mut sum, mut count) = (Vec3::ZERO, 0.0f32);
                        for dz in -1i32..=1 {
                            for dy in -1i32..=1 {
                                for dx in -1i32..=1 {
                                    let (a, b, c) = (x as i32 + dx, y as i32 + dy, z as i32 + dz);
                                    let range = 0..res as i32;
                                    if range.contains(&a)
                                        && range.contains(&b)
                                        && range.contains(&c)
                                    {
                                        sum += v[idx(res, a as usize, b as usize, c as usize)];
                                        count += 1.0;
                                    }
                                }
                            }
                        }
                        out[idx(res, x, y, z)] = sum / count;
                    }
                }
            }
            out
        };
        phi = blur(&phi);
        flux = blur(&flux);
    }
    // As the diffusion stores them: φ = 4π J_iso, the flux direction F / φ.
    let lum = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    for (f, j) in flux.iter_mut().zip(&mut phi) {
        *f = (*f / lum(*j).max(1e-9)).clamp_length_max(1.0 / 3.0_f32.max(1e-6) * 3.0);
        *j *= 4.0 * PI;
    }
    (
        Solved {
            grids,
            phi,
            flux,
            second: Vec::new(),
        },
        Vec::new(),
    )
}

/// Mode 4: photons traced from the sun and the sky through the extinction grids of every
/// cloud at once (their σt added where boxes meet), their track lengths deposited into a
/// `res`³ grid over each cloud's box (a track-length estimator of the fluence): the sun's after
/// their first scattering (its unscattered light is the view march's exact single scattering),
/// the sky's from the start (so the grids hold the sky's single scattering too). Light passes
/// between clouds: a photon scattered by one cloud may light another. J = φ / 4π, with the net
/// flux for the P1 term.
fn solve_photons(
    settings: &Settings,
    clouds: Vec<PhysicalGrids>,
    res: usize,
    photons: u32,
    u: &FrameUniforms,
) -> Vec<Solved> {
    let p = &settings.physical;
    let albedo = p.albedo;
    let sun = Vec3::from(p.sun_irradiance);
    let sky = Vec3::from(p.sky_top);
    let light = Vec4::from(u.light_direction).truncate();
    let lo = clouds
        .iter()
        .fold(Vec3::splat(f32::INFINITY), |a, c| a.min(c.bounds_min));
    let hi = clouds
        .iter()
        .fold(Vec3::splat(f32::NEG_INFINITY), |a, c| a.max(c.bounds_max));
    let centre = (lo + hi) * 0.5;
    let radius = (hi - lo).length() * 0.5;
    let h = clouds
        .iter()
        .map(|c| (c.bounds_max - c.bounds_min).x / c.resolution as f32)
        .fold(f32::INFINITY, f32::min);
    let uvw_in = |c: &PhysicalGrids, x: Vec3| {
        let uvw = (x - c.bounds_min) / (c.bounds_max - c.bounds_min);
        (uvw.cmpge(Vec3::ZERO).all() && uvw.cmple(Vec3::ONE).all()).then_some(uvw)
    };
    let sigma_at = |x: Vec3| -> f32 {
        clouds
            .iter()
            .filter_map(|c| {
                let uvw = uvw_in(c, x)?;
                let r = c.resolution as usize;
                Some(trilinear(r, uvw, |a, b, cc| c.density[idx(r, a, b, cc)]))
            })
            .sum()
    };
    let inside = |x: Vec3| x.cmpge(lo).all() && x.cmple(hi).all();
    let m = res * res * res;
    let mut phi = vec![vec![Vec3::ZERO; m]; clouds.len()];
    let mut flux = vec![vec![Vec3::ZERO; m]; clouds.len()];
    let mut second = vec![vec![[0.0f32; 6]; m]; clouds.len()];
    let mut rng = cumulo::scene::SeededRng::new(777);
    let step = h * 0.5;
    let scatter = |d: Vec3, rng: &mut cumulo::scene::SeededRng| scatter_two_lobes(p, d, rng);
    let launch_area = PI * radius * radius;
    for k in 0..photons {
        let from_sun = k % 2 == 0;
        let (direction, power) = if from_sun {
            (light, sun * launch_area / (photons / 2) as f32)
        } else {
            let z = 2.0 * rng.next_unit() - 1.0;
            let a = 2.0 * PI * rng.next_unit();
            let s = (1.0 - z * z).max(0.0).sqrt();
            let d = Vec3::new(s * a.cos(), s * a.sin(), z);
            (d, sky * 4.0 * PI * launch_area / (photons / 2) as f32)
        };
        // A point on the disc across the bounding sphere, behind it.
        let (t1, t2) = basis(direction);
        let (ra, rb) = (rng.next_unit().sqrt() * radius, 2.0 * PI * rng.next_unit());
        let start =
            centre - direction * radius * 1.01 + t1 * (ra * rb.cos()) + t2 * (ra * rb.sin());
        let span = cumulo::reference::ray_box_span(lo, hi, start, direction);
        if span.y <= span.x.max(0.0) {
            continue;
        }
        let mut at = start + direction * (span.x.max(0.0) + 1e-4);
        let mut d = direction;
        let mut weight = power;
        let mut scattered = false;
        let mut survived = 1.0f32;
        for bounce in 0..4096 {
            // Free flight, depositing the track into the cells it crosses.
            let target = -(1.0 - rng.next_unit().min(0.999_999)).ln();
            let (mut tau, mut t) = (0.0f32, 0.0f32);
            let mut prev = sigma_at(at);
            let mut collided = None;
            loop {
                let q = at + d * (t + step);
                let out = !inside(q);
                let now = if out { 0.0 } else { sigma_at(q) };
                let add = 0.5 * (prev + now) * step;
                let (length, hit) = if !out && tau + add >= target {
                    let f = (target - tau) / add.max(1e-9);
                    (f * step, true)
                } else {
                    (step, false)
                };
                if scattered || !from_sun {
                    let mid = at + d * (t + 0.5 * length);
                    for (c, cloud) in clouds.iter().enumerate() {
                        let Some(uvw) = uvw_in(cloud, mid) else {
                            continue;
                        };
                        let cell = (uvw * res as f32)
                            .floor()
                            .min(Vec3::splat(res as f32 - 1.0));
                        let i = idx(res, cell.x as usize, cell.y as usize, cell.z as usize);
                        phi[c][i] += weight * length;
                        let lum = weight.dot(Vec3::new(0.2126, 0.7152, 0.0722));
                        flux[c][i] += d * lum * length;
                        let w = lum * length;
                        let q = &mut second[c][i];
                        q[0] += d.x * d.x * w;
                        q[1] += d.y * d.y * w;
                        q[2] += d.z * d.z * w;
                        q[3] += d.x * d.y * w;
                        q[4] += d.x * d.z * w;
                        q[5] += d.y * d.z * w;
                    }
                }
                if hit {
                    collided = Some(at + d * (t + length));
                    break;
                }
                if out {
                    break;
                }
                tau += add;
                t += step;
                prev = now;
            }
            let Some(y) = collided else { break };
            weight *= albedo;
            scattered = true;
            // Russian roulette on the throughput (albedo^k): a photon keeps going while it
            // still carries much of its power, as deep in a dense cloud it must.
            let throughput = albedo.powi(bounce + 1) * survived;
            if throughput < 0.5 {
                let q = throughput / 0.5;
                if rng.next_unit() > q {
                    break;
                }
                weight /= q;
                survived /= q;
            }
            d = scatter(d, &mut rng);
            at = y;
        }
    }
    let lum = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    clouds
        .into_iter()
        .zip(phi.into_iter().zip(flux).zip(second))
        .map(|(grids, ((mut phi, mut flux), mut second))| {
            let cell = (grids.bounds_max - grids.bounds_min) / res as f32;
            let volume = cell.x * cell.y * cell.z;
            for ((f, j), q) in flux.iter_mut().zip(&mut phi).zip(&mut second) {
                *j /= volume;
                let l = lum(*j).max(1e-9);
                for v in q.iter_mut() {
                    *v /= volume * l;
                }
                // |F| ≤ φ / 3 keeps the P1 radiance (φ + 3 F·ω) / 4π from going negative.
                *f = (*f / volume / l).clamp_length_max(1.0 / 3.0);
            }
            Solved {
                grids,
                phi,
                flux,
                second,
            }
        })
        .collect()
}

fn trilinear<T: Copy + std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T>>(
    r: usize,
    uvw: Vec3,
    at: impl Fn(usize, usize, usize) -> T,
) -> T {
    let q = (uvw * r as f32 - 0.5).clamp(Vec3::ZERO, Vec3::splat(r as f32 - 1.0));
    let b = q.floor();
    let f = q - b;
    let (x0, y0, z0) = (b.x as usize, b.y as usize, b.z as usize);
    let (x1, y1, z1) = (
        (x0 + 1).min(r - 1),
        (y0 + 1).min(r - 1),
        (z0 + 1).min(r - 1),
    );
    let lerp = |a: T, b: T, t: f32| a * (1.0 - t) + b * t;
    let c00 = lerp(at(x0, y0, z0), at(x1, y0, z0), f.x);
    let c10 = lerp(at(x0, y1, z0), at(x1, y1, z0), f.x);
    let c01 = lerp(at(x0, y0, z1), at(x1, y0, z1), f.x);
    let c11 = lerp(at(x0, y1, z1), at(x1, y1, z1), f.x);
    lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z)
}

/// Two unit vectors completing `d` to an orthonormal basis.
fn basis(d: Vec3) -> (Vec3, Vec3) {
    let helper = if d.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let t1 = d.cross(helper).normalize();
    (t1, d.cross(t1))
}

/// A direction scattered from `d` by the settings' two Henyey–Greenstein lobes.
fn scatter_two_lobes(
    p: &cumulo::PhysicalSettings,
    d: Vec3,
    rng: &mut cumulo::scene::SeededRng,
) -> Vec3 {
    let g = if rng.next_unit() < p.forward_weight {
        p.forward_g
    } else {
        p.back_g
    };
    let xi = rng.next_unit();
    let cos = if g.abs() < 1e-3 {
        2.0 * xi - 1.0
    } else {
        let sq = (1.0 - g * g) / (1.0 - g + 2.0 * g * xi);
        (1.0 + g * g - sq * sq) / (2.0 * g)
    };
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let a = 2.0 * PI * rng.next_unit();
    let (t1, t2) = basis(d);
    (d * cos + t1 * (sin * a.cos()) + t2 * (sin * a.sin())).normalize()
}

/// The sky's single scattering toward the eye along `dir` from the six axis transmittances
/// (+x, -x, +y, -y, +z, -z), as the GPU's `sky_scattering` with one order: each lobe takes the
/// share |g| of its light from its mean direction, the rest evenly.
fn sky_through_lobes(p: &cumulo::PhysicalSettings, m: [f32; 6], dir: Vec3) -> Vec3 {
    let (top, bottom) = (Vec3::from(p.sky_top), Vec3::from(p.sky_bottom));
    let colours = [bottom, bottom, top, bottom, bottom, bottom];
    let axis: Vec<Vec3> = m.iter().zip(colours).map(|(&t, c)| c * t).collect();
    let even = axis.iter().copied().sum::<Vec3>() / 6.0;
    let w2 = dir * dir;
    let pick = |k: usize, positive: bool| axis[2 * k + usize::from(!positive)];
    let (mut ahead, mut behind) = (Vec3::ZERO, Vec3::ZERO);
    for k in 0..3 {
        ahead += pick(k, dir[k] > 0.0) * w2[k];
        behind += pick(k, dir[k] <= 0.0) * w2[k];
    }
    let forward = even + (ahead - even) * p.forward_g;
    let back = even + (behind - even) * p.back_g.abs();
    back + (forward - back) * p.forward_weight
}

fn hg(g: f32, c: f32) -> f32 {
    let g2 = g * g;
    (1.0 - g2) / (4.0 * PI * (1.0 + g2 - 2.0 * g * c).max(1e-6).powf(1.5))
}

/// The view march with J = single scattering (sun and sky) + φ/4π (with the P1 term).
fn march(
    settings: &Settings,
    u: &FrameUniforms,
    clouds: &[Solved],
    eye: Vec3,
    dir: Vec3,
    knobs: &Knobs,
) -> (Vec3, f32) {
    let p = &settings.physical;
    let (mut start, mut end) = (f32::INFINITY, f32::NEG_INFINITY);
    for c in clouds {
        let span =
            cumulo::reference::ray_box_span(c.grids.bounds_min, c.grids.bounds_max, eye, dir);
        if span.y > span.x.max(0.0) {
            start = start.min(span.x.max(0.0));
            end = end.max(span.y);
        }
    }
    let (mut radiance, mut t) = (Vec3::ZERO, 1.0f32);
    if end <= start {
        return (radiance, t);
    }
    let light = Vec4::from(u.light_direction).truncate();
    let cos_theta = light.dot(-dir);
    let phase = p.forward_weight * hg(p.forward_g, cos_theta)
        + (1.0 - p.forward_weight) * hg(p.back_g, cos_theta);
    let g = p.forward_weight * p.forward_g + (1.0 - p.forward_weight) * p.back_g;
    let sun = Vec3::from(p.sun_irradiance);
    let steps = 384;
    let ds = (end - start) / steps as f32;
    for i in 0..steps {
        let x = eye + dir * (start + (i as f32 + 0.5) * ds);
        let (mut sigma, mut weighted) = (0.0f32, Vec3::ZERO);
        for c in clouds {
            let uvw = (x - c.grids.bounds_min) / (c.grids.bounds_max - c.grids.bounds_min);
            if uvw.cmplt(Vec3::ZERO).any() || uvw.cmpgt(Vec3::ONE).any() {
                continue;
            }
            let r = c.grids.resolution as usize;
            let n = r * r * r;
            let st = trilinear(r, uvw, |a, b, cc| c.grids.density[idx(r, a, b, cc)]);
            if st <= 1e-6 {
                continue;
            }
            let lit = trilinear(r, uvw, |a, b, cc| {
                Vec4::from(c.grids.lighting[idx(r, a, b, cc)])
            });
            let sky4 = trilinear(r, uvw, |a, b, cc| {
                Vec4::from(c.grids.lighting[idx(r, a, b, cc) + n])
            });
            let sky = sky_through_lobes(p, [sky4.x, sky4.y, sky4.z, sky4.w, lit.z, lit.w], dir);
            let mr = (c.phi.len() as f64).cbrt().round() as usize;
            let phi = trilinear(mr, uvw, |a, b, cc| c.phi[idx(mr, a, b, cc)]);
            let flux = trilinear(mr, uvw, |a, b, cc| c.flux[idx(mr, a, b, cc)]);
            let mut band2 = 0.0;
            if knobs.p2 > 0.0 && !c.second.is_empty() {
                let q = trilinear(mr, uvw, |a, b, cc| {
                    let v = c.second[idx(mr, a, b, cc)];
                    Vec3::new(v[0], v[1], v[2])
                });
                let o = trilinear(mr, uvw, |a, b, cc| {
                    let v = c.second[idx(mr, a, b, cc)];
                    Vec3::new(v[3], v[4], v[5])
                });
                let quadratic = |v: Vec3| {
                    v.x * v.x * q.x
                        + v.y * v.y * q.y
                        + v.z * v.z * q.z
                        + 2.0 * (v.x * v.y * o.x + v.x * v.z * o.y + v.y * v.z * o.z)
                };
                let mut quad = quadratic(dir);
                if std::env::var("MS_AXIAL").is_ok() {
                    // Q about the flux's axis alone: (1 - a)/3 I + a n n^T.
                    let n = flux.normalize_or_zero();
                    let a = if n == Vec3::ZERO {
                        0.0
                    } else {
                        (3.0 * quadratic(n) - 1.0) / 2.0
                    };
                    quad = (1.0 - a) / 3.0 + a * n.dot(dir).powi(2);
                }
                let g2 = p.forward_weight * p.forward_g * p.forward_g
                    + (1.0 - p.forward_weight) * p.back_g * p.back_g;
                band2 = knobs.p2 * 2.5 * g2 * (3.0 * quad - 1.0);
            }
            let multiple = phi / (4.0 * PI)
                * (1.0 - knobs.p1 * 3.0 * g * flux.dot(dir) + band2).max(0.0)
                * knobs.scale;
            let sky = if std::env::var("MS_SKY_IN_GRID").is_ok() || knobs.mode == 4 {
                Vec3::ZERO
            } else {
                sky
            };
            let j = sun * phase * (-lit.x).exp() + sky + multiple;
            sigma += st;
            weighted += st * j;
        }
        if sigma <= 1e-6 {
            continue;
        }
        let step_t = (-sigma * ds).exp();
        radiance += t * p.albedo * weighted / sigma * (1.0 - step_t);
        t *= step_t;
    }
    (radiance, t)
}

fn paths() -> u32 {
    std::env::var("MS_PATHS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(16)
}

fn main() {
    let mut knobs = Knobs {
        iterations: 24,
        limiter: true,
        p1: 0.0,
        p2: 0.0,
        similarity: true,
        scale: 1.0,
        mode: 1,
    };
    let mut only: Option<Vec<String>> = None;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--scenes" {
            only = args
                .next()
                .map(|l| l.split(',').map(str::to_string).collect());
        } else if let Some((k, v)) = arg.split_once('=') {
            let f: f32 = v.parse().expect("number");
            match k {
                "iterations" => knobs.iterations = f as u32,
                "limiter" => knobs.limiter = f != 0.0,
                "p1" => knobs.p1 = f,
                "p2" => knobs.p2 = f,
                "similarity" => knobs.similarity = f != 0.0,
                "scale" => knobs.scale = f,
                "mode" => knobs.mode = f as u32,
                _ => panic!("unknown knob {k}"),
            }
        }
    }
    let gpu = pollster::block_on(GpuContext::new(wgpu::Backends::VULKAN)).expect("gpu");
    // The reference set, or the scenes asked for (the sky scenes two-clouds-* too).
    let names: Vec<String> = match &only {
        Some(asked) => asked.clone(),
        None => FIT
            .iter()
            .chain(&HELD_OUT)
            .chain(&FRESH)
            .map(|n| n.to_string())
            .collect(),
    };
    let (mut sum_mean, mut sum_bias) = (0.0, 0.0);
    println!("knobs {knobs:?}");
    for name in &names {
        let mut settings = physical_scenes::scene(name);
        if knobs.mode >= 1 {
            settings.physical.scattering_octaves = 1;
            settings.physical.multiple_tail = 0.0;
            settings.physical.powder = 0.0;
        }
        let format = wgpu::TextureFormat::Rgba16Float;
        let target = OffscreenTarget::new(&gpu.device, WIDTH, HEIGHT, format).expect("target");
        let mut renderer =
            Renderer::new(&gpu.device, &gpu.queue, format, &settings).expect("renderer");
        let camera = Camera::from(&settings.camera);
        let matrices = CameraMatrices::from_camera(&camera, WIDTH as f32 / HEIGHT as f32);
        let premultiplied = Background::Transparent(AlphaMode::Premultiplied);
        render_frame_and_read(&gpu, &mut renderer, &target, matrices, 0.0, premultiplied)
            .expect("frame");
        let started = std::time::Instant::now();
        let prepared = renderer.prepared_clouds();
        let grids: Vec<PhysicalGrids> = prepared
            .iter()
            .map(|c| {
                PhysicalGrids::from_f16_bytes(
                    c.settings.physical.density_resolution,
                    (c.bounds_min, c.bounds_max),
                    &gpu.read_texture(c.density.expect("grid"), 0),
                    &gpu.read_texture(c.lighting.expect("grid"), 0),
                )
                .expect("grids")
            })
            .collect();
        let u = FrameUniforms::with_matrices(prepared[0].settings, &matrices, 0.0, false);
        let solved: Vec<Solved> = if knobs.mode == 4 {
            let photons: u32 = std::env::var("MS_PHOTONS")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(1_000_000);
            solve_photons(&settings, grids, knobs.iterations as usize, photons, &u)
        } else if knobs.mode == 2 {
            grids
                .into_iter()
                .map(|g| solve_mc(&settings, g, knobs.iterations as usize, paths(), &u, &[]).0)
                .collect()
        } else if knobs.mode == 1 {
            grids
                .into_iter()
                .map(|g| solve(&settings, g, &knobs))
                .collect()
        } else {
            grids
                .into_iter()
                .map(|g| Solved {
                    grids: g,
                    phi: Vec::new(),
                    flux: Vec::new(),
                    second: Vec::new(),
                })
                .collect()
        };
        if knobs.mode == 3 {
            // Every 4th pixel each way, path traced on the grids (one cloud's).
            let mut pixels = Vec::new();
            for y in (2..HEIGHT).step_by(4) {
                for x in (2..WIDTH).step_by(4) {
                    let ndc = Vec2::new(
                        (x as f32 + 0.5) / WIDTH as f32 * 2.0 - 1.0,
                        1.0 - (y as f32 + 0.5) / HEIGHT as f32 * 2.0,
                    );
                    let (eye, dir) = view_ray_ndc(&u, ndc);
                    pixels.push(((y * WIDTH + x) as usize, eye, dir));
                }
            }
            let coverage = physical_scenes::reference_coverage(name);
            let reference = reference(name);
            let grid = solved.into_iter().next().expect("a cloud").grids;
            let (_, traced) = solve_mc(&settings, grid, 1, paths(), &u, &pixels);
            let mut signed = Vec::new();
            for (pixel, radiance) in traced {
                if coverage[pixel] <= physical_scenes::CLOUD_COVERAGE {
                    continue;
                }
                let r = luminance(&reference[pixel]);
                signed.push((luminance(&radiance.to_array()) - r) / r.max(1e-6));
            }
            let n = signed.len().max(1) as f64;
            let bias = signed.iter().sum::<f64>() / n;
            let mean = signed.iter().map(|e| e.abs()).sum::<f64>() / n;
            sum_mean += mean;
            sum_bias += bias;
            println!(
                "  {name:<18} {:5.1}%  {:+5.1}%  {:6} px  (path traced on the grids)",
                mean * 100.0,
                bias * 100.0,
                signed.len()
            );
            continue;
        }
        let solve_time = started.elapsed().as_secs_f32();
        let reference = reference(name);
        let mut signed = Vec::new();
        let sky_bg = Vec3::from(settings.physical.sky_top);
        for y in 0..HEIGHT {
            for x in 0..WIDTH {
                let ndc = Vec2::new(
                    (x as f32 + 0.5) / WIDTH as f32 * 2.0 - 1.0,
                    1.0 - (y as f32 + 0.5) / HEIGHT as f32 * 2.0,
                );
                let (eye, dir) = view_ray_ndc(&u, ndc);
                let (l, t) = if knobs.mode >= 1 {
                    march(&settings, &u, &solved, eye, dir, &knobs)
                } else {
                    let refs: Vec<&PhysicalGrids> = solved.iter().map(|s| &s.grids).collect();
                    physical_march(&u, &refs, eye, dir, 384)
                };
                if 1.0 - t <= physical_scenes::CLOUD_COVERAGE {
                    continue;
                }
                let ours = l + t * sky_bg;
                let r = luminance(&reference[(y * WIDTH + x) as usize]);
                signed.push((luminance(&ours.to_array()) - r) / r.max(1e-6));
            }
        }
        let n = signed.len().max(1) as f64;
        let bias = signed.iter().sum::<f64>() / n;
        let mean = signed.iter().map(|e| e.abs()).sum::<f64>() / n;
        sum_mean += mean;
        sum_bias += bias;
        println!(
            "  {name:<18} {:5.1}%  {:+5.1}%  {:6} px  (solve {solve_time:.1}s)",
            mean * 100.0,
            bias * 100.0,
            signed.len()
        );
    }
    let k = names.len().max(1) as f64;
    println!(
        "  all                {:5.1}%  {:+5.1}%",
        sum_mean / k * 100.0,
        sum_bias / k * 100.0
    );
}
