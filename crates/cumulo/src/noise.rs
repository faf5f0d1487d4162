//! The soft-particle noise texture (SPEC.md §3, "Noise texture"; after Lorach, "Soft
//! Particles", NVIDIA 2007, as used by the paper).
//!
//! A `n³` signed RGBA texture made once from a seed: alpha is a uniform random density in
//! [-1, 1), RGB the normalized central-difference gradient of that density, wrapping at the
//! edges (the reference's `a - b/0.5` precedence bug is not copied). The bytes are made on the
//! CPU, where a seeded generator is exact and portable, and uploaded as `rgba8snorm` with linear
//! filtering and repeat addressing, which the fog samples every frame.
//!
//! A host may bring its own volume instead (a tileable noise made in another tool, or a
//! constant one for a test): [`crate::Pipelines::register_noise`] puts it in the place of a
//! seed's.

use crate::error::Error;
use crate::scene::SeededRng;

/// The noise texture's texels, as `rgba8snorm` bytes, x fastest, then y, then z.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseVolume {
    /// Texels per axis.
    pub resolution: u32,
    /// `resolution³ * 4` signed bytes: gradient x, y, z and density.
    pub texels: Vec<i8>,
}

/// Encodes a number in [-1, 1] the way `rgba8snorm` stores it.
pub fn encode_snorm8(value: f32) -> i8 {
    (value.clamp(-1.0, 1.0) * 127.0).round() as i8
}

/// Decodes an `rgba8snorm` byte.
pub fn decode_snorm8(byte: i8) -> f32 {
    (f32::from(byte) / 127.0).max(-1.0)
}

