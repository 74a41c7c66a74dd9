//! Position references `X_d(t)` with analytic first and second derivatives (SPEC §6).
//!
//! All positions are in the world frame W (ENU, m); velocities in m/s, accelerations
//! in m/s²; yaw `ψ_d` in rad.

use crate::math::Vec3;
use crate::{Error, Result};

pub mod spline;

pub use spline::{check_knots, Piecewise};

/// One sample of a reference: position, velocity, acceleration (W) and yaw (defined in
/// [`uamkit_control`], where the controllers take it).
pub use uamkit_control::RefPoint;

tagged_config! {
    /// A reference trajectory, as data (TOML: `[trajectory] type = "..."`).
    ///
    /// Every variant has analytic first and second derivatives. Positions are in the world
    /// frame W (ENU, z up), m; times in s; yaw `ψ_d` in rad (held constant).
    #[derive(Debug, Clone, PartialEq)]
    pub enum TrajectoryConfig {
        /// The paper reference `X_d = (2 sin 0.2t, 2(1 - cos 0.2t), 1.5 - cos 0.1t)`, `ψ_d = 0`.
        Paper,
        /// Hold a fixed position (m, W) and yaw (rad).
        Hover {
            /// Position, m (W).
            #[cfg_attr(feature = "serde", serde(default))]
            position: [f64; 3],
            /// Yaw, rad.
            #[cfg_attr(feature = "serde", serde(default))]
            yaw: f64,
        },
        /// A horizontal circle `X_d = center + radius (cos ωt, sin ωt, 0)`: at
        /// `center + (radius, 0, 0)` at t = 0, counter-clockwise seen from above for `ω > 0`.
        Circle {
            /// Centre, m (W).
            center: [f64; 3],
            /// Radius, m (> 0).
            radius: f64,
            /// Angular rate `ω`, rad/s (sign = direction).
            omega: f64,
            /// Yaw, rad.
            #[cfg_attr(feature = "serde", serde(default))]
            yaw: f64,
        },
        /// A helix: the [`TrajectoryConfig::Circle`] plus a vertical climb,
        /// `X_d = center + (radius cos ωt, radius sin ωt, climb_rate t)`.
        Helix {
            /// Centre at t = 0, m (W).
            center: [f64; 3],
            /// Radius, m (> 0).
            radius: f64,
            /// Angular rate `ω`, rad/s.
            omega: f64,
            /// Vertical rate, m/s (W, + up).
            climb_rate: f64,
            /// Yaw, rad.
            #[cfg_attr(feature = "serde", serde(default))]
            yaw: f64,
        },
        /// A figure eight (the 1:2 Lissajous curve, lemniscate of Gerono) in the horizontal
        /// plane: `X_d = center + (a sin ωt, (a/2) sin 2ωt, 0)`; it passes `center` at t = 0
        /// heading +x, spans `±a` in x and `±a/2` in y, period `2π/ω`.
        FigureEight {
            /// Centre, m (W).
            center: [f64; 3],
            /// Half-width along x, m (> 0).
            a: f64,
            /// Angular rate `ω`, rad/s.
            omega: f64,
            /// Yaw, rad.
            #[cfg_attr(feature = "serde", serde(default))]
            yaw: f64,
        },
        /// Waypoints `points[i]` (m, W) reached at `times[i]` (s), joined by minimum-jerk
        /// quintic segments with zero velocity and acceleration at every waypoint; the first
        /// point is held before `times[0]` and the last one after the last time.
        Waypoints {
            /// Waypoints, m (W); at least 2.
            points: Vec<[f64; 3]>,
            /// Arrival times, s; strictly increasing, one per point.
            times: Vec<f64>,
            /// Yaw, rad.
            #[cfg_attr(feature = "serde", serde(default))]
            yaw: f64,
        },
        /// User samples `pos[i]` (m, W) at `t[i]` (s), interpolated by a natural cubic spline
        /// per axis (C2; zero acceleration at both ends); the end samples are held outside
        /// `[t[0], t[last]]` (velocity and acceleration zero there).
        Samples {
            /// Sample times, s; at least 2, strictly increasing.
            t: Vec<f64>,
            /// Positions, m (W); one per time.
            pos: Vec<[f64; 3]>,
            /// Yaw, rad.
            #[cfg_attr(feature = "serde", serde(default))]
            yaw: f64,
        },
    }
}

