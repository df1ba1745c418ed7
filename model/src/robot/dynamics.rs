//! Inverse dynamics in single support: the joint torques that move the robot
//! along a commanded motion while it stands on one sole, from the masses and
//! inertias of the robot description (Newton–Euler).
//!
//! The support sole is fixed in the frame S (z up, gravity along −z). Each
//! link's acceleration comes from three consecutive commanded poses, so the
//! torques are those of the motion the joint targets describe. The torque of
//! a joint is the moment, about its axis, of the wrench that the joint
//! transmits to the side of the tree away from the support sole: the child
//! links for the swing leg, the parent side (trunk, swing leg and the support
//! leg above the joint) for the support leg.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

use super::description::{LinkInfo, Robot};
use super::fk::Fk;
use super::Side;
use capstep_interfaces::messages::{LegJoints, Legs};

/// Links of the tree: the trunk, then the left and the right leg's six.
const LINKS: usize = 13;

/// Index of a leg link in the tree order.
fn link_index(side: Side, i: usize) -> usize {
    1 + 6 * side.index() + i
}

/// Every link's pose (link frame in S) for joint angles `q`, with the sole of
/// `support` at the origin of S.
fn poses_in_sole(robot: &Robot, q: &Legs, support: Side) -> [Isometry3<f64>; LINKS] {
    let fk: Fk = robot.fk(q);
    let to_sole = fk.sole(support).inverse();
    let mut out = [to_sole; LINKS];
    for side in Side::BOTH {
        for (i, pose) in fk.leg(side).links.iter().enumerate() {
            out[link_index(side, i)] = to_sole * pose;
        }
    }
    out
}

/// The mass properties of every link, in the tree order.
fn link_infos(robot: &Robot) -> [&LinkInfo; LINKS] {
    let mut out = [robot.trunk(); LINKS];
    for side in Side::BOTH {
        for (i, l) in robot.leg(side).links.iter().enumerate() {
            out[link_index(side, i)] = l;
        }
    }
    out
}

/// Origin and unit axis, in S, of joint `j` of the leg on `side`, from the
/// link poses of [`poses_in_sole`] (a joint's frame is its child link's).
fn joint_axis(
    robot: &Robot,
    poses: &[Isometry3<f64>; LINKS],
    side: Side,
    j: usize,
) -> (Vector3<f64>, Vector3<f64>) {
    let frame = &poses[link_index(side, j)];
    let axis = frame.rotation * robot.leg(side).joints[j].axis.into_inner();
    (frame.translation.vector, axis)
}

/// Angular velocity that turns `a` into `b` in `dt`, in the frame both are
/// expressed in, rad/s.
fn angular_velocity(a: &Isometry3<f64>, b: &Isometry3<f64>, dt: f64) -> Vector3<f64> {
    (b.rotation * a.rotation.inverse()).scaled_axis() / dt
}

