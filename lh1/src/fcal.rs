//! Factory calibration of the two rotors, written once: the forward model ([`Fcal::distort`],
//! the angles a base station reports for a point, with its Jacobian for solvers and filters)
//! and its inverse ([`Fcal::correct`], for closed-form steps that need ideal angles).
//!
//! The form is libsurvive's, the one the OOTX values are defined in together with the
//! earliest-rise flash time (`shared/spec/lighthouse-v1.md`, "Factory calibration"). With the
//! ideal angles `a0 = atan2(x, z)`, `a1 = atan2(y, z)` of a point in frame C:
//!
//! ```text
//! v0 = a0 − phase0 − asin(tan(tilt0) · tan(a1) · cos(a0))
//! m0 = v0 + gibmag0 · sin(gibphase0 + v0) + curve0 · a1²
//! v1 = a1 − phase1 + asin(tan(tilt1) · tan(a0) · cos(a1))
//! m1 = v1 + gibmag1 · sin(gibphase1 + v1) + curve1 · a0²
//! ```
//!
//! The phase sign was pinned by a real two-station recording (flipped: 321–491 µrad residual);
//! the tilt, curve and gibbous signs only weakly. The model is not a small perturbation to be
//! linearised: the real recording's base stations have phases of 23–62 mrad.

/// Factory-calibration values per rotor (index 0: axis-0 rotor, θ; index 1: axis-1 rotor, φ).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fcal {
    pub phase: [f32; 2],
    pub tilt: [f32; 2],
    pub curve: [f32; 2],
    pub gibphase: [f32; 2],
    pub gibmag: [f32; 2],
}

/// The measured angles of a point and their derivatives by its ideal angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distorted {
    /// `[m0, m1]`.
    pub angles: [f64; 2],
    /// `jacobian[i][j] = ∂m_i / ∂a_j`.
    pub jacobian: [[f64; 2]; 2],
}

impl Fcal {
    /// Whether every value is zero (an ideal base station, or one without calibration).
    pub fn is_zero(&self) -> bool {
        *self == Fcal::default()
    }

    /// The angles the rotors report for a point whose ideal angles are `ideal = [a0, a1]`.
    pub fn distort(&self, ideal: [f64; 2]) -> [f64; 2] {
        self.distort_with_jacobian(ideal).angles
    }

    /// [`Fcal::distort`] and its Jacobian by the ideal angles.
    pub fn distort_with_jacobian(&self, ideal: [f64; 2]) -> Distorted {
        let [a0, a1] = ideal;
        let trig = Trig {
            tan: [a0.tan(), a1.tan()],
            cos: [a0.cos(), a1.cos()],
            sin: [a0.sin(), a1.sin()],
        };
        self.distort_trig(ideal, &trig, self.tilt_tangents())
    }

    /// `tan(tilt)` per rotor.
    fn tilt_tangents(&self) -> [f64; 2] {
        [(self.tilt[0] as f64).tan(), (self.tilt[1] as f64).tan()]
    }

