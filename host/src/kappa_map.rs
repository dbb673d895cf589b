//! `lighthouse kappa`: the relative condition number κ over a grid of frame positions (the seed
//! paper, Fig. 4). The definition of κ is in `lighthouse_geometry::kappa`.
//!
//! Config (TOML, `shared/spec/cli-and-files.md`): `sensors` (frame B), `rotation` (rows of `R`,
//! frame B → C), and `x`, `y`, `z`: each a fixed number or `{ from, to, steps }`, the grid of
//! frame B's origin in frame C.

use anyhow::{bail, Context, Result};
use lighthouse_geometry::frames::{self, Rotation, B, C};
use lighthouse_geometry::kappa;
use lighthouse_geometry::pose::BToC;
use lighthouse_geometry::so3;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One coordinate of the grid: fixed, or `steps` values from `from` to `to` inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Axis {
    Fixed(f64),
    Range(Range),
}

/// A number is a fixed value, a table a range. Deserialised by hand rather than as an untagged
/// enum so that a mistake inside the table (`steps = "x"`, `form = 0`) is reported at its own
/// key, not as "data did not match any variant".
impl<'de> Deserialize<'de> for Axis {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Axis;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a table { from, to, steps }")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Axis, E> {
                Ok(Axis::Fixed(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Axis, E> {
                Ok(Axis::Fixed(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Axis, E> {
                Ok(Axis::Fixed(v as f64))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> std::result::Result<Axis, A::Error> {
                Range::deserialize(serde::de::value::MapAccessDeserializer::new(map)).map(Axis::Range)
            }
        }
        d.deserialize_any(Visitor)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub from: f64,
    pub to: f64,
    pub steps: usize,
}

impl Axis {
    /// The values of this axis.
    pub fn values(&self) -> Vec<f64> {
        match *self {
            Axis::Fixed(v) => vec![v],
            Axis::Range(Range { from, to, steps }) => {
                if steps <= 1 {
                    vec![from]
                } else {
                    (0..steps)
                        .map(|i| from + (to - from) * i as f64 / (steps - 1) as f64)
                        .collect()
                }
            }
        }
    }

    pub fn varies(&self) -> bool {
        matches!(self, Axis::Range(r) if r.steps > 1)
    }
}

/// The kappa config file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub sensors: Vec<frames::Point<B>>,
    /// The rotation of frame B in frame C (by rows in the file); checked by [`Config::parse`].
    pub rotation: Rotation<B, C>,
    pub x: Axis,
    pub y: Axis,
    pub z: Axis,
}

/// Grids larger than this are refused (a typo in `steps` should not run for an hour).
pub const MAX_POINTS: usize = 1_000_000;

impl Config {
    /// Parses and checks a config; `file` names it in errors, which also name the line and key
    /// path of a TOML mistake (`lighthouse_toml`).
    pub fn parse(text: &str, file: &str) -> Result<Config> {
        let c: Config =
            lighthouse_toml::from_str(text).with_context(|| format!("{file}: not a valid kappa config"))?;
        c.check()
            .with_context(|| format!("{file}: invalid kappa config"))?;
        Ok(c)
    }

    pub fn read(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read kappa config {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    fn check(&self) -> Result<()> {
        if self.sensors.len() < 3 {
            bail!(
                "`sensors` has {} entries; at least 3 are needed",
                self.sensors.len()
            );
        }
        let finite = self.sensors.iter().all(frames::Point::is_finite)
            && self.rotation.matrix().iter().all(|v| v.is_finite());
        if !finite {
            bail!("`sensors` and `rotation` must be finite numbers");
        }
        if !so3::is_rotation(self.rotation.matrix(), 1e-6) {
            bail!("`rotation` is not a rotation matrix (orthonormal rows, determinant +1)");
        }
        let mut n = 1usize;
        for (name, a) in [("x", &self.x), ("y", &self.y), ("z", &self.z)] {
            match a {
                Axis::Fixed(v) if !v.is_finite() => bail!("`{name}` is not finite"),
                Axis::Range(r) if !(r.from.is_finite() && r.to.is_finite()) => {
                    bail!("`{name}` range is not finite")
                }
                Axis::Range(r) if r.steps == 0 => bail!("`{name}.steps` must be at least 1"),
                _ => {}
            }
            n = n.saturating_mul(a.values().len());
        }
        if n > MAX_POINTS {
            bail!("the grid has {n} points; at most {MAX_POINTS} are allowed");
        }
        Ok(())
    }
}

/// κ at one grid point; `None` (JSON `null`) where it is undefined (a sensor behind the
/// lighthouse, or a pose the images do not determine).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point {
    /// Frame B's origin in frame C.
    pub position: frames::Point<C>,
    pub kappa: Option<f64>,
}

/// The map: JSON `{"points": [{"position": [x, y, z], "kappa": k}]}`, x varying slowest.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KappaMap {
    pub points: Vec<Point>,
}

impl KappaMap {
    /// Smallest and largest defined κ.
    pub fn range(&self) -> Option<(f64, f64)> {
        let ks = self.points.iter().filter_map(|p| p.kappa);
        ks.fold(None, |acc, k| {
            Some(acc.map_or((k, k), |(a, b): (f64, f64)| (a.min(k), b.max(k))))
        })
    }

    pub fn undefined(&self) -> usize {
        self.points.iter().filter(|p| p.kappa.is_none()).count()
    }
}

/// κ over the config's grid.
pub fn compute(config: &Config) -> KappaMap {
    let mut points = Vec::new();
    for x in config.x.values() {
        for y in config.y.values() {
            for z in config.z.values() {
                let pose = BToC::new(config.rotation, Vector3::new(x, y, z));
                points.push(Point {
                    position: pose.origin(),
                    kappa: kappa::kappa(&pose, &config.sensors).ok(),
                });
            }
        }
    }
    KappaMap { points }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig4() -> Config {
        Config::read(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/kappa/fig4.toml"))).unwrap()
    }

    /// The paper's Fig. 4 graph A: κ "rates between 1.4 and 1.6" over most of the floor.
    #[test]
    fn fig4_config_reproduces_the_papers_range() {
        let c = fig4();
        let map = compute(&c);
        assert_eq!(map.points.len(), 21 * 21);
        assert_eq!(map.undefined(), 0);
        let ks: Vec<f64> = map.points.iter().filter_map(|p| p.kappa).collect();
        let mut sorted = ks.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let (lo, hi) = map.range().unwrap();
        eprintln!("fig4: kappa min {lo:.4} median {median:.4} max {hi:.4}");
        assert!((1.4..=1.6).contains(&median), "median {median}");
        assert!(lo >= 1.0);
        // The paper: more than 1 m from the lighthouse κ is nearly constant just above 1.5.
        let far: Vec<f64> = map
            .points
            .iter()
            .filter(|p| p.position.coords.norm() > 2.0 && p.position.x().abs() < 0.5)
            .filter_map(|p| p.kappa)
            .collect();
        assert!(far.iter().all(|k| (1.4..1.7).contains(k)), "{far:?}");
    }

    #[test]
    fn config_errors_are_reported() {
        let good = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/kappa/fig4.toml")).unwrap();
        assert!(Config::parse(&good, "f").is_ok());
        let e = Config::parse(&good.replace("steps = 21", "stpes = 21"), "f").unwrap_err();
        assert!(format!("{e:#}").contains("f: not a valid kappa config"), "{e:#}");
        let e = Config::parse(&good.replace("[0, 1, 0]]", "[0, 2, 0]]"), "f").unwrap_err();
        assert!(format!("{e:#}").contains("not a rotation"), "{e:#}");
        let e = Config::parse(&good.replace("steps = 21", "steps = 0"), "f").unwrap_err();
        assert!(format!("{e:#}").contains("steps"), "{e:#}");
        let e = Config::parse(&good.replace("steps = 21", "steps = 100000"), "f").unwrap_err();
        assert!(format!("{e:#}").contains("at most"), "{e:#}");
        assert_eq!(
            Axis::Range(Range {
                from: 0.0,
                to: 1.0,
                steps: 3
            })
            .values(),
            vec![0.0, 0.5, 1.0]
        );
        assert_eq!(Axis::Fixed(2.0).values(), vec![2.0]);
    }

    #[test]
    fn json_has_the_spec_shape() {
        let mut c = fig4();
        c.x = Axis::Fixed(0.0);
        c.z = Axis::Range(Range {
            from: 1.0,
            to: 2.0,
            steps: 2,
        });
        let v = serde_json::to_value(compute(&c)).unwrap();
        assert_eq!(v["points"].as_array().unwrap().len(), 2);
        assert_eq!(v["points"][1]["position"], serde_json::json!([0.0, -1.0, 2.0]));
        assert!(v["points"][0]["kappa"].as_f64().unwrap() > 1.0);
        // Behind the lighthouse κ is undefined: null, not a made-up number.
        c.z = Axis::Fixed(-1.0);
        let v = serde_json::to_value(compute(&c)).unwrap();
        assert!(v["points"][0]["kappa"].is_null());
    }
}
