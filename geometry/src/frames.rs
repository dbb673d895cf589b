//! Typed frames: a point knows the frame it is in, a pose knows which way it maps.
//!
//! Three frames run through the whole project (`shared/spec/lighthouse-v1.md`, "Frames and
//! conventions"): B, the mobile frame the sensors and legs are fixed in; C, one base station's
//! frame (+z out of its face, a point imaging at `(x/z, y/z)`); W, the world frame several
//! stations share. The bundle adjustment adds a fourth, [`Table`]. A sensor position is a
//! [`Point<B>`], a swivel point a [`Point<C>`], a station's origin a [`Point<W>`]; the pose of the
//! frame is a [`Pose<B, C>`] ([`BToC`]) whose [`transform`](Pose::transform) takes a `Point<B>`
//! and gives a `Point<C>`, and whose [`inverse`](Pose::inverse) is a `Pose<C, B>`. Composition
//! only type-checks when the frames meet: `c_to_w * b_to_c` is a `Pose<B, W>`.
//!
//! Why types and not `[f64; 3]` or loose `(Matrix3, Vector3)` pairs: the two mistakes that cost
//! days in pose code — a B point used as a C point, and `R` used where `Rᵀ` was meant — then fail
//! to compile instead of giving a plausible wrong number (rust-cv's `WorldToCamera` /
//! `CameraPoint` are the model). The frame is a zero-sized marker (`PhantomData`), and every
//! type is `#[repr(transparent)]` over its nalgebra value, so the solvers' inner loops run on the
//! same `Vector3`/`Matrix3` arithmetic as before: the types cost nothing at run time.
//!
//! Rotations stay on SO(3): [`Rotation`] wraps nalgebra's `Rotation3`, and the solvers perturb
//! it through the tangent space ([`crate::so3`]), never through Euler angles.
//!
//! The file schemas ([`crate::rig`], [`crate::stations`]) hold these types but write exactly the
//! arrays they always wrote: a point as `[x, y, z]`, a rotation as its rows. Values read from a
//! file arrive unchecked (`From<[f64; 3]>`, `From<[[f64; 3]; 3]>`): a "direction" may not be a
//! unit vector and a "rotation" may not be orthonormal until the schema's `validate` has looked,
//! which is where a user gets told what is wrong with the file.

use crate::image::ImagePoint;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;
use std::ops::{Add, Mul, Neg, Sub};

/// A coordinate frame, named for `Debug` output.
pub trait Frame: 'static {
    const NAME: &'static str;
}

/// Frame B: the mobile frame (sensors and legs are fixed in it; legs at z = 0 by convention).
#[derive(Debug)]
pub enum B {}
/// Frame C: one base station's frame, +z out of its face; a point images at `(x/z, y/z)`.
#[derive(Debug)]
pub enum C {}
/// Frame W: the world frame shared by several base stations (the stations file).
#[derive(Debug)]
pub enum W {}
/// The table frame of the bundle adjustment: B turned by the frame's tilt `T` so that its z is
/// the table normal, the swivel axis (`crate::bundle`). A run turns it about z, then its tilt
/// `A_j` takes it to C.
#[derive(Debug)]
pub enum Table {}

impl Frame for B {
    const NAME: &'static str = "B";
}
impl Frame for C {
    const NAME: &'static str = "C";
}
impl Frame for W {
    const NAME: &'static str = "W";
}
impl Frame for Table {
    const NAME: &'static str = "Table";
}

/// A marker that is `Copy`, `Send` and `Sync` whatever the frame type.
type Marker<F> = PhantomData<fn() -> F>;

/// A point in frame `F`, metres.
#[repr(transparent)]
pub struct Point<F> {
    pub coords: Vector3<f64>,
    frame: Marker<F>,
}

/// A sensor or leg position.
pub type PointB = Point<B>;
/// A point in a base station's frame.
pub type PointC = Point<C>;
/// A point in the world frame.
pub type PointW = Point<W>;

