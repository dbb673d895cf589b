//! The image of a point as a lighthouse sees it: `(tan θ, tan φ) = (x/z, y/z)` in frame C
//! (`shared/spec/lighthouse-v1.md`, "Frames and conventions").
//!
//! [`ImagePoint::from_angles`] is the one place measured angles become image points, so the
//! convention is written once; every solver (conic fit, pose, bundle adjustment) takes
//! `ImagePoint`s, so an angle pair cannot reach them by mistake. The other ways in are a
//! projection ([`crate::frames::Point::image`]) and [`ImagePoint::new`] from tangents.
//!
//! The fields are plain `x`, `y` (`#[repr(C)]`, the layout of `[f64; 2]`): the pose solver's
//! inner loop reads them once per sensor and must not pay for a wrapper.

use crate::frames::{Direction, C};
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::ops::{Add, Sub};

/// A point of the image plane z = 1 of frame C: `x = tan θ`, `y = tan φ`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct ImagePoint {
    pub x: f64,
    pub y: f64,
}

impl ImagePoint {
    /// From tangents (`x/z`, `y/z` of a point in C).
    pub const fn new(x: f64, y: f64) -> ImagePoint {
        ImagePoint { x, y }
    }

    /// The image point of the angles `theta` (axis 0) and `phi` (axis 1), or `None` when either
    /// tangent is not finite (an angle at ±90° or not a number).
    pub fn from_angles(theta: f64, phi: f64) -> Option<ImagePoint> {
        let p = ImagePoint::new(theta.tan(), phi.tan());
        p.is_finite().then_some(p)
    }

    /// The angles `(θ, φ)` back.
    pub fn angles(&self) -> (f64, f64) {
        (self.x.atan(), self.y.atan())
    }

    pub fn vector(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }

    /// The unit ray from the station through this point.
    pub fn ray(&self) -> Direction<C> {
        Direction::new_unchecked(Vector3::new(self.x, self.y, 1.0).normalize())
    }

    #[inline]
    pub fn is_finite(&self) -> bool {
        // `&`, not `&&`: no branch in the pose solver's input check.
        self.x.is_finite() & self.y.is_finite()
    }
}

/// The residual between two image points.
impl Sub for ImagePoint {
    type Output = Vector2<f64>;
    fn sub(self, rhs: ImagePoint) -> Vector2<f64> {
        Vector2::new(self.x - rhs.x, self.y - rhs.y)
    }
}

/// An image point moved by a residual (noise in tests and benches).
impl Add<Vector2<f64>> for ImagePoint {
    type Output = ImagePoint;
    fn add(self, rhs: Vector2<f64>) -> ImagePoint {
        ImagePoint::new(self.x + rhs.x, self.y + rhs.y)
    }
}

impl From<Vector2<f64>> for ImagePoint {
    fn from(v: Vector2<f64>) -> ImagePoint {
        ImagePoint::new(v.x, v.y)
    }
}

impl From<[f64; 2]> for ImagePoint {
    fn from(a: [f64; 2]) -> ImagePoint {
        ImagePoint::new(a[0], a[1])
    }
}

impl From<ImagePoint> for [f64; 2] {
    fn from(p: ImagePoint) -> [f64; 2] {
        [p.x, p.y]
    }
}

/// As `[x, y]`, the form reports have always written.
impl Serialize for ImagePoint {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        [self.x, self.y].serialize(s)
    }
}

impl<'de> Deserialize<'de> for ImagePoint {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <[f64; 2]>::deserialize(d).map(ImagePoint::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangents_of_the_angles_and_none_when_not_finite() {
        let p = ImagePoint::from_angles(0.3, -0.2).unwrap();
        assert_eq!(p, ImagePoint::new(0.3f64.tan(), (-0.2f64).tan()));
        let (t, f) = p.angles();
        assert!((t - 0.3).abs() < 1e-16 && (f + 0.2).abs() < 1e-16);
        assert!(ImagePoint::from_angles(f64::NAN, 0.0).is_none());
        assert!(ImagePoint::from_angles(0.0, f64::INFINITY).is_none());
    }
}
