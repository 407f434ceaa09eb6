//! A robot's placement error: the model ([`PlacementNoise`]), one draw of it
//! ([`PlacementError`]) and its text form (`8mm,3deg,1deg`).
//!
//! A robot that is told to put a stone at (x, y) turned by ψ puts it at
//! (x + dx, y + dy) turned by ψ + dψ and tilted by θ about a horizontal axis,
//! then lowers it until it touches. The environment draws that error from
//! its own stream ([`crate::env::StackEnv`]), separate from the rocks' and
//! the goal's, and a planner samples its own (the `plan` layer's
//! `LookaheadConfig::noise`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The largest yaw or tilt σ a model may have, rad (45°): past it the
/// "error" is a different placement.
pub const MAX_ANGLE_SIGMA: f64 = std::f64::consts::FRAC_PI_4;

/// A Gaussian model of a robot's placement error: independent zero-mean
/// normal errors of the position along each horizontal axis, of the yaw and
/// of a tilt about a horizontal axis of uniformly random direction.
/// [`PlacementNoise::NONE`] (the default) places exactly, as the thesis does.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlacementNoise {
    /// σ of the position error along x and along y (each), m.
    pub position: f64,
    /// σ of the yaw error, rad.
    pub yaw: f64,
    /// σ of the tilt, rad, about a horizontal axis whose direction is uniform.
    #[serde(default)]
    pub tilt: f64,
}

/// Why a placement-error model was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoiseError {
    /// A σ that is NaN, infinite or negative.
    #[error("the placement error's {what} σ must be finite and ≥ 0, got {value}")]
    NotFinite {
        /// Which σ: "position", "yaw" or "tilt".
        what: &'static str,
        /// The value given (m or rad).
        value: f64,
    },
    /// A position σ over a tenth of the site's shorter side.
    #[error(
        "the placement error's position σ is {value} m, more than a tenth of the site \
         ({limit} m)"
    )]
    PositionTooLarge {
        /// The σ given, m.
        value: f64,
        /// A tenth of the site's shorter side, m.
        limit: f64,
    },
    /// A yaw or tilt σ over 45°.
    #[error(
        "the placement error's {what} σ is {value} rad ({:.1}°), more than 45°",
        value.to_degrees()
    )]
    AngleTooLarge {
        /// "yaw" or "tilt".
        what: &'static str,
        /// The σ given, rad.
        value: f64,
    },
    /// Text that is not `POSITION,YAW[,TILT]` with known units.
    #[error(
        "a placement error is POSITION,YAW[,TILT] (e.g. 8mm,3deg or 0.008,0.052,0.017: \
         m/cm/mm and rad/deg, plain numbers are metres and radians), got {0:?}"
    )]
    Syntax(String),
}

impl PlacementNoise {
    /// No error: every placement exactly where it is asked for.
    pub const NONE: PlacementNoise = PlacementNoise {
        position: 0.0,
        yaw: 0.0,
        tilt: 0.0,
    };

    /// True when every σ is 0: placing is exact and draws nothing.
    pub fn is_none(&self) -> bool {
        self.position == 0.0 && self.yaw == 0.0 && self.tilt == 0.0
    }

    /// Checks the model for a site `shorter_side` m across at its narrowest:
    /// every σ finite and ≥ 0, the position's at most a tenth of the site,
    /// the angles' at most 45°.
    pub fn validate(&self, shorter_side: f64) -> Result<(), NoiseError> {
        for (what, value) in [
            ("position", self.position),
            ("yaw", self.yaw),
            ("tilt", self.tilt),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(NoiseError::NotFinite { what, value });
            }
        }
        let limit = shorter_side / 10.0;
        if self.position > limit {
            return Err(NoiseError::PositionTooLarge {
                value: self.position,
                limit,
            });
        }
        for (what, value) in [("yaw", self.yaw), ("tilt", self.tilt)] {
            if value > MAX_ANGLE_SIGMA {
                return Err(NoiseError::AngleTooLarge { what, value });
            }
        }
        Ok(())
    }

    /// Reads `POSITION,YAW[,TILT]`: a length (`8mm`, `0.8cm`, `0.008m` or a
    /// plain number of metres) and one or two angles (`3deg` or a plain
    /// number of radians). The values are not checked against a site
    /// ([`PlacementNoise::validate`]), only that they are numbers.
    pub fn parse(text: &str) -> Result<PlacementNoise, NoiseError> {
        let bad = || NoiseError::Syntax(text.to_string());
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        if !(2..=3).contains(&parts.len()) {
            return Err(bad());
        }
        let number = |s: &str, units: &[(&str, f64)]| -> Result<f64, NoiseError> {
            let (digits, scale) = units
                .iter()
                .find_map(|(u, k)| s.strip_suffix(u).map(|d| (d, *k)))
                .unwrap_or((s, 1.0));
            digits
                .trim()
                .parse::<f64>()
                .map(|v| v * scale)
                .map_err(|_| bad())
        };
        // Longer suffixes first, so that "mm" is not read as "m".
        let lengths = [("mm", 1e-3), ("cm", 1e-2), ("m", 1.0)];
        let angles = [
            ("deg", std::f64::consts::PI / 180.0),
            ("°", std::f64::consts::PI / 180.0),
            ("rad", 1.0),
        ];
        Ok(PlacementNoise {
            position: number(parts[0], &lengths)?,
            yaw: number(parts[1], &angles)?,
            tilt: match parts.get(2) {
                Some(p) => number(p, &angles)?,
                None => 0.0,
            },
        })
    }

    /// One draw of the error. Every draw takes the same five numbers from
    /// `rng` whatever the σ are (four standard normals, then the tilt
    /// axis's direction), so that models of different sizes meet the same
    /// stream: a draw of a larger model is the same error scaled.
    pub fn draw(&self, rng: &mut impl Rng) -> PlacementError {
        let mut normal = || -> f64 { StandardNormal.sample(rng) };
        let (a, b, c, d) = (normal(), normal(), normal(), normal());
        let axis = rng.random_range(0.0..std::f64::consts::TAU);
        PlacementError {
            dx: self.position * a,
            dy: self.position * b,
            dyaw: self.yaw * c,
            tilt: self.tilt * d,
            tilt_axis: axis,
        }
    }
}

