//! The scene of SPEC.md §0: the seeded billboard cloud, the viewer's camera and the light
//! camera that is rebuilt every frame.

use glam::{Mat4, Vec3};

use crate::error::Error;
use crate::settings::{Billboard, CameraSettings, Settings};

/// A small, fast, seeded generator (SplitMix64). The same seed gives the same sequence on
/// every platform, which is what makes a cloud or a noise texture reproducible.
#[derive(Clone, Debug)]
pub struct SeededRng {
    state: u64,
}

impl SeededRng {
    /// A generator started from `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in [0, 1), with 24 bits of precision.
    pub fn next_unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A uniform number in [min, max).
    pub fn range(&mut self, min: f32, max: f32) -> f32 {
        min + (max - min) * self.next_unit()
    }
}

/// A billboard as the GPU draws it: a sphere in world space, its radius already multiplied by
/// the fluffiness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// World-space center.
    pub center: Vec3,
    /// World-space radius.
    pub radius: f32,
    /// Its share of the cloud's density, in (0, 1] ([`Billboard::density`]).
    pub density: f32,
}

/// The cloud's billboards as the settings describe them, before the volume position and
/// the fluffiness apply: `billboards.count` random ones from the seed, then the hand-placed
/// `billboards.extra`. A VDB grid's cloud (`source.density`) in paper lighting has the grid's
/// own ([`crate::vdb::DensityGrid::billboards`]), in physical lighting none.
pub fn billboards(settings: &Settings) -> Vec<Billboard> {
    if let Some(grid) = &settings.source.density {
        return match settings.lighting {
            crate::settings::Lighting::Paper => grid.billboards(settings),
            crate::settings::Lighting::Physical => Vec::new(),
        };
    }
    let boards = &settings.billboards;
    let mut rng = SeededRng::new(boards.seed);
    let random = (0..boards.count).map(|_| {
        let offset =
            [0, 1, 2].map(|axis| rng.range(boards.offset_min[axis], boards.offset_max[axis]));
        let radius = rng.range(boards.radius_min, boards.radius_max);
        Billboard {
            offset,
            radius,
            density: 1.0,
        }
    });
    random.chain(boards.extra.iter().copied()).collect()
}

/// The cloud's spheres in world space: [`billboards`] offset by the volume position, their
/// radii multiplied by the fluffiness.
pub fn cloud_spheres(settings: &Settings) -> Vec<Sphere> {
    let volume_center = Vec3::from(settings.volume.position);
    let fluffiness = settings.volume.fluffiness;
    billboards(settings)
        .into_iter()
        .map(|board| Sphere {
            center: volume_center + Vec3::from(board.offset),
            radius: board.radius * fluffiness,
            density: board.density,
        })
        .collect()
}

/// A perspective camera: eye, the point looked at, and the projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position, world space.
    pub position: Vec3,
    /// Point looked at, world space.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y_radians: f32,
    /// Near plane distance.
    pub near: f32,
    /// Far plane distance.
    pub far: f32,
    /// The reference's stretched framing (`camera.paper_framing`): the vertical field of view
    /// of 45 read as radians and the aspect ratio divided in integers; `fov_y_radians` is not
    /// used.
    pub paper_framing: bool,
}

/// tan(fov_y / 2) of the reference's projection: it passed 45, meant as degrees, to a function
/// that takes radians, so tan(22.5 rad) = 0.558, a vertical field of view of about 58.3°.
pub const PAPER_TAN_HALF_FOV_Y: f32 = 0.557_851_7;

impl From<&CameraSettings> for Camera {
    fn from(settings: &CameraSettings) -> Self {
        Self {
            position: settings.position.into(),
            target: settings.target.into(),
            fov_y_radians: settings.fov_y_degrees.to_radians(),
            near: settings.near,
            far: settings.far,
            paper_framing: settings.paper_framing,
        }
    }
}

