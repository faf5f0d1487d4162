//! CPU ports of the GPU passes, written in deliberately shader-like Rust, that the tests
//! compare the GPU's output against: the voxelization's two passes (SPEC.md §1), the mip
//! chain, the cone trace (§2), the fog (§3) and their combination and blending (§4), and
//! physical lighting's view march through any number of clouds at once. They follow the WGSL
//! line by line, and are slow; use them on small inputs.

use glam::{Mat4, Vec2, Vec3, Vec4};

use crate::noise::NoiseVolume;
use crate::scene::{cloud_spheres, Camera, LightCamera, Sphere};
use crate::settings::Settings;
use crate::uniforms::FrameUniforms;
use crate::view::CameraMatrices;

/// A volume level as the GPU stores it: `dim³` rgba8 texels (red = lit, green = inside,
/// blue = body: inside and not lit, alpha = the inside voxels' density), x fastest, no row
/// padding.
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeLevel {
    /// Texels per axis.
    pub dim: u32,
    /// `dim³ * 4` bytes.
    pub texels: Vec<u8>,
}

impl VolumeLevel {
    fn index(&self, x: u32, y: u32, z: u32) -> usize {
        (((z * self.dim + y) * self.dim + x) * 4) as usize
    }

    /// The (lit, inside) bytes of a texel.
    pub fn texel(&self, x: u32, y: u32, z: u32) -> [u8; 2] {
        let i = self.index(x, y, z);
        [self.texels[i], self.texels[i + 1]]
    }

    /// Whether a texel is lit.
    pub fn lit(&self, x: u32, y: u32, z: u32) -> bool {
        self.texel(x, y, z)[0] > 0
    }

    /// Whether a texel is inside the cloud body.
    pub fn inside(&self, x: u32, y: u32, z: u32) -> bool {
        self.texel(x, y, z)[1] > 0
    }

    /// Trilinear sample of what the cone trace counts as lit at normalized coordinates,
    /// clamped to edge: red (lit) plus `body` times blue (the unlit body).
    fn sample_lit(&self, uvw: Vec3, body: f32) -> f32 {
        trilinear(self.dim, uvw, |[x, y, z]| {
            let i = self.index(x, y, z);
            (f32::from(self.texels[i]) + body * f32::from(self.texels[i + 2])) / 255.0
        })
    }
}

/// Trilinear filtering of a `dim³` grid at normalized coordinates, clamped to edge, where
/// `texel` reads one texel.
pub fn trilinear(dim: u32, uvw: Vec3, texel: impl Fn([u32; 3]) -> f32) -> f32 {
    trilinear_in([dim; 3], uvw, texel)
}

/// [`trilinear`] of a grid of `dims` texels of any value that scales and adds.
pub fn trilinear_in<T>(dims: [u32; 3], uvw: Vec3, texel: impl Fn([u32; 3]) -> T) -> T
where
    T: Copy + Default + std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T>,
{
    let p = uvw * Vec3::from(dims.map(|d| d as f32)) - 0.5;
    let base = p.floor();
    let f = p - base;
    let mut sum = T::default();
    for corner in 0..8 {
        let offset = [corner & 1, (corner >> 1) & 1, (corner >> 2) & 1];
        let mut weight = 1.0;
        let mut coord = [0u32; 3];
        for axis in 0..3 {
            let c = (base[axis] as i32 + offset[axis]).clamp(0, dims[axis] as i32 - 1);
            coord[axis] = c as u32;
            weight *= if offset[axis] == 1 {
                f[axis]
            } else {
                1.0 - f[axis]
            };
        }
        sum = sum + texel(coord) * weight;
    }
    sum
}

/// The light volume (`performance.light_volume`): the cone trace from every voxel's center,
/// rounded to `f16` as the GPU stores it, x fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct LightVolumeLevel {
    /// Texels per axis.
    pub dim: u32,
    /// `dim³` values.
    pub values: Vec<f32>,
}

impl LightVolumeLevel {
    /// The light-volume pass: [`cone_trace`] from each voxel center of `levels`.
    pub fn trace(u: &FrameUniforms, levels: &[VolumeLevel]) -> Self {
        let dim = u.resolution;
        let min = Vec4::from(u.volume_min).truncate();
        let max = Vec4::from(u.volume_max).truncate();
        let mut values = Vec::with_capacity((dim * dim * dim) as usize);
        for z in 0..dim {
            for y in 0..dim {
                for x in 0..dim {
                    let voxel = Vec3::new(x as f32, y as f32, z as f32);
                    let center = min + (voxel + 0.5) / dim as f32 * (max - min);
                    values.push(round_to_f16(cone_trace(u, levels, center)));
                }
            }
        }
        Self { dim, values }
    }

    /// The value of voxel (x, y, z).
    pub fn value(&self, x: u32, y: u32, z: u32) -> f32 {
        self.values[((z * self.dim + y) * self.dim + x) as usize]
    }

    /// Trilinear lookup at a world point, as the cloud pass reads it.
    fn sample(&self, u: &FrameUniforms, world: Vec3) -> f32 {
        let min = Vec4::from(u.volume_min).truncate();
        let max = Vec4::from(u.volume_max).truncate();
        trilinear(self.dim, (world - min) / (max - min), |[x, y, z]| {
            self.value(x, y, z)
        })
    }
}

/// WGSL's `pack4x8unorm` for one channel.
fn pack_unorm8(value: f32) -> u8 {
    (0.5 + 255.0 * value.clamp(0.0, 1.0)).floor() as u8
}