impl<F> Point<F> {
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Point::from_coords(Vector3::new(x, y, z))
    }

    pub const fn from_coords(coords: Vector3<f64>) -> Self {
        Point {
            coords,
            frame: PhantomData,
        }
    }

    /// The frame's origin.
    pub fn origin() -> Self {
        Point::from_coords(Vector3::zeros())
    }

    pub fn x(&self) -> f64 {
        self.coords.x
    }

    pub fn y(&self) -> f64 {
        self.coords.y
    }

    pub fn z(&self) -> f64 {
        self.coords.z
    }

    /// `[x, y]`: the point in the xy plane (the table plane of frame B).
    pub fn xy(&self) -> [f64; 2] {
        [self.coords.x, self.coords.y]
    }

    /// Euclidean distance to `other` (same frame).
    pub fn distance(&self, other: &Point<F>) -> f64 {
        (self.coords - other.coords).norm()
    }

    /// Distance to `other` in the xy plane (the legs' and sensors' radii about a vertical axis).
    pub fn distance_xy(&self, other: &Point<F>) -> f64 {
        (self.coords.x - other.coords.x).hypot(self.coords.y - other.coords.y)
    }

    #[inline]
    pub fn is_finite(&self) -> bool {
        let c = &self.coords;
        c.x.is_finite() & c.y.is_finite() & c.z.is_finite()
    }

    /// The mean of `points`, or `None` for none.
    pub fn mean(points: &[Point<F>]) -> Option<Point<F>> {
        if points.is_empty() {
            return None;
        }
        let sum: Vector3<f64> = points.iter().map(|p| p.coords).sum();
        Some(Point::from_coords(sum / points.len() as f64))
    }
}

impl Point<C> {
    /// The image point `(x/z, y/z)` of this point (not finite when z = 0; behind the station
    /// when z < 0, which the caller judges).
    pub fn image(&self) -> ImagePoint {
        ImagePoint::new(self.coords.x / self.coords.z, self.coords.y / self.coords.z)
    }
}

/// A direction in frame `F`: a unit vector (a sensor's normal, the normal of a circle's plane).
/// One read from a file is not checked here (see the module notes).
#[repr(transparent)]
pub struct Direction<F> {
    pub coords: Vector3<f64>,
    frame: Marker<F>,
}

impl<F> Direction<F> {
    /// `v` scaled to unit length, or `None` for a (near-)zero or non-finite vector.
    pub fn normalize(v: Vector3<f64>) -> Option<Self> {
        v.try_normalize(1e-300)
            .filter(|u| u.iter().all(|x| x.is_finite()))
            .map(Direction::new_unchecked)
    }

    /// `v` as it is: the caller vouches for its length.
    pub const fn new_unchecked(v: Vector3<f64>) -> Self {
        Direction {
            coords: v,
            frame: PhantomData,
        }
    }

    /// The frame's z axis.
    pub fn z_axis() -> Self {
        Direction::new_unchecked(Vector3::z())
    }

    pub fn is_finite(&self) -> bool {
        self.coords.iter().all(|x| x.is_finite())
    }
}

/// A rotation taking frame `From`'s axes to frame `To`'s: `v_To = R · v_From`.
#[repr(transparent)]
pub struct Rotation<From, To> {
    rotation: Rotation3<f64>,
    frames: PhantomData<fn(From) -> To>,
}

impl<From, To> Rotation<From, To> {
    pub fn identity() -> Self {
        Rotation::from_rotation3(Rotation3::identity())
    }

    pub const fn from_rotation3(rotation: Rotation3<f64>) -> Self {
        Rotation {
            rotation,
            frames: PhantomData,
        }
    }

    /// `m` taken for a rotation without a check (a solver's own iterate, or a file's value that
    /// its schema validates).
    pub const fn from_matrix_unchecked(m: Matrix3<f64>) -> Self {
        Rotation::from_rotation3(Rotation3::from_matrix_unchecked(m))
    }

    pub fn matrix(&self) -> &Matrix3<f64> {
        self.rotation.matrix()
    }

    pub fn rotation3(&self) -> &Rotation3<f64> {
        &self.rotation
    }

    pub fn inverse(&self) -> Rotation<To, From> {
        Rotation::from_rotation3(self.rotation.inverse())
    }

    pub fn rotate(&self, d: &Direction<From>) -> Direction<To> {
        Direction::new_unchecked(self.rotation * d.coords)
    }

    /// The angle of the rotation taking `self` to `other` (radians).
    pub fn angle_to(&self, other: &Rotation<From, To>) -> f64 {
        crate::so3::angle_between(self.matrix(), other.matrix())
    }

    /// The rows, as a file writes them (callers outside convert with `Into<[[f64; 3]; 3]>`).
    pub(crate) fn rows(&self) -> [[f64; 3]; 3] {
        let m = self.matrix();
        [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]])
    }
}

