// The light between clouds and the sky's shadow map (sky_shadow.rs). Every square here is seen
// from the sun along one direction, so going from one square to another is a scale and an
// offset. A splat lays one cloud's shadow columns (its `cloud_shadow` map) over part of another
// square, added up in an rgba16float image as shadow_sum.wgsl lays out. A cloud's entry image
// (the light that the clouds between it and the sun leave) is read by between_clouds.wgsl,
// each point down to its own light depth; the sky's map is resolved into the `rgba32float`
// columns of shadow.wgsl.

@group(0) @binding(0) var columns: texture_2d<f32>;

struct Splat {
    @builtin(position) clip: vec4f,
    // Where in the caster's map the receiver's texel lies.
    @location(0) caster_uv: vec2f,
    // The depth offset to the receiver's square, and the receiver's half width.
    @location(1) @interpolate(flat) depth: vec2f,
}

// rect: the receiver's texels covered, as uv (x0, y0, x1, y1). map: uv in the caster's map is
// receiver uv times map.x plus map.yz. depth: the offset, the receiver's half width.
@vertex
fn vs_splat(
    @builtin(vertex_index) vertex_index: u32,
    @location(0) rect: vec4f,
    @location(1) map: vec4f,
    @location(2) depth: vec4f,
) -> Splat {
    var corners = array<vec2f, 6>(
        vec2f(0.0, 0.0), vec2f(1.0, 0.0), vec2f(0.0, 1.0),
        vec2f(0.0, 1.0), vec2f(1.0, 0.0), vec2f(1.0, 1.0),
    );
    let corner = corners[vertex_index];
    let uv = mix(rect.xy, rect.zw, corner);
    var out: Splat;
    out.clip = vec4f(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.caster_uv = uv * map.x + map.yz;
    out.depth = depth.xy;
    return out;
}

@fragment
fn fs_splat(in: Splat) -> @location(0) vec4f {
    let size = vec2i(textureDimensions(columns));
    let texel = in.caster_uv * vec2f(size) - 0.5;
    let base = vec2i(floor(texel));
    let f = texel - floor(texel);
    let scale = shadow_sum_scale(in.depth.y);
    var sum = vec4f(0.0);
    for (var corner = 0; corner < 4; corner++) {
        let offset = vec2i(corner & 1, corner >> 1u);
        let c = base + offset;
        if any(c < vec2i(0)) || any(c >= size) {
            continue;
        }
        let w = select(1.0 - f.x, f.x, offset.x == 1) * select(1.0 - f.y, f.y, offset.y == 1);
        let column = textureLoad(columns, c, 0);
        if column.x <= 0.0 {
            continue;
        }
        let start = (column.y + in.depth.x) * scale;
        let end = (column.z + in.depth.x) * scale;
        sum += w * column.x * vec4f(1.0, start, end, 0.0);
    }
    return sum;
}

// The sky's map: each texel's sum resolved into a column of shadow.wgsl (optical depth, start
// and end light depths, 1), in a compute pass (an `rgba32float` storage texture, which every
// backend writes; not every one renders to it). `resolve_square.x` is the map's half width.
@group(0) @binding(1) var summed: texture_2d<f32>;
@group(0) @binding(2) var sky_map: texture_storage_2d<rgba32float, write>;
@group(0) @binding(3) var<uniform> resolve_square: vec4f;

@compute @workgroup_size(8, 8)
fn resolve(@builtin(global_invocation_id) id: vec3u) {
    let size = textureDimensions(sky_map);
    if any(id.xy >= size) {
        return;
    }
    let sum = textureLoad(summed, vec2i(id.xy), 0);
    textureStore(sky_map, vec2i(id.xy), shadow_sum_column(sum, resolve_square.x));
}