/// Rounds to the nearest value an `rgba16float` texel holds.
fn round_to_f16(x: f32) -> f32 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let quantum = 2f32.powi(x.abs().log2().floor() as i32 - 10);
    (x / quantum).round() * quantum
}

fn voxel_of(u: &FrameUniforms, world: Vec3) -> Option<[u32; 3]> {
    let min = Vec4::from(u.volume_min).truncate();
    let max = Vec4::from(u.volume_max).truncate();
    let v = (u.resolution as f32 * (world - min) / (max - min)).floor();
    let dim = u.resolution as f32;
    if v.min_element() < 0.0 || v.max_element() >= dim {
        return None;
    }
    Some([v.x as u32, v.y as u32, v.z as u32])
}

fn mark(level: &mut VolumeLevel, u: &FrameUniforms, world: Vec3, channel: usize) {
    mark_at_least(level, u, world, channel, 255);
}

/// Raises a texel's `channel` byte to `value` at least (voxel_store.wgsl's `mark_inside`, for
/// the density byte).
fn mark_at_least(
    level: &mut VolumeLevel,
    u: &FrameUniforms,
    world: Vec3,
    channel: usize,
    value: u8,
) {
    if let Some([x, y, z]) = voxel_of(u, world) {
        let i = level.index(x, y, z);
        level.texels[i + channel] = level.texels[i + channel].max(value);
    }
}

/// Passes 1 and 2 of the voxelization on the CPU: level 0 of the volume.
pub fn voxelize(settings: &Settings) -> VolumeLevel {
    let u = FrameUniforms::new(settings, &Camera::from(&settings.camera), 1.0, 0.0, false);
    let light = LightCamera::new(settings);
    let dim = settings.volume.resolution;
    let mut level = VolumeLevel {
        dim,
        texels: vec![0; (dim * dim * dim * 4) as usize],
    };
    let right = Vec4::from(u.light_right).truncate();
    let up = Vec4::from(u.light_up).truncate();
    let toward_light = -light.direction;
    let res = settings.volume.light_map_resolution as usize;
    // Light-view coordinates: x along right, y along up, z = depth along the light.
    let near_plane = 0.01;
    let far_plane = near_plane + 2.0 * light.half_width;
    let mut nearest: Vec<Option<(f32, Vec3)>> = vec![None; res * res];
    for sphere in cloud_spheres(settings) {
        let rel = sphere.center - light.eye;
        let (cx, cy, cz) = (rel.dot(right), rel.dot(up), rel.dot(light.direction));
        if cz < near_plane || cz > far_plane {
            continue; // the quad is clipped
        }
        for j in 0..res {
            for i in 0..res {
                // Texel center in light-view units.
                let x = ((i as f32 + 0.5) / res as f32 * 2.0 - 1.0) * light.half_width;
                let y = (1.0 - (j as f32 + 0.5) / res as f32 * 2.0) * light.half_width;
                if (x - cx).abs() > sphere.radius || (y - cy).abs() > sphere.radius {
                    continue;
                }
                let frag_world = light.eye + right * x + up * y + light.direction * cz;
                let d = sphere.center.distance(frag_world) / sphere.radius;
                let s = (1.0 - d * d).max(0.0).sqrt();
                if s < 0.01 {
                    continue;
                }
                let half_chord = sphere.radius * s;
                let near = frag_world + toward_light * half_chord;
                let density = (sphere.density.clamp(0.0, 1.0) * 255.0).round() as u8;
                let mut t = 0.0;
                while t < 2.0 * half_chord {
                    let at = near - toward_light * t;
                    mark(&mut level, &u, at, 1);
                    mark_at_least(&mut level, &u, at, 3, density);
                    t += u.voxel_size;
                }
                let depth =
                    ((cz - half_chord - near_plane) / (far_plane - near_plane)).clamp(0.0, 1.0);
                let texel = &mut nearest[j * res + i];
                if texel.is_none_or(|(best, _)| depth < best) {
                    *texel = Some((depth, near));
                }
            }
        }
    }
    // Pass 2: the position map holds positions relative to the center in rgba16float.
    let center = Vec4::from(u.volume_center).truncate();
    let diagonal = u.voxel_size / 3f32.sqrt();
    for (_, near) in nearest.into_iter().flatten() {
        let local = near - center;
        let p = Vec3::new(
            round_to_f16(local.x),
            round_to_f16(local.y),
            round_to_f16(local.z),
        ) + center;
        mark(&mut level, &u, p, 0);
        for i in 0..8 {
            let signs = Vec3::new(
                if i & 1 != 0 { 1.0 } else { -1.0 },
                if i & 2 != 0 { 1.0 } else { -1.0 },
                if i & 4 != 0 { 1.0 } else { -1.0 },
            );
            mark(&mut level, &u, p + signs * diagonal, 0);
        }
    }
    level
}

/// The mips pass's first step on level 0: blue = the density byte (alpha) where a voxel is
/// inside and not lit, else 0.
pub fn mark_body(level: &mut VolumeLevel) {
    for texel in level.texels.chunks_exact_mut(4) {
        texel[2] = if texel[1] != 0 && texel[0] == 0 {
            texel[3]
        } else {
            0
        };
    }
}