    /// The forward model from the ideal angles and their trigonometry, which the callers get
    /// in different ways (exactly, or from the tangents alone: see [`Fcal::correct`]).
    fn distort_trig(&self, ideal: [f64; 2], trig: &Trig, tilt_tan: [f64; 2]) -> Distorted {
        let [a0, a1] = ideal;
        let f = |v: f32| v as f64;
        let [t0, t1] = tilt_tan;
        // s0 = tan(tilt0)·tan(a1)·cos(a0), v0 = a0 − phase0 − asin(s0).
        let ([tan0, tan1], [cos0, cos1], [sin0, sin1]) = (trig.tan, trig.cos, trig.sin);
        let s0 = t0 * tan1 * cos0;
        let s1 = t1 * tan0 * cos1;
        let d_asin = |s: f64| 1.0 / (1.0 - s * s).max(f64::MIN_POSITIVE).sqrt();
        let (k0, k1) = (d_asin(s0), d_asin(s1));
        let v0 = a0 - f(self.phase[0]) - s0.asin();
        let v1 = a1 - f(self.phase[1]) + s1.asin();
        // ∂s0/∂a0 = −t0·tan(a1)·sin(a0), ∂s0/∂a1 = t0·cos(a0)/cos²(a1); likewise s1.
        let dv0 = [1.0 + k0 * t0 * tan1 * sin0, -k0 * t0 * cos0 / (cos1 * cos1)];
        let dv1 = [k1 * t1 * cos1 / (cos0 * cos0), 1.0 - k1 * t1 * tan0 * sin1];
        let (g0, g1) = (f(self.gibphase[0]) + v0, f(self.gibphase[1]) + v1);
        let (gm0, gm1) = (f(self.gibmag[0]), f(self.gibmag[1]));
        let (c0, c1) = (f(self.curve[0]), f(self.curve[1]));
        let ((sin_g0, cos_g0), (sin_g1, cos_g1)) = (g0.sin_cos(), g1.sin_cos());
        let m0 = v0 + gm0 * sin_g0 + c0 * a1 * a1;
        let m1 = v1 + gm1 * sin_g1 + c1 * a0 * a0;
        let (w0, w1) = (1.0 + gm0 * cos_g0, 1.0 + gm1 * cos_g1);
        Distorted {
            angles: [m0, m1],
            jacobian: [
                [w0 * dv0[0], w0 * dv0[1] + 2.0 * c0 * a1],
                [w1 * dv1[0] + 2.0 * c1 * a0, w1 * dv1[1]],
            ],
        }
    }

    /// One axis of [`Fcal::distort_with_jacobian`] for a point in front of the station seen at
    /// the tangents `[x/z, y/z]` (`z > 0`): the measured angle `m_axis` and `[∂m/∂a0, ∂m/∂a1]`.
    /// A tracker evaluates this per sweep angle, and from the point the tangents are exact:
    /// `cos a = 1/√(1 + tan² a)`, `sin a = tan a · cos a`. So of the trigonometry only the two
    /// arctangents, one tilt tangent, one arcsine and the gibbous term remain (5 calls where
    /// the two-axis form makes 16).
    pub fn distort_axis(&self, tangents: [f64; 2], axis: usize) -> (f64, [f64; 2]) {
        let f = |v: f32| v as f64;
        let [tan0, tan1] = tangents;
        let (a0, a1) = (tan0.atan(), tan1.atan());
        let (cos0, cos1) = (1.0 / (1.0 + tan0 * tan0).sqrt(), 1.0 / (1.0 + tan1 * tan1).sqrt());
        let d_asin = |s: f64| 1.0 / (1.0 - s * s).max(f64::MIN_POSITIVE).sqrt();
        // Axis 1 is axis 0 with the roles of the two angles swapped and the tilt's sign flipped.
        let (i, sign, [ta, tb], [ca, cb], [aa, ab]) = if axis == 0 {
            (0, -1.0, [tan0, tan1], [cos0, cos1], [a0, a1])
        } else {
            (1, 1.0, [tan1, tan0], [cos1, cos0], [a1, a0])
        };
        let t = f(self.tilt[i]).tan();
        let s = t * tb * ca;
        let k = d_asin(s);
        let v = aa - f(self.phase[i]) + sign * s.asin();
        // ∂s/∂aa = −t·tan(ab)·sin(aa), ∂s/∂ab = t·cos(aa)/cos²(ab).
        let dv = [1.0 - sign * k * t * tb * ta * ca, sign * k * t * ca / (cb * cb)];
        let (sin_g, cos_g) = (f(self.gibphase[i]) + v).sin_cos();
        let (gm, c) = (f(self.gibmag[i]), f(self.curve[i]));
        let m = v + gm * sin_g + c * ab * ab;
        let w = 1.0 + gm * cos_g;
        let own = w * dv[0];
        let other = w * dv[1] + 2.0 * c * ab;
        (m, if axis == 0 { [own, other] } else { [other, own] })
    }

