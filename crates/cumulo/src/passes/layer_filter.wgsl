// Nearest-depth upsampling of a smaller image of the clouds (premultiplied color and
// coverage), shared by the upsample (render scale) and temporal reuse's resolve. The image's
// texel `t` has its centre at this pass's pixel `(t + 0.5 - to_layer.zw) / to_layer.xy`, so
// pixel `p` sits at texel coordinate `p * to_layer.xy + to_layer.zw - 0.5`. Each pixel mixes
// the four nearest texels bilinearly where the host scene's distance at their centres all
// match this pixel's (within 5%), else takes the one texel whose scene distance is nearest to
// this pixel's: at a silhouette a pixel of the nearer surface takes the cloud computed on
// that surface, so no cloud bleeds over a nearer edge and none is missing around it.

// This pass's pixel at the centre of texel `texel`.
fn layer_texel_centre(texel: vec2i, to_layer: vec4f) -> vec2f {
    return (vec2f(texel) + 0.5 - to_layer.zw) / to_layer.xy;
}

// Whether the scene distances `there` and `here` belong to the same surface (within 5%).
fn same_surface(there: f32, here: f32) -> bool {
    return abs(there - here) <= 0.05 * max(min(there, here), 1e-3);
}

fn filtered_layer(image: texture_2d<f32>, pixel: vec2f, to_layer: vec4f) -> vec4f {
    let size = vec2i(textureDimensions(image));
    let q = pixel * to_layer.xy + to_layer.zw - 0.5;
    let base = vec2i(floor(q));
    let f = q - floor(q);
    let here = scene_distance_at(pixel);
    var sum = vec4f(0.0);
    var all_same = true;
    var nearest = vec4f(0.0);
    var nearest_gap = NO_SCENE;
    for (var corner = 0; corner < 4; corner++) {
        let offset = vec2i(corner & 1, corner >> 1u);
        let texel = clamp(base + offset, vec2i(0), size - 1);
        let w = select(1.0 - f.x, f.x, offset.x == 1) * select(1.0 - f.y, f.y, offset.y == 1);
        let c = textureLoad(image, texel, 0);
        sum += w * c;
        if frame.scene_flags.x != 0u {
            // The scene's distance where the texel was computed (its centre's pixel).
            let there = scene_distance_at(layer_texel_centre(texel, to_layer));
            all_same = all_same && same_surface(there, here);
            let gap = abs(there - here);
            if gap < nearest_gap {
                nearest_gap = gap;
                nearest = c;
            }
        }
    }
    if !all_same {
        return nearest;
    }
    return sum;
}
