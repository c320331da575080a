//! The camera that frames the avatar by itself: it looks at the bounding sphere of what is
//! drawn from a fixed elevation, at a distance where the sphere fills the view.

use glam::{Mat4, Vec3};

/// Axis-aligned bounds of the drawn content (non-finite points are ignored).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub fn of<'a>(points: impl IntoIterator<Item = &'a Vec3>) -> Option<Bounds> {
        let mut b: Option<Bounds> = None;
        for p in points.into_iter().filter(|p| p.is_finite()) {
            b = Some(match b {
                None => Bounds { min: *p, max: *p },
                Some(b) => Bounds {
                    min: b.min.min(*p),
                    max: b.max.max(*p),
                },
            });
        }
        b
    }

    pub fn union(self, o: Bounds) -> Bounds {
        Bounds {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Half the diagonal, at least 5 cm so a single point still frames.
    pub fn radius(&self) -> f32 {
        (0.5 * (self.max - self.min).length()).max(0.05)
    }
}

/// Orbit camera around the framed content. The subject faces +Z, so yaw 0 looks at the
/// front of the avatar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Rotation about +Y from the front view, radians.
    pub yaw: f32,
    /// Elevation above the horizontal, radians.
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Extra room around the subject (1 = the bounding sphere touches the edges).
    pub margin: f32,
}

impl Default for Camera {
    fn default() -> Camera {
        Camera {
            yaw: 20f32.to_radians(),
            pitch: 8f32.to_radians(),
            fov_y: 40f32.to_radians(),
            margin: 1.02,
        }
    }
}

/// A placed camera for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub eye: Vec3,
    pub view_proj: Mat4,
}

impl Camera {
    /// Places the camera so that a sphere (`center`, `radius`) fits the view at `aspect`.
    pub fn frame(&self, center: Vec3, radius: f32, aspect: f32) -> View {
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let half_y = 0.5 * self.fov_y;
        let half_x = (half_y.tan() * aspect).atan();
        let dist = self.margin * radius / half_y.min(half_x).sin();
        let dir = Vec3::new(
            self.yaw.sin() * self.pitch.cos(),
            self.pitch.sin(),
            self.yaw.cos() * self.pitch.cos(),
        );
        let eye = center + dir * dist;
        let view = glam::camera::rh::view::look_at_mat4(eye, center, Vec3::Y);
        // Depth 0..1 and +Y up in clip space, as wgpu wants (glam's "directx" convention).
        // The floor reaches a few radii beyond the subject: keep it inside the far plane.
        let near = (dist - 2.0 * radius).max(0.02 * dist);
        let far = dist + 5.0 * radius;
        let proj = glam::camera::rh::proj::directx::perspective(self.fov_y, aspect, near, far);
        View {
            eye,
            view_proj: proj * view,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_framed_sphere_projects_inside_the_view_at_any_aspect() {
        let (c, r) = (Vec3::new(0.1, 0.9, 0.0), 0.9);
        for aspect in [0.5, 1.0, 16.0 / 9.0, 3.0] {
            let v = Camera::default().frame(c, r, aspect);
            for d in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z] {
                let p = v.view_proj.project_point3(c + d * r);
                assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0, "{aspect} {d} {p}");
                assert!((0.0..=1.0).contains(&p.z));
            }
        }
    }

    #[test]
    fn bounds_ignore_nan_points() {
        let b = Bounds::of(&[Vec3::ZERO, Vec3::NAN, Vec3::ONE]).unwrap();
        assert_eq!(b.max, Vec3::ONE);
        assert!(Bounds::of(&[Vec3::NAN]).is_none());
    }
}