    /// The ideal angles whose distortion is `measured` (Newton's method on the forward model,
    /// started from `measured` shifted back by the phases).
    ///
    /// Every decoded angle goes through here, so each step takes the trigonometry from the
    /// angles' tangents (`cos a = 1/√(1 + tan² a)`, `sin a = tan a · cos a`, exact for
    /// `|a| < π/2`, where every angle a base station sweeps lies): 6 calls where the exact
    /// form makes 10, and the tilts' tangents once. Newton converges quadratically, so once a
    /// step is below [`NEWTON_DONE`] the next would be below rounding and is not taken.
    pub fn correct(&self, measured: [f64; 2]) -> [f64; 2] {
        self.corrector().correct(measured)
    }

    /// Where [`Fcal::correct`]'s Newton starts: `measured` shifted back by the phases.
    fn newton_start(&self, measured: [f64; 2]) -> [f64; 2] {
        [
            measured[0] + self.phase[0] as f64,
            measured[1] + self.phase[1] as f64,
        ]
    }

    /// [`Fcal::correct`] with Newton started at `start` (a guess nearer than the phase-shifted
    /// angles saves steps; a stream of one sensor's angles is best served by
    /// [`Corrector::correct_next`]).
    pub fn correct_from(&self, measured: [f64; 2], start: [f64; 2]) -> [f64; 2] {
        self.corrector().correct_from(measured, start)
    }

    /// [`Fcal::correct_from`] for a stream of angles: the tilts' tangents once, not per pair
    /// (two of the eight transcendental calls a pair cost).
    pub fn corrector(&self) -> Corrector {
        Corrector {
            fcal: *self,
            zero: self.is_zero(),
            tilt_tan: self.tilt_tangents(),
        }
    }
}

/// One station's [`Fcal::correct_from`], with what depends on the calibration alone computed
/// once ([`Fcal::corrector`]); the same values bit for bit.
#[derive(Debug, Clone, Copy)]
pub struct Corrector {
    fcal: Fcal,
    zero: bool,
    tilt_tan: [f64; 2],
}

/// What one sensor's last correction leaves for its next ([`Corrector::correct_next`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LastCorrection {
    measured: [f64; 2],
    ideal: [f64; 2],
    /// `∂ideal/∂measured` there: the inverse of the model's Jacobian.
    inverse_jacobian: [[f64; 2]; 2],
}

impl Corrector {
    /// [`Fcal::correct_from`].
    pub fn correct_from(&self, measured: [f64; 2], start: [f64; 2]) -> [f64; 2] {
        self.newton(measured, start).0
    }

    /// [`Fcal::correct`].
    pub fn correct(&self, measured: [f64; 2]) -> [f64; 2] {
        self.correct_from(measured, self.fcal.newton_start(measured))
    }

    /// [`Fcal::correct`] of one sensor's next angle pair, started where the last pair's
    /// correction and its derivative predict it (`ideal + J⁻¹·(measured − last measured)`):
    /// the prediction misses by the model's curvature times the angles' change squared
    /// (~1e-8 rad between sweeps), so one Newton step ends it where a start at the last
    /// correction (off by the correction's change, ~1e-5 rad) needed two.
    pub fn correct_next(
        &self,
        measured: [f64; 2],
        last: Option<&LastCorrection>,
    ) -> ([f64; 2], LastCorrection) {
        let start = last.map_or_else(
            || self.fcal.newton_start(measured),
            |l| {
                let dm = [measured[0] - l.measured[0], measured[1] - l.measured[1]];
                let j = l.inverse_jacobian;
                [
                    l.ideal[0] + j[0][0] * dm[0] + j[0][1] * dm[1],
                    l.ideal[1] + j[1][0] * dm[0] + j[1][1] * dm[1],
                ]
            },
        );
        let (ideal, inverse_jacobian) = self.newton(measured, start);
        (
            ideal,
            LastCorrection {
                measured,
                ideal,
                inverse_jacobian,
            },
        )
    }