/// The mip chain of `levels` levels built from `level0` as the mips pass builds it: level 0's
/// body marked ([`mark_body`]), then each level the 2x2x2 box filter of the one above, rounded
/// to 8 bits.
pub fn mip_chain(level0: &VolumeLevel, levels: u32) -> Vec<VolumeLevel> {
    let mut source = level0.clone();
    mark_body(&mut source);
    let mut chain = vec![source.clone()];
    while source.dim > 1 && chain.len() < levels as usize {
        let dim = source.dim / 2;
        let mut texels = Vec::with_capacity((dim * dim * dim * 4) as usize);
        for z in 0..dim {
            for y in 0..dim {
                for x in 0..dim {
                    let mut sum = [0.0f32; 4];
                    for child in 0..8 {
                        let i = source.index(
                            x * 2 + (child & 1),
                            y * 2 + ((child >> 1) & 1),
                            z * 2 + ((child >> 2) & 1),
                        );
                        for (c, total) in sum.iter_mut().enumerate() {
                            *total += f32::from(source.texels[i + c]) / 255.0;
                        }
                    }
                    texels.extend(sum.map(|total| pack_unorm8(total * 0.125)));
                }
            }
        }
        source = VolumeLevel { dim, texels };
        chain.push(source.clone());
    }
    chain
}

/// `textureSampleLevel` of what the cone trace counts as lit (red plus `body` times blue),
/// with linear mip filtering, clamped to edge and to the last level.
pub fn sample_volume_lit(levels: &[VolumeLevel], uvw: Vec3, lod: f32, body: f32) -> f32 {
    let max_level = (levels.len() - 1) as f32;
    let lod = lod.clamp(0.0, max_level);
    let lower = lod.floor();
    let fraction = lod - lower;
    let a = levels[lower as usize].sample_lit(uvw, body);
    if fraction == 0.0 {
        return a;
    }
    let b = levels[(lower as usize + 1).min(levels.len() - 1)].sample_lit(uvw, body);
    a + (b - a) * fraction
}

/// SPEC.md §2: the cone trace from a surface point toward the sun.
pub fn cone_trace(u: &FrameUniforms, levels: &[VolumeLevel], surface: Vec3) -> f32 {
    let min = Vec4::from(u.volume_min).truncate();
    let max = Vec4::from(u.volume_max).truncate();
    let uvw0 = (surface - min) / (max - min);
    let to_sun = Vec4::from(u.sun_position).truncate() - surface;
    let toward_sun = if to_sun.length_squared() < 1e-8 {
        -Vec4::from(u.light_direction).truncate()
    } else {
        to_sun.normalize()
    };
    let direction = toward_sun / u.resolution as f32;
    let mut height = u.cone_initial_height;
    let mut accumulated = 0.0;
    let weight = 1.0 / (u.cone_steps as f32 * u.cone_down_scaling);
    for i in 1..=u.cone_steps {
        let cone_radius = height * u.cone_tan_half_angle;
        let lod = (2.0 * cone_radius).max(1.0).log2() + u.cone_lod_offset;
        let lit = sample_volume_lit(levels, uvw0 + height * direction, lod, u.cone_body);
        accumulated += lit * i as f32 * weight;
        height += cone_radius;
    }
    accumulated
}

/// `textureSampleLevel` of the noise at level 0, linear, repeating.
pub fn sample_noise(noise: &NoiseVolume, t: Vec3) -> Vec4 {
    let p = t * noise.resolution as f32 - 0.5;
    let base = p.floor();
    let f = p - base;
    let mut sum = Vec4::ZERO;
    for corner in 0..8i64 {
        let offset = [corner & 1, (corner >> 1) & 1, (corner >> 2) & 1];
        let mut weight = 1.0;
        for axis in 0..3 {
            weight *= if offset[axis] == 1 {
                f[axis]
            } else {
                1.0 - f[axis]
            };
        }
        let texel = noise.texel(
            base.x as i64 + offset[0],
            base.y as i64 + offset[1],
            base.z as i64 + offset[2],
        );
        sum += weight * Vec4::from(texel);
    }
    sum
}

fn noise_octaves(u: &FrameUniforms, noise: &NoiseVolume, t: Vec3) -> Vec4 {
    let mut sum = Vec4::ZERO;
    let mut frequency = 1.0;
    let mut amplitude = 1.0;
    for k in 0..u.noise_octaves as usize {
        let p = (t + Vec4::from(u.wind_offsets[k]).truncate()) * frequency;
        sum += amplitude * sample_noise(noise, p);
        frequency *= u.noise_frequency;
        amplitude *= u.noise_persistence;
    }
    sum
}

/// The fog volume (`performance.fog_volume`): the octaves' summed (gradient xyz, density) at
/// every grid point over the volume's box, rounded to `f16` as the GPU stores them.
#[derive(Clone, Debug, PartialEq)]
pub struct FogVolumeLevel {
    /// Grid points per axis.
    pub dim: u32,
    /// `dim³` (gradient x, y, z, density), x fastest.
    pub values: Vec<[f32; 4]>,
}

impl FogVolumeLevel {
    /// The fog-volume pass: the octave sums at each grid point's center, or `None` where the
    /// uniforms ask for no fog volume.
    pub fn sum(u: &FrameUniforms, noise: &NoiseVolume) -> Option<Self> {
        let dim = u.fog_volume_resolution;
        if dim == 0 {
            return None;
        }
        let min = Vec4::from(u.volume_min).truncate();
        let max = Vec4::from(u.volume_max).truncate();
        let mut values = Vec::with_capacity((dim * dim * dim) as usize);
        for z in 0..dim {
            for y in 0..dim {
                for x in 0..dim {
                    let point = Vec3::new(x as f32, y as f32, z as f32);
                    let world = min + (point + 0.5) / dim as f32 * (max - min);
                    let c = noise_octaves(u, noise, world / u.noise_scale);
                    values.push(c.to_array().map(round_to_f16));
                }
            }
        }
        Some(Self { dim, values })
    }

