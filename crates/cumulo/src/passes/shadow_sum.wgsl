// A sum of splatted shadow columns (shadow_splat.wgsl, sky_shadow.rs): in an rgba16float
// image, r the columns' optical depth, g and b the light depths where they start and end
// times it and the receiving square's depth scale (so that they stay near [0, 1] in 16
// bits), a unused. A cloud's entry image and the sky's map before its resolve are such sums.

// The depth scale of a square `half_width` wide each way.
fn shadow_sum_scale(half_width: f32) -> f32 {
    return 0.25 / half_width;
}

// The column (shadow.wgsl's layout: optical depth, start and end light depths, 1) that `sum`
// over a square `half_width` wide each way stands for; no cloud where it holds none.
fn shadow_sum_column(sum: vec4f, half_width: f32) -> vec4f {
    if sum.r <= 0.0 {
        return vec4f(0.0, 0.0, 0.0, 1.0);
    }
    let scale = shadow_sum_scale(half_width);
    return vec4f(sum.r, sum.g / sum.r / scale, sum.b / sum.r / scale, 1.0);
}