impl TrajectoryConfig {
    /// Checks every field; `field` is the dotted prefix used in error messages.
    pub fn validate(&self, field: &str) -> Result<()> {
        crate::checks::note("trajectory");
        let f = |name: &str| format!("{field}.{name}");
        match self {
            TrajectoryConfig::Paper => Ok(()),
            TrajectoryConfig::Hover { position, yaw } => {
                check_finite3(&f("position"), position)?;
                check_finite(&f("yaw"), *yaw)
            }
            TrajectoryConfig::Circle { .. }
            | TrajectoryConfig::Helix { .. }
            | TrajectoryConfig::FigureEight { .. } => {
                let (size, climbs, o) = self.orbit().expect("a periodic curve");
                check_finite3(&f("center"), &o.center.into())?;
                check_length(&f(size), o.size)?;
                check_finite(&f("omega"), o.omega)?;
                if climbs {
                    check_finite(&f("climb_rate"), o.climb_rate)?;
                }
                check_finite(&f("yaw"), o.yaw)
            }
            TrajectoryConfig::Waypoints { points, times, yaw } => {
                if points.len() < 2 {
                    return Err(Error::invalid(
                        f("points"),
                        format!("{} points", points.len()),
                        "at least 2 points",
                    ));
                }
                check_points(&f("points"), points)?;
                check_count(&f("times"), times.len(), points.len(), "point")?;
                check_knots(&f("times"), times)?;
                check_finite(&f("yaw"), *yaw)
            }
            TrajectoryConfig::Samples { t, pos, yaw } => {
                check_knots(&f("t"), t)?;
                check_count(&f("pos"), pos.len(), t.len(), "sample time in `t`")?;
                check_points(&f("pos"), pos)?;
                check_finite(&f("yaw"), *yaw)
            }
        }
    }

    /// Builds the evaluable trajectory (validates first).
    pub fn build(&self) -> Result<Trajectory> {
        self.validate("trajectory")?;
        Ok(self.build_validated())
    }

    /// [`TrajectoryConfig::build`] of a configuration already validated (a run validates
    /// its scenario once).
    pub(crate) fn build_validated(&self) -> Trajectory {
        let flat = |pts: &[[f64; 3]]| pts.iter().flatten().copied().collect::<Vec<f64>>();
        let kind = match self {
            TrajectoryConfig::Paper => Kind::Paper,
            TrajectoryConfig::Hover { position, yaw } => {
                Kind::Fixed(RefPoint::fixed(Vec3::from(*position), *yaw))
            }
            TrajectoryConfig::Circle { .. } | TrajectoryConfig::Helix { .. } => {
                Kind::Circle(self.orbit().expect("a periodic curve").2)
            }
            TrajectoryConfig::FigureEight { .. } => {
                Kind::FigureEight(self.orbit().expect("a periodic curve").2)
            }
            TrajectoryConfig::Waypoints { points, times, yaw } => Kind::Spline {
                curve: Piecewise::min_jerk(times, &flat(points), 3),
                yaw: *yaw,
            },
            TrajectoryConfig::Samples { t, pos, yaw } => Kind::Spline {
                curve: Piecewise::natural_cubic(t, &flat(pos), 3),
                yaw: *yaw,
            },
        };
        Trajectory { kind }
    }

    /// The circle, helix and figure eight as one [`Orbit`] (a circle climbs at 0 m/s),
    /// with the name of their size field and whether they have a climb rate; `None` for
    /// the other trajectories.
    fn orbit(&self) -> Option<(&'static str, bool, Orbit)> {
        let (size_name, center, size, omega, yaw) = match *self {
            TrajectoryConfig::Circle {
                center,
                radius,
                omega,
                yaw,
            }
            | TrajectoryConfig::Helix {
                center,
                radius,
                omega,
                yaw,
                ..
            } => ("radius", center, radius, omega, yaw),
            TrajectoryConfig::FigureEight {
                center,
                a,
                omega,
                yaw,
            } => ("a", center, a, omega, yaw),
            _ => return None,
        };
        let climb_rate = match *self {
            TrajectoryConfig::Helix { climb_rate, .. } => Some(climb_rate),
            _ => None,
        };
        let orbit = Orbit {
            center: Vec3::from(center),
            size,
            omega,
            climb_rate: climb_rate.unwrap_or(0.0),
            yaw,
        };
        Some((size_name, climb_rate.is_some(), orbit))
    }
}

