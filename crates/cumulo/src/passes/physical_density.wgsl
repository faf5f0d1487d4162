// Physical lighting, step 1 (docs/PHYSICAL.md): the extinction field. At every point of a grid
// over the volume's box, the voxelized body (the "inside" channel, read at a blurred mip level)
// is eroded by the noise octaves' density, Nubis-style: the lower the noise, the more of the
// body's soft edge is cut away. Then a finer, billowy noise (`physical.detail`) pushes the
// body's surface in and out and cuts into what is still thin, leaving the dense core alone. Times the extinction coefficient, this is the σt(x) that the
// view march and the sun march integrate, and what `cumulo export-density` writes. Below the
// cloud's flat base (`[shape]`) it is 0, and the erosion grows from the base to the top. Two grid
// points per invocation, packed as f16 into the grid's padded rows.

@group(1) @binding(0) var volume: texture_3d<f32>;
@group(1) @binding(1) var volume_sampler: sampler;
@group(1) @binding(2) var noise: texture_3d<f32>;
@group(1) @binding(3) var noise_sampler: sampler;
@group(1) @binding(4) var<storage, read_write> density_words: array<u32>;

fn grid_point_world(point: vec3u, res: u32) -> vec3f {
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    return frame.volume_min.xyz + (vec3f(point) + 0.5) / f32(res) * extent;
}

fn extinction_at(world: vec3f) -> f32 {
    // The flat base (`[shape]`): nothing below it, cut rather than faded.
    if world.y < frame.shape.x {
        return 0.0;
    }
    let height = (world.y - frame.shape.y) * frame.shape.z;
    // The erosion grows from `shape.base_erosion` of its strength at the base to all of it
    // at the top, so the base stays full and smooth while the top and sides are torn.
    let erosion_share = mix(frame.shape.w, 1.0, saturate(height));
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    // The detail also pushes the body's surface in and out: the body is read a little away
    // from the point, along a smooth field of directions (the noise's gradients at the detail
    // scale), by up to an eighth of the detail scale.
    let warp = textureSampleLevel(noise, noise_sampler, world / frame.physical_detail_scale + 0.5, 0.0).xyz
        * (frame.physical_detail * frame.physical_detail_scale * 0.125);
    let uvw = (world + warp + fractal_warp(world) - frame.volume_min.xyz) / extent;
    let texel = textureSampleLevel(volume, volume_sampler, uvw, frame.physical_medium.w);
    let body = texel.g;
    // The spheres' density (a sphere list's, `Billboard::density`): the mean over the inside
    // voxels read, alpha over green; 1 for the cloud's own. It scales σt after the erosion, so a
    // thin sphere is thinner, not eaten away.
    let sphere_density = select(0.0, texel.a / texel.g, texel.g > 0.0);
    var shaped = body;
    if frame.noise_enabled != 0u {
        // The octaves' density, scaled by the sum of their amplitudes to about [-1, 1].
        var amplitudes = 0.0;
        var amplitude = 1.0;
        for (var k = 0u; k < frame.noise_octaves; k++) {
            amplitudes += amplitude;
            amplitude *= frame.noise_persistence;
        }
        let density = noise_octaves(noise, noise_sampler, world / frame.noise_scale).a;
        let high = saturate(0.5 + density / amplitudes);
        let cut = frame.physical_medium.z * erosion_share * (1.0 - high);
        shaped = saturate((body - cut) / max(1.0 - cut, 1e-3));
        if frame.physical_detail > 0.0 {
            // Deep into the edge band (sqrt), so the billows shape the silhouette.
            let creases = 1.0 - smoothstep(0.35, 0.85, billows(world));
            let detail_cut = frame.physical_detail * erosion_share * creases * sqrt(1.0 - shaped);
            shaped = saturate((shaped - detail_cut) / max(1.0 - detail_cut, 1e-3));
        }
    }
    return frame.physical_medium.x * shaped * sphere_density;
}

// The outline's roughness (`shape.fractal`): octaves of the noise's gradients (unit vectors,
// one texel of the 32³ noise per feature) from `fractal_scale` down to the grid's spacing, each
// half the wavelength of the one before and `fractal_persistence` of its displacement. Read
// the body there, and its outline wanders by about that much at every scale.
fn fractal_warp(world: vec3f) -> vec3f {
    var warp = vec3f(0.0);
    var amplitude = frame.shape_fractal.x;
    var wavelength = frame.shape_fractal.y;
    for (var k = 0u; k < 10u; k++) {
        if amplitude <= 0.0 || wavelength < frame.shape_fractal.w {
            break;
        }
        let offset = vec3f(0.37, 0.71, 0.13) * f32(k);
        warp += amplitude
            * textureSampleLevel(noise, noise_sampler, world / (32.0 * wavelength) + offset, 0.0).xyz;
        amplitude *= frame.shape_fractal.z;
        wavelength *= 0.5;
    }
    return warp;
}

// Billowy detail in [0, 1], high inside a puff: three octaves of the noise's density at the
// detail scale, each folded (|n|, turbulence) and inverted so that puffs are round and the
// creases between them sharp, as in cauliflower-like cumulus edges. The octaves do not move with
// the wind (the body's noise does).
fn billows(world: vec3f) -> f32 {
    let p = world / frame.physical_detail_scale;
    var sum = 0.0;
    var amplitude = 1.0;
    var amplitudes = 0.0;
    var frequency = 1.0;
    for (var k = 0u; k < 3u; k++) {
        // Each octave offset so that their creases do not line up.
        let offset = vec3f(0.31, 0.17, 0.73) * f32(k);
        let n = textureSampleLevel(noise, noise_sampler, p * frequency + offset, 0.0).a;
        sum += amplitude * (1.0 - abs(n));
        amplitudes += amplitude;
        amplitude *= 0.5;
        frequency *= 2.0;
    }
    return saturate(sum / amplitudes);
}

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let res = frame.physical_flags.y;
    if id.x * 2u >= res || id.y >= res || id.z >= res {
        return;
    }
    let even = extinction_at(grid_point_world(vec3u(id.x * 2u, id.y, id.z), res));
    let odd = extinction_at(grid_point_world(vec3u(id.x * 2u + 1u, id.y, id.z), res));
    let row_words = (res * 2u + 255u) / 256u * 64u;
    density_words[(id.z * res + id.y) * row_words + id.x] = pack2x16float(vec2f(even, odd));
}