    /// The cloud pass's `fog_octaves`: (gradient xyz, density) at `t` in noise units, from the
    /// grid inside it, else summed from the noise.
    fn fog_octaves(this: Option<&Self>, u: &FrameUniforms, noise: &NoiseVolume, t: Vec3) -> Vec4 {
        if let Some(grid) = this {
            let min = Vec4::from(u.volume_min).truncate();
            let max = Vec4::from(u.volume_max).truncate();
            let uvw = (t * u.noise_scale - min) / (max - min);
            let margin = 0.5 / grid.dim as f32;
            if uvw.min_element() >= margin && uvw.max_element() <= 1.0 - margin {
                let at = |channel: usize| {
                    trilinear(grid.dim, uvw, |[x, y, z]| {
                        grid.values[((z * grid.dim + y) * grid.dim + x) as usize][channel]
                    })
                };
                return Vec4::new(at(0), at(1), at(2), at(3));
            }
        }
        noise_octaves(u, noise, t)
    }
}

/// "No scene geometry along this ray" (`NO_SCENE` of common.wgsl).
pub const NO_SCENE: f32 = 3.0e38;

/// `view_ray_through` of common.wgsl: the view ray through a world point, as (origin, unit
/// direction); for an orthographic camera the origin is the point's foot on the view plane.
pub fn view_ray_through(u: &FrameUniforms, world: Vec3) -> (Vec3, Vec3) {
    let eye = Vec4::from(u.camera_position).truncate();
    let forward = Vec4::from(u.camera_forward).truncate();
    if u.scene_flags[1] != 0 {
        return (world - forward * (world - eye).dot(forward), forward);
    }
    (eye, (world - eye).normalize())
}

/// `view_ray_ndc` of common.wgsl: the view ray of a point in normalized device coordinates,
/// unprojected at the far end of the depth range.
pub fn view_ray_ndc(u: &FrameUniforms, ndc: Vec2) -> (Vec3, Vec3) {
    let far_end = if u.scene_flags[3] != 0 { 0.0 } else { 1.0 };
    let p = Mat4::from_cols_array_2d(&u.camera_world_from_clip) * ndc.extend(far_end).extend(1.0);
    if u.scene_flags[1] != 0 {
        return view_ray_through(u, p.truncate() / p.w);
    }
    let eye = Vec4::from(u.camera_position).truncate();
    let sign = if p.w < 0.0 { -1.0 } else { 1.0 };
    (eye, ((p.truncate() - eye * p.w) * sign).normalize())
}

/// SPEC.md §3: grey and alpha of the fog through a sphere for a fragment, or `None` where
/// the view ray misses it; the octaves come from `fog_volume` where it is given and covers
/// the sample. As in the reference: ceil(n) samples for a fractional n, sums divided by
/// n - 1, and the light term from the normalized sum of gradient and sphere normal. A scene
/// at distance `limit` along the ray ends the march: samples beyond it add nothing, the grey
/// is the mean of those before it.
pub fn soft_particle_fog(
    u: &FrameUniforms,
    noise: &NoiseVolume,
    fog_volume: Option<&FogVolumeLevel>,
    frag_world: Vec3,
    sphere: &Sphere,
    uv: Vec2,
    limit: f32,
) -> Option<(f32, f32)> {
    let (eye, ray) = view_ray_through(u, frag_world);
    let oc = eye - sphere.center;
    let b = oc.dot(ray);
    let discriminant = b * b - (oc.dot(oc) - sphere.radius * sphere.radius);
    if discriminant < 0.01 {
        return None;
    }
    let root = discriminant.sqrt();
    if limit <= -b - root {
        return None;
    }
    let entry = eye + ray * (-b - root);
    let exit = eye + ray * (-b + root);
    let mut unit = (entry - sphere.center) / sphere.radius;
    let t_entry = entry / u.noise_scale;
    let t_exit = exit / u.noise_scale;
    let span = (u.noise_max_steps - u.noise_min_steps) as f32;
    let n = ((t_exit - t_entry).length() / u.noise_step_size).min(span) + u.noise_min_steps as f32;
    let dt = (t_exit - t_entry) / (n - 1.0);
    let visible_steps = (limit - (-b - root)) / (2.0 * root) * (n - 1.0);
    let mut t = t_entry;
    let mut opacity = 0.0;
    let mut light = 0.0;
    let (mut taken, mut visible) = (0.0f32, 0.0f32);
    let mut i = 0u32;
    while (i as f32) < n {
        // Samples below the cloud's flat base (`[shape]`) add nothing.
        if (i as f32) < visible_steps && t.y * u.noise_scale >= u.shape[0] {
            let c = FogVolumeLevel::fog_octaves(fog_volume, u, noise, t);
            opacity += c.w.abs() * (1.0 - unit.dot(unit));
            light += (fog_normal_up(c.truncate(), unit) * 0.5 + 0.5).clamp(0.0, 1.0);
            visible += 1.0;
        }
        taken += 1.0;
        t += dt;
        unit += dt;
        i += 1;
    }
    if visible < 1.0 {
        return None;
    }
    let samples = n - 1.0;
    let mut mean_light = light / samples;
    if visible < taken {
        mean_light *= taken / visible;
    }
    let grey = u.noise_min_color + u.noise_color_scale * mean_light;
    let edge = (1.0 - 2.0 * (uv - 0.5).length()).max(0.0);
    let alpha = (opacity * u.noise_opacity / samples).clamp(0.0, 1.0) * edge;
    Some((grey, alpha))
}

