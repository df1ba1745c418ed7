//! Analytic inverse kinematics of a leg: sole pose in B → six joint angles.
//!
//! With the three hip axes through one point and the two ankle axes through
//! one point the leg decouples (Pieper): the hip centre seen from the ankle
//! in the foot frame, `d = R_footᵀ (p_hip - p_ankle)`, fixes the knee by its
//! length, `|d|² = l₁² + l₂² + 2 l₁ l₂ cos q_knee`, and the ankle roll and
//! pitch by its direction; the hip's yaw-roll-pitch rotation
//! `Rz(q₁) Rx(q₂) Ry(q₃) = R_foot Rx(-q₆) Ry(-(q₄ + q₅))` then follows. Within
//! the joint limits the solution is unique (knee ≥ 0, |rolls| < π/2).
//!
//! Hip axes that do not meet (small offsets, as on many robots) make the
//! closed form that of a nearby leg; Newton's method on FK then refines it
//! to [`REFINED_EXACT`].

use nalgebra::{Isometry3, Matrix6, Rotation3, Vector3, Vector6};

use super::description::{Leg, Robot};
use super::Side;
use crate::angle::wrap;
use capstep_interfaces::messages::{LegJoints, Legs};

/// Tolerance on joint limits, rad: an angle this far outside is accepted as is.
pub const LIMIT_TOL: f64 = 1e-9;

/// Why a leg's IK has no solution.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IkError {
    #[error("{side:?} leg IK: the sole pose is not finite")]
    NonFinite { side: Side },
    #[error("{side:?} leg IK: the sole pose is unreachable: {cause}")]
    Unreachable { side: Side, cause: Unreachable },
}

/// What makes a sole pose unreachable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unreachable {
    /// The ankle is farther from the hip than the leg reaches (m).
    TooFar { distance: f64, max: f64 },
    /// The ankle is closer to the hip than the knee limit allows (m).
    TooClose { distance: f64, min: f64 },
    /// The refinement for offset hip axes did not converge (residual, m
    /// and rad).
    NotConverged { residual: f64 },
    /// A joint would have to leave its limits (rad).
    JointLimit {
        joint: &'static str,
        angle: f64,
        lower: f64,
        upper: f64,
    },
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unreachable::TooFar { distance, max } => {
                write!(f, "hip-ankle distance {distance:.4} m > reach {max:.4} m")
            }
            Unreachable::TooClose { distance, min } => {
                write!(f, "hip-ankle distance {distance:.4} m < minimum {min:.4} m")
            }
            Unreachable::NotConverged { residual } => {
                write!(
                    f,
                    "the offset-hip refinement left a residual of {residual:.2e}"
                )
            }
            Unreachable::JointLimit {
                joint,
                angle,
                lower,
                upper,
            } => write!(
                f,
                "{joint} = {angle:.4} rad outside [{lower:.4}, {upper:.4}]"
            ),
        }
    }
}

/// A clamped IK solution: within the joint limits, exact unless `clamped`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClampedIk {
    pub q: LegJoints,
    /// True when the pose was unreachable and `q` is the nearest solution
    /// found by clamping the hip-ankle distance and each angle to its limits.
    pub clamped: bool,
}

struct Solver<'a> {
    leg: &'a Leg,
    clamp: bool,
    clamped: bool,
}

