// The clouds' ambient from the atmosphere: the sky seen from the clouds' altitude
// (`atmosphere.eye.w`) as physical lighting's two colours (`sky_top` straight up, `sky_bottom`
// at the horizon and below, linear between by the direction's height): the pair nearest the
// sky over the sphere (least squares over 256 directions of equal solid angle, so the light
// reaching a point from all around, its fluence, is kept), the ground included below the
// horizon. Written to `ambient_out` (top, bottom), which the frame copies into the clouds'
// uniforms.

@group(0) @binding(0) var<uniform> atmosphere: Atmosphere;
@group(0) @binding(1) var transmittance_lut: texture_2d<f32>;
@group(0) @binding(2) var atmosphere_sampler: sampler;
@group(0) @binding(3) var multiple_lut: texture_2d<f32>;
@group(0) @binding(5) var multiple_ground_lut: texture_2d<f32>;
@group(0) @binding(6) var<storage, read_write> ambient_out: array<vec4f, 2>;

const AMBIENT_DIRECTIONS: u32 = 256u;

var<workgroup> seen: array<vec3f, AMBIENT_DIRECTIONS>;

@compute @workgroup_size(256)
fn build_ambient(@builtin(local_invocation_index) i: u32) {
    // 16 heights of equal solid angle by 16 azimuths (half a turn each way of the sun's, the
    // sky being symmetric about it; both halves, so every direction counts once).
    let row = i / 16u;
    let column = i % 16u;
    let y = 1.0 - 2.0 * (f32(row) + 0.5) / 16.0;
    let azimuth = 2.0 * ATMOSPHERE_PI * (f32(column) + 0.5) / 16.0;
    let level = sqrt(max(1.0 - y * y, 0.0));
    let direction = vec3f(level * cos(azimuth), y, level * sin(azimuth));
    let mu_s = atmosphere.sun_direction.y;
    let sun = vec3f(sqrt(max(1.0 - mu_s * mu_s, 0.0)), mu_s, 0.0);
    let r = air_planet_radius() + max(atmosphere.eye.w, 1e-3);
    seen[i] = air_in_scattered(r, direction, sun) + atmosphere.night.rgb;
    workgroupBarrier();
    if i != 0u {
        return;
    }
    // The normal equations of sky(d) = (1 - b) bottom + b top, b = saturate(d.y).
    var aa = 0.0;
    var ab = 0.0;
    var bb = 0.0;
    var a_sky = vec3f(0.0);
    var b_sky = vec3f(0.0);
    for (var k = 0u; k < AMBIENT_DIRECTIONS; k++) {
        let height = 1.0 - 2.0 * (f32(k / 16u) + 0.5) / 16.0;
        let b = saturate(height);
        let a = 1.0 - b;
        aa += a * a;
        ab += a * b;
        bb += b * b;
        a_sky += a * seen[k];
        b_sky += b * seen[k];
    }
    let determinant = aa * bb - ab * ab;
    let bottom = (bb * a_sky - ab * b_sky) / determinant;
    let top = (aa * b_sky - ab * a_sky) / determinant;
    ambient_out[0] = vec4f(max(top, vec3f(0.0)), 1.0);
    ambient_out[1] = vec4f(max(bottom, vec3f(0.0)), 1.0);
}
