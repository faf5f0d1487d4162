//! Temporal reuse's state between frames (`performance.temporal_phases`): which sub-pixel phase
//! a frame draws, the jittered camera that draws it, the camera of the frame before, whether
//! the history may be used at all (its images are the view's, `targets.rs`).
//!
//! A frame of `n` phases (4 or 16) splits the history image into blocks of `k` x `k` pixels
//! (`k` = 2 or 4) and draws the clouds into a layer of one texel per block whose texel
//! centres lie on one pixel of each block: the `phase`'s offset in the block, in the order of
//! a Bayer matrix so that consecutive frames fill the blocks evenly. The resolve pass
//! (`passes/temporal.*`) writes that pixel from the layer and every other one from the
//! reprojected history. A still camera has drawn every pixel after `n` frames.

use glam::{Mat4, Vec3, Vec4};

use crate::view::CameraMatrices;

/// The 4x4 Bayer matrix: the frame (mod 16) at which each pixel of a 4x4 block is drawn,
/// row by row. Its top-left 2x2 quarter, divided by 4, is the 2x2 Bayer matrix.
const BAYER_4: [[u32; 4]; 4] = [[0, 8, 2, 10], [12, 4, 14, 6], [3, 11, 1, 9], [15, 7, 13, 5]];

/// The pixels per block side of `phases` (1, 4 or 16).
pub fn block_side(phases: u32) -> u32 {
    match phases {
        16 => 4,
        4 => 2,
        _ => 1,
    }
}

/// The pixel of a block (column, row) that frame `frame` draws with `phases` phases.
pub fn phase_offset(phases: u32, frame: u64) -> (u32, u32) {
    let side = block_side(phases);
    if side == 1 {
        return (0, 0);
    }
    let phase = (frame % u64::from(phases)) as u32;
    for row in 0..side {
        for column in 0..side {
            let order = if side == 2 {
                BAYER_4[row as usize][column as usize] / 4
            } else {
                BAYER_4[row as usize][column as usize]
            };
            if order == phase {
                return (column, row);
            }
        }
    }
    (0, 0)
}

/// The layer's size: one texel per block of the history image (the last blocks may reach past
/// its edge).
pub fn layer_size((width, height): (u32, u32), side: u32) -> (u32, u32) {
    (width.div_ceil(side), height.div_ceil(side))
}

/// The camera that draws the layer of `offset` for a history image of `history` pixels: the
/// same view, its projection followed by the map from the history's normalized device
/// coordinates to the layer's that puts layer texel `i`'s centre on history pixel
/// `side * i + offset` (per axis; y runs down in pixels, up in device coordinates).
pub fn jittered(
    camera: &CameraMatrices,
    history: (u32, u32),
    side: u32,
    offset: (u32, u32),
) -> CameraMatrices {
    let layer = layer_size(history, side);
    let k = side as f32;
    // x' = a x + b with pixel p = (x + 1) w / 2 and layer texel q = (p - offset - 1/2) / k.
    let axis = |full: u32, texels: u32, offset: u32| {
        let (w, n, o) = (full as f32, texels as f32, offset as f32);
        let scale = w / (k * n);
        let bias = (w + k - 1.0 - 2.0 * o) / (k * n) - 1.0;
        (scale, bias)
    };
    let (ax, bx) = axis(history.0, layer.0, offset.0);
    let (ay, by) = axis(history.1, layer.1, offset.1);
    // y is flipped both ways: y' = ay y - by.
    let map = Mat4::from_cols(
        Vec4::new(ax, 0.0, 0.0, 0.0),
        Vec4::new(0.0, ay, 0.0, 0.0),
        Vec4::Z,
        Vec4::new(bx, -by, 0.0, 1.0),
    );
    CameraMatrices {
        view_from_world: camera.view_from_world,
        clip_from_view: map * camera.clip_from_view,
    }
}

/// Whether the camera moved so far between two frames that the history shows another view (a
/// cut): it turned by more than 15 degrees, moved by more than a fifth of its distance to the
/// cloud's centre, or its projection changed by more than 10% in any entry.
pub fn is_cut(previous: &CameraMatrices, current: &CameraMatrices, cloud_centre: Vec3) -> bool {
    let turned = previous.forward().dot(current.forward()) < 15f32.to_radians().cos();
    let distance = previous
        .position()
        .distance(cloud_centre)
        .max(current.position().distance(cloud_centre))
        .max(1e-3);
    let moved = previous.position().distance(current.position()) > 0.2 * distance;
    let (a, b) = (
        previous.clip_from_view.to_cols_array(),
        current.clip_from_view.to_cols_array(),
    );
    let reprojected = a
        .iter()
        .zip(b)
        .any(|(x, y)| (x - y).abs() > 0.1 * x.abs().max(y.abs()).max(1e-3));
    turned || moved || reprojected
}

