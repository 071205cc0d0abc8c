//! Camera matrices: OpenGL-style look-at, perspective and orthographic projections, the
//! `pixels` projection, and the viewport (DESIGN.md §2).
//!
//! In: a [`Camera`] and the image size. Out: `f64` matrices from world space to clip space
//! and from clip space to the screen (pixels, y down, depth `z/w` in `[0, 1]`).

use glam::{DMat4, DVec3, DVec4};

use crate::scene::{Camera, Projection};

/// The right-handed look-at view matrix: the camera at `eye` looks down its −z axis.
pub fn look_at(eye: DVec3, target: DVec3, up: DVec3) -> DMat4 {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    DMat4::from_cols(
        DVec4::new(s.x, u.x, -f.x, 0.0),
        DVec4::new(s.y, u.y, -f.y, 0.0),
        DVec4::new(s.z, u.z, -f.z, 0.0),
        DVec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// OpenGL's perspective matrix (`gluPerspective`): NDC z in `[−1, 1]` from near to far.
pub fn perspective(fov_y_deg: f64, aspect: f64, near: f64, far: f64) -> DMat4 {
    let f = 1.0 / (fov_y_deg.to_radians() * 0.5).tan();
    DMat4::from_cols(
        DVec4::new(f / aspect, 0.0, 0.0, 0.0),
        DVec4::new(0.0, f, 0.0, 0.0),
        DVec4::new(0.0, 0.0, (far + near) / (near - far), -1.0),
        DVec4::new(0.0, 0.0, 2.0 * far * near / (near - far), 0.0),
    )
}

/// OpenGL's orthographic matrix (`glOrtho`) for a view `height` world units tall.
pub fn orthographic(height: f64, aspect: f64, near: f64, far: f64) -> DMat4 {
    let (w, h) = (height * aspect * 0.5, height * 0.5);
    DMat4::from_cols(
        DVec4::new(1.0 / w, 0.0, 0.0, 0.0),
        DVec4::new(0.0, 1.0 / h, 0.0, 0.0),
        DVec4::new(0.0, 0.0, -2.0 / (far - near), 0.0),
        DVec4::new(0.0, 0.0, -(far + near) / (far - near), 1.0),
    )
}

/// World space to clip space for `camera` at `width × height`.
pub fn world_to_clip(camera: &Camera, width: u32, height: u32) -> DMat4 {
    let (w, h) = (width as f64, height as f64);
    let aspect = w / h;
    let view = || {
        look_at(
            camera.eye.as_dvec3(),
            camera.target.as_dvec3(),
            camera.up.as_dvec3(),
        )
    };
    let (near, far) = (camera.near as f64, camera.far as f64);
    match camera.projection {
        Projection::Perspective { fov_y_deg } => {
            perspective(fov_y_deg as f64, aspect, near, far) * view()
        }
        Projection::Orthographic { height } => {
            orthographic(height as f64, aspect, near, far) * view()
        }
        // x, y are pixels (y down), z in [0, 1] is depth: the inverse of the viewport.
        Projection::Pixels => DMat4::from_cols(
            DVec4::new(2.0 / w, 0.0, 0.0, 0.0),
            DVec4::new(0.0, -2.0 / h, 0.0, 0.0),
            DVec4::new(0.0, 0.0, 2.0, 0.0),
            DVec4::new(-1.0, 1.0, -1.0, 1.0),
        ),
    }
}

/// The clip-space `w` on the near and on the far plane. Every projection here makes `w` a
/// function of the eye-space depth alone (perspective: `w = −z_eye`; orthographic and
/// `pixels`: `w = 1`), so it is one number on each plane; the clipper puts it on the
/// vertices it makes there.
pub fn clip_w_near_far(camera: &Camera) -> (f64, f64) {
    match camera.projection {
        Projection::Perspective { .. } => (camera.near as f64, camera.far as f64),
        Projection::Orthographic { .. } | Projection::Pixels => (1.0, 1.0),
    }
}

/// Clip space (after the divide by w) to the screen: pixel `(i, j)` has its centre at NDC
/// `x = (i + ½)/W·2 − 1`, `y = 1 − (j + ½)/H·2`; depth is `(z + 1)/2`.
pub fn viewport(width: u32, height: u32) -> DMat4 {
    let (w, h) = (width as f64, height as f64);
    DMat4::from_cols(
        DVec4::new(w * 0.5, 0.0, 0.0, 0.0),
        DVec4::new(0.0, -h * 0.5, 0.0, 0.0),
        DVec4::new(0.0, 0.0, 0.5, 0.0),
        DVec4::new(w * 0.5, h * 0.5, 0.5, 1.0),
    )
}