/// A periodic curve about a center: a circle (or helix) of radius `size` or a figure
/// eight of half-width `size`, at the angular rate `omega`.
#[derive(Debug, Clone, Copy)]
struct Orbit {
    /// Center, m (W).
    center: Vec3,
    /// Radius or half-width, m.
    size: f64,
    /// Angular rate, rad/s.
    omega: f64,
    /// Vertical speed, m/s (0 but for a helix).
    climb_rate: f64,
    /// Yaw, rad.
    yaw: f64,
}

impl Orbit {
    /// The circle (helix) at time `t` (s).
    fn circle(&self, t: f64) -> RefPoint {
        let Orbit {
            center,
            size: radius,
            omega,
            climb_rate,
            yaw,
        } = *self;
        let (s, c) = (omega * t).sin_cos();
        let (rw, rw2) = (radius * omega, radius * omega * omega);
        RefPoint {
            pos: center + Vec3::new(radius * c, radius * s, climb_rate * t),
            vel: Vec3::new(-rw * s, rw * c, climb_rate),
            acc: Vec3::new(-rw2 * c, -rw2 * s, 0.0),
            yaw,
        }
    }

    /// The figure eight `(a sin ωt, (a/2) sin 2ωt, 0)` about the center at time `t` (s).
    fn figure_eight(&self, t: f64) -> RefPoint {
        let (a, omega) = (self.size, self.omega);
        let (s1, c1) = (omega * t).sin_cos();
        let (s2, c2) = (2.0 * omega * t).sin_cos();
        let (aw, aw2) = (a * omega, a * omega * omega);
        RefPoint {
            pos: self.center + Vec3::new(a * s1, 0.5 * a * s2, 0.0),
            vel: Vec3::new(aw * c1, aw * c2, 0.0),
            acc: Vec3::new(-aw2 * s1, -2.0 * aw2 * s2, 0.0),
            yaw: self.yaw,
        }
    }
}

/// What [`Trajectory::eval`] evaluates, precomputed by [`TrajectoryConfig::build`].
#[derive(Debug, Clone)]
enum Kind {
    Paper,
    Fixed(RefPoint),
    /// Circle (climb rate 0) or helix.
    Circle(Orbit),
    FigureEight(Orbit),
    /// Waypoints (minimum jerk) or samples (natural cubic spline), 3 channels.
    Spline {
        curve: Piecewise,
        yaw: f64,
    },
}

/// An evaluable reference trajectory, built from a [`TrajectoryConfig`].
#[derive(Debug, Clone)]
pub struct Trajectory {
    kind: Kind,
}

impl Trajectory {
    /// Evaluates the reference at time `t` (s); never allocates.
    pub fn eval(&self, t: f64) -> RefPoint {
        match &self.kind {
            Kind::Paper => paper(t),
            Kind::Fixed(p) => *p,
            Kind::Circle(o) => o.circle(t),
            Kind::FigureEight(o) => o.figure_eight(t),
            Kind::Spline { curve, yaw } => {
                let (mut p, mut v, mut a) = ([0.0; 3], [0.0; 3], [0.0; 3]);
                curve.eval(t, &mut p, &mut v, &mut a);
                RefPoint {
                    pos: Vec3::from(p),
                    vel: Vec3::from(v),
                    acc: Vec3::from(a),
                    yaw: *yaw,
                }
            }
        }
    }
}

/// The paper reference (SPEC §6).
pub fn paper(t: f64) -> RefPoint {
    let (s2, c2) = (0.2 * t).sin_cos();
    let (s1, c1) = (0.1 * t).sin_cos();
    RefPoint {
        pos: Vec3::new(2.0 * s2, 2.0 * (1.0 - c2), 1.5 - c1),
        vel: Vec3::new(0.4 * c2, 0.4 * s2, 0.1 * s1),
        acc: Vec3::new(-0.08 * s2, 0.08 * c2, 0.01 * c1),
        yaw: 0.0,
    }
}