/// How a frame uses the history, decided on the CPU before it is recorded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameHistory {
    /// Pixels per block side (2 or 4).
    pub side: u32,
    /// The block pixel this frame draws.
    pub offset: (u32, u32),
    /// Whether the history holds the earlier frames of this view (else the frame is filled
    /// from its own layer alone, as after a cut).
    pub valid: bool,
    /// The frame's number since the renderer was made.
    pub frame: u64,
    /// Frames since the history began (0 for a frame that starts it): below the phase count,
    /// this frame's pixels are drawn for the first time since then; it seeds the march's
    /// jitter, so that a history drawn from the same start is the same.
    pub age: u64,
    /// Whether the clouds' look changed since the last frame without a cut: a new time (the
    /// wind moves the noise) or a new time of day. The history is kept but clamped to this
    /// frame, as under a moving camera.
    pub changed: bool,
}

/// What temporal reuse remembers between frames.
#[derive(Debug, Default)]
pub struct TemporalState {
    frame: u64,
    /// The frame that began the history.
    began: u64,
    /// The light changed since the last frame.
    relit: bool,
    /// The last frame's time (its bits).
    time: Option<u32>,
    previous: Option<Remembered>,
    reset: bool,
}

#[derive(Clone, Copy, Debug)]
struct Remembered {
    camera: CameraMatrices,
    history: (u32, u32),
    phases: u32,
    scene_depth: bool,
}

impl TemporalState {
    /// Forgets the history: the next frame starts from its own layer.
    pub fn reset(&mut self) {
        self.reset = true;
    }

    /// The light changed but not the clouds (`[daylight]` alone): the next frame keeps the
    /// history, clamped to what it draws.
    pub fn relight(&mut self) {
        self.relit = true;
    }

    /// The camera of the last frame that used the history.
    pub fn previous_camera(&self) -> Option<CameraMatrices> {
        self.previous.map(|p| p.camera)
    }

    /// Decides this frame's phase and whether its history is valid, and remembers its
    /// camera for the next.
    #[allow(clippy::too_many_arguments)]
    pub fn begin_frame(
        &mut self,
        camera: &CameraMatrices,
        time: f32,
        history: (u32, u32),
        phases: u32,
        scene_depth: bool,
        cloud_centre: Vec3,
    ) -> FrameHistory {
        let new_time = self.time.is_some_and(|t| t != time.to_bits());
        self.time = Some(time.to_bits());
        let valid = !self.reset
            && self.previous.is_some_and(|p| {
                p.history == history
                    && p.phases == phases
                    && p.scene_depth == scene_depth
                    && !is_cut(&p.camera, camera, cloud_centre)
            });
        if !valid {
            // A fresh history starts at the first phase.
            self.frame = self.frame.next_multiple_of(u64::from(phases.max(1)));
            self.began = self.frame;
        }
        self.reset = false;
        let frame = FrameHistory {
            side: block_side(phases),
            offset: phase_offset(phases, self.frame),
            valid,
            frame: self.frame,
            age: self.frame - self.began,
            changed: std::mem::take(&mut self.relit) || new_time,
        };
        self.frame += 1;
        frame
    }