impl Solver<'_> {
    /// Checks (or clamps) angle `q` of joint `i`.
    fn limit(&mut self, i: usize, q: f64) -> Result<f64, Unreachable> {
        let l = self.leg.joints[i].limit;
        if l.contains(q, LIMIT_TOL) {
            return Ok(q);
        }
        if self.clamp {
            self.clamped = true;
            return Ok(l.clamp(q));
        }
        Err(Unreachable::JointLimit {
            joint: LegJoints::NAMES[i],
            angle: q,
            lower: l.lower,
            upper: l.upper,
        })
    }

    /// Hip-ankle distance for a knee angle, m.
    fn reach(&self, knee: f64) -> f64 {
        let (l1, l2) = (self.leg.thigh, self.leg.shank);
        (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * knee.cos())
            .max(0.0)
            .sqrt()
    }

    fn solve(&mut self, sole: &Isometry3<f64>) -> Result<LegJoints, Unreachable> {
        let leg = self.leg;
        let (l1, l2) = (leg.thigh, leg.shank);
        let r = sole.rotation.to_rotation_matrix();
        let ankle = sole.translation.vector - r * leg.sole;
        let mut d = r.inverse() * (leg.hip - ankle);
        let n = d.norm();
        let knee_lim = leg.joints[3].limit;
        let cos_knee = (n * n - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if cos_knee > 1.0 + 1e-12 && !self.clamp {
            return Err(Unreachable::TooFar {
                distance: n,
                max: self.reach(knee_lim.lower),
            });
        }
        let raw_knee = cos_knee.clamp(-1.0, 1.0).acos();
        let q4 = match self.limit(3, raw_knee) {
            Ok(q) => q,
            Err(_) if raw_knee < knee_lim.lower => {
                return Err(Unreachable::TooFar {
                    distance: n,
                    max: self.reach(knee_lim.lower),
                })
            }
            Err(_) => {
                return Err(Unreachable::TooClose {
                    distance: n,
                    min: self.reach(knee_lim.upper),
                })
            }
        };
        if self.clamp && (cos_knee > 1.0 + 1e-12 || q4 != raw_knee) {
            // Move the ankle along the hip-ankle line to the clamped reach.
            self.clamped = true;
            let dir = if n > 1e-12 { d / n } else { Vector3::z() };
            d = dir * self.reach(q4);
        }
        // Hip centre relative to the ankle in the frame after ankle roll and
        // pitch: v = Ry(-q₄)(0, 0, l₁) + (0, 0, l₂).
        let (s4, c4) = q4.sin_cos();
        let v = Vector3::new(-l1 * s4, 0.0, l1 * c4 + l2);
        // d = Rx(-q₆) Ry(-q₅) v: q₆ = atan(d_y / d_z), the branch with
        // |q₆| < π/2 (the hip may lie above or below the ankle's pitch axis).
        let roll = if d.z >= 0.0 {
            d.y.atan2(d.z)
        } else {
            (-d.y).atan2(-d.z)
        };
        let q6 = self.limit(5, roll)?;
        let dp = Rotation3::from_axis_angle(&Vector3::x_axis(), q6) * d;
        let q5 = self.limit(4, wrap(v.x.atan2(v.z) - dp.x.atan2(dp.z)))?;
        // Hip rotation Rz(q₁) Rx(q₂) Ry(q₃).
        let h = r
            * Rotation3::from_axis_angle(&Vector3::x_axis(), -q6)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), -(q4 + q5));
        let m = h.matrix();
        let q2 = self.limit(1, m[(2, 1)].clamp(-1.0, 1.0).asin())?;
        let q3 = self.limit(2, (-m[(2, 0)]).atan2(m[(2, 2)]))?;
        let q1 = self.limit(0, (-m[(0, 1)]).atan2(m[(1, 1)]))?;
        Ok(LegJoints::from_array([q1, q2, q3, q4, q5, q6]))
    }
}

/// Newton steps of the offset-hip refinement, at most.
const REFINE_STEPS: usize = 20;
/// Pose error at which the refinement stops, m and rad.
const REFINE_TOL: f64 = 1e-12;
/// Largest pose error of a refined solution, m and rad.
pub const REFINED_EXACT: f64 = 1e-9;