/// `chord_before` of cloud.wgsl: the share of the sphere's chord along the view ray through
/// `frag_world` before the scene at distance `limit`.
fn chord_before(u: &FrameUniforms, frag_world: Vec3, sphere: &Sphere, limit: f32) -> f32 {
    if limit >= NO_SCENE {
        return 1.0;
    }
    let (origin, direction) = view_ray_through(u, frag_world);
    let oc = origin - sphere.center;
    let b = oc.dot(direction);
    let discriminant = b * b - (oc.dot(oc) - sphere.radius * sphere.radius);
    if discriminant <= 0.0 {
        let ahead = limit - (sphere.center - origin).dot(direction);
        return if ahead > 0.0 { 1.0 } else { 0.0 };
    }
    let root = discriminant.sqrt();
    ((limit - (-b - root)) / (2.0 * root)).clamp(0.0, 1.0)
}

/// The up component of normalize(gradient + normalize(unit)), 0 where that sum vanishes.
fn fog_normal_up(gradient: Vec3, unit: Vec3) -> f32 {
    let normal = gradient + unit / unit.length_squared().max(1e-12).sqrt();
    let length_squared = normal.length_squared();
    if length_squared < 1e-12 {
        return 0.0;
    }
    normal.y / length_squared.sqrt()
}

/// A frame on the CPU: the cloud's shading of chosen pixels, for comparison with the GPU.
pub struct ReferenceFrame<'a> {
    /// The frame's uniforms, exactly as the GPU gets them.
    pub uniforms: FrameUniforms,
    /// The volume's levels (e.g. read back from the GPU, to test the shading alone).
    pub levels: &'a [VolumeLevel],
    /// The noise texture.
    pub noise: &'a NoiseVolume,
    /// The spheres, sorted back to front as the renderer draws them.
    pub sorted_spheres: Vec<Sphere>,
    /// The light volume the fragments read, where `performance.light_volume` is on.
    pub light_volume: Option<LightVolumeLevel>,
    /// `performance.early_termination`: (opaque alpha, batch size).
    pub early_termination: Option<(f32, u32)>,
    /// The fog volume the fog samples read, where `performance.fog_volume` makes one.
    pub fog_volume: Option<FogVolumeLevel>,
    width: u32,
    height: u32,
}

impl<'a> ReferenceFrame<'a> {
    /// The frame of `settings` at `time`, `width` x `height` pixels, from the settings' camera.
    pub fn new(
        settings: &Settings,
        levels: &'a [VolumeLevel],
        noise: &'a NoiseVolume,
        width: u32,
        height: u32,
        time: f32,
    ) -> Self {
        let camera = Camera::from(&settings.camera);
        let matrices = CameraMatrices::from_camera(&camera, width as f32 / height as f32);
        Self::with_camera(settings, levels, noise, [width, height], time, &matrices)
    }

    /// The frame of `settings` at `time`, `size` pixels, seen through `camera`'s matrices.
    pub fn with_camera(
        settings: &Settings,
        levels: &'a [VolumeLevel],
        noise: &'a NoiseVolume,
        [width, height]: [u32; 2],
        time: f32,
        camera: &CameraMatrices,
    ) -> Self {
        let mut uniforms = FrameUniforms::with_matrices(settings, camera, time, false);
        let fragments =
            crate::plan::estimated_fragments_for(&cloud_spheres(settings), camera, width, height);
        let frame_plan = crate::plan::plan(settings, fragments);
        uniforms.apply(&frame_plan);
        let eye = camera.position();
        let orthographic = camera.is_orthographic().then(|| camera.forward());
        let key = |center: Vec3| match orthographic {
            Some(forward) => (center - eye).dot(forward),
            None => center.distance_squared(eye),
        };
        let mut sorted_spheres: Vec<(usize, Sphere)> =
            cloud_spheres(settings).into_iter().enumerate().collect();
        sorted_spheres
            .sort_by(|(ia, a), (ib, b)| key(b.center).total_cmp(&key(a.center)).then(ia.cmp(ib)));
        let performance = &settings.performance;
        let light_volume = frame_plan
            .light_volume
            .then(|| LightVolumeLevel::trace(&uniforms, levels));
        let early_termination = performance
            .early_termination
            .then_some((performance.opaque_alpha, performance.batch_size));
        let fog_volume = FogVolumeLevel::sum(&uniforms, noise);
        Self {
            fog_volume,
            light_volume,
            early_termination,
            uniforms,
            levels,
            noise,
            sorted_spheres: sorted_spheres.into_iter().map(|(_, s)| s).collect(),
            width,
            height,
        }
    }

