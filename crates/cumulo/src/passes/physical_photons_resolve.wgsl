// Physical lighting, step 2b's third pass (physical_photons.wgsl): the photons' estimate
// (physical_photons_blend.wgsl) turned into what the view march reads, in place of the
// octaves' terms of the lighting grid. At every lighting-grid point, from the fluence grid's
// cells (trilinear between their centres):
//   φ = E_sun φ_sun + L_horizon φ_horizon + L_up φ_up, J = φ / 4π (the in-scattered radiance of the light scattered at
//   least once, and of the sky's unscattered light, per unit σs, taken as isotropic), and the
//   net flux over φ (for the P1 term, at most 1/3 so that the radiance (φ + 3 F·ω) / 4π stays
//   positive), and the radiance's spread along the flux's axis n, a = (3 n·Q n / φ − 1) / 2
//   in [−1/2, 1] (Q the second moment): the second moment taken as (1 − a) / 3 I + a n nᵀ
//   times φ, for the view march's P2 term (0 where the flux has no direction).
// The point's optical depth toward the sun (from step 2) is kept: its words become (τ_sun,
// J red), (J green, J blue), then (F/φ x, y), (F/φ z, a).

@group(1) @binding(0) var<storage, read_write> estimate: array<f32>;
@group(1) @binding(1) var<storage, read_write> light_words: array<u32>;

const LUMINANCE: vec3f = vec3f(0.2126, 0.7152, 0.0722);

const USED_VALUES: u32 = 11u;

// The estimate's values of a cell, clamped to the grid.
fn sums(c: vec3i) -> array<f32, 11> {
    let n = i32(frame.physical_photons.z);
    let k = clamp(c, vec3i(0), vec3i(n - 1));
    let base = u32((k.z * n + k.y) * n + k.x) * PHOTON_SUMS_PER_CELL;
    var out: array<f32, 11>;
    for (var i = 0u; i < USED_VALUES; i++) {
        out[i] = estimate[base + i];
    }
    return out;
}

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let res = frame.physical_flags.y;
    if any(id >= vec3u(res)) {
        return;
    }
    // Where this point sits among the fluence grid's cell centres.
    let cells = f32(frame.physical_photons.z);
    let q = (vec3f(id) + 0.5) / f32(res) * cells - 0.5;
    let base = vec3i(floor(q));
    let f = q - floor(q);
    var total: array<f32, 11>;
    for (var corner = 0; corner < 8; corner++) {
        let offset = vec3i(corner & 1, (corner >> 1u) & 1, corner >> 2u);
        let w = select(1.0 - f.x, f.x, offset.x == 1) * select(1.0 - f.y, f.y, offset.y == 1)
            * select(1.0 - f.z, f.z, offset.z == 1);
        let s = sums(base + offset);
        for (var i = 0u; i < USED_VALUES; i++) {
            total[i] += w * s[i];
        }
    }
    let phi = frame.physical_sun.rgb * total[0] + frame.physical_sky_bottom.rgb * total[1]
        + frame.physical_sky_top.rgb * total[2];
    let flux = vec3f(total[3], total[4], total[5]);
    let j = phi / (4.0 * PI);
    let phi_luminance = max(dot(phi, LUMINANCE), 1e-9);
    var direction = flux / phi_luminance;
    let reach = length(direction);
    // The spread along the flux's axis.
    var spread = 0.0;
    if reach > 1e-3 {
        let n = direction / reach;
        // zz is the luminance's fluence less xx and yy.
        let square = vec3f(total[6], total[7], phi_luminance - total[6] - total[7]);
        let along = n * n * square
            + 2.0 * vec3f(n.x * n.y, n.x * n.z, n.y * n.z) * vec3f(total[8], total[9], total[10]);
        spread = clamp((3.0 * (along.x + along.y + along.z) / phi_luminance - 1.0) / 2.0, -0.5, 1.0);
    }
    if reach > 1.0 / 3.0 {
        direction *= (1.0 / 3.0) / reach;
    }
    let row_words = (res * 8u + 255u) / 256u * 64u;
    let word = (id.z * res + id.y) * row_words + id.x * 2u;
    let tau_sun = unpack2x16float(light_words[word]).x;
    light_words[word] = pack2x16float(vec2f(tau_sun, j.r));
    light_words[word + 1u] = pack2x16float(vec2f(j.g, j.b));
    let second = word + res * res * row_words;
    light_words[second] = pack2x16float(vec2f(direction.x, direction.y));
    light_words[second + 1u] = pack2x16float(vec2f(direction.z, spread));
}
