// The fog volume (`performance.fog_volume`): the noise octaves' sums of SPEC.md §3 evaluated
// once per frame on a grid over the volume's box, (gradient xyz, density) packed as four f16 in
// two words per grid point, in rows padded to 256 bytes; the frame copies the buffer into an
// `rgba16float` 3D texture. A fog sample inside the grid then costs one lookup instead of one
// per octave.

@group(1) @binding(0) var noise: texture_3d<f32>;
@group(1) @binding(1) var noise_sampler: sampler;
@group(1) @binding(2) var<storage, read_write> fog_words: array<u32>;

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let res = frame.fog_volume_resolution;
    if any(id >= vec3u(res)) {
        return;
    }
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    let world = frame.volume_min.xyz + (vec3f(id) + 0.5) / f32(res) * extent;
    let c = noise_octaves(noise, noise_sampler, world / frame.noise_scale);
    let row_stride = (res * 8u + 255u) / 256u * 64u;
    let word = (id.z * res + id.y) * row_stride + id.x * 2u;
    fog_words[word] = pack2x16float(c.xy);
    fog_words[word + 1u] = pack2x16float(c.zw);
}
