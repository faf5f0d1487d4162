// Physical lighting, step 1 (docs/PHYSICAL.md): the extinction field. At every point of a grid
// over the volume's box, the voxelized body (the "inside" channel, read at a blurred mip level)
// is eroded by the noise octaves' density, Nubis-style: the lower the noise, the more of the
// body's soft edge is cut away. Times the extinction coefficient, this is the σt(x) that the
// view march and the sun march integrate, and what `cumulo export-density` writes. Two grid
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
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    let uvw = (world - frame.volume_min.xyz) / extent;
    let body = textureSampleLevel(volume, volume_sampler, uvw, frame.physical_medium.w).g;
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
        let cut = frame.physical_medium.z * (1.0 - high);
        shaped = saturate((body - cut) / max(1.0 - cut, 1e-3));
    }
    return frame.physical_medium.x * shaped;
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
