// Physical lighting, step 3 (docs/PHYSICAL.md): one full-screen pass marching every view ray
// through the extinction grid: of one cloud (physical_one.wgsl), or of up to MAX_JOINT
// interpenetrating clouds jointly (physical_joint.wgsl), each of which defines `gather_ray`.
// Per step of length ds, with σt from the grid, σs = albedo σt and the in-scattered radiance
// per unit σs
//   J = E_sun Σ_n b^n P(cos θ, c^n g) exp(-a^n τ_sun) + sky term (from step 2),
// the step adds T · σs J (1 - exp(-σt ds)) / σt (Hillaire 2016: exact for a constant σt and J
// over the step) and multiplies T by exp(-σt ds). The background (the sky, and the sun's disc
// with its irradiance spread over its solid angle) is seen through the final T. HDR targets
// get the linear radiance (alpha = 1 - T); 8-bit targets the exposed, tone-mapped image.

struct VertexOutput {
    @builtin(position) clip: vec4f,
    // Normalized device coordinates, interpolated across the screen.
    @location(0) ndc: vec2f,
}

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> VertexOutput {
    let ndc = vec2f(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u)) * 2.0 - 1.0;
    var out: VertexOutput;
    out.clip = vec4f(ndc, 0.0, 1.0);
    out.ndc = ndc;
    return out;
}

fn henyey_greenstein(g: f32, cos_theta: f32) -> f32 {
    let g2 = g * g;
    return (1.0 - g2) / (4.0 * PI * pow(max(1.0 + g2 - 2.0 * g * cos_theta, 1e-6), 1.5));
}

fn phase(cos_theta: f32, eccentricity: f32) -> f32 {
    let forward = henyey_greenstein(frame.physical_phase.x * eccentricity, cos_theta);
    let back = henyey_greenstein(frame.physical_phase.y * eccentricity, cos_theta);
    return mix(back, forward, frame.physical_phase.z);
}

// The sun's in-scattered radiance per unit σs and unit irradiance at optical depth `tau`, the
// scattering orders weighted by how `embedded` the point is, then the orders beyond them
// (`multiple_tail`): their geometric sum, scattered evenly, attenuated as the last.
fn sun_scattering(cos_theta: f32, tau: f32, embedded: f32) -> f32 {
    var sum = 0.0;
    var extinction_scale = 1.0;
    var contribution = 1.0;
    var eccentricity = 1.0;
    for (var n = 0u; n < u32(frame.physical_octaves.w); n++) {
        sum += contribution * phase(cos_theta, eccentricity) * exp(-extinction_scale * tau);
        extinction_scale *= frame.physical_octaves.x;
        contribution *= frame.physical_octaves.y * embedded;
        eccentricity *= frame.physical_octaves.z;
    }
    return sum + tail_weight(contribution, embedded) / (4.0 * PI) * exp(-extinction_scale * tau);
}

// Where grid `which` (0 or 1) of the two stacked lighting grids of resolution `res` holds
// `uvw`, clamped half a texel inside it so that filtering never mixes the two.
fn lighting_uvw(uvw: vec3f, which: f32, res: f32) -> vec3f {
    let z = clamp(uvw.z * res, 0.5, res - 0.5);
    return vec3f(uvw.xy, (z + which * res) / (2.0 * res));
}

