//! The viewer's camera controllers: an orbit around the cloud and a free fly camera, as plain
//! state updated from input deltas, so the mapping from input to camera is unit-tested.

use cumulo::Camera;
use glam::Vec3;

/// How the mouse and keys move the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraMode {
    /// Drag rotates around a target, the wheel zooms.
    Orbit,
    /// WASD moves, Space/E up, C/Q down, Shift faster, drag looks around.
    Fly,
}

/// Keys held this frame, as movement along the camera's own axes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlyInput {
    /// +1 forward (W), -1 back (S).
    pub forward: f32,
    /// +1 right (D), -1 left (A).
    pub right: f32,
    /// +1 up (Space/E), -1 down (C/Q).
    pub up: f32,
    /// Shift held: move faster.
    pub fast: bool,
}

/// Radians of turn per pixel dragged.
const LOOK_SPEED: f32 = 0.005;
/// World units per second when flying.
const FLY_SPEED: f32 = 8.0;
/// Multiplier with Shift held.
const FAST_FACTOR: f32 = 4.0;
/// Pitch stays inside ±89° so the view never flips over.
const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;

/// The viewer's camera: a position with a yaw and pitch, plus the orbit's target and distance.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraController {
    /// Current mode.
    pub mode: CameraMode,
    /// Eye position.
    pub position: Vec3,
    /// Rotation around +Y, radians; 0 looks along +X.
    pub yaw: f32,
    /// Rotation up from the horizon, radians.
    pub pitch: f32,
    /// Point the orbit turns around.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y_radians: f32,
    /// Near plane.
    pub near: f32,
    /// Far plane.
    pub far: f32,
    /// The reference's stretched framing (`camera.paper_framing`).
    pub paper_framing: bool,
}

impl CameraController {
    /// A controller that starts at `camera`, orbiting its target.
    pub fn new(camera: &Camera, mode: CameraMode) -> Self {
        let forward = (camera.target - camera.position).normalize_or(Vec3::X);
        Self {
            mode,
            position: camera.position,
            yaw: forward.z.atan2(forward.x),
            pitch: forward
                .y
                .clamp(-1.0, 1.0)
                .asin()
                .clamp(-MAX_PITCH, MAX_PITCH),
            target: camera.target,
            fov_y_radians: camera.fov_y_radians,
            near: camera.near,
            far: camera.far,
            paper_framing: camera.paper_framing,
        }
    }

    /// The unit direction the camera looks.
    pub fn forward(&self) -> Vec3 {
        Vec3::new(
            self.pitch.cos() * self.yaw.cos(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.sin(),
        )
    }

    /// The camera as the renderer takes it.
    pub fn camera(&self) -> Camera {
        Camera {
            position: self.position,
            target: self.position + self.forward(),
            fov_y_radians: self.fov_y_radians,
            near: self.near,
            far: self.far,
            paper_framing: self.paper_framing,
        }
    }

    fn orbit_distance(&self) -> f32 {
        self.position.distance(self.target).max(0.1)
    }

    /// Turns the view by a mouse drag of `(dx, dy)` pixels: around the target when orbiting,
    /// in place when flying.
    pub fn drag(&mut self, dx: f32, dy: f32) {
        let distance = self.orbit_distance();
        self.yaw += dx * LOOK_SPEED;
        self.pitch = (self.pitch - dy * LOOK_SPEED).clamp(-MAX_PITCH, MAX_PITCH);
        if self.mode == CameraMode::Orbit {
            self.position = self.target - self.forward() * distance;
        }
    }

    /// Zooms the orbit by `steps` wheel notches (positive = closer); flying moves forward.
    pub fn zoom(&mut self, steps: f32) {
        match self.mode {
            CameraMode::Orbit => {
                let distance = (self.orbit_distance() * 0.9f32.powf(steps)).clamp(0.5, 2000.0);
                self.position = self.target - self.forward() * distance;
            }
            CameraMode::Fly => self.position += self.forward() * steps,
        }
    }

    /// Moves the fly camera for `seconds` of held keys; the orbit target moves along.
    pub fn fly(&mut self, input: FlyInput, seconds: f32) {
        let forward = self.forward();
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::Z);
        let speed = FLY_SPEED * if input.fast { FAST_FACTOR } else { 1.0 };
        let step =
            (forward * input.forward + right * input.right + Vec3::Y * input.up) * speed * seconds;
        self.position += step;
        self.target += step;
    }

    /// Writes the live camera into settings: eye, a target along the view at the orbit's
    /// distance, field of view and clip planes.
    pub fn store(&self, settings: &mut cumulo::settings::CameraSettings) {
        let distance = self.orbit_distance().max(1.0);
        settings.position = self.position.into();
        settings.target = (self.position + self.forward() * distance).into();
        settings.fov_y_degrees = self.fov_y_radians.to_degrees();
        settings.near = self.near;
        settings.far = self.far;
        settings.paper_framing = self.paper_framing;
    }