impl Camera {
    /// The world-to-view transform (right-handed, looking down -Z in view space).
    pub fn view_from_world(&self) -> Mat4 {
        Mat4::look_at_rh(
            self.position,
            self.target,
            stable_up(self.target - self.position),
        )
    }

    /// The world-to-clip transform for a target of the given aspect ratio (width / height).
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let (fov_y, aspect) = self.projection(aspect);
        Mat4::perspective_rh(fov_y, aspect, self.near, self.far) * self.view_from_world()
    }

    /// The vertical field of view (radians) and aspect ratio the projection uses for a target
    /// of the given aspect ratio: the camera's own, or the reference's with paper framing.
    pub fn projection(&self, aspect: f32) -> (f32, f32) {
        if self.paper_framing {
            // The reference divided the window's width by its height as integers.
            (2.0 * PAPER_TAN_HALF_FOV_Y.atan(), aspect.floor().max(1.0))
        } else {
            (self.fov_y_radians, aspect)
        }
    }

    /// Refuses a camera that cannot make a picture: non-finite numbers, the eye on the target,
    /// a field of view outside (0°, 180°), or clip planes not `0 < near < far`, all finite.
    pub fn check(&self) -> Result<(), Error> {
        let invalid = |what: String| Err(Error::InvalidCamera { what });
        if !self.position.is_finite() || !self.target.is_finite() {
            return invalid(format!(
                "position {} and target {} must be finite",
                self.position, self.target
            ));
        }
        if self.position.distance_squared(self.target) < 1e-12 {
            return invalid(format!(
                "target {} must differ from position {}",
                self.target, self.position
            ));
        }
        if !(self.fov_y_radians.is_finite()
            && self.fov_y_radians > 0.0
            && self.fov_y_radians < std::f32::consts::PI)
        {
            return invalid(format!(
                "fov_y_radians = {} must be in (0, π)",
                self.fov_y_radians
            ));
        }
        if !(self.near.is_finite()
            && self.far.is_finite()
            && self.near > 0.0
            && self.far > self.near)
        {
            return invalid(format!(
                "near = {} and far = {} must be finite with 0 < near < far",
                self.near, self.far
            ));
        }
        Ok(())
    }
}