    /// Newton's method on the forward model from `start`; the ideal angles and the inverse
    /// Jacobian at the last iterate.
    fn newton(&self, measured: [f64; 2], start: [f64; 2]) -> ([f64; 2], [[f64; 2]; 2]) {
        if self.zero {
            return (measured, [[1.0, 0.0], [0.0, 1.0]]);
        }
        let (fcal, tilt_tan) = (&self.fcal, self.tilt_tan);
        let mut a = start;
        let mut inverse = [[1.0, 0.0], [0.0, 1.0]];
        for _ in 0..30 {
            let d = if a[0].abs() < TANGENT_RANGE && a[1].abs() < TANGENT_RANGE {
                let tan = [a[0].tan(), a[1].tan()];
                let cos = tan.map(|t| 1.0 / (1.0 + t * t).sqrt());
                let trig = Trig {
                    tan,
                    cos,
                    sin: [tan[0] * cos[0], tan[1] * cos[1]],
                };
                fcal.distort_trig(a, &trig, tilt_tan)
            } else {
                fcal.distort_with_jacobian(a)
            };
            let r = [d.angles[0] - measured[0], d.angles[1] - measured[1]];
            let [[j00, j01], [j10, j11]] = d.jacobian;
            let det = j00 * j11 - j01 * j10;
            if det.abs() < 1e-12 || !det.is_finite() {
                break;
            }
            inverse = [[j11 / det, -j01 / det], [-j10 / det, j00 / det]];
            let step = [(j11 * r[0] - j01 * r[1]) / det, (-j10 * r[0] + j00 * r[1]) / det];
            a[0] -= step[0];
            a[1] -= step[1];
            if step[0].abs() < NEWTON_DONE && step[1].abs() < NEWTON_DONE {
                break;
            }
        }
        (a, inverse)
    }
}

/// Newton converges quadratically: after a step `h` the error is below `c·h²`, `c` half the
/// model's curvature over its slope, under 0.05 for LH1 calibrations within ±60° (the tilt's
/// term dominates: `tan(tilt)·tan·sec²`, ~0.1 at 1 rad). So once a step is below this, the
/// error left is under 5e-16 rad, rounding for angles near 1 rad, and no further step is taken.
const NEWTON_DONE: f64 = 1e-7;

/// Angles (rad) below which [`Fcal::correct`] takes cos and sin from the tangent (the sign of
/// the cosine is then known); a station sweeps ±60°.
const TANGENT_RANGE: f64 = 1.5;