    /// The shaded, blended RGB bytes of pixel (x, y) over the sky (no sun disc).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let sky = Vec4::from(self.uniforms.sky_color)
            .truncate()
            .to_array()
            .map(pack_unorm8);
        self.pixel_over(x, y, sky, NO_SCENE)
    }

    /// The shaded RGB bytes of pixel (x, y) blended over `background`, with the host's scene
    /// at distance `scene` along the pixel's view ray (as `scene_depth.wgsl` measures it).
    pub fn pixel_over(&self, x: u32, y: u32, background: [u8; 3], scene: f32) -> [u8; 3] {
        let spheres = self.sorted_spheres.iter().map(|sphere| (self, sphere));
        self.blend(spheres, x, y, background, scene)
    }

    /// Pixel (x, y) of several clouds' frames of one camera drawn together, over `background`:
    /// every billboard of every cloud in one order by its distance from the eye (the frames'
    /// sort key), as one cloud's are, whatever the clouds' centres; ties in the frames' order.
    /// Blending and early termination follow `frames[0]`.
    pub fn pixel_of_clouds(
        frames: &[ReferenceFrame<'_>],
        x: u32,
        y: u32,
        background: [u8; 3],
    ) -> [u8; 3] {
        let Some(first) = frames.first() else {
            return background;
        };
        let eye = Vec4::from(first.uniforms.camera_position).truncate();
        let mut spheres: Vec<(&ReferenceFrame, &Sphere)> = frames
            .iter()
            .flat_map(|frame| frame.sorted_spheres.iter().map(move |s| (frame, s)))
            .collect();
        spheres.sort_by(|(_, a), (_, b)| {
            b.center
                .distance_squared(eye)
                .total_cmp(&a.center.distance_squared(eye))
        });
        first.blend(spheres.into_iter(), x, y, background, NO_SCENE)
    }

    /// `spheres` (each with the frame it is shaded in), back to front, blended at pixel (x, y)
    /// over `background` as this frame blends: back to front in 8 bits, or front to back in
    /// half floats with early termination.
    fn blend<'s>(
        &self,
        spheres: impl DoubleEndedIterator<Item = (&'s ReferenceFrame<'s>, &'s Sphere)>,
        x: u32,
        y: u32,
        background: [u8; 3],
        scene: f32,
    ) -> [u8; 3] {
        let u = &self.uniforms;
        let ndc = Vec2::new(
            (x as f32 + 0.5) / self.width as f32 * 2.0 - 1.0,
            1.0 - (y as f32 + 0.5) / self.height as f32 * 2.0,
        );
        let (eye, ray) = view_ray_ndc(u, ndc);
        let right = Vec4::from(u.camera_right).truncate();
        let up = Vec4::from(u.camera_up).truncate();
        let forward = Vec4::from(u.camera_forward).truncate();
        let sky = background;
        let mut dst = sky;
        // Front to back: premultiplied color and alpha in rgba16float, and the batch's
        // snapshot of the alpha.
        let mut accumulated = Vec4::ZERO;
        let mut snapshot_alpha = 0.0;
        let order: Box<dyn Iterator<Item = (&ReferenceFrame, &Sphere)>> =
            match self.early_termination {
                Some(_) => Box::new(spheres.rev()),
                None => Box::new(spheres),
            };
        for (index, (frame, sphere)) in order.enumerate() {
            if let Some((opaque_alpha, batch_size)) = self.early_termination {
                if index as u32 % batch_size == 0 {
                    snapshot_alpha = accumulated.w;
                }
                if snapshot_alpha >= opaque_alpha {
                    continue;
                }
            }
            // The billboard's plane faces the camera: normal = -forward, through the center.
            let denominator = ray.dot(forward);
            if denominator <= 0.0 {
                continue;
            }
            let distance = (sphere.center - eye).dot(forward) / denominator;
            if distance <= 0.0 {
                continue;
            }
            let frag_world = eye + ray * distance;
            let local = frag_world - sphere.center;
            let corner = Vec2::new(local.dot(right), local.dot(up)) / sphere.radius;
            if corner.x.abs() > 1.0 || corner.y.abs() > 1.0 {
                continue;
            }
            let Some(color) = frame.shade(frag_world, sphere, corner * 0.5 + 0.5, scene) else {
                continue;
            };
            let alpha = color.w;
            if self.early_termination.is_some() {
                let premultiplied =
                    Vec4::new(color.x * alpha, color.y * alpha, color.z * alpha, alpha);
                accumulated = (accumulated + premultiplied * (1.0 - accumulated.w))
                    .to_array()
                    .map(round_to_f16)
                    .into();
            } else {
                for c in 0..3 {
                    let blended = color[c] * alpha + f32::from(dst[c]) / 255.0 * (1.0 - alpha);
                    dst[c] = pack_unorm8(blended);
                }
            }
        }
        if self.early_termination.is_some() {
            for c in 0..3 {
                let over = accumulated[c] + f32::from(sky[c]) / 255.0 * (1.0 - accumulated.w);
                dst[c] = pack_unorm8(over);
            }
        }
        dst
    }

    /// SPEC.md §4: one fragment of one billboard, or `None` where it is discarded.
    fn shade(&self, frag_world: Vec3, sphere: &Sphere, uv: Vec2, limit: f32) -> Option<Vec4> {
        let u = &self.uniforms;
        let d = sphere.center.distance(frag_world) / sphere.radius;
        let s = (1.0 - d * d).max(0.0).sqrt();
        if s < 0.01 {
            return None;
        }
        let toward_camera = -Vec4::from(u.camera_forward).truncate();
        let surface = frag_world + toward_camera * sphere.radius * s;
        let cone_on = u.cone_enabled != 0;
        let acc = if !cone_on {
            1.0
        } else if let Some(light_volume) = &self.light_volume {
            light_volume.sample(u, surface)
        } else {
            cone_trace(u, self.levels, surface)
        };
        let color = if u.noise_enabled != 0 {
            let (grey, alpha) = soft_particle_fog(
                u,
                self.noise,
                self.fog_volume.as_ref(),
                frag_world,
                sphere,
                uv,
                limit,
            )?;
            Vec4::new(grey * acc, grey * acc, grey * acc, alpha)
        } else {
            let visible = chord_before(u, frag_world, sphere, limit);
            if visible <= 0.0 {
                return None;
            }
            if cone_on {
                Vec4::new(acc, acc, acc, acc * visible)
            } else {
                Vec4::new(1.0, 1.0, 1.0, s * visible)
            }
        };
        // cloud.wgsl's near_fade: billboards fade out as the near plane reaches their center.
        let eye = Vec4::from(u.camera_position).truncate();
        let depth = (sphere.center - eye).dot(Vec4::from(u.camera_forward).truncate());
        let fade = ((depth - u.camera_near[0]) / sphere.radius).clamp(0.0, 1.0);
        // The daylight's tint (white without it).
        let tint = Vec4::from(u.paper_tint);
        let color = Vec4::new(
            color.x * tint.x,
            color.y * tint.y,
            color.z * tint.z,
            color.w * fade * sphere.density,
        );
        Some(color.clamp(Vec4::ZERO, Vec4::ONE))
    }
}

