// Shared by every pass: the per-frame uniforms (group 0, binding 0) and small helpers.
// Keep `Frame` in sync with `FrameUniforms` in uniforms.rs (same fields, same order).

const MAX_OCTAVES: u32 = 10u;

struct Frame {
    camera_clip_from_world: mat4x4f,
    light_clip_from_world: mat4x4f,
    // World-space camera eye and basis (w unused).
    camera_position: vec4f,
    camera_right: vec4f,
    camera_up: vec4f,
    camera_forward: vec4f,
    // Light camera basis; `light_direction` points from the sun toward the volume.
    light_right: vec4f,
    light_up: vec4f,
    light_direction: vec4f,
    sun_position: vec4f,
    sun_inner_color: vec4f,
    sun_outer_color: vec4f,
    sky_color: vec4f,
    // World-space box of the volume and its center.
    volume_min: vec4f,
    volume_max: vec4f,
    volume_center: vec4f,
    // Per-octave noise offsets (wind * time), noise-texture units.
    wind_offsets: array<vec4f, MAX_OCTAVES>,
    sun_inner_radius: f32,
    sun_outer_radius: f32,
    voxel_size: f32,
    resolution: u32,
    row_stride: u32,
    light_map_resolution: u32,
    output_srgb: u32,
    cone_enabled: u32,
    cone_steps: u32,
    cone_tan_half_angle: f32,
    cone_initial_height: f32,
    cone_lod_offset: f32,
    cone_down_scaling: f32,
    noise_enabled: u32,
    noise_step_size: f32,
    noise_opacity: f32,
    noise_octaves: u32,
    noise_frequency: f32,
    noise_persistence: f32,
    noise_scale: f32,
    noise_min_steps: u32,
    noise_max_steps: u32,
    noise_min_color: f32,
    noise_color_scale: f32,
    light_volume_enabled: u32,
    light_row_words: u32,
    opaque_alpha: f32,
    // Grid points per axis of the fog volume, 0 where the fog sums the octaves itself.
    fog_volume_resolution: u32,
    // How much an unlit body voxel counts as lit in the cone trace (SPEC.md §2).
    cone_body: f32,
    // Physical lighting: strength of the detail erosion, world units per detail noise repeat.
    physical_detail: f32,
    physical_detail_scale: f32,
    // Physical lighting: weight of the scattering orders beyond the octaves.
    physical_tail: f32,
    // Physical lighting (uniforms.rs documents each component).
    physical_medium: vec4f,
    physical_phase: vec4f,
    physical_octaves: vec4f,
    physical_sun: vec4f,
    physical_sky_top: vec4f,
    physical_sky_bottom: vec4f,
    physical_flags: vec4u,
    // Clip to world space.
    camera_world_from_clip: mat4x4f,
    // Target width, height, 1 / width, 1 / height.
    viewport: vec4f,
    // Scene depth on; orthographic camera; background (0 sky, 1 kept, 2 transparent
    // premultiplied, 3 transparent straight); unused.
    scene_flags: vec4u,
    // The light camera's eye (xyz) and the half width of its square (w).
    light_eye: vec4f,
    // The shadow map: paper extinction, steps, texels per side, 1 when made.
    shadow_params: vec4f,
    // The near plane's distance along the view axis (x); full-resolution pixels per pixel of
    // this pass's target (y); the offset of this pass's pixels in full-resolution pixels (zw).
    camera_near: vec4f,
    // Temporal reuse: 1 where the view march jitters its start; the frame's seed; unused ×2.
    temporal: vec4f,
    // Paper lighting's clouds are multiplied by this colour (rgb; white without daylight).
    paper_tint: vec4f,
    // Physical lighting's photons: 1 when on; unused; fluence grid cells per axis; unused.
    physical_photons: vec4u,
    // The cloud's shape (`ShapeSettings::uniform`): the world y below which nothing is drawn;
    // the base's y; 1 / (box top - base); the erosion at the base as a share of the top's.
    shape: vec4f,
    // The outline's roughness: the largest octave's displacement (world units), its
    // wavelength, the persistence, the finest wavelength.
    shape_fractal: vec4f,
}

@group(0) @binding(0) var<uniform> frame: Frame;
// The host scene's distance along each pixel's view ray (scene_depth.wgsl), where
// `scene_flags.x` is 1; a 1x1 placeholder otherwise. Only fragment shaders read it.
@group(0) @binding(1) var scene_distance: texture_2d<f32>;

// "No scene geometry along this ray."
const NO_SCENE: f32 = 3.0e38;

