// The voxel view of the paper's Figure 3: every non-empty voxel of the volume's level 0 drawn
// as a cube, lit voxels white, inside voxels black, with optional outlines and transparency.
// One instance per voxel; empty voxels collapse to a clipped point. Reads the volume on the GPU.
// Keep `VoxelParams` in sync with `VoxelParamsUniforms` in voxels.rs.

struct VoxelParams {
    alpha: f32,
    outlines: u32,
    _padding: vec2u,
}

@group(1) @binding(0) var volume: texture_3d<f32>;
@group(1) @binding(1) var<uniform> params: VoxelParams;

struct VertexOutput {
    @builtin(position) clip: vec4f,
    // Position inside the cube, 0..1 on each axis.
    @location(0) local: vec3f,
    @location(1) @interpolate(flat) shade: f32,
}

// Corner of the cube for vertex 0..35: six faces of two triangles.
fn cube_corner(vertex_index: u32) -> vec3f {
    let face = vertex_index / 6u;
    let square = quad_corner(vertex_index % 6u) * 0.5 + 0.5;
    let axis = face / 2u;
    let side = f32(face % 2u);
    if axis == 0u {
        return vec3f(side, square.x, square.y);
    }
    if axis == 1u {
        return vec3f(square.x, side, square.y);
    }
    return vec3f(square.x, square.y, side);
}

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32, @builtin(instance_index) instance: u32) -> VertexOutput {
    let dim = frame.resolution;
    let voxel = vec3u(instance % dim, (instance / dim) % dim, instance / (dim * dim));
    let texel = textureLoad(volume, voxel, 0);
    var out: VertexOutput;
    if texel.r == 0.0 && texel.g == 0.0 {
        out.clip = vec4f(0.0, 0.0, -2.0, 1.0); // outside the clip volume: nothing drawn
        return out;
    }
    let corner = cube_corner(vertex_index);
    let voxel_extent = (frame.volume_max.xyz - frame.volume_min.xyz) / f32(dim);
    let world = frame.volume_min.xyz + (vec3f(voxel) + corner) * voxel_extent;
    out.clip = frame.camera_clip_from_world * vec4f(world, 1.0);
    out.local = corner;
    out.shade = select(0.0, 1.0, texel.r > 0.0);
    return out;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4f {
    var shade = in.shade;
    if params.outlines != 0u {
        // Distance to the face's nearest edge: the second smallest distance to a cube side.
        let d = min(in.local, 1.0 - in.local);
        let edge = d.x + d.y + d.z - min(d.x, min(d.y, d.z)) - max(d.x, max(d.y, d.z));
        if edge < 0.06 {
            shade = 0.5;
        }
    }
    return to_target(vec4f(vec3f(shade), params.alpha));
}