// The sky's in-scattered radiance per unit σs toward the eye: ∫ P L_sky T over directions,
// from the six axis transmittances M_k. Each Henyey-Greenstein lobe keeps the share |g| of
// its light from its mean direction (light arriving along the view ray for the forward lobe,
// against it for the backward one), read from the six as an ambient cube, and the share
// 1 - |g| from all directions evenly.
fn sky_scattering(direction: vec3f, m_xy: vec4f, m_z: vec2f, embedded: f32) -> vec3f {
    let top = frame.physical_sky_top.rgb;
    let bottom = frame.physical_sky_bottom.rgb;
    // Radiance times transmittance along +x, -x, +y, -y, +z, -z.
    let px = bottom * m_xy.x;
    let nx = bottom * m_xy.y;
    let py = top * m_xy.z;
    let ny = bottom * m_xy.w;
    let pz = bottom * m_z.x;
    let nz = bottom * m_z.y;
    let even = (px + nx + py + ny + pz + nz) / 6.0;
    // Light arriving from direction w (travelling along -w) scatters toward the eye by
    // cos θ = dot(w, direction): the forward lobe's light comes from w = direction.
    let w = direction;
    let w2 = w * w;
    let from_ahead = select(nx, px, w.x > 0.0) * w2.x + select(ny, py, w.y > 0.0) * w2.y
        + select(nz, pz, w.z > 0.0) * w2.z;
    let from_behind = select(px, nx, w.x > 0.0) * w2.x + select(py, ny, w.y > 0.0) * w2.y
        + select(pz, nz, w.z > 0.0) * w2.z;
    // The orders above the first scatter more evenly (g times c^n): the lobes' shares shrink
    // to their mean over the orders, Σ (b e c)^n g / Σ (b e)^n.
    var orders = 0.0;
    var eccentric = 0.0;
    var weight = 1.0;
    var eccentricity = 1.0;
    for (var n = 0u; n < u32(frame.physical_octaves.w); n++) {
        orders += weight;
        eccentric += weight * eccentricity;
        weight *= frame.physical_octaves.y * embedded;
        eccentricity *= frame.physical_octaves.z;
    }
    let anisotropy = eccentric / orders;
    let g_forward = frame.physical_phase.x * anisotropy;
    let g_back = abs(frame.physical_phase.y) * anisotropy;
    let forward = mix(even, from_ahead, g_forward);
    let back = mix(even, from_behind, g_back);
    return mix(back, forward, frame.physical_phase.z);
}

// The medium at a point of the march: its extinction σt, and the radiance it scatters toward
// the eye per unit σs (J).
struct Medium {
    sigma_t: f32,
    scattered: vec3f,
}

// J at a point from its lighting grids' two texels: the sun's (optical depth toward the sun in
// red, how embedded in green, the z axis transmittances in blue and alpha) and the sky's
// (the x and y axis transmittances).
fn scattering(light: vec4f, sky_xy: vec4f, direction: vec3f, cos_theta: f32) -> vec3f {
    if frame.physical_photons.x != 0u {
        return photon_scattering(light, sky_xy, direction, cos_theta);
    }
    let tau_sun = light.r;
    let powder = mix(1.0, 1.0 - exp(-2.0 * tau_sun), frame.physical_phase.w);
    let sky = sky_scattering(direction, sky_xy, light.ba, light.g);
    return frame.physical_sun.rgb * sun_scattering(cos_theta, tau_sun, light.g) * powder + sky;
}

// J with `physical.multiple = "photons"` (physical_photons.wgsl): the sun's single scattering
// exactly, then the photons' in-scattered radiance (the orders above the first and the sky's
// light) through the phase's first two Legendre bands (Funk–Hecke: band l of the radiance
// times the lobes' mean g^l): 1 + 3 g₁ F/φ·ω + (5/2) g₂ a (3 (n·ω)² − 1), ω toward the eye,
// n the flux's axis and a the radiance's spread along it, from the lighting grid's texels
// (τ_sun, J rgb) and (F/φ xyz, a). At most 0 where the truncated series dips below it.
fn photon_scattering(light: vec4f, flux: vec4f, direction: vec3f, cos_theta: f32) -> vec3f {
    let single = frame.physical_sun.rgb * phase(cos_theta, 1.0) * exp(-light.r);
    let w = frame.physical_phase.z;
    let g1 = mix(frame.physical_phase.y, frame.physical_phase.x, w);
    let g2 = mix(frame.physical_phase.y * frame.physical_phase.y,
        frame.physical_phase.x * frame.physical_phase.x, w);
    let reach = length(flux.xyz);
    var band2 = 0.0;
    if reach > 1e-3 {
        let along = dot(flux.xyz / reach, direction);
        band2 = 2.5 * g2 * flux.w * (3.0 * along * along - 1.0);
    }
    let bands = max(0.0, 1.0 - 3.0 * g1 * dot(flux.xyz, direction) + band2);
    return single + light.gba * bands;
}

