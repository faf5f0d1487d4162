// Physical lighting, step 2b's second pass (physical_photons.wgsl): a batch's fixed-point sums
// turned into the fluence and the net flux per fluence cell, blended into the estimate the
// cloud keeps (the batch's weight: 1 starts it anew), and the sums cleared for the next batch.
// Per cell, from the sums S of a batch of N photons:
//   φ = S A / (N / 2) / V in the sums' units (`photon_units`), A the launch area's unit and V
// the cell's volume (half the photons are the sun's, half the sky's); the sun's part is per
// unit of its irradiance.
// The estimate's 16 values: the sun's φ per unit irradiance, the sky's per unit radiance of
// its colour toward the horizon and straight up, the net flux (xyz), the radiance's second
// moment (xx, yy, xy, xz, yz), five unused.

@group(1) @binding(0) var<storage, read_write> fluence: array<i32>;
@group(1) @binding(1) var<storage, read_write> estimate: array<f32>;
@group(1) @binding(2) var<uniform> batch: PhotonBatch;

const USED_SUMS: u32 = 11u;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let cells = frame.physical_photons.z;
    if id.x >= cells * cells * cells {
        return;
    }
    let units = photon_units();
    let cell = (frame.volume_max.xyz - frame.volume_min.xyz) / f32(cells);
    let volume = cell.x * cell.y * cell.z;
    let per_sum = units.length * units.area / (0.5 * f32(batch.photons) * volume * FLUENCE_SCALE);
    let base = id.x * PHOTON_SUMS_PER_CELL;
    for (var k = 0u; k < USED_SUMS; k++) {
        // The sun's per unit irradiance, the sky's per unit radiance (its photons carry 4π),
        // the moments in the flux's unit.
        var unit = units.flux;
        if k == 0u {
            unit = 1.0;
        } else if k < 3u {
            unit = 4.0 * PI;
        }
        let fresh = f32(fluence[base + k]) * per_sum * unit;
        estimate[base + k] = mix(estimate[base + k], fresh, batch.weight);
        fluence[base + k] = 0;
    }
}