/// `R_UT · R_TF = R_UF`: rotations compose when the frames meet.
impl<F, T, U> Mul<Rotation<F, T>> for Rotation<T, U> {
    type Output = Rotation<F, U>;
    fn mul(self, rhs: Rotation<F, T>) -> Rotation<F, U> {
        Rotation::from_rotation3(self.rotation * rhs.rotation)
    }
}

/// A rigid transform from frame `From` to frame `To`: `p_To = R · p_From + t`, `t` being where
/// `From`'s origin sits in `To`.
pub struct Pose<From, To> {
    pub rotation: Rotation<From, To>,
    /// The origin of `From` in `To`.
    pub translation: Vector3<f64>,
}

/// The pose of the mobile frame in a base station's frame: what a pose solve finds.
pub type BToC = Pose<B, C>;
/// A base station's pose in the world frame: what the stations file holds.
pub type CToW = Pose<C, W>;
/// The mobile frame in the world frame.
pub type BToW = Pose<B, W>;

impl<From, To> Pose<From, To> {
    pub fn new(rotation: Rotation<From, To>, translation: Vector3<f64>) -> Self {
        Pose {
            rotation,
            translation,
        }
    }

    /// From a rotation matrix taken without a check (see [`Rotation::from_matrix_unchecked`]).
    pub fn from_matrix_unchecked(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Pose::new(Rotation::from_matrix_unchecked(rotation), translation)
    }

    pub fn identity() -> Self {
        Pose::new(Rotation::identity(), Vector3::zeros())
    }

    /// The rotation matrix `R`.
    pub fn matrix(&self) -> &Matrix3<f64> {
        self.rotation.matrix()
    }

    /// Where `From`'s origin sits in `To`.
    pub fn origin(&self) -> Point<To> {
        Point::from_coords(self.translation)
    }

    /// A point of `From` expressed in `To`.
    pub fn transform(&self, p: &Point<From>) -> Point<To> {
        Point::from_coords(self.matrix() * p.coords + self.translation)
    }

    pub fn rotate(&self, d: &Direction<From>) -> Direction<To> {
        self.rotation.rotate(d)
    }

    /// A point of `To` expressed in `From`, `Rᵀ (p − t)`: what [`inverse`](Pose::inverse) then
    /// [`transform`](Pose::transform) give, without forming the inverse pose — one product
    /// instead of two per point in the trackers' angle model, and its rounding unchanged.
    pub fn inverse_transform(&self, p: &Point<To>) -> Point<From> {
        Point::from_coords(
            self.rotation
                .rotation3()
                .inverse_transform_vector(&(p.coords - self.translation)),
        )
    }

    /// The transform back: `p_From = Rᵀ (p_To − t)`.
    pub fn inverse(&self) -> Pose<To, From> {
        let r = self.rotation.inverse();
        let t = -(r.matrix() * self.translation);
        Pose::new(r, t)
    }

    /// `self`, then `next`: the transform from `From` to `Next`.
    pub fn then<Next>(&self, next: &Pose<To, Next>) -> Pose<From, Next> {
        *next * *self
    }

    /// The same transform between frames that are one by definition: W taken as station 0's
    /// frame C (the stations survey's world), or as station 1's. Explicit, so that every place
    /// where a frame changes its name can be found.
    pub fn renamed<F2, T2>(&self) -> Pose<F2, T2> {
        Pose::new(Rotation::from_rotation3(self.rotation.rotation), self.translation)
    }

    /// The unit quaternion of `R` (an object pose's is the track CSV's `qw,qx,qy,qz`).
    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_rotation_matrix(self.rotation.rotation3())
    }

    /// Translation difference (metres) and rotation angle (radians) from `other` to `self`,
    /// kept apart: a tracker's errors are judged in millimetres and degrees, not in one sum
    /// (the angle through `so3::log`, exact near zero where `acos` of the trace is not).
    pub fn error_to(&self, other: &Pose<From, To>) -> (f64, f64) {
        (
            (self.translation - other.translation).norm(),
            self.rotation.angle_to(&other.rotation),
        )
    }

    /// A combined distance for choosing between candidate poses: rotation angle (rad) plus
    /// translation difference relative to the larger distance of the two origins.
    pub fn distance_to(&self, other: &Pose<From, To>) -> f64 {
        let scale = self.translation.norm().max(other.translation.norm()).max(1e-12);
        self.rotation.angle_to(&other.rotation) + (self.translation - other.translation).norm() / scale
    }
}

impl<From> Pose<From, C> {
    /// The image point of a point of `From`: [`Point::image`] of its transform.
    pub fn project(&self, p: &Point<From>) -> ImagePoint {
        self.transform(p).image()
    }
}

