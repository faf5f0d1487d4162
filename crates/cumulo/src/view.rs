//! What a host hands a frame (docs/INTEGRATION.md): its camera as matrices, its scene depth,
//! and how the clouds go into its target.
//!
//! [`Renderer::render`](crate::Renderer::render) keeps the simple form (a [`Camera`], the sky
//! drawn behind the cloud); [`Renderer::render_frame`](crate::Renderer::render_frame) takes a
//! [`FrameInputs`] and draws the clouds into a world the host already drew.

use glam::{Mat4, Vec3, Vec4};

use crate::error::Error;
use crate::scene::Camera;

/// What a frame is drawn into: a view of a 2D texture of the renderer's target format.
#[derive(Clone, Copy, Debug)]
pub struct Target<'a> {
    /// The view to draw into (e.g. the window's surface texture, or an offscreen texture).
    pub view: &'a wgpu::TextureView,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// A camera as view and projection matrices, in wgpu's clip space (x, y in [-1, 1], depth in
/// [0, 1]). Any projection the host uses works: perspective with standard or reverse-Z depth,
/// a finite or infinite far plane, and orthographic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraMatrices {
    /// World to view space (right-handed, the camera looking down -Z).
    pub view_from_world: Mat4,
    /// View to clip space.
    pub clip_from_view: Mat4,
}

impl CameraMatrices {
    /// The matrices of `camera` for a target of the given aspect ratio (width / height).
    pub fn from_camera(camera: &Camera, aspect: f32) -> Self {
        let (fov_y, aspect) = camera.projection(aspect);
        Self {
            view_from_world: camera.view_from_world(),
            clip_from_view: Mat4::perspective_rh(fov_y, aspect, camera.near, camera.far),
        }
    }

    /// World to clip space.
    pub fn clip_from_world(&self) -> Mat4 {
        self.clip_from_view * self.view_from_world
    }

    /// View to world space.
    pub fn world_from_view(&self) -> Mat4 {
        self.view_from_world.inverse()
    }

    /// The eye (perspective) or a point of the view plane (orthographic), world space.
    pub fn position(&self) -> Vec3 {
        self.world_from_view().w_axis.truncate()
    }

    /// The unit direction the camera looks, world space.
    pub fn forward(&self) -> Vec3 {
        (-self.world_from_view().z_axis.truncate()).normalize()
    }

    /// Whether the projection is orthographic: clip w does not depend on the view depth.
    pub fn is_orthographic(&self) -> bool {
        self.clip_from_view.z_axis.w.abs() < 1e-12
    }

    /// The near plane's distance along the view axis: where clip depth is at its near end (0,
    /// or 1 for reverse-Z). May be 0 or negative for an orthographic camera.
    pub fn near_distance(&self) -> f32 {
        let near_end = if self.is_reverse_z() { 1.0 } else { 0.0 };
        let p = self.clip_from_view.inverse() * Vec4::new(0.0, 0.0, near_end, 1.0);
        -p.z / p.w
    }

    /// Whether depth 0, not 1, is the far end of the projection (reverse-Z): the clip depth that
    /// unprojects farther along the view axis.
    pub fn is_reverse_z(&self) -> bool {
        let view_from_clip = self.clip_from_view.inverse();
        let distance = |depth: f32| {
            let p = view_from_clip * Vec4::new(0.0, 0.0, depth, 1.0);
            if p.w.abs() < 1e-12 {
                f32::INFINITY
            } else {
                -p.z / p.w
            }
        };
        distance(0.0) > distance(1.0)
    }

    /// Refuses matrices that no picture can come from: non-finite entries, a singular view or
    /// projection, a view that is not a rigid motion (rotation and translation), a projection
    /// that is neither perspective nor orthographic.
    pub fn check(&self) -> Result<(), Error> {
        let invalid = |what: String| Err(Error::InvalidCamera { what });
        for (name, m) in [
            ("view_from_world", self.view_from_world),
            ("clip_from_view", self.clip_from_view),
        ] {
            if !m.is_finite() {
                return invalid(format!("{name} has a non-finite entry: {m}"));
            }
            let det = m.determinant();
            if !det.is_finite() || det.abs() < 1e-12 {
                return invalid(format!(
                    "{name} is singular (determinant {det}): it must be invertible"
                ));
            }
        }
        let view = self.view_from_world;
        let axes = [view.x_axis, view.y_axis, view.z_axis].map(Vec4::truncate);
        let rigid = axes.iter().all(|a| (a.length() - 1.0).abs() < 1e-3)
            && axes[0].dot(axes[1]).abs() < 1e-3
            && axes[1].dot(axes[2]).abs() < 1e-3
            && axes[0].dot(axes[2]).abs() < 1e-3
            && view.row(3).abs_diff_eq(Vec4::W, 1e-5);
        if !rigid {
            return invalid(format!(
                "view_from_world = {view} must be a rotation and a translation (no scale, \
                 shear or projection)"
            ));
        }
        let p = self.clip_from_view;
        let perspective = (p.z_axis.w + 1.0).abs() < 1e-4 && p.w_axis.w.abs() < 1e-6;
        let orthographic = self.is_orthographic() && (p.w_axis.w - 1.0).abs() < 1e-6;
        if !(perspective || orthographic) || p.x_axis.w != 0.0 || p.y_axis.w != 0.0 {
            return invalid(format!(
                "clip_from_view = {p} must be a perspective projection (clip w = -view z) or \
                 an orthographic one (clip w = 1)"
            ));
        }
        Ok(())
    }
}