/// The sunlight's transmittance from the sun to `world` through a medium, marched on the CPU
/// in steps of `step` world units: `extinction` gives σt at a point of the volume's box
/// (normalized coordinates). The reference of the shadow map (shadow.rs).
pub fn sun_transmittance(
    u: &FrameUniforms,
    world: Vec3,
    step: f32,
    extinction: impl Fn(Vec3) -> f32,
) -> f32 {
    let min = Vec4::from(u.volume_min).truncate();
    let max = Vec4::from(u.volume_max).truncate();
    let toward_sun = -Vec4::from(u.light_direction).truncate();
    let span = ray_box_span(min, max, world, toward_sun);
    let (near, far) = (span.x.max(0.0), span.y);
    let mut tau = 0.0;
    let mut t = near + 0.5 * step;
    while t < far {
        let p = world + toward_sun * t;
        tau += extinction((p - min) / (max - min)) * step;
        t += step;
    }
    (-tau).exp()
}

/// One cloud's grids of physical lighting as the GPU holds them (read back, to test the march
/// alone): its box in world units, the extinction grid (σt per world unit, `resolution³`, x
/// fastest) and the two stacked lighting grids (`resolution² × 2 resolution` rgba texels:
/// the sun's, then the sky's; physical_light.wgsl).
#[derive(Clone, Debug, PartialEq)]
pub struct PhysicalGrids {
    /// The box's low corner.
    pub bounds_min: Vec3,
    /// The box's high corner.
    pub bounds_max: Vec3,
    /// Texels per side.
    pub resolution: u32,
    /// σt per world unit.
    pub density: Vec<f32>,
    /// The lighting grids' texels.
    pub lighting: Vec<[f32; 4]>,
}

impl PhysicalGrids {
    /// The grids from the bytes of an `r16float` extinction grid and an `rgba16float` lighting
    /// grid read back.
    pub fn from_f16_bytes(
        resolution: u32,
        (bounds_min, bounds_max): (Vec3, Vec3),
        density: &[u8],
        lighting: &[u8],
    ) -> Result<Self, String> {
        let n = (resolution as usize).pow(3);
        if density.len() != 2 * n || lighting.len() != 16 * n {
            return Err(format!(
                "a {resolution}³ grid pair is {} and {} bytes, not {} and {}",
                2 * n,
                16 * n,
                density.len(),
                lighting.len()
            ));
        }
        let f16 = |b: &[u8]| half::f16::from_le_bytes([b[0], b[1]]).to_f32();
        Ok(Self {
            bounds_min,
            bounds_max,
            resolution,
            density: density.chunks_exact(2).map(f16).collect(),
            lighting: lighting
                .chunks_exact(8)
                .map(|t| [0, 1, 2, 3].map(|c| f16(&t[2 * c..])))
                .collect(),
        })
    }

    /// σt and J (the radiance scattered toward the eye per unit σs) at `p`, or `None` outside
    /// the box or where σt is zero: `medium_at` of physical_one.wgsl.
    fn medium(
        &self,
        u: &FrameUniforms,
        p: Vec3,
        direction: Vec3,
        cos_theta: f32,
    ) -> Option<(f32, Vec3)> {
        let uvw = (p - self.bounds_min) / (self.bounds_max - self.bounds_min);
        if uvw.cmplt(Vec3::ZERO).any() || uvw.cmpgt(Vec3::ONE).any() {
            return None;
        }
        let r = self.resolution;
        let index = |[x, y, z]: [u32; 3]| ((z * r + y) * r + x) as usize;
        let sigma_t = trilinear(r, uvw, |t| self.density[index(t)]);
        if sigma_t <= 1e-6 {
            return None;
        }
        let res = r as f32;
        let texel = |which: f32| {
            let z = (uvw.z * res).clamp(0.5, res - 0.5);
            let at = Vec3::new(uvw.x, uvw.y, (z + which * res) / (2.0 * res));
            trilinear_in([r, r, 2 * r], at, |t| Vec4::from(self.lighting[index(t)]))
        };
        let (light, sky_xy) = (texel(0.0), texel(1.0));
        Some((
            sigma_t,
            physical_scattering(u, light, sky_xy, direction, cos_theta),
        ))
    }

    /// Where the ray from `eye` along `direction` enters and leaves the box.
    fn span(&self, eye: Vec3, direction: Vec3) -> Vec2 {
        ray_box_span(self.bounds_min, self.bounds_max, eye, direction)
    }
}

/// `ray_box_span` of physical_common.wgsl: the distances along the ray from `origin` along
/// `direction` where it enters and leaves the box from `low` to `high` (entry after exit: a
/// miss).
pub fn ray_box_span(low: Vec3, high: Vec3, origin: Vec3, direction: Vec3) -> Vec2 {
    let inverse = direction.recip();
    let (a, b) = ((low - origin) * inverse, (high - origin) * inverse);
    Vec2::new(a.min(b).max_element(), a.max(b).min_element())
}

fn henyey_greenstein(g: f32, cos_theta: f32) -> f32 {
    let g2 = g * g;
    (1.0 - g2) / (4.0 * std::f32::consts::PI * (1.0 + g2 - 2.0 * g * cos_theta).max(1e-6).powf(1.5))
}