/// `tan`, `cos` and `sin` of the two ideal angles.
struct Trig {
    tan: [f64; 2],
    cos: [f64; 2],
    sin: [f64; 2],
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The factory calibration of a real base station (0xF77E21F3, from the libsurvive
    /// recording in `data/real`): the scale the model must hold at.
    fn real() -> Fcal {
        Fcal {
            phase: [0.022842, 0.029099],
            tilt: [-0.009453, -0.007851],
            curve: [0.002314, 0.002054],
            gibphase: [1.810547, -1.176758],
            gibmag: [0.020615, -0.012276],
        }
    }

    #[test]
    fn zero_is_identity() {
        let f = Fcal::default();
        assert!(f.is_zero());
        assert_eq!(f.distort([0.3, -0.2]), [0.3, -0.2]);
        assert_eq!(f.correct([0.3, -0.2]), [0.3, -0.2]);
    }

    #[test]
    fn each_term_with_the_spec_sign() {
        let only = |g: fn(&mut Fcal)| {
            let mut f = Fcal::default();
            g(&mut f);
            f
        };
        let (a0, a1) = (0.3, -0.2);
        let f = |v: f32| v as f64;
        let p = only(|f| f.phase = [0.01, 0.02]);
        assert_eq!(p.distort([a0, a1]), [a0 - f(0.01), a1 - f(0.02)]);
        let t = only(|f| f.tilt = [0.01, 0.02]);
        let m = t.distort([a0, a1]);
        assert!((m[0] - (a0 - (f(0.01).tan() * a1.tan() * a0.cos()).asin())).abs() < 1e-15);
        assert!((m[1] - (a1 + (f(0.02).tan() * a0.tan() * a1.cos()).asin())).abs() < 1e-15);
        let c = only(|f| f.curve = [0.01, 0.02]);
        let m = c.distort([a0, a1]);
        assert!((m[0] - (a0 + f(0.01) * a1 * a1)).abs() < 1e-15);
        assert!((m[1] - (a1 + f(0.02) * a0 * a0)).abs() < 1e-15);
        let g = only(|f| {
            f.gibmag = [0.01, 0.02];
            f.gibphase = [1.0, 2.0];
        });
        let m = g.distort([a0, a1]);
        assert!((m[0] - (a0 + f(0.01) * (f(1.0) + a0).sin())).abs() < 1e-15);
        assert!((m[1] - (a1 + f(0.02) * (f(2.0) + a1).sin())).abs() < 1e-15);
    }

    proptest! {
        /// Started near the answer (a neighbouring sweep's correction), the same to rounding.
        #[test]
        fn correct_from_a_neighbour_is_correct(t in -1.0f64..1.0, p in -1.0f64..1.0, dt in -0.01f64..0.01, dp in -0.01f64..0.01) {
            let f = real();
            let (m0, m) = (f.distort([t + dt, p + dp]), f.distort([t, p]));
            let start = [m[0] + (t + dt - m0[0]), m[1] + (p + dp - m0[1])];
            let back = f.correct_from(m, start);
            prop_assert!((back[0] - t).abs() < 1e-14 && (back[1] - p).abs() < 1e-14, "{back:?}");
        }

        /// Predicted from a neighbouring sweep's correction and its derivative: the same to
        /// rounding, in one Newton step.
        #[test]
        fn correct_next_from_a_neighbour_is_correct(t in -1.0f64..1.0, p in -1.0f64..1.0, dt in -0.01f64..0.01, dp in -0.01f64..0.01) {
            let c = real().corrector();
            let f = real();
            let (_, last) = c.correct_next(f.distort([t + dt, p + dp]), None);
            let (back, _) = c.correct_next(f.distort([t, p]), Some(&last));
            prop_assert!((back[0] - t).abs() < 1e-14 && (back[1] - p).abs() < 1e-14, "{back:?}");
        }

        #[test]
        fn correct_inverts_distort(t in -1.0f64..1.0, p in -1.0f64..1.0) {
            let f = real();
            // To rounding: the tangent-based steps and the early stop lose nothing.
            let back = f.correct(f.distort([t, p]));
            prop_assert!((back[0] - t).abs() < 1e-14 && (back[1] - p).abs() < 1e-14, "{back:?}");
        }

        /// The one-axis form from tangents is the two-axis form, to rounding.
        #[test]
        fn one_axis_from_tangents_is_the_two_axis_form(t in -1.2f64..1.2, p in -1.2f64..1.2) {
            let f = real();
            let d = f.distort_with_jacobian([t, p]);
            for axis in 0..2 {
                let (m, j) = f.distort_axis([t.tan(), p.tan()], axis);
                prop_assert!((m - d.angles[axis]).abs() < 1e-14, "axis {axis}: {m} vs {}", d.angles[axis]);
                for (k, (a, b)) in j.iter().zip(&d.jacobian[axis]).enumerate() {
                    prop_assert!((a - b).abs() < 1e-13, "axis {axis}, ∂/∂a{k}");
                }
            }
        }

        #[test]
        fn jacobian_matches_finite_differences(t in -1.0f64..1.0, p in -1.0f64..1.0) {
            let f = real();
            let d = f.distort_with_jacobian([t, p]);
            let h = 1e-6;
            for j in 0..2 {
                let (mut lo, mut hi) = ([t, p], [t, p]);
                lo[j] -= h;
                hi[j] += h;
                let (a, b) = (f.distort(lo), f.distort(hi));
                for i in 0..2 {
                    let fd = (b[i] - a[i]) / (2.0 * h);
                    prop_assert!((fd - d.jacobian[i][j]).abs() < 1e-8, "∂m{i}/∂a{j}: {fd} vs {}", d.jacobian[i][j]);
                }
            }
        }
    }
}