/// How the scene depth texture's values are to be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DepthEncoding {
    /// A depth buffer written through the frame's own projection (`Depth32Float`,
    /// `Depth24Plus`, or their stencil forms): standard or reverse-Z, finite or infinite far
    /// plane, perspective or orthographic, read by unprojecting with the frame's matrices.
    /// The cleared value (the far plane, or 0 for infinite reverse-Z) means "no geometry".
    #[default]
    Projected,
    /// A colour texture (`R32Float` or `R16Float`) of linear view depth: the distance in world
    /// units along the camera's forward axis (view-space -z). 0, negative or non-finite values
    /// mean "no geometry".
    ViewDepth,
}

/// The host's scene depth for a frame: clouds behind it are hidden per pixel, and the cloud's
/// march stops at it.
#[derive(Clone, Copy, Debug)]
pub struct SceneDepth<'a> {
    /// The texture, of the target's size, with `TEXTURE_BINDING` usage and one sample.
    pub texture: &'a wgpu::Texture,
    /// How its values are to be read.
    pub encoding: DepthEncoding,
}

/// The texture formats a [`SceneDepth`] may have, by encoding.
pub const SCENE_DEPTH_FORMATS: [(wgpu::TextureFormat, DepthEncoding); 6] = [
    (wgpu::TextureFormat::Depth32Float, DepthEncoding::Projected),
    (
        wgpu::TextureFormat::Depth32FloatStencil8,
        DepthEncoding::Projected,
    ),
    (wgpu::TextureFormat::Depth24Plus, DepthEncoding::Projected),
    (
        wgpu::TextureFormat::Depth24PlusStencil8,
        DepthEncoding::Projected,
    ),
    (wgpu::TextureFormat::R32Float, DepthEncoding::ViewDepth),
    (wgpu::TextureFormat::R16Float, DepthEncoding::ViewDepth),
];

impl SceneDepth<'_> {
    /// Refuses a depth texture the frame cannot read: another size than the target's, a
    /// format that does not fit its encoding, no `TEXTURE_BINDING` usage, multisampled.
    pub fn check(&self, target: &Target<'_>) -> Result<(), Error> {
        let t = self.texture;
        let invalid = |what: String| Err(Error::InvalidSceneDepth { what });
        if (t.width(), t.height()) != (target.width, target.height) {
            return invalid(format!(
                "it is {}x{}, the target {}x{}: they must be the same size",
                t.width(),
                t.height(),
                target.width,
                target.height
            ));
        }
        if !SCENE_DEPTH_FORMATS.contains(&(t.format(), self.encoding)) {
            let allowed: Vec<String> = SCENE_DEPTH_FORMATS
                .iter()
                .filter(|(_, e)| *e == self.encoding)
                .map(|(f, _)| format!("{f:?}"))
                .collect();
            return invalid(format!(
                "format {:?} cannot hold {:?} depth: allowed are {}",
                t.format(),
                self.encoding,
                allowed.join(", ")
            ));
        }
        if !t.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) {
            return invalid(format!(
                "its usage {:?} lacks TEXTURE_BINDING, which the clouds need to read it",
                t.usage()
            ));
        }
        if t.sample_count() != 1 || t.dimension() != wgpu::TextureDimension::D2 {
            return invalid(format!(
                "it has {} samples and dimension {:?}: it must be a 2D texture of one sample \
                 (resolve a multisampled depth first)",
                t.sample_count(),
                t.dimension()
            ));
        }
        Ok(())
    }
}

/// How the alpha channel of a transparent cloud layer holds the clouds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AlphaMode {
    /// Colour already multiplied by coverage: composite with `One, OneMinusSrcAlpha`.
    #[default]
    Premultiplied,
    /// Colour not multiplied by coverage: composite with `SrcAlpha, OneMinusSrcAlpha`.
    Straight,
}

/// What the clouds are drawn over.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Background {
    /// The target is cleared to cumulo's sky and the sun's disc is drawn (as
    /// [`Renderer::render`](crate::Renderer::render) does). With a scene depth, the target
    /// keeps the host's pixels and the sky and sun are drawn only where the scene depth has no
    /// geometry: cumulo's sky behind the host's world.
    #[default]
    Sky,
    /// The clouds are blended over what the target already holds (the host's sky and scene).
    /// The target's alpha becomes `a + a_dst (1 - a)`.
    Keep,
    /// The target is cleared to transparent and holds the clouds alone (coverage in alpha), for
    /// the host to composite later.
    Transparent(AlphaMode),
}