    /// Switches mode; a new orbit turns around the point the camera looks at, at the old
    /// target's distance.
    pub fn set_mode(&mut self, mode: CameraMode) {
        if mode == CameraMode::Orbit && self.mode == CameraMode::Fly {
            self.target = self.position + self.forward() * self.orbit_distance();
        }
        self.mode = mode;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start() -> CameraController {
        let camera = Camera::from(&cumulo::Settings::default().camera);
        CameraController::new(&camera, CameraMode::Orbit)
    }

    #[test]
    fn starts_where_the_settings_camera_is_and_looks_the_same_way() {
        let controller = start();
        let camera = controller.camera();
        assert!(camera.position.abs_diff_eq(Vec3::ZERO, 1e-5));
        let forward = (camera.target - camera.position).normalize();
        assert!(forward.abs_diff_eq(Vec3::X, 1e-5), "{forward}");
    }

    #[test]
    fn orbit_drag_keeps_the_distance_to_the_target() {
        let mut controller = start();
        let before = controller.position.distance(controller.target);
        controller.drag(120.0, -40.0);
        let after = controller.position.distance(controller.target);
        assert!((before - after).abs() < 1e-3, "{before} vs {after}");
        assert!(
            controller.position.y < 0.0,
            "dragging up looks up from below"
        );
        let looks_at = controller.position + controller.forward() * after;
        assert!(looks_at.abs_diff_eq(controller.target, 1e-3));
    }

    #[test]
    fn wheel_zooms_toward_the_target() {
        let mut controller = start();
        controller.zoom(3.0);
        let distance = controller.position.distance(controller.target);
        assert!(
            (distance - 25.0 * 0.9f32.powi(3)).abs() < 1e-3,
            "{distance}"
        );
    }

    #[test]
    fn fly_moves_along_the_view_and_shift_is_faster() {
        let mut controller = start();
        controller.set_mode(CameraMode::Fly);
        let input = FlyInput {
            forward: 1.0,
            ..Default::default()
        };
        controller.fly(input, 0.5);
        assert!(controller
            .position
            .abs_diff_eq(Vec3::new(4.0, 0.0, 0.0), 1e-4));
        controller.fly(
            FlyInput {
                up: 1.0,
                fast: true,
                ..Default::default()
            },
            0.25,
        );
        assert!((controller.position.y - 8.0).abs() < 1e-4);
    }

    #[test]
    fn storing_the_camera_round_trips_through_settings() {
        let mut controller = start();
        controller.drag(50.0, 20.0);
        controller.fov_y_radians = 0.5;
        let mut settings = cumulo::Settings::default().camera;
        controller.store(&mut settings);
        let again = CameraController::new(&Camera::from(&settings), CameraMode::Orbit);
        assert!(again.position.abs_diff_eq(controller.position, 1e-4));
        assert!(again.forward().abs_diff_eq(controller.forward(), 1e-4));
        assert!((again.fov_y_radians - 0.5).abs() < 1e-5);
        let valid = cumulo::Settings {
            camera: settings,
            ..Default::default()
        };
        valid.validate().expect("a stored camera is valid");
    }

    #[test]
    fn pitch_never_flips_over() {
        let mut controller = start();
        controller.drag(0.0, -100000.0);
        // At most 89° up (the constant's own value would pass a wrong constant).
        assert!(
            controller.pitch <= 89f32.to_radians() + 1e-6,
            "{}",
            controller.pitch
        );
        assert!(
            controller.pitch >= 88.9f32.to_radians(),
            "{}",
            controller.pitch
        );
        assert!(controller.camera().target.is_finite());
        controller.drag(0.0, 100000.0);
        assert!(
            controller.pitch >= -89f32.to_radians() - 1e-6,
            "{}",
            controller.pitch
        );
    }

    /// Flying moves the eye and the orbit's target together, along the view, to the right
    /// (the view crossed with up) and up; the wheel moves a fly camera forward by its steps.
    #[test]
    fn flying_carries_the_target_along_each_axis() {
        let mut controller = start();
        controller.set_mode(CameraMode::Fly);
        controller.drag(300.0, -100.0);
        let (eye, target) = (controller.position, controller.target);
        let forward = controller.forward();
        let right = forward.cross(Vec3::Y).normalize();
        let input = FlyInput {
            forward: 1.0,
            right: 1.0,
            up: 1.0,
            ..Default::default()
        };
        controller.fly(input, 0.25);
        let step = (forward + right + Vec3::Y) * FLY_SPEED * 0.25;
        assert!(controller.position.abs_diff_eq(eye + step, 1e-4));
        assert!(controller.target.abs_diff_eq(target + step, 1e-4));
        let before = controller.position;
        controller.zoom(2.0);
        assert!(controller
            .position
            .abs_diff_eq(before + forward * 2.0, 1e-4));
    }

    /// A fly camera switched to orbit turns around the point it looks at, at the old target's
    /// distance; an orbit switched to orbit again keeps its target.
    #[test]
    fn switching_to_orbit_turns_around_the_point_looked_at() {
        let mut controller = start();
        let distance = controller.position.distance(controller.target);
        controller.set_mode(CameraMode::Fly);
        controller.drag(200.0, 50.0);
        controller.set_mode(CameraMode::Orbit);
        let ahead = controller.position + controller.forward() * distance;
        assert!(
            controller.target.abs_diff_eq(ahead, 1e-3),
            "{}",
            controller.target
        );
        let target = controller.target;
        controller.set_mode(CameraMode::Orbit);
        assert_eq!(controller.target, target);
    }
}
