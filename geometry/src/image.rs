//! The image of a point as a lighthouse sees it: `(tan θ, tan φ) = (x/z, y/z)` in frame C
//! (`shared/spec/lighthouse-v1.md`, "Frames and conventions"). Every pipeline turns measured
//! angles into image points here, so the convention is written once.

/// The image point of the angles `theta` (axis 0) and `phi` (axis 1), or `None` when either
/// tangent is not finite (an angle at ±90° or not a number).
pub fn image_point(theta: f64, phi: f64) -> Option<[f64; 2]> {
    let p = [theta.tan(), phi.tan()];
    (p[0].is_finite() && p[1].is_finite()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangents_of_the_angles_and_none_when_not_finite() {
        let p = image_point(0.3, -0.2).unwrap();
        assert_eq!(p, [0.3f64.tan(), (-0.2f64).tan()]);
        assert!(image_point(f64::NAN, 0.0).is_none());
        assert!(image_point(0.0, f64::INFINITY).is_none());
    }
}