// What a view ray's march gathers: the radiance toward the eye, the transmittance, the
// distance along the ray weighted by each step's share of the opacity (divided by it: the
// cloud's transmittance-weighted depth, or 0 where the ray saw no cloud), and the ray.
struct March {
    radiance: vec3f,
    transmittance: f32,
    depth: f32,
    direction: vec3f,
    scene: f32,
}

// A hash of a pixel in [0, 1): interleaved gradient noise (Jimenez 2014), whose neighbours
// differ evenly, so that the jittered starts look like fine blue-ish noise, not clumps.
fn interleaved_gradient_noise(pixel: vec2f) -> f32 {
    return fract(52.9829189 * fract(dot(pixel, vec2f(0.06711056, 0.00583715))));
}

// What a march has gathered so far: the radiance toward the eye, the transmittance, and the
// distance weighted by each step's share of the opacity.
struct Gathered {
    radiance: vec3f,
    transmittance: f32,
    weighted_depth: f32,
}

// Adds a step of `ds` through `medium`, sampled `distance` along the ray (Hillaire 2016: ∫ T σs
// J over the step, with σs = albedo σt, is albedo J (1 - exp(-σt ds))); whether the ray is now
// opaque.
fn gather(g: ptr<function, Gathered>, medium: Medium, ds: f32, distance: f32) -> bool {
    let step_transmittance = exp(-medium.sigma_t * ds);
    let albedo = frame.physical_medium.y;
    (*g).radiance += (*g).transmittance * albedo * medium.scattered * (1.0 - step_transmittance);
    (*g).weighted_depth += (*g).transmittance * (1.0 - step_transmittance) * distance;
    (*g).transmittance *= step_transmittance;
    return (*g).transmittance < 1e-4;
}

// The march of a pixel: its ray through the medium (`gather_ray`, of one cloud or of several
// jointly), up to the host's scene.
fn march(in: VertexOutput) -> March {
    let ray = view_ray_ndc(in.ndc);
    let scene = scene_distance_at(in.clip.xy);
    // Temporal reuse: the samples' place within their steps, per pixel and frame (else the
    // middle of each step).
    var within = 0.5;
    if frame.temporal.x != 0.0 {
        let full = in.clip.xy * frame.camera_near.y + frame.camera_near.zw;
        within = fract(interleaved_gradient_noise(floor(full)) + frame.temporal.y);
    }
    var g = Gathered(vec3f(0.0), 1.0, 0.0);
    gather_ray(&g, ray.origin, ray.direction, scene, within);
    let depth = g.weighted_depth / max(1.0 - g.transmittance, 1e-6);
    return March(g.radiance, g.transmittance, depth, ray.direction, scene);
}

// The march's radiance seen through the air between the eye and the cloud (the atmosphere's
// aerial perspective, at the march's transmittance-weighted depth): dimmed by the air's
// transmittance, and the air's own light added where the cloud hides what lies behind (the
// sky behind it already holds the air's light all the way).
fn through_air(in: VertexOutput, m: March) -> vec3f {
    let air = atmosphere_aerial(in.ndc, m.depth);
    return m.radiance * air.a + (1.0 - m.transmittance) * air.rgb;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4f {
    let m = march(in);
    return physical_output(through_air(in, m), m.transmittance, in.ndc, m.direction, m.scene);
}

// Temporal reuse's layer: the march's premultiplied radiance and coverage, and in a second
// image its depth times its coverage (red) and its coverage, as the paper layer's.
struct LayerOutput {
    @location(0) color: vec4f,
    @location(1) depth: vec4f,
}

@fragment
fn fs_layer_depth(in: VertexOutput) -> LayerOutput {
    let m = march(in);
    let coverage = 1.0 - m.transmittance;
    let color = physical_output(through_air(in, m), m.transmittance, in.ndc, m.direction, m.scene);
    return LayerOutput(color, vec4f(m.depth * coverage, 0.0, 0.0, coverage));
}