pub(crate) fn check_finite(field: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(field, v, "a finite number"))
    }
}

pub(crate) fn check_finite3(field: &str, v: &[f64; 3]) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        check_finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

/// A finite length > 0 m.
fn check_length(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, v, "a finite length > 0 m"))
    }
}

/// Every coordinate of every point finite (`field[i][j]` names the offender).
fn check_points(field: &str, points: &[[f64; 3]]) -> Result<()> {
    for (i, p) in points.iter().enumerate() {
        check_finite3(&format!("{field}[{i}]"), p)?;
    }
    Ok(())
}

/// `got` entries where `want` (one per `what`) are required.
pub(crate) fn check_count(field: &str, got: usize, want: usize, what: &str) -> Result<()> {
    if got == want {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("{got} entries"),
            format!("{want} entries, one per {what}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of position/velocity match the analytic derivatives.
    pub(crate) fn check_derivatives(tr: &Trajectory, ts: &[f64]) {
        let h = 1e-5;
        for &t in ts {
            let (a, b, c) = (tr.eval(t - h), tr.eval(t), tr.eval(t + h));
            let v = (c.pos - a.pos) / (2.0 * h);
            let acc = (c.vel - a.vel) / (2.0 * h);
            assert!(
                (v - b.vel).norm() < 1e-6,
                "vel at t={t}: fd {v:?} vs {:?}",
                b.vel
            );
            assert!(
                (acc - b.acc).norm() < 1e-6,
                "acc at t={t}: fd {acc:?} vs {:?}",
                b.acc
            );
        }
    }

    #[test]
    fn paper_derivatives() {
        let tr = TrajectoryConfig::Paper.build().unwrap();
        check_derivatives(&tr, &[0.0, 1.3, 10.0, 33.3, 50.0]);
        let p0 = tr.eval(0.0);
        assert!((p0.pos - Vec3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
    }

    /// The error is `Invalid` and names exactly `field` (and the given value, if any).
    fn expect_invalid(r: Result<Trajectory>, field: &str, value: Option<&str>) {
        match r {
            Err(Error::Invalid {
                field: f, value: v, ..
            }) => {
                assert_eq!(f, field);
                if let Some(value) = value {
                    assert_eq!(v, value);
                }
            }
            other => panic!("expected an invalid `{field}`, got {other:?}"),
        }
    }

    #[test]
    fn circle_geometry_and_derivatives() {
        let (r, w) = (1.5, 0.4);
        let tr = TrajectoryConfig::Circle {
            center: [-1.5, 0.5, 2.0],
            radius: r,
            omega: w,
            yaw: 0.3,
        }
        .build()
        .unwrap();
        check_derivatives(&tr, &[0.0, 0.7, 3.9, 12.0, 47.1]);
        let c = Vec3::new(-1.5, 0.5, 2.0);
        let p0 = tr.eval(0.0);
        assert!((p0.pos - (c + Vec3::new(r, 0.0, 0.0))).norm() < 1e-15);
        assert!((p0.vel - Vec3::new(0.0, r * w, 0.0)).norm() < 1e-15);
        assert_eq!(p0.yaw, 0.3);
        for &t in &[1.0, 5.5, 20.0] {
            let p = tr.eval(t);
            let rel = p.pos - c;
            assert!(rel.z.abs() < 1e-15);
            assert!((rel.norm() - r).abs() < 1e-12);
            assert!((p.vel.norm() - r * w).abs() < 1e-12);
            // Centripetal: a = -ω² (X - c).
            assert!((p.acc + w * w * rel).norm() < 1e-12);
        }
        // A quarter period later it is at c + (0, r, 0).
        let q = tr.eval(std::f64::consts::FRAC_PI_2 / w);
        assert!((q.pos - (c + Vec3::new(0.0, r, 0.0))).norm() < 1e-12);
    }

    #[test]
    fn helix_climbs() {
        let tr = TrajectoryConfig::Helix {
            center: [0.0, 0.0, 1.0],
            radius: 2.0,
            omega: -0.5,
            climb_rate: 0.2,
            yaw: 0.0,
        }
        .build()
        .unwrap();
        check_derivatives(&tr, &[0.0, 1.1, 9.0, 30.3]);
        let p = tr.eval(10.0);
        assert!((p.pos.z - 3.0).abs() < 1e-12);
        assert!((p.vel.z - 0.2).abs() < 1e-15);
        assert_eq!(p.acc.z, 0.0);
        // ω < 0: clockwise, so y < 0 shortly after t = 0.
        assert!(tr.eval(0.1).pos.y < 0.0);
        let horiz = Vec3::new(p.pos.x, p.pos.y, 0.0);
        assert!((horiz.norm() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn figure_eight_shape() {
        let (a, w) = (2.0, 0.3);
        let tr = TrajectoryConfig::FigureEight {
            center: [1.0, -1.0, 1.5],
            a,
            omega: w,
            yaw: 0.0,
        }
        .build()
        .unwrap();
        check_derivatives(&tr, &[0.0, 2.2, 7.7, 19.0]);
        let c = Vec3::new(1.0, -1.0, 1.5);
        let period = 2.0 * std::f64::consts::PI / w;
        // Through the centre at t = 0 and half a period, heading +x then -x.
        let p0 = tr.eval(0.0);
        assert!((p0.pos - c).norm() < 1e-15);
        assert!((p0.vel - Vec3::new(a * w, a * w, 0.0)).norm() < 1e-15);
        let ph = tr.eval(period / 2.0);
        assert!((ph.pos - c).norm() < 1e-12);
        assert!((ph.vel - Vec3::new(-a * w, a * w, 0.0)).norm() < 1e-12);
        // Extremes: x = c + a at a quarter period (where y is back on the axis).
        let pq = tr.eval(period / 4.0);
        assert!((pq.pos - (c + Vec3::new(a, 0.0, 0.0))).norm() < 1e-12);
        // y peaks at a/2 at an eighth of a period.
        let pe = tr.eval(period / 8.0);
        assert!((pe.pos.y - c.y - a / 2.0).abs() < 1e-12);
        assert!(pe.vel.y.abs() < 1e-12);
        // Periodic.
        assert!((tr.eval(period + 1.0).pos - tr.eval(1.0).pos).norm() < 1e-12);
    }

    fn waypoints() -> Trajectory {
        TrajectoryConfig::Waypoints {
            points: vec![
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 1.0],
                [1.0, 0.5, 1.0],
                [2.0, -1.0, 1.5],
            ],
            times: vec![1.0, 3.0, 6.0, 10.0],
            yaw: 0.2,
        }
        .build()
        .unwrap()
    }

    #[test]
    fn waypoints_hit_and_stop_at_every_point() {
        let tr = waypoints();
        let pts = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(2.0, -1.0, 1.5),
        ];
        for (p, t) in pts.iter().zip([1.0, 3.0, 6.0, 10.0]) {
            let r = tr.eval(t);
            assert!((r.pos - p).norm() < 1e-12, "t={t}: {:?}", r.pos);
            assert!(r.vel.norm() < 1e-12, "t={t}: {:?}", r.vel);
            assert!(r.acc.norm() < 1e-12, "t={t}: {:?}", r.acc);
            assert_eq!(r.yaw, 0.2);
        }
        // Hold before the first and after the last waypoint.
        assert_eq!(tr.eval(-3.0).pos, pts[0]);
        assert_eq!(tr.eval(0.5).vel, Vec3::zeros());
        assert_eq!(tr.eval(12.0).pos, pts[3]);
        assert_eq!(tr.eval(1e6).acc, Vec3::zeros());
        check_derivatives(&tr, &[1.3, 2.9, 3.2, 4.4, 5.99, 7.0, 9.5]);
    }

    #[test]
    fn waypoints_follow_the_minimum_jerk_profile() {
        // Segment 3 → 6 s from (0,0,1) to (1,0.5,1): p = p0 + Δ (10s³ - 15s⁴ + 6s⁵).
        let tr = waypoints();
        let (p0, d, t_seg) = (Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.5, 0.0), 3.0);
        for &s in &[0.1, 0.25, 0.5, 0.8] {
            let r = tr.eval(3.0 + s * t_seg);
            let b = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            let bd = (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / t_seg;
            let bdd = (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / (t_seg * t_seg);
            assert!((r.pos - (p0 + b * d)).norm() < 1e-12, "s={s}");
            assert!((r.vel - bd * d).norm() < 1e-12, "s={s}");
            assert!((r.acc - bdd * d).norm() < 1e-12, "s={s}");
        }
        // Peak speed 1.875 |Δ|/T at the midpoint.
        let mid = tr.eval(4.5);
        assert!((mid.vel.norm() - 1.875 * d.norm() / t_seg).abs() < 1e-12);
    }

    #[test]
    fn samples_natural_cubic_spline() {
        // y = (0, 1, 0) at t = (0, 1, 2): M1 = -3, S(x) = -x³/2 + 3x/2 on [0, 1].
        let tr = TrajectoryConfig::Samples {
            t: vec![0.0, 1.0, 2.0],
            pos: vec![[0.0, 0.0, 1.0], [1.0, 2.0, 1.0], [0.0, 0.0, 1.0]],
            yaw: 0.0,
        }
        .build()
        .unwrap();
        let r = tr.eval(0.5);
        assert!((r.pos.x - 0.6875).abs() < 1e-15, "{:?}", r.pos);
        assert!((r.pos.y - 1.375).abs() < 1e-15);
        assert!((r.pos.z - 1.0).abs() < 1e-15);
        assert!((r.vel.x - (-0.375 + 1.5)).abs() < 1e-15);
        assert!((r.acc.x - (-1.5)).abs() < 1e-15);
        assert!((tr.eval(0.0).vel.x - 1.5).abs() < 1e-15);
        // Natural ends (zero acceleration) and symmetry about t = 1.
        assert!(tr.eval(0.0).acc.norm() < 1e-15);
        assert!(tr.eval(2.0).acc.norm() < 1e-14);
        assert!((tr.eval(1.5).pos - tr.eval(0.5).pos).norm() < 1e-14);
        assert!((tr.eval(1.0).acc.x + 3.0).abs() < 1e-14);
    }

    #[test]
    fn samples_hit_and_hold() {
        let t = vec![0.0, 0.7, 2.0, 2.5, 4.0, 7.0];
        let pos: Vec<[f64; 3]> = t
            .iter()
            .map(|&x: &f64| [x.sin(), (0.5 * x).cos(), 0.1 * x * x])
            .collect();
        let tr = TrajectoryConfig::Samples {
            t: t.clone(),
            pos: pos.clone(),
            yaw: 0.0,
        }
        .build()
        .unwrap();
        for (ti, p) in t.iter().zip(&pos) {
            assert!((tr.eval(*ti).pos - Vec3::from(*p)).norm() < 1e-12, "t={ti}");
        }
        check_derivatives(&tr, &[0.2, 1.0, 2.2, 3.3, 5.0, 6.9]);
        // C2 at the knots: acceleration continuous across t = 2.
        let (l, r) = (tr.eval(2.0 - 1e-9), tr.eval(2.0 + 1e-9));
        assert!((l.acc - r.acc).norm() < 1e-6);
        assert_eq!(tr.eval(-1.0).pos, Vec3::from(pos[0]));
        assert_eq!(tr.eval(8.0).pos, Vec3::from(pos[5]));
        assert_eq!(tr.eval(8.0).vel, Vec3::zeros());
        assert_eq!(tr.eval(f64::NAN).pos, Vec3::from(pos[0]));
    }

    #[test]
    fn validation_names_the_field() {
        let circle = |radius: f64, omega: f64| TrajectoryConfig::Circle {
            center: [0.0; 3],
            radius,
            omega,
            yaw: 0.0,
        };
        expect_invalid(circle(0.0, 1.0).build(), "trajectory.radius", Some("0"));
        expect_invalid(circle(-1.0, 1.0).build(), "trajectory.radius", Some("-1"));
        expect_invalid(
            circle(f64::NAN, 1.0).build(),
            "trajectory.radius",
            Some("NaN"),
        );
        expect_invalid(
            circle(f64::INFINITY, 1.0).build(),
            "trajectory.radius",
            Some("inf"),
        );
        // The smallest positive radius is a radius.
        assert!(circle(f64::MIN_POSITIVE, 1.0).build().is_ok());
        expect_invalid(
            circle(1.0, f64::INFINITY).build(),
            "trajectory.omega",
            Some("inf"),
        );
        expect_invalid(
            TrajectoryConfig::Helix {
                center: [0.0, f64::NAN, 0.0],
                radius: 1.0,
                omega: 1.0,
                climb_rate: 0.0,
                yaw: 0.0,
            }
            .build(),
            "trajectory.center[1]",
            Some("NaN"),
        );
        expect_invalid(
            TrajectoryConfig::Helix {
                center: [0.0; 3],
                radius: 1.0,
                omega: 1.0,
                climb_rate: f64::NEG_INFINITY,
                yaw: 0.0,
            }
            .build(),
            "trajectory.climb_rate",
            Some("-inf"),
        );
        expect_invalid(
            TrajectoryConfig::FigureEight {
                center: [0.0; 3],
                a: -2.0,
                omega: 1.0,
                yaw: 0.0,
            }
            .build(),
            "trajectory.a",
            Some("-2"),
        );
        let wp = |points: Vec<[f64; 3]>, times: Vec<f64>| TrajectoryConfig::Waypoints {
            points,
            times,
            yaw: 0.0,
        };
        expect_invalid(
            wp(vec![[0.0; 3]], vec![0.0]).build(),
            "trajectory.points",
            Some("1 points"),
        );
        expect_invalid(
            wp(vec![[0.0; 3], [1.0; 3]], vec![0.0, 1.0, 2.0]).build(),
            "trajectory.times",
            Some("3 entries"),
        );
        expect_invalid(
            wp(vec![[0.0; 3], [1.0; 3], [2.0; 3]], vec![0.0, 2.0, 2.0]).build(),
            "trajectory.times[2]",
            Some("2"),
        );
        expect_invalid(
            wp(vec![[0.0; 3], [1.0; 3]], vec![1.0, 0.5]).build(),
            "trajectory.times[1]",
            Some("0.5"),
        );
        expect_invalid(
            wp(vec![[0.0; 3], [1.0, f64::INFINITY, 0.0]], vec![0.0, 1.0]).build(),
            "trajectory.points[1][1]",
            Some("inf"),
        );
        let samples =
            |t: Vec<f64>, pos: Vec<[f64; 3]>| TrajectoryConfig::Samples { t, pos, yaw: 0.0 };
        expect_invalid(
            samples(vec![0.0], vec![[0.0; 3]]).build(),
            "trajectory.t",
            Some("1 samples"),
        );
        expect_invalid(
            samples(vec![0.0, 1.0], vec![[0.0; 3]]).build(),
            "trajectory.pos",
            Some("1 entries"),
        );
        expect_invalid(
            samples(vec![0.0, f64::NAN], vec![[0.0; 3]; 2]).build(),
            "trajectory.t[1]",
            Some("NaN"),
        );
        let e = TrajectoryConfig::Samples {
            t: vec![0.0, 1.0],
            pos: vec![[0.0; 3]; 2],
            yaw: f64::NAN,
        }
        .validate("x.trajectory")
        .unwrap_err();
        assert!(e.to_string().contains("x.trajectory.yaw"), "{e}");
    }

    #[cfg(feature = "scenario")]
    #[test]
    fn new_variants_parse_from_toml() {
        let cfg: TrajectoryConfig = toml::from_str(
            "type = 'waypoints'\npoints = [[0, 0, 0], [1, 2, 3]]\ntimes = [0, 4.5]\n",
        )
        .unwrap();
        assert_eq!(
            cfg,
            TrajectoryConfig::Waypoints {
                points: vec![[0.0; 3], [1.0, 2.0, 3.0]],
                times: vec![0.0, 4.5],
                yaw: 0.0
            }
        );
        let cfg: TrajectoryConfig =
            toml::from_str("type = 'figure-eight'\ncenter = [0, 0, 1]\na = 2\nomega = 0.5\n")
                .unwrap();
        assert!(matches!(cfg, TrajectoryConfig::FigureEight { a, .. } if a == 2.0));
        let err = toml::from_str::<TrajectoryConfig>(
            "type = 'circle'\ncenter = [0, 0, 1]\nradius = 2\nomega = 0.5\nspeed = 1\n",
        )
        .unwrap_err();
        assert!(err.to_string().contains("speed"), "{err}");
    }
}