impl std::fmt::Display for PlacementNoise {
    /// The text form [`PlacementNoise::parse`] reads: `8mm,3deg,1deg`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}mm,{}deg,{}deg",
            round6(self.position * 1e3),
            round6(self.yaw.to_degrees()),
            round6(self.tilt.to_degrees())
        )
    }
}

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// One placement's error: how far the executed place is from the commanded
/// one. Positive angles are counter-clockwise (the yaw seen from above, the
/// tilt about its axis).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlacementError {
    /// Position error along x, m.
    pub dx: f64,
    /// Position error along y, m.
    pub dy: f64,
    /// Yaw error, rad.
    pub dyaw: f64,
    /// Tilt, rad, about the horizontal axis at `tilt_axis`.
    pub tilt: f64,
    /// The tilt axis's direction in the horizontal plane, rad from +x.
    pub tilt_axis: f64,
}

impl PlacementError {
    /// True when the error is finite.
    pub fn is_finite(&self) -> bool {
        [self.dx, self.dy, self.dyaw, self.tilt, self.tilt_axis]
            .iter()
            .all(|v| v.is_finite())
    }

    /// The rotation the error adds to a rock placed at `yaw` (rad): the tilt
    /// about its axis after the turn by yaw + dyaw, as a unit quaternion.
    pub fn orientation(&self, yaw: f64) -> nalgebra::UnitQuaternion<f64> {
        use nalgebra::{UnitQuaternion, Vector3};
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw + self.dyaw);
        let (s, c) = self.tilt_axis.sin_cos();
        let axis = nalgebra::Unit::new_normalize(Vector3::new(c, s, 0.0));
        UnitQuaternion::from_axis_angle(&axis, self.tilt) * turn
    }
}

/// The placing pose of `rock` commanded at action pixel (i, j) and `yaw` on
/// `site` over the overhead map `overhead`, executed with `e`, and the
/// error executed: the rock turned by yaw + dyaw and tilted about its
/// centre of mass, its centre moved by (dx, dy) (kept on the action grid's
/// extent, which clamps the executed error), lowered onto the scene by the
/// placing formula on the exact heights there. The move is split into whole
/// pixels, which pick the overhead window, and a sub-pixel rest, which
/// shifts the mesh inside its object map. `None` when the object map
/// covers nothing.
pub(crate) fn executed_placement(
    site: &crate::env::Site,
    overhead: &[f64],
    rock: &crate::rock::Rock,
    (i, j): (usize, usize),
    yaw: f64,
    e: PlacementError,
) -> Option<(crate::bullet::Pose, PlacementError)> {
    let p = site.pixel;
    let half = site.object_pixels as f64 * p / 2.0;
    let split = |k: usize, d: f64, cells: usize| {
        let centre = k as f64 * p + half;
        let moved = centre + d;
        let at = moved.clamp(half, (cells - 1) as f64 * p + half);
        let cell = ((at - half) / p).round().clamp(0.0, (cells - 1) as f64) as usize;
        let executed = if at == moved { d } else { at - centre };
        (cell, at - (cell as f64 * p + half), executed)
    };
    let (ci, rx, dx) = split(i, e.dx, site.action_rows());
    let (cj, ry, dy) = split(j, e.dy, site.action_cols());
    let q = e.orientation(yaw);
    let r = q.to_rotation_matrix();
    let com = nalgebra::Vector3::from(rock.com);
    let shape = rock.shape();
    let mesh = crate::rock::TriMesh {
        vertices: shape
            .vertices
            .iter()
            .map(|v| {
                let w = com + r * (nalgebra::Vector3::from(*v) - com);
                [w.x + rx, w.y + ry, w.z]
            })
            .collect(),
        triangles: shape.triangles.clone(),
    };
    let [x, y, z] = site.placing_position(overhead, &site.object_map(&mesh), ci, cj)?;
    let q = q.quaternion();
    let pose = crate::bullet::Pose {
        position: [x + rx, y + ry, z],
        orientation_xyzw: [q.i, q.j, q.k, q.w],
    };
    Some((pose, PlacementError { dx, dy, ..e }))
}