/// `(A: T → U) · (B: F → T) = (F → U)`, applying `B` first.
impl<F, T, U> Mul<Pose<F, T>> for Pose<T, U> {
    type Output = Pose<F, U>;
    fn mul(self, rhs: Pose<F, T>) -> Pose<F, U> {
        Pose::new(
            self.rotation * rhs.rotation,
            self.matrix() * rhs.translation + self.translation,
        )
    }
}

// Clone, Copy, PartialEq and Debug by hand: derived ones would demand them of the frame markers.

impl<F> Clone for Point<F> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<F> Copy for Point<F> {}
impl<F> PartialEq for Point<F> {
    fn eq(&self, other: &Self) -> bool {
        self.coords == other.coords
    }
}
impl<F: Frame> fmt::Debug for Point<F> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let c = &self.coords;
        write!(f, "Point<{}>({:?}, {:?}, {:?})", F::NAME, c.x, c.y, c.z)
    }
}
impl<F> Default for Point<F> {
    fn default() -> Self {
        Point::origin()
    }
}

impl<F> Clone for Direction<F> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<F> Copy for Direction<F> {}
impl<F> PartialEq for Direction<F> {
    fn eq(&self, other: &Self) -> bool {
        self.coords == other.coords
    }
}
impl<F: Frame> fmt::Debug for Direction<F> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let c = &self.coords;
        write!(f, "Direction<{}>({:?}, {:?}, {:?})", F::NAME, c.x, c.y, c.z)
    }
}

impl<F, T> Clone for Rotation<F, T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<F, T> Copy for Rotation<F, T> {}
impl<F, T> PartialEq for Rotation<F, T> {
    fn eq(&self, other: &Self) -> bool {
        self.rotation == other.rotation
    }
}
impl<F: Frame, T: Frame> fmt::Debug for Rotation<F, T> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "Rotation<{}, {}>{:?}", F::NAME, T::NAME, self.rows())
    }
}

impl<F, T> Clone for Pose<F, T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<F, T> Copy for Pose<F, T> {}
impl<F, T> PartialEq for Pose<F, T> {
    fn eq(&self, other: &Self) -> bool {
        self.rotation == other.rotation && self.translation == other.translation
    }
}
impl<F: Frame, T: Frame> fmt::Debug for Pose<F, T> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.debug_struct("Pose")
            .field("rotation", &self.rotation)
            .field("translation", &self.translation)
            .finish()
    }
}

// Arithmetic of points: a difference is a displacement (in the points' frame), and a point
// moved by one stays in its frame.

impl<F> Sub for Point<F> {
    type Output = Vector3<f64>;
    fn sub(self, rhs: Point<F>) -> Vector3<f64> {
        self.coords - rhs.coords
    }
}
impl<F> Add<Vector3<f64>> for Point<F> {
    type Output = Point<F>;
    fn add(self, rhs: Vector3<f64>) -> Point<F> {
        Point::from_coords(self.coords + rhs)
    }
}
impl<F> Sub<Vector3<f64>> for Point<F> {
    type Output = Point<F>;
    fn sub(self, rhs: Vector3<f64>) -> Point<F> {
        Point::from_coords(self.coords - rhs)
    }
}

/// The opposite direction (a normal turned to the other side).
impl<F> Neg for Direction<F> {
    type Output = Direction<F>;
    fn neg(self) -> Direction<F> {
        Direction::new_unchecked(-self.coords)
    }
}

// Conversions: arrays (the files, and code that builds specs from them) and nalgebra vectors.

impl<F> From<[f64; 3]> for Point<F> {
    fn from(a: [f64; 3]) -> Self {
        Point::from_coords(Vector3::from(a))
    }
}
impl<F> From<Point<F>> for [f64; 3] {
    fn from(p: Point<F>) -> [f64; 3] {
        p.coords.into()
    }
}
impl<F> From<Vector3<f64>> for Point<F> {
    fn from(v: Vector3<f64>) -> Self {
        Point::from_coords(v)
    }
}
impl<F> From<Point<F>> for Vector3<f64> {
    fn from(p: Point<F>) -> Vector3<f64> {
        p.coords
    }
}

