// SPEC.md §3, "Fog": the summed octaves of the noise at a point in noise units, each octave
// moved by its wind offset. Shared by the cloud pass (per fog sample) and the fog-volume pass
// (per grid point).

fn noise_octaves(noise_texture: texture_3d<f32>, noise_sampler: sampler, t: vec3f) -> vec4f {
    var sum = vec4f(0.0);
    var frequency = 1.0;
    var amplitude = 1.0;
    for (var k = 0u; k < frame.noise_octaves; k++) {
        let p = (t + frame.wind_offsets[k].xyz) * frequency;
        sum += amplitude * textureSampleLevel(noise_texture, noise_sampler, p, 0.0);
        frequency *= frame.noise_frequency;
        amplitude *= frame.noise_persistence;
    }
    return sum;
}