/// How a step's placement is executed.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Execution {
    /// With a draw of [`crate::env::EnvConfig::placement_noise`] (exact when it is none).
    Configured,
    /// Exactly as commanded.
    Exact,
    /// With this error.
    Given(PlacementError),
}

/// The placement error's stream for an episode seeded `seed`: ChaCha's
/// stream 1 of that seed (the rocks and the goal draw from stream 0).
pub(crate) fn noise_stream(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn text_forms_read_in_si_units() {
        let n = PlacementNoise::parse("8mm,3deg").unwrap();
        assert!((n.position - 0.008).abs() < 1e-15);
        assert!((n.yaw - 3f64.to_radians()).abs() < 1e-15);
        assert_eq!(n.tilt, 0.0);
        let n = PlacementNoise::parse("0.008, 0.052, 0.017").unwrap();
        assert_eq!((n.position, n.yaw, n.tilt), (0.008, 0.052, 0.017));
        let n = PlacementNoise::parse("1.5cm,0.1rad,2deg").unwrap();
        assert!((n.position - 0.015).abs() < 1e-15);
        assert_eq!(n.yaw, 0.1);
        assert!((n.tilt - 2f64.to_radians()).abs() < 1e-15);
        let back = PlacementNoise::parse(&n.to_string()).unwrap();
        assert!((back.position - n.position).abs() < 1e-12);
        assert!((back.tilt - n.tilt).abs() < 1e-12);
        for bad in ["", "8mm", "8mm,3deg,1deg,1deg", "eight,3deg", "8mm,3grad"] {
            assert!(
                matches!(PlacementNoise::parse(bad), Err(NoiseError::Syntax(_))),
                "{bad}"
            );
        }
    }

    #[test]
    fn models_are_checked_and_name_the_value() {
        let ok = PlacementNoise {
            position: 0.05,
            yaw: MAX_ANGLE_SIGMA,
            tilt: 0.0,
        };
        assert_eq!(ok.validate(0.5), Ok(()));
        let with = |position, yaw, tilt| PlacementNoise {
            position,
            yaw,
            tilt,
        };
        let e = with(f64::NAN, 0.0, 0.0).validate(0.5).unwrap_err();
        assert!(matches!(
            e,
            NoiseError::NotFinite {
                what: "position",
                ..
            }
        ));
        let e = with(0.0, -0.1, 0.0).validate(0.5).unwrap_err();
        assert!(e.to_string().contains("yaw σ") && e.to_string().contains("-0.1"));
        let e = with(0.051, 0.0, 0.0).validate(0.5).unwrap_err();
        assert!(e.to_string().contains("0.051") && e.to_string().contains("0.05 m"));
        let e = with(0.0, 0.0, 0.8).validate(0.5).unwrap_err();
        assert!(matches!(e, NoiseError::AngleTooLarge { what: "tilt", .. }));
        assert!(e.to_string().contains("45.8°"), "{e}");
    }

    #[test]
    fn a_draw_scales_with_the_model_on_one_stream() {
        let small = PlacementNoise::parse("4mm,2deg,1deg").unwrap();
        let large = PlacementNoise::parse("8mm,4deg,2deg").unwrap();
        let mut a = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut b = a.clone();
        for _ in 0..10 {
            let (x, y) = (small.draw(&mut a), large.draw(&mut b));
            assert!((2.0 * x.dx - y.dx).abs() < 1e-15);
            assert!((2.0 * x.dyaw - y.dyaw).abs() < 1e-15);
            assert!((2.0 * x.tilt - y.tilt).abs() < 1e-15);
            assert_eq!(x.tilt_axis, y.tilt_axis);
        }
        let none = PlacementNoise::NONE.draw(&mut a);
        assert_eq!(
            (none.dx, none.dy, none.dyaw, none.tilt),
            (0.0, 0.0, 0.0, 0.0)
        );
    }
}