/// Unchecked: see the module notes.
impl<F> From<[f64; 3]> for Direction<F> {
    fn from(a: [f64; 3]) -> Self {
        Direction::new_unchecked(Vector3::from(a))
    }
}
impl<F> From<Direction<F>> for [f64; 3] {
    fn from(d: Direction<F>) -> [f64; 3] {
        d.coords.into()
    }
}
impl<F> From<Direction<F>> for Vector3<f64> {
    fn from(d: Direction<F>) -> Vector3<f64> {
        d.coords
    }
}

/// By rows, unchecked: see the module notes.
impl<F, T> From<[[f64; 3]; 3]> for Rotation<F, T> {
    fn from(rows: [[f64; 3]; 3]) -> Self {
        let [a, b, c] = rows;
        Rotation::from_matrix_unchecked(Matrix3::new(a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]))
    }
}
impl<F, T> From<Rotation<F, T>> for [[f64; 3]; 3] {
    fn from(r: Rotation<F, T>) -> [[f64; 3]; 3] {
        r.rows()
    }
}
impl<F, T> From<Rotation3<f64>> for Rotation<F, T> {
    fn from(r: Rotation3<f64>) -> Self {
        Rotation::from_rotation3(r)
    }
}

// Serde: exactly the arrays the schemas wrote before they were typed.

impl<F> Serialize for Point<F> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        <[f64; 3]>::from(*self).serialize(s)
    }
}
impl<'de, F> Deserialize<'de> for Point<F> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <[f64; 3]>::deserialize(d).map(Point::from)
    }
}
impl<F> Serialize for Direction<F> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        <[f64; 3]>::from(*self).serialize(s)
    }
}
impl<'de, F> Deserialize<'de> for Direction<F> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <[f64; 3]>::deserialize(d).map(Direction::from)
    }
}
impl<F, T> Serialize for Rotation<F, T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.rows().serialize(s)
    }
}
impl<'de, F, T> Deserialize<'de> for Rotation<F, T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <[[f64; 3]; 3]>::deserialize(d).map(Rotation::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::so3;

    fn b_to_c() -> BToC {
        Pose::new(
            Rotation::from_rotation3(Rotation3::new(Vector3::new(0.3, -1.1, 0.4))),
            Vector3::new(0.1, -0.2, 1.3),
        )
    }

    #[test]
    fn a_pose_and_its_inverse_undo_each_other_and_compose_in_order() {
        let p = b_to_c();
        let s = Point::<B>::new(0.04, 0.27, 0.035);
        let c = p.transform(&s);
        assert_eq!(c.coords, p.matrix() * s.coords + p.translation);
        assert!(p.inverse().transform(&c).distance(&s) < 1e-15);
        let c_to_w: CToW = Pose::new(
            Rotation::from_rotation3(Rotation3::new(Vector3::new(-0.2, 0.5, 2.0))),
            Vector3::new(1.0, 2.0, 0.5),
        );
        let b_to_w: BToW = c_to_w * p;
        assert!(b_to_w.transform(&s).distance(&c_to_w.transform(&c)) < 1e-15);
        assert_eq!(p.then(&c_to_w), b_to_w);
        let back: Pose<B, B> = p.inverse() * p;
        assert!(so3::angle_between(back.matrix(), &Matrix3::identity()) < 1e-15);
        assert!(back.translation.norm() < 1e-15);
        assert_eq!(p.project(&s), c.image());
        assert_eq!(c.image(), ImagePoint::new(c.x() / c.z(), c.y() / c.z()));
    }

    #[test]
    fn files_see_arrays_rows_and_the_same_bytes() {
        #[derive(Serialize, Deserialize, PartialEq, Debug)]
        struct Doc {
            p: Point<W>,
            r: Rotation<C, W>,
            n: Direction<B>,
        }
        let text = "p = [1.5, -0.25, 3.0]\nr = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]\n\
                    n = [0.0, 0.6, 0.8]\n";
        let doc: Doc = toml::from_str(text).unwrap();
        assert_eq!(doc.p, Point::new(1.5, -0.25, 3.0));
        // By rows: the second row is (1, 0, 0), so x_C turns into y_W.
        assert_eq!(
            doc.r.rotate(&Direction::new_unchecked(Vector3::x())).coords,
            Vector3::y()
        );
        assert_eq!(doc.r.rows()[1], [1.0, 0.0, 0.0]);
        assert_eq!(toml::to_string(&doc).unwrap(), text);
        let arrays: [f64; 3] = doc.p.into();
        assert_eq!(arrays, [1.5, -0.25, 3.0]);
        assert_eq!(<[[f64; 3]; 3]>::from(doc.r), doc.r.rows());
    }
}