/// Everything one frame is drawn from.
#[derive(Clone, Copy, Debug)]
pub struct FrameInputs<'a> {
    /// What the frame is drawn into.
    pub target: Target<'a>,
    /// The camera.
    pub camera: CameraMatrices,
    /// Seconds since the start (the noise's wind).
    pub time: f32,
    /// The host's scene depth, if any.
    pub scene_depth: Option<SceneDepth<'a>>,
    /// What the clouds are drawn over.
    pub background: Background,
}

impl<'a> FrameInputs<'a> {
    /// A frame of `camera` over cumulo's own sky, as [`Renderer::render`](crate::Renderer::render)
    /// draws it.
    pub fn new(target: Target<'a>, camera: &Camera, time: f32) -> Self {
        Self {
            target,
            camera: CameraMatrices::from_camera(camera, target.width as f32 / target.height as f32),
            time,
            scene_depth: None,
            background: Background::Sky,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            position: Vec3::new(0.0, 1.0, 10.0),
            target: Vec3::ZERO,
            fov_y_radians: 1.0,
            near: 0.1,
            far: 100.0,
            paper_framing: false,
        }
    }

    #[test]
    fn perspective_orthographic_and_reverse_z_matrices_pass_the_check() {
        let m = CameraMatrices::from_camera(&camera(), 1.5);
        assert!(m.check().is_ok());
        assert!(!m.is_orthographic());
        assert!(m.position().abs_diff_eq(Vec3::new(0.0, 1.0, 10.0), 1e-5));
        let reverse = CameraMatrices {
            clip_from_view: Mat4::perspective_infinite_reverse_rh(1.0, 1.5, 0.1),
            ..m
        };
        assert!(reverse.check().is_ok());
        assert!(reverse.is_reverse_z() && !m.is_reverse_z());
        let ortho = CameraMatrices {
            clip_from_view: Mat4::orthographic_rh(-5.0, 5.0, -3.0, 3.0, 0.1, 50.0),
            ..m
        };
        assert!(ortho.check().is_ok());
        assert!(ortho.is_orthographic() && !ortho.is_reverse_z());
        let reverse_ortho = CameraMatrices {
            clip_from_view: Mat4::orthographic_rh(-5.0, 5.0, -3.0, 3.0, 50.0, 0.1),
            ..m
        };
        assert!(reverse_ortho.check().is_ok() && reverse_ortho.is_reverse_z());
    }

    /// The near plane comes back out of each projection as it went in: 0.1 for a standard and a
    /// reverse-Z perspective, 2.5 for an orthographic one, whichever end of depth is near; the
    /// eye looks toward the target.
    #[test]
    fn the_near_plane_and_the_forward_axis_come_out_as_they_went_in() {
        let m = CameraMatrices::from_camera(&camera(), 1.5);
        let close = |a: f32, b: f32| (a - b).abs() < 1e-4 * b.abs().max(1.0);
        assert!(close(m.near_distance(), 0.1), "{}", m.near_distance());
        let toward_target = (Vec3::ZERO - Vec3::new(0.0, 1.0, 10.0)).normalize();
        assert!(
            m.forward().abs_diff_eq(toward_target, 1e-5),
            "{}",
            m.forward()
        );
        for clip_from_view in [
            Mat4::perspective_infinite_reverse_rh(1.0, 1.5, 0.1),
            Mat4::perspective_rh(1.0, 1.5, 0.1, 100.0),
        ] {
            let p = CameraMatrices {
                clip_from_view,
                ..m
            };
            assert!(close(p.near_distance(), 0.1), "{}", p.near_distance());
        }
        for (near, far) in [(2.5, 50.0), (50.0, 2.5)] {
            let ortho = CameraMatrices {
                clip_from_view: Mat4::orthographic_rh(-5.0, 5.0, -3.0, 3.0, near, far),
                ..m
            };
            let expected = if near < far { near } else { far };
            assert!(
                close(ortho.near_distance(), expected),
                "{} for {near} to {far}",
                ortho.near_distance()
            );
        }
    }

    #[test]
    fn singular_non_finite_and_skewed_matrices_are_refused() {
        let m = CameraMatrices::from_camera(&camera(), 1.5);
        let cases = [
            (
                CameraMatrices {
                    clip_from_view: Mat4::ZERO,
                    ..m
                },
                "singular",
            ),
            (
                CameraMatrices {
                    view_from_world: Mat4::from_scale(Vec3::splat(f32::NAN)),
                    ..m
                },
                "non-finite",
            ),
            (
                CameraMatrices {
                    view_from_world: Mat4::from_scale(Vec3::splat(2.0)),
                    ..m
                },
                "rotation and a translation",
            ),
            (
                CameraMatrices {
                    clip_from_view: Mat4::from_cols(
                        Vec4::X,
                        Vec4::Y,
                        Vec4::Z,
                        Vec4::new(0.0, 0.0, 0.0, 2.0),
                    ),
                    ..m
                },
                "perspective projection",
            ),
        ];
        for (matrices, expected) in cases {
            let message = matrices.check().expect_err("refused").to_string();
            assert!(message.contains(expected), "{message}");
        }
    }
}