impl NoiseVolume {
    /// Makes the noise texture of `resolution³` texels from `seed`.
    pub fn generate(seed: u64, resolution: u32) -> Self {
        let n = resolution as usize;
        let mut rng = SeededRng::new(seed);
        let density: Vec<f32> = (0..n * n * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let at = |x: usize, y: usize, z: usize| density[(z * n + y) * n + x];
        let mut texels = Vec::with_capacity(n * n * n * 4);
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let (xp, xm) = ((x + 1) % n, (x + n - 1) % n);
                    let (yp, ym) = ((y + 1) % n, (y + n - 1) % n);
                    let (zp, zm) = ((z + 1) % n, (z + n - 1) % n);
                    let gradient = glam::Vec3::new(
                        at(xp, y, z) - at(xm, y, z),
                        at(x, yp, z) - at(x, ym, z),
                        at(x, y, zp) - at(x, y, zm),
                    ) * 0.5;
                    let normal = gradient.normalize_or_zero();
                    texels.extend([
                        encode_snorm8(normal.x),
                        encode_snorm8(normal.y),
                        encode_snorm8(normal.z),
                        encode_snorm8(at(x, y, z)),
                    ]);
                }
            }
        }
        Self { resolution, texels }
    }

    /// A volume whose every texel holds `texel` (gradient x, y, z and density, each in
    /// [-1, 1]): a constant field, whose fog has a closed form (tests/analytic.rs).
    pub fn uniform(resolution: u32, texel: [f32; 4]) -> Self {
        let bytes = texel.map(encode_snorm8);
        let count = (resolution as usize).pow(3);
        Self {
            resolution,
            texels: bytes.iter().copied().cycle().take(count * 4).collect(),
        }
    }

    /// Whether the volume can be a noise texture: a resolution that is a power of two in
    /// [4, 128], as `noise.resolution` allows, and `resolution³ * 4` texels.
    pub fn check(&self) -> Result<(), Error> {
        let n = self.resolution;
        if !(4..=128).contains(&n) || !n.is_power_of_two() {
            return Err(Error::InvalidNoise {
                what: format!(
                    "resolution {n}: allowed is a power of two in [4, 128], as noise.resolution"
                ),
            });
        }
        let expected = (n as usize).pow(3) * 4;
        if self.texels.len() != expected {
            return Err(Error::InvalidNoise {
                what: format!(
                    "{} texel bytes for resolution {n}: allowed is exactly {n}³ * 4 = {expected}",
                    self.texels.len()
                ),
            });
        }
        Ok(())
    }

    /// The texel at integer coordinates, wrapped, decoded to [-1, 1].
    pub fn texel(&self, x: i64, y: i64, z: i64) -> [f32; 4] {
        let n = i64::from(self.resolution);
        let index = ((z.rem_euclid(n) * n + y.rem_euclid(n)) * n + x.rem_euclid(n)) as usize * 4;
        let t = &self.texels[index..index + 4];
        [
            decode_snorm8(t[0]),
            decode_snorm8(t[1]),
            decode_snorm8(t[2]),
            decode_snorm8(t[3]),
        ]
    }

    /// Uploads the texels as a 3D `rgba8snorm` texture.
    pub fn create_texture(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::Texture {
        let size = wgpu::Extent3d {
            width: self.resolution,
            height: self.resolution,
            depth_or_array_layers: self.resolution,
        };
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("Noise::texture"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: wgpu::TextureFormat::Rgba8Snorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        queue.write_texture(
            texture.as_image_copy(),
            bytemuck::cast_slice(&self.texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(self.resolution * 4),
                rows_per_image: Some(self.resolution),
            },
            size,
        );
        texture
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_is_the_real_central_difference() {
        let noise = NoiseVolume::generate(3, 8);
        let mut rng = SeededRng::new(3);
        let density: Vec<f32> = (0..512).map(|_| rng.range(-1.0, 1.0)).collect();
        // Texel (0, 0, 0): neighbours wrap to x = 7.
        let gx = density[1] - density[7];
        let gy = density[8] - density[7 * 8];
        let gz = density[64] - density[7 * 64];
        let expected = glam::Vec3::new(gx, gy, gz).normalize();
        let texel = noise.texel(0, 0, 0);
        assert!(
            (texel[0] - expected.x).abs() < 0.01,
            "{texel:?} vs {expected}"
        );
        assert!((texel[1] - expected.y).abs() < 0.01);
        assert!((texel[2] - expected.z).abs() < 0.01);
        assert!((texel[3] - density[0]).abs() < 0.01);
    }

    #[test]
    fn a_uniform_volume_holds_its_texel_everywhere_and_bad_volumes_are_refused() {
        let noise = NoiseVolume::uniform(4, [0.0, 0.5, -1.0, 0.25]);
        assert!(noise.check().is_ok());
        assert_eq!(noise.texels.len(), 4 * 4 * 4 * 4);
        for (x, y, z) in [(0, 0, 0), (3, 1, 2), (-1, 7, 4)] {
            let texel = noise.texel(x, y, z);
            let expected = [0.0, 64.0 / 127.0, -1.0, 32.0 / 127.0];
            assert_eq!(texel, expected, "texel ({x}, {y}, {z})");
        }
        let message = |volume: &NoiseVolume| volume.check().expect_err("refused").to_string();
        assert!(message(&NoiseVolume::uniform(6, [0.0; 4])).contains("resolution 6"));
        assert!(message(&NoiseVolume::uniform(2, [0.0; 4])).contains("[4, 128]"));
        assert!(message(&NoiseVolume::uniform(256, [0.0; 4])).contains("[4, 128]"));
        assert!(NoiseVolume::uniform(128, [0.0; 4]).check().is_ok());
        let mut short = NoiseVolume::uniform(8, [0.0; 4]);
        short.texels.pop();
        assert!(
            message(&short).contains("2047 texel bytes"),
            "{}",
            message(&short)
        );
    }

    #[test]
    fn seed_decides_the_bytes() {
        assert_eq!(NoiseVolume::generate(5, 16), NoiseVolume::generate(5, 16));
        assert_ne!(NoiseVolume::generate(5, 16), NoiseVolume::generate(6, 16));
    }
}