    /// Remembers the camera of the frame just recorded.
    pub fn end_frame(
        &mut self,
        camera: &CameraMatrices,
        history: (u32, u32),
        phases: u32,
        scene_depth: bool,
    ) {
        self.previous = Some(Remembered {
            camera: *camera,
            history,
            phases,
            scene_depth,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Camera;

    #[test]
    fn every_phase_draws_a_different_pixel_of_the_block() {
        for phases in [4, 16] {
            let side = block_side(phases);
            let mut seen = std::collections::HashSet::new();
            for frame in 0..u64::from(phases) {
                let (x, y) = phase_offset(phases, frame);
                assert!(x < side && y < side);
                assert!(
                    seen.insert((x, y)),
                    "phase {frame} of {phases} repeats ({x}, {y})"
                );
            }
            assert_eq!(
                phase_offset(phases, u64::from(phases)),
                phase_offset(phases, 0)
            );
        }
        assert_eq!(phase_offset(1, 7), (0, 0));
    }

    /// The jittered camera projects the world point seen at history pixel `side * i + offset`
    /// (its centre) onto layer texel `i`'s centre, for sizes a block side does not divide.
    #[test]
    fn layer_texel_centres_land_on_their_history_pixels() {
        let camera = Camera::from(&crate::settings::CameraSettings::default());
        let history = (37, 21);
        let full = CameraMatrices::from_camera(&camera, history.0 as f32 / history.1 as f32);
        for (side, offset) in [(2, (1, 0)), (4, (3, 2)), (4, (0, 3))] {
            let layer = layer_size(history, side);
            let jittered = jittered(&full, history, side, offset);
            let world_from_clip = full.clip_from_world().inverse();
            for (i, j) in [(0, 0), (3, 2), (layer.0 - 1, layer.1 - 1)] {
                let pixel = (
                    (side * i + offset.0) as f32 + 0.5,
                    (side * j + offset.1) as f32 + 0.5,
                );
                let ndc = Vec4::new(
                    2.0 * pixel.0 / history.0 as f32 - 1.0,
                    1.0 - 2.0 * pixel.1 / history.1 as f32,
                    0.5,
                    1.0,
                );
                let world = world_from_clip * ndc;
                let clip = jittered.clip_from_world() * (world / world.w);
                let (x, y) = (clip.x / clip.w, clip.y / clip.w);
                let texel = (
                    (x + 1.0) * 0.5 * layer.0 as f32,
                    (1.0 - y) * 0.5 * layer.1 as f32,
                );
                assert!(
                    (texel.0 - (i as f32 + 0.5)).abs() < 1e-3
                        && (texel.1 - (j as f32 + 0.5)).abs() < 1e-3,
                    "side {side} offset {offset:?}: texel ({i}, {j}) at {texel:?}"
                );
            }
            assert!((jittered.near_distance() - full.near_distance()).abs() < 1e-4);
        }
    }

    #[test]
    fn cuts_are_large_turns_moves_and_zooms() {
        let camera = Camera::from(&crate::settings::CameraSettings::default());
        let base = CameraMatrices::from_camera(&camera, 16.0 / 9.0);
        let centre = camera.target;
        let moved = |f: &dyn Fn(&mut Camera)| {
            let mut c = camera;
            f(&mut c);
            CameraMatrices::from_camera(&c, 16.0 / 9.0)
        };
        assert!(!is_cut(&base, &base, centre));
        let small_step = moved(&|c| c.position.x += 0.05 * c.position.distance(centre));
        assert!(!is_cut(&base, &small_step, centre));
        let far_step = moved(&|c| c.position.x += 0.5 * c.position.distance(centre));
        assert!(is_cut(&base, &far_step, centre));
        let turned = moved(&|c| {
            let dir = c.target - c.position;
            c.target = c.position + glam::Quat::from_rotation_y(0.5) * dir;
        });
        assert!(is_cut(&base, &turned, centre));
        let zoomed = moved(&|c| c.fov_y_radians *= 0.5);
        assert!(is_cut(&base, &zoomed, centre));
    }

    #[test]
    fn the_history_is_invalid_after_a_reset_a_resize_or_a_cut() {
        let camera = CameraMatrices::from_camera(
            &Camera::from(&crate::settings::CameraSettings::default()),
            1.5,
        );
        let centre = Vec3::ZERO;
        let mut state = TemporalState::default();
        let begin = |state: &mut TemporalState, size, phases| {
            let frame = state.begin_frame(&camera, 0.0, size, phases, false, centre);
            state.end_frame(&camera, size, phases, false);
            frame
        };
        assert!(!begin(&mut state, (64, 32), 4).valid);
        let second = begin(&mut state, (64, 32), 4);
        assert!(second.valid);
        assert_ne!(second.offset, (0, 0));
        state.reset();
        let after_reset = begin(&mut state, (64, 32), 4);
        assert!(!after_reset.valid);
        assert_eq!(
            after_reset.offset,
            (0, 0),
            "a fresh history starts at phase 0"
        );
        assert_eq!(after_reset.age, 0);
        let next = begin(&mut state, (64, 32), 4);
        assert!(next.valid);
        assert_eq!(next.age, 1);
        assert!(!begin(&mut state, (64, 34), 4).valid);
        assert!(!begin(&mut state, (64, 34), 16).valid);
    }
}
