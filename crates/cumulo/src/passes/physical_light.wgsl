// Physical lighting, step 2 (docs/PHYSICAL.md): what reaches every grid point, from the
// extinction grid of step 1.
// - The sun's optical depth τ: σt marched from the point toward the sun out of the box, plus
//   the other clouds' between the box and the sun (sky_shadow.rs); the view march turns it
//   into transmittance exp(-a^n τ) per scattering order n.
// - How embedded the point is, e = 1 - mean exp(-τ_k) over the six axis directions (one minus
//   the mean transmittance to the outside): scattering order n is weighted by e^n, so thin
//   edges get mostly single scattering and the core all orders.
// - The sky's transmittance toward six axis directions d_k, each from its own optical depth
//   out of the box (coarser steps), summed over the same scattering orders:
//   M_k = Σ (b e)^n exp(-a^n τ_k), plus the orders beyond (`multiple_tail`). The view march
//   weights them by the phase function.
// Written as two stacked rgba16float grids: (τ, e, M+z, M-z) and (M+x, M-x, M+y, M-y).

@group(1) @binding(0) var density: texture_3d<f32>;
@group(1) @binding(1) var density_sampler: sampler;
@group(1) @binding(2) var<storage, read_write> light_words: array<u32>;
// The other clouds' optical depth toward the sun over the light square (sky_shadow.rs).
@group(1) @binding(3) var entry_light: texture_2d<f32>;

// Optical depth from `start` along `direction` out of the box, in `steps` steps across the
// box's diagonal.
fn optical_depth(start: vec3f, direction: vec3f, steps: u32) -> f32 {
    let span = box_span(start, direction);
    let length = max(span.y, 0.0);
    let diagonal = distance(frame.volume_min.xyz, frame.volume_max.xyz);
    let n = max(1u, u32(ceil(length / diagonal * f32(steps))));
    let ds = length / f32(n);
    var tau = 0.0;
    for (var i = 0u; i < n; i++) {
        let p = start + direction * (f32(i) + 0.5) * ds;
        tau += textureSampleLevel(density, density_sampler, grid_uvw(p), 0.0).r * ds;
    }
    return tau;
}

// `optical_depth` from grid point `id` along an axis (`sign` 1 toward its far side, -1 toward
// its near side): the same steps and samples, for less. The ray runs along the point's row of
// grid points, so each trilinear sample is the linear mix of two of the row's points, read
// directly (clamped to the row as the sampler clamps to the edge).
fn axis_optical_depth(id: vec3u, axis: u32, sign: f32, steps: u32) -> f32 {
    let res = frame.physical_flags.y;
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    let cell = extent[axis] / f32(res);
    // In grid points along the axis, from the point to the box's side.
    let start = f32(id[axis]) + 0.5;
    let to_side = select(start, f32(res) - start, sign > 0.0);
    let diagonal = distance(frame.volume_min.xyz, frame.volume_max.xyz);
    let n = max(1u, u32(ceil(to_side * cell / diagonal * f32(steps))));
    let ds = to_side / f32(n);
    let last = i32(res) - 1;
    var q = vec3i(id);
    var sum = 0.0;
    for (var i = 0u; i < n; i++) {
        let texel = start + sign * (f32(i) + 0.5) * ds - 0.5;
        let below = floor(texel);
        q[axis] = clamp(i32(below), 0, last);
        let a = textureLoad(density, q, 0).r;
        q[axis] = clamp(i32(below) + 1, 0, last);
        let b = textureLoad(density, q, 0).r;
        sum += mix(a, b, texel - below);
    }
    return sum * ds * cell;
}

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let res = frame.physical_flags.y;
    if any(id >= vec3u(res)) {
        return;
    }
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    let p = frame.volume_min.xyz + (vec3f(id) + 0.5) / f32(res) * extent;
    let sun_steps = u32(frame.physical_sky_bottom.w);
    // Through this cloud out of its box, then through the clouds between it and the sun.
    let tau_sun = optical_depth(p, -frame.light_direction.xyz, sun_steps)
        + between_clouds_depth(entry_light, density_sampler, p);
    let row_words = (res * 8u + 255u) / 256u * 64u;
    let word = (id.z * res + id.y) * row_words + id.x * 2u;
    // With photons (physical_photons.wgsl) the rest of the point's words are theirs.
    if frame.physical_photons.x != 0u {
        light_words[word] = pack2x16float(vec2f(tau_sun, 0.0));
        return;
    }
    // Toward +x, -x, +y, -y, +z and -z.
    var tau_sky: array<f32, 6>;
    let sky_steps = max(4u, sun_steps / 4u);
    for (var k = 0u; k < 6u; k++) {
        tau_sky[k] = axis_optical_depth(id, k / 2u, select(1.0, -1.0, k % 2u == 1u), sky_steps);
    }
    // How embedded the point is: the chance that light reaching it has scattered before, one
    // minus its mean transmittance to the outside. Scattering order n is weighted by its n-th
    // power, so thin edges get mostly single scattering and the core all orders.
    var open = 0.0;
    for (var k = 0u; k < 6u; k++) {
        open += exp(-tau_sky[k]) / 6.0;
    }
    let embedded = 1.0 - open;
    // Per direction, the sky's transmittance summed over the scattering orders.
    var sky: array<f32, 6>;
    for (var k = 0u; k < 6u; k++) {
        var extinction_scale = 1.0;
        var contribution = 1.0;
        var sum = 0.0;
        for (var n = 0u; n < u32(frame.physical_octaves.w); n++) {
            sum += contribution * exp(-extinction_scale * tau_sky[k]);
            extinction_scale *= frame.physical_octaves.x;
            contribution *= frame.physical_octaves.y * embedded;
        }
        sky[k] = sum + tail_weight(contribution, embedded) * exp(-extinction_scale * tau_sky[k]);
    }
    light_words[word] = pack2x16float(vec2f(tau_sun, embedded));
    light_words[word + 1u] = pack2x16float(vec2f(sky[4], sky[5]));
    let second = word + res * res * row_words;
    light_words[second] = pack2x16float(vec2f(sky[0], sky[1]));
    light_words[second + 1u] = pack2x16float(vec2f(sky[2], sky[3]));
}
