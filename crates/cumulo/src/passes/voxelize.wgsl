// SPEC.md §1, pass 1: light-facing spherical billboards. Each fragment fills the chord of its
// sphere with "inside" voxels (green 255, and alpha the sphere's density: 255 for the cloud's own,
// the densest sphere's where spheres overlap) and writes the sphere point nearest the light to the position
// map, with that point's own depth, so the depth test keeps the nearest sphere surface.

struct VertexOutput {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) @interpolate(flat) center: vec3f,
    @location(2) @interpolate(flat) radius: f32,
    @location(3) @interpolate(flat) density: f32,
}

@vertex
fn vs_main(
    @builtin(vertex_index) vertex_index: u32,
    @location(0) sphere: vec4f,
    @location(1) density: f32,
) -> VertexOutput {
    let corner = quad_corner(vertex_index);
    let world = sphere.xyz
        + sphere.w * (frame.light_right.xyz * corner.x + frame.light_up.xyz * corner.y);
    var out: VertexOutput;
    out.clip = frame.light_clip_from_world * vec4f(world, 1.0);
    out.world = world;
    out.center = sphere.xyz;
    out.radius = sphere.w;
    out.density = density;
    return out;
}

struct FragmentOutput {
    // Position relative to the volume center (keeps rgba16float precise); alpha 1 = valid.
    @location(0) position: vec4f,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_main(in: VertexOutput) -> FragmentOutput {
    let s = spherical_profile(in.center, in.radius, in.world);
    if s < 0.01 {
        discard;
    }
    let half_chord = in.radius * s;
    let toward_light = -frame.light_direction.xyz;
    let nearest = in.world + toward_light * half_chord;
    // Fill the chord: the cloud body. The volume is clear before this pass (no lit bits yet), and
    // every word written holds the inside bits: its largest value has the largest density byte.
    let inside = (u32(round(saturate(in.density) * 255.0)) << 24u) | INSIDE_BITS;
    var t = 0.0;
    loop {
        if t >= 2.0 * half_chord {
            break;
        }
        mark_inside(nearest - toward_light * t, inside);
        t += frame.voxel_size;
    }
    let clip = frame.light_clip_from_world * vec4f(nearest, 1.0);
    var out: FragmentOutput;
    out.position = vec4f(nearest - frame.volume_center.xyz, 1.0);
    out.depth = clamp(clip.z / clip.w, 0.0, 1.0);
    return out;
}
