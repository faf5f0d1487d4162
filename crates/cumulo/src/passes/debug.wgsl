// Debug views of the intermediate images the paper shows: the position map's color (its
// Figure 2a) and depth (2b), a montage of the volume's slices (lit white, inside black, the
// content of its Figure 3) and a slice of the noise texture (Figure 5). A full-screen triangle
// reads the GPU's own resources; nothing is read back to the CPU.
// Keep `DebugParams` in sync with `DebugParamsUniforms` in debug.rs.

struct DebugParams {
    mode: u32,
    tiles_per_row: u32,
    target_width: f32,
    target_height: f32,
}

@group(1) @binding(0) var position_map: texture_2d<f32>;
@group(1) @binding(2) var volume: texture_3d<f32>;
@group(1) @binding(3) var noise: texture_3d<f32>;
@group(1) @binding(4) var<uniform> params: DebugParams;

const MODE_POSITION_MAP: u32 = 0u;
const MODE_DEPTH_MAP: u32 = 1u;
const MODE_VOLUME: u32 = 2u;
const MODE_NOISE: u32 = 3u;

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> @builtin(position) vec4f {
    let x = f32(i32(vertex_index) / 2) * 4.0 - 1.0;
    let y = f32(i32(vertex_index) & 1) * 4.0 - 1.0;
    return vec4f(x, y, 0.0, 1.0);
}

// The texel of a 2D texture under the fragment, the texture stretched over the target.
fn texel_under(pixel: vec2f, size: vec2u) -> vec2u {
    let uv = pixel / vec2f(params.target_width, params.target_height);
    return min(vec2u(uv * vec2f(size)), size - 1u);
}

fn volume_montage(pixel: vec2f) -> vec4f {
    let dim = textureDimensions(volume);
    let tiles = params.tiles_per_row;
    let tile_size = min(params.target_width, params.target_height) / f32(tiles);
    let tile = vec2u(pixel / tile_size);
    let slice = tile.y * tiles + tile.x;
    if tile.x >= tiles || slice >= dim.z {
        return vec4f(frame.sky_color.rgb, 1.0);
    }
    let in_tile = (pixel - vec2f(tile) * tile_size) / tile_size;
    // Volume +Y up on screen.
    let xy = min(vec2u(vec2f(in_tile.x, 1.0 - in_tile.y) * f32(dim.x)), dim.xy - 1u);
    let voxel = textureLoad(volume, vec3u(xy, slice), 0);
    if voxel.r > 0.0 {
        return vec4f(1.0);
    }
    if voxel.g > 0.0 {
        return vec4f(0.0, 0.0, 0.0, 1.0);
    }
    return vec4f(frame.sky_color.rgb, 1.0);
}

fn noise_slice(pixel: vec2f) -> vec4f {
    let dim = textureDimensions(noise);
    let texel = textureLoad(noise, vec3u(texel_under(pixel, dim.xy), 0u), 0);
    // Signed values shown clamped at 0 over a checkerboard, like the paper's Figure 5.
    let checker = select(0.8, 1.0, ((u32(pixel.x) / 8u + u32(pixel.y) / 8u) & 1u) == 0u);
    let alpha = saturate(texel.a);
    return vec4f(mix(vec3f(checker), saturate(texel.rgb), alpha), 1.0);
}

@fragment
fn fs_main(@builtin(position) position: vec4f) -> @location(0) vec4f {
    let pixel = position.xy;
    var color: vec4f;
    switch params.mode {
        case MODE_POSITION_MAP: {
            let texel = textureLoad(position_map, texel_under(pixel, textureDimensions(position_map)), 0);
            // World position, clamped to [0, 1], like the paper's Figure 2a.
            color = vec4f(saturate(texel.xyz + frame.volume_center.xyz) * texel.a, 1.0);
        }
        case MODE_DEPTH_MAP: {
            // The depth pass 1 wrote, recomputed from the stored point (GLSL cannot read
            // depth textures this way); 1 where no sphere was drawn.
            let texel = textureLoad(position_map, texel_under(pixel, textureDimensions(position_map)), 0);
            let clip = frame.light_clip_from_world * vec4f(texel.xyz + frame.volume_center.xyz, 1.0);
            let depth = select(1.0, clip.z / clip.w, texel.a > 0.0);
            color = vec4f(vec3f(depth), 1.0);
        }
        case MODE_VOLUME: {
            color = volume_montage(pixel);
        }
        default: {
            color = noise_slice(pixel);
        }
    }
    return to_target(color);
}