// The view ray through a world point: its origin (the eye, or for an orthographic camera the
// point's foot on the view plane) and unit direction. Distances along view rays, the scene
// distance included, are measured from that origin.
struct Ray {
    origin: vec3f,
    direction: vec3f,
}

fn view_ray_through(world: vec3f) -> Ray {
    let eye = frame.camera_position.xyz;
    let forward = frame.camera_forward.xyz;
    if frame.scene_flags.y != 0u {
        return Ray(world - forward * dot(world - eye, forward), forward);
    }
    return Ray(eye, normalize(world - eye));
}

// The view ray of a point in normalized device coordinates, unprojected at the far end of
// the depth range (1, or 0 for reverse-Z) where the direction is precise; with an infinite
// far plane that point is at infinity (w = 0), a direction.
fn view_ray_ndc(ndc: vec2f) -> Ray {
    let far_end = select(1.0, 0.0, frame.scene_flags.w != 0u);
    let p = frame.camera_world_from_clip * vec4f(ndc, far_end, 1.0);
    if frame.scene_flags.y != 0u {
        return view_ray_through(p.xyz / p.w);
    }
    let eye = frame.camera_position.xyz;
    let toward = (p.xyz - eye * p.w) * select(1.0, -1.0, p.w < 0.0);
    return Ray(eye, normalize(toward));
}

// The scene's distance along the view ray of the fragment at `pixel` (framebuffer
// coordinates), NO_SCENE where there is no scene depth or no geometry.
fn scene_distance_at(pixel: vec2f) -> f32 {
    if frame.scene_flags.x == 0u {
        return NO_SCENE;
    }
    let full = vec2i(pixel * frame.camera_near.y + frame.camera_near.zw);
    return textureLoad(scene_distance, min(full, vec2i(textureDimensions(scene_distance)) - 1), 0).r;
}

// The volume's level-0 texel is rgba8unorm packed in a u32: red = lit, green = inside.
const LIT_BITS: u32 = 0x000000ffu;
const INSIDE_BITS: u32 = 0x0000ff00u;

// Corner of a unit quad (corners ±1) for vertex 0..5 of two triangles.
fn quad_corner(vertex_index: u32) -> vec2f {
    var corners = array<vec2f, 6>(
        vec2f(-1.0, -1.0), vec2f(1.0, -1.0), vec2f(1.0, 1.0),
        vec2f(-1.0, -1.0), vec2f(1.0, 1.0), vec2f(-1.0, 1.0),
    );
    return corners[vertex_index];
}

// SPEC.md §1: 1 at the billboard's center, 0 at its rim: the sphere's half chord / radius.
fn spherical_profile(center: vec3f, radius: f32, frag_world: vec3f) -> f32 {
    let d = distance(center, frag_world) / radius;
    return sqrt(max(0.0, 1.0 - d * d));
}

// Voxel index of a world point: `dim * (p - min) / (max - min)`, truncated (SPEC.md §0).
fn voxel_of(world: vec3f) -> vec3i {
    let extent = frame.volume_max.xyz - frame.volume_min.xyz;
    return vec3i(floor(f32(frame.resolution) * (world - frame.volume_min.xyz) / extent));
}

// Word of the voxel in the level-0 buffer, or -1 outside the volume.
fn voxel_word(world: vec3f) -> i32 {
    let v = voxel_of(world);
    let dim = i32(frame.resolution);
    if any(v < vec3i(0)) || any(v >= vec3i(dim)) {
        return -1;
    }
    return (v.z * dim + v.y) * i32(frame.row_stride) + v.x;
}

// The paper's colors are written as they are: on an sRGB target, undo the encoding the
// hardware will apply so the stored bytes equal the paper's values.
fn to_target(color: vec4f) -> vec4f {
    if frame.output_srgb == 0u {
        return color;
    }
    return vec4f(srgb_to_linear(clamp(color.rgb, vec3f(0.0), vec3f(1.0))), color.a);
}

// The sRGB transfer function's inverse: encoded `c` in [0, 1] to linear light.
fn srgb_to_linear(c: vec3f) -> vec3f {
    return select(pow((c + 0.055) / 1.055, vec3f(2.4)), c / 12.92, c <= vec3f(0.04045));
}

// The view's normalized device coordinates of the framebuffer position `pixel`.
fn pixel_ndc(pixel: vec2f) -> vec2f {
    return vec2f(pixel.x * 2.0 * frame.viewport.z - 1.0, 1.0 - pixel.y * 2.0 * frame.viewport.w);
}