impl Robot {
    /// Newton's method on the leg's FK from `q0` (the closed form for hip
    /// axes taken to meet at the hip pitch joint), for hip axes that do not
    /// meet: the geometric Jacobian of the sole, column i = (aᵢ × (p − oᵢ), aᵢ).
    fn refine(
        &self,
        side: Side,
        sole: &Isometry3<f64>,
        q0: &LegJoints,
    ) -> Result<LegJoints, Unreachable> {
        let leg = self.leg(side);
        let mut q = q0.to_array();
        let mut residual = f64::INFINITY;
        for _ in 0..=REFINE_STEPS {
            let fk = self.leg_fk(side, &LegJoints::from_array(q));
            let p = fk.sole.translation.vector;
            let ep = sole.translation.vector - p;
            let er = (sole.rotation * fk.sole.rotation.inverse()).scaled_axis();
            let e = Vector6::new(ep.x, ep.y, ep.z, er.x, er.y, er.z);
            residual = e.amax();
            if residual < REFINE_TOL {
                break;
            }
            let mut jac = Matrix6::zeros();
            for (i, frame) in fk.links.iter().enumerate() {
                let a = frame.rotation * leg.joints[i].axis.into_inner();
                let v = a.cross(&(p - frame.translation.vector));
                jac.set_column(i, &Vector6::new(v.x, v.y, v.z, a.x, a.y, a.z));
            }
            let Some(dq) = jac.lu().solve(&e) else { break };
            for (qi, d) in q.iter_mut().zip(dq.iter()) {
                *qi = wrap(*qi + d);
            }
        }
        if residual > REFINED_EXACT {
            return Err(Unreachable::NotConverged { residual });
        }
        for (i, (a, j)) in q.iter().zip(leg.joints.iter()).enumerate() {
            if !j.limit.contains(*a, LIMIT_TOL) {
                return Err(Unreachable::JointLimit {
                    joint: LegJoints::NAMES[i],
                    angle: *a,
                    lower: j.limit.lower,
                    upper: j.limit.upper,
                });
            }
        }
        Ok(LegJoints::from_array(q))
    }
}

fn finite(p: &Isometry3<f64>) -> bool {
    p.translation.vector.iter().all(|v| v.is_finite())
        && p.rotation.coords.iter().all(|v| v.is_finite())
}

impl Robot {
    /// Joint angles that put the sole frame of `side` at `sole` (in B).
    /// Exact, within the joint limits (± [`LIMIT_TOL`]), or an error.
    pub fn leg_ik(&self, side: Side, sole: &Isometry3<f64>) -> Result<LegJoints, IkError> {
        if !finite(sole) {
            return Err(IkError::NonFinite { side });
        }
        let mut s = Solver {
            leg: self.leg(side),
            clamp: false,
            clamped: false,
        };
        let exact = s.solve(sole);
        if s.leg.spherical_hip {
            return exact.map_err(|cause| IkError::Unreachable { side, cause });
        }
        // Offset hips: refine the closed form of the nearby leg, which may
        // leave the limits where the true solution does not.
        let seed = match exact {
            Ok(q) => Ok(q),
            Err(cause @ Unreachable::JointLimit { .. }) => {
                s.clamp = true;
                s.solve(sole).map_err(|_| cause)
            }
            Err(cause) => Err(cause),
        };
        seed.and_then(|q| self.refine(side, sole, &q))
            .map_err(|cause| IkError::Unreachable { side, cause })
    }

    /// Like [`Robot::leg_ik`], but an unreachable pose gives the nearest
    /// solution within the limits, flagged `clamped`. Fails only on a
    /// non-finite pose.
    pub fn leg_ik_clamped(&self, side: Side, sole: &Isometry3<f64>) -> Result<ClampedIk, IkError> {
        if !finite(sole) {
            return Err(IkError::NonFinite { side });
        }
        let mut s = Solver {
            leg: self.leg(side),
            clamp: true,
            clamped: false,
        };
        match s.solve(sole) {
            Ok(q) if s.leg.spherical_hip || s.clamped => Ok(ClampedIk {
                q,
                clamped: s.clamped,
            }),
            // Offset hips: the refined solution, else the closed form's.
            Ok(q) => Ok(match self.refine(side, sole, &q) {
                Ok(q) => ClampedIk { q, clamped: false },
                Err(_) => ClampedIk { q, clamped: true },
            }),
            Err(cause) => Err(IkError::Unreachable { side, cause }),
        }
    }

    /// IK of both legs, sole poses in B.
    pub fn ik(&self, left: &Isometry3<f64>, right: &Isometry3<f64>) -> Result<Legs, IkError> {
        Ok(Legs {
            left: self.leg_ik(Side::Left, left)?,
            right: self.leg_ik(Side::Right, right)?,
        })
    }

    /// Clamped IK of both legs; the flag is true if either leg was clamped.
    pub fn ik_clamped(
        &self,
        left: &Isometry3<f64>,
        right: &Isometry3<f64>,
    ) -> Result<(Legs, bool), IkError> {
        let l = self.leg_ik_clamped(Side::Left, left)?;
        let r = self.leg_ik_clamped(Side::Right, right)?;
        Ok((
            Legs {
                left: l.q,
                right: r.q,
            },
            l.clamped || r.clamped,
        ))
    }
}