/// An up vector that is not parallel to `forward`: +Y, or +Z when looking straight up or down.
pub(crate) fn stable_up(forward: Vec3) -> Vec3 {
    let forward = forward.normalize_or_zero();
    if forward.cross(Vec3::Y).length_squared() < 1e-6 {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// The light's orthographic camera, rebuilt every frame (SPEC.md §0, "Light camera").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightCamera {
    /// Unit direction the light travels: from the sun toward the volume center.
    pub direction: Vec3,
    /// Eye of the light camera, `half_width` before the volume center along `-direction`.
    pub eye: Vec3,
    /// The light's world-to-view transform.
    pub view_from_world: Mat4,
    /// The light's world-to-clip transform (orthographic).
    pub clip_from_world: Mat4,
    /// Half the width of the orthographic box: it covers the whole volume from any side.
    pub half_width: f32,
}

impl LightCamera {
    /// The light camera for the sun and volume of `settings`.
    pub fn new(settings: &Settings) -> Self {
        let center = Vec3::from(settings.volume.position);
        let bounds_min = Vec3::from(settings.volume.bounds_min);
        let bounds_max = Vec3::from(settings.volume.bounds_max);
        let direction = (center - Vec3::from(settings.sun.position)).normalize();
        // SPEC.md puts the eye R = max |bound| before the center; a box corner can lie
        // sqrt(3) R away, so the eye and the clip range use the bounding sphere's radius
        // instead, which covers the volume from every direction.
        let half_width = bounds_min.abs().max(bounds_max.abs()).length();
        let eye = center - direction * half_width;
        let view_from_world = Mat4::look_at_rh(eye, center, stable_up(direction));
        let near = 0.01;
        let far = near + 2.0 * half_width;
        let clip_from_view =
            Mat4::orthographic_rh(-half_width, half_width, -half_width, half_width, near, far);
        Self {
            direction,
            eye,
            view_from_world,
            clip_from_world: clip_from_view * view_from_world,
            half_width,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_cloud_other_seed_other_cloud() {
        let settings = Settings::default();
        assert_eq!(cloud_spheres(&settings), cloud_spheres(&settings));
        let mut other = settings.clone();
        other.billboards.seed = 2;
        assert_ne!(cloud_spheres(&settings), cloud_spheres(&other));
    }

    #[test]
    fn random_billboards_stay_in_their_ranges() {
        let settings = Settings::default();
        let spheres = cloud_spheres(&settings);
        assert_eq!(spheres.len(), 200);
        let center = Vec3::from(settings.volume.position);
        for sphere in spheres {
            let offset = sphere.center - center;
            assert!(offset.abs().max_element() <= 2.5);
            assert!((1.0..=2.5).contains(&sphere.radius));
        }
    }

    #[test]
    fn paper_framing_stretches_as_the_reference_did() {
        let mut camera = Camera::from(&CameraSettings::default());
        let (fov, aspect) = camera.projection(1280.0 / 720.0);
        assert!((fov - 45f32.to_radians()).abs() < 1e-6 && (aspect - 1.777_777_8).abs() < 1e-6);
        camera.paper_framing = true;
        let (fov, aspect) = camera.projection(1280.0 / 720.0);
        assert!(((fov * 0.5).tan() - 22.5f32.tan()).abs() < 1e-4, "{fov}");
        assert_eq!(aspect, 1.0);
        assert_eq!(camera.projection(0.5).1, 1.0);
        // A sphere straight ahead is 1.78x wider than tall at 16:9, as Figure 4's is.
        let clip = camera.clip_from_world(1280.0 / 720.0);
        let x = clip
            .project_point3(camera.target + Vec3::new(0.0, 0.0, 1.0))
            .x
            * 1280.0;
        let y = clip
            .project_point3(camera.target + Vec3::new(0.0, 1.0, 0.0))
            .y
            * 720.0;
        assert!((x.abs() / y.abs() - 1.777_777_8).abs() < 1e-3, "{x} {y}");
    }

    #[test]
    fn cameras_that_make_no_picture_are_refused() {
        let good = Camera::from(&CameraSettings::default());
        assert!(good.check().is_ok());
        let mut nan = good;
        nan.position.x = f32::NAN;
        let message = nan.check().expect_err("NaN eye").to_string();
        assert!(message.contains("finite"), "{message}");
        let mut same = good;
        same.target = same.position;
        assert!(same.check().is_err());
        let mut flat = good;
        flat.fov_y_radians = 0.0;
        assert!(flat.check().is_err());
        let mut inverted = good;
        inverted.far = inverted.near * 0.5;
        assert!(inverted.check().is_err());
    }

    #[test]
    fn light_camera_sees_the_whole_volume_even_from_straight_above() {
        let mut settings = Settings::default();
        settings.sun.position = [25.0, 50.0, 0.0];
        let light = LightCamera::new(&settings);
        assert!(light.clip_from_world.is_finite());
        let center = Vec3::from(settings.volume.position);
        for corner in 0..8 {
            let pick = |bit: u32, axis: usize| {
                if corner & bit == 0 {
                    settings.volume.bounds_min[axis]
                } else {
                    settings.volume.bounds_max[axis]
                }
            };
            let p = center + Vec3::new(pick(1, 0), pick(2, 1), pick(4, 2));
            let clip = light.clip_from_world.project_point3(p);
            assert!(clip.x.abs() <= 1.0 && clip.y.abs() <= 1.0, "{clip}");
            assert!((0.0..=1.0).contains(&clip.z), "{clip}");
        }
    }
}