/// Joint torques (N·m, the servo's sign: acting on the child link about the
/// joint axis) that move the robot through the joint angles `q` = [q(t − dt),
/// q(t), q(t + dt)] while it stands on the sole of `support`, under gravity
/// `g` (m/s², along −z of S). The accelerations are central differences at t.
pub fn single_support_torques(
    robot: &Robot,
    q: [&Legs; 3],
    dt: f64,
    support: Side,
    g: f64,
) -> Legs {
    let poses = q.map(|qi| poses_in_sole(robot, qi, support));
    let infos = link_infos(robot);
    // Force (about the CoM) and moment each link needs, in S.
    let mut force = [Vector3::zeros(); LINKS];
    let mut moment = [Vector3::zeros(); LINKS];
    let mut com = [Vector3::zeros(); LINKS];
    let gravity = Vector3::new(0.0, 0.0, -g);
    for l in 0..LINKS {
        let info = infos[l];
        let p = poses.map(|ps| ps[l].transform_point(&Point3::from(info.com)).coords);
        let a = (p[0] - 2.0 * p[1] + p[2]) / (dt * dt);
        let w0 = angular_velocity(&poses[0][l], &poses[1][l], dt);
        let w1 = angular_velocity(&poses[1][l], &poses[2][l], dt);
        let alpha = (w1 - w0) / dt;
        let w = 0.5 * (w0 + w1);
        let r = poses[1][l].rotation.to_rotation_matrix();
        let inertia: Matrix3<f64> = r.matrix() * info.inertia * r.matrix().transpose();
        force[l] = info.mass * (a - gravity);
        moment[l] = inertia * alpha + w.cross(&(inertia * w));
        com[l] = p[1];
    }
    // The wrench a set of links needs, as a moment about `o`.
    let moment_about = |o: Vector3<f64>, set: &dyn Fn(usize) -> bool| -> Vector3<f64> {
        (0..LINKS)
            .filter(|&l| set(l))
            .map(|l| moment[l] + (com[l] - o).cross(&force[l]))
            .sum()
    };
    let mut tau = Legs::default();
    for side in Side::BOTH {
        let mut t = [0.0; 6];
        for (j, tj) in t.iter_mut().enumerate() {
            let (o, axis) = joint_axis(robot, &poses[1], side, j);
            // Links j..5 of this leg are the joint's child side.
            let child = |l: usize| (link_index(side, j)..=link_index(side, 5)).contains(&l);
            *tj = if side == support {
                // The joint holds up everything but its child side, and acts
                // on it with the reaction: minus its torque on the child.
                -axis.dot(&moment_about(o, &|l| !child(l)))
            } else {
                axis.dot(&moment_about(o, &child))
            };
        }
        *side.of_mut(&mut tau) = LegJoints::from_array(t);
    }
    tau
}