/// `scattering` of physical.wgsl: J from the lighting grids' two texels.
fn physical_scattering(
    u: &FrameUniforms,
    light: Vec4,
    sky_xy: Vec4,
    direction: Vec3,
    cos_theta: f32,
) -> Vec3 {
    let [forward_g, back_g, forward_weight, powder_weight] = u.physical_phase;
    let [extinction_step, contribution_step, eccentricity_step, octaves] = u.physical_octaves;
    let phase = |cos: f32, e: f32| {
        let forward = henyey_greenstein(forward_g * e, cos);
        let back = henyey_greenstein(back_g * e, cos);
        back + (forward - back) * forward_weight
    };
    if u.physical_photons[0] != 0 {
        // `photon_scattering`: the sun's single scattering, then the photons' J through the
        // phase's first two bands.
        let single =
            Vec4::from(u.physical_sun).truncate() * phase(cos_theta, 1.0) * (-light.x).exp();
        let g1 = back_g + (forward_g - back_g) * forward_weight;
        let g2 = back_g * back_g + (forward_g * forward_g - back_g * back_g) * forward_weight;
        let flux = sky_xy.truncate();
        let reach = flux.length();
        let band2 = if reach > 1e-3 {
            let along = (flux / reach).dot(direction);
            2.5 * g2 * sky_xy.w * (3.0 * along * along - 1.0)
        } else {
            0.0
        };
        let bands = (1.0 - 3.0 * g1 * flux.dot(direction) + band2).max(0.0);
        return single + Vec3::new(light.y, light.z, light.w) * bands;
    }
    let (tau, embedded) = (light.x, light.y);
    // The sun's orders, then the tail beyond them.
    let (mut sum, mut scale, mut contribution, mut e) = (0.0, 1.0, 1.0, 1.0);
    // The sky's lobes shrink to their mean over the orders.
    let (mut orders, mut eccentric) = (0.0, 0.0);
    for _ in 0..octaves as u32 {
        sum += contribution * phase(cos_theta, e) * (-scale * tau).exp();
        orders += contribution;
        eccentric += contribution * e;
        scale *= extinction_step;
        contribution *= contribution_step * embedded;
        e *= eccentricity_step;
    }
    let tail = u.physical_tail * contribution / (1.0 - contribution_step * embedded).max(0.05);
    let sun = sum + tail / (4.0 * std::f32::consts::PI) * (-scale * tau).exp();
    let powder = 1.0 + ((1.0 - (-2.0 * tau).exp()) - 1.0) * powder_weight;
    // The sky: an ambient cube from the six axis transmittances.
    let top = Vec4::from(u.physical_sky_top).truncate();
    let bottom = Vec4::from(u.physical_sky_bottom).truncate();
    let axis = [
        bottom * sky_xy.x,
        bottom * sky_xy.y,
        top * sky_xy.z,
        bottom * sky_xy.w,
        bottom * light.z,
        bottom * light.w,
    ];
    let even = axis.iter().copied().sum::<Vec3>() / 6.0;
    let w2 = direction * direction;
    let pick = |k: usize, positive: bool| axis[2 * k + usize::from(!positive)];
    let (mut ahead, mut behind) = (Vec3::ZERO, Vec3::ZERO);
    for k in 0..3 {
        // Light from w = direction arrives along the forward lobe.
        ahead += pick(k, direction[k] > 0.0) * w2[k];
        behind += pick(k, direction[k] <= 0.0) * w2[k];
    }
    let anisotropy = eccentric / orders;
    let forward = even + (ahead - even) * forward_g * anisotropy;
    let back = even + (behind - even) * back_g.abs() * anisotropy;
    let sky = back + (forward - back) * forward_weight;
    Vec4::from(u.physical_sun).truncate() * sun * powder + sky
}

/// Physical lighting's view march along one ray through every cloud of `clouds` at once, from
/// `eye` along `direction`: `steps` midpoint steps over the span from the first box the ray
/// enters to the last it leaves, each sampling every cloud's grids, their extinctions added
/// and their J weighted by σt. The linear radiance toward the eye and the transmittance: the
/// order of the clouds along the ray is the ray's own, whatever their boxes or centres.
/// Medium and light come from `u` (any of the clouds' uniforms: the sky's are one medium).
pub fn physical_march(
    u: &FrameUniforms,
    clouds: &[&PhysicalGrids],
    eye: Vec3,
    direction: Vec3,
    steps: u32,
) -> (Vec3, f32) {
    let (mut start, mut end) = (f32::INFINITY, f32::NEG_INFINITY);
    for cloud in clouds {
        let span = cloud.span(eye, direction);
        if span.y > span.x.max(0.0) {
            start = start.min(span.x.max(0.0));
            end = end.max(span.y);
        }
    }
    let (mut radiance, mut transmittance) = (Vec3::ZERO, 1.0);
    if end <= start {
        return (radiance, transmittance);
    }
    let cos_theta = Vec4::from(u.light_direction).truncate().dot(-direction);
    let albedo = u.physical_medium[1];
    let ds = (end - start) / steps.max(1) as f32;
    for i in 0..steps.max(1) {
        let p = eye + direction * (start + (i as f32 + 0.5) * ds);
        let (mut sigma_t, mut weighted) = (0.0, Vec3::ZERO);
        for (s, j) in clouds
            .iter()
            .filter_map(|c| c.medium(u, p, direction, cos_theta))
        {
            sigma_t += s;
            weighted += s * j;
        }
        if sigma_t <= 1e-6 {
            continue;
        }
        let step_transmittance = (-sigma_t * ds).exp();
        radiance += transmittance * albedo * weighted / sigma_t * (1.0 - step_transmittance);
        transmittance *= step_transmittance;
    }
    (radiance, transmittance)
}