/// `tau` with the support ankle's pitch and roll torques limited to what the
/// sole can transmit: the moment, about each ankle axis, of the robot's weight
/// N = m g standing on a point of the sole rectangle (the CoP, eq. (1)'s z,
/// cannot leave the sole). Horizontal ground forces (their moment arm is the
/// ankle height) are left out. Without the limit, a commanded motion that
/// needs more would tip the foot about its edge.
pub fn limit_to_sole(robot: &Robot, tau: &Legs, q: &Legs, support: Side, g: f64) -> Legs {
    let poses = poses_in_sole(robot, q, support);
    let foot = robot.foot();
    let weight = Vector3::new(0.0, 0.0, -robot.total_mass() * g);
    let corners = [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
        .map(|(a, b)| Vector3::new(a * foot.length / 2.0, b * foot.width / 2.0, 0.0));
    let mut out = *tau;
    let leg = support.of_mut(&mut out);
    let mut t = leg.to_array();
    for j in [4, 5] {
        let (o, axis) = joint_axis(robot, &poses, support, j);
        let moments = corners.map(|p| axis.dot(&(p - o).cross(&weight)));
        let lo = moments.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = moments.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        t[j] = t[j].clamp(lo, hi);
    }
    *leg = LegJoints::from_array(t);
    out
}

impl Robot {
    /// The joint torques of a commanded motion in single support, see
    /// [`single_support_torques`].
    pub fn single_support_torques(&self, q: [&Legs; 3], dt: f64, support: Side, g: f64) -> Legs {
        single_support_torques(self, q, dt, support, g)
    }

    /// See [`limit_to_sole`].
    pub fn limit_to_sole(&self, tau: &Legs, q: &Legs, support: Side, g: f64) -> Legs {
        limit_to_sole(self, tau, q, support, g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot() -> Robot {
        Robot::builtin()
    }

    #[test]
    fn at_rest_the_support_ankle_carries_the_weight_above_it() {
        // Standing still on the left sole: the ankle pitch and roll hold the
        // moment of the weight of every link above them about their axes.
        let r = robot();
        let mut q = r.standing_pose();
        q.right.hip_pitch = -0.6;
        q.right.knee = 0.9;
        let tau = single_support_torques(&r, [&q, &q, &q], 0.005, Side::Left, 9.81);
        let poses = poses_in_sole(&r, &q, Side::Left);
        let infos = link_infos(&r);
        for (j, got) in [(4, tau.left.ankle_pitch), (5, tau.left.ankle_roll)] {
            let (o, axis) = joint_axis(&r, &poses, Side::Left, j);
            // Gravity's moment on the links above joint j, which the joint
            // (acting with −τ on them) cancels.
            let above = (0..LINKS)
                .filter(|&l| l < link_index(Side::Left, j) || l > link_index(Side::Left, 5));
            let m_g: Vector3<f64> = above
                .map(|l| {
                    let c = poses[l].transform_point(&Point3::from(infos[l].com)).coords;
                    (c - o).cross(&Vector3::new(0.0, 0.0, -9.81 * infos[l].mass))
                })
                .sum();
            assert!(
                (got - axis.dot(&m_g)).abs() < 1e-9,
                "joint {j}: {got} vs {}",
                axis.dot(&m_g)
            );
            assert!(got.abs() > 0.1, "joint {j} carries a moment: {got}");
        }
    }

    #[test]
    fn the_support_ankle_is_limited_to_the_sole() {
        // 1 N·m (the weight 8 mm from the ankle) is kept; 100 N·m is cut to
        // the weight standing on the toe (pitch) or on the edge (roll): N
        // times the edge's distance from the axis. Standing on one sole in the
        // double-support pose, the CoM is beyond the sole's inner edge.
        let r = robot();
        let q = r.standing_pose();
        let g = 9.81;
        let mut tau = Legs::default();
        tau.left.ankle_pitch = 1.0;
        tau.left.ankle_roll = 1.0;
        assert_eq!(limit_to_sole(&r, &tau, &q, Side::Left, g), tau);
        let n = r.total_mass() * g;
        let foot = r.foot();
        let stand = single_support_torques(&r, [&q, &q, &q], 0.005, Side::Left, g);
        let kept = limit_to_sole(&r, &stand, &q, Side::Left, g);
        assert!((kept.left.ankle_roll.abs() - n * foot.width / 2.0).abs() < 1e-6 * n);
        let mut big = tau;
        big.left.ankle_pitch = 100.0;
        big.left.ankle_roll = -100.0;
        big.right.hip_pitch = 100.0;
        let cut = limit_to_sole(&r, &big, &q, Side::Left, g);
        let toe = foot.sole_offset.x + foot.length / 2.0;
        assert!(
            (cut.left.ankle_pitch.abs() - n * toe).abs() < 1e-6 * n,
            "{cut:?}"
        );
        assert!((cut.left.ankle_roll.abs() - n * foot.width / 2.0).abs() < 1e-6 * n);
        assert_eq!(cut.right.hip_pitch, 100.0);
    }

    #[test]
    fn at_rest_a_swing_joint_holds_its_own_leg_only() {
        // Swing hip pitch: the weight of the thigh, shank, foot and the small
        // ankle link about the hip axis; independent of the support leg.
        let r = robot();
        let mut q = r.standing_pose();
        q.right.hip_pitch = -0.8;
        q.right.knee = 0.4;
        let tau = single_support_torques(&r, [&q, &q, &q], 0.005, Side::Left, 9.81);
        let fk = r.fk(&q);
        let leg = r.leg(Side::Right);
        let hip = fk.right.links[2].translation.vector;
        let mut m_y = 0.0;
        for i in 2..6 {
            let c = fk.right.links[i]
                .transform_point(&Point3::from(leg.links[i].com))
                .coords;
            // Gravity's moment about y at the hip, (c − hip) × (−m g ẑ).
            m_y += (c - hip).x * leg.links[i].mass * 9.81;
        }
        // The joint must cancel it: τ = −m_y.
        assert!(
            (tau.right.hip_pitch + m_y).abs() < 1e-9,
            "{} vs {}",
            tau.right.hip_pitch,
            -m_y
        );
        let mut q2 = q;
        q2.left.knee += 0.1;
        q2.left.hip_pitch -= 0.05;
        q2.left.ankle_pitch -= 0.05;
        let tau2 = single_support_torques(&r, [&q2, &q2, &q2], 0.005, Side::Left, 9.81);
        assert!((tau2.right.hip_pitch - tau.right.hip_pitch).abs() < 1e-9);
    }

    #[test]
    fn the_support_torques_balance_the_momentum_rate() {
        // Moving along a commanded motion, the support ankle roll transmits
        // the moment that changes the angular momentum of everything above
        // it: check against a finite difference of that angular momentum.
        let r = robot();
        let dt = 0.005;
        let pose = |t: f64| {
            let mut q = r.standing_pose();
            q.right.hip_pitch = -0.3 - 0.4 * (3.0 * t).sin();
            q.right.knee = 0.6 + 0.5 * (3.0 * t).sin().abs();
            q.left.hip_roll = 0.05 * (2.0 * t).sin();
            q.left.ankle_roll = -0.05 * (2.0 * t).sin();
            q
        };
        let t0 = 0.3;
        let q = [pose(t0 - dt), pose(t0), pose(t0 + dt)];
        let tau = single_support_torques(&r, [&q[0], &q[1], &q[2]], dt, Side::Left, 9.81);
        // Angular momentum about a fixed point o of all links (h = 1e-4 s
        // differences of a finer sampling), plus gravity's moment.
        let fk = r.fk(&q[1]);
        let frame = fk.sole(Side::Left).inverse() * fk.left.links[5];
        let o = frame.translation.vector;
        let axis = frame.rotation * r.leg(Side::Left).joints[5].axis.into_inner();
        let infos = link_infos(&r);
        let momentum = |t: f64| -> Vector3<f64> {
            let h = 1e-5;
            let (a, b) = (
                poses_in_sole(&r, &pose(t - h), Side::Left),
                poses_in_sole(&r, &pose(t + h), Side::Left),
            );
            let mid = poses_in_sole(&r, &pose(t), Side::Left);
            (0..LINKS)
                .filter(|&l| l != link_index(Side::Left, 5))
                .map(|l| {
                    let c =
                        |p: &Isometry3<f64>| p.transform_point(&Point3::from(infos[l].com)).coords;
                    let v = (c(&b[l]) - c(&a[l])) / (2.0 * h);
                    let w = angular_velocity(&a[l], &b[l], 2.0 * h);
                    let rm = mid[l].rotation.to_rotation_matrix();
                    let i_w = rm.matrix() * infos[l].inertia * rm.matrix().transpose();
                    (c(&mid[l]) - o).cross(&(infos[l].mass * v)) + i_w * w
                })
                .sum()
        };
        let h = 1e-4;
        let ldot = (momentum(t0 + h) - momentum(t0 - h)) / (2.0 * h);
        let gravity: Vector3<f64> = (0..LINKS)
            .filter(|&l| l != link_index(Side::Left, 5))
            .map(|l| {
                let p = poses_in_sole(&r, &q[1], Side::Left)[l];
                let c = p.transform_point(&Point3::from(infos[l].com)).coords;
                (c - o).cross(&Vector3::new(0.0, 0.0, -9.81 * infos[l].mass))
            })
            .sum();
        // The joint's torque on the parent side is −τ: −τ = axis·(L̇ − M_g).
        let expect = -axis.dot(&(ldot - gravity));
        // Central differences of 5 ms: agreement to a few per cent.
        let tol = 0.03 * expect.abs().max(1.0);
        assert!(
            (tau.left.ankle_roll - expect).abs() < tol,
            "{} vs {expect}",
            tau.left.ankle_roll
        );
    }
}
