//! Quantities read off the rapier world: joint states, whole-body CoM and
//! momentum, sole poses, contact forces. All vectors in W unless named
//! otherwise; f32 physics values are widened to f64.

use rapier3d::math::{Real, Vector};
use rapier3d::prelude::*;
use rapier3d::utils::OrthonormalBasis;

use crate::world::World;

/// Widens a rapier vector.
pub fn v3(v: Vector) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

/// Quaternion (w, x, y, z) of a rapier rotation.
pub fn quat(r: &Rotation) -> [f64; 4] {
    [r.w as f64, r.x as f64, r.y as f64, r.z as f64]
}

/// Joint angles q (rad) and rates q̇ (rad/s), in [`Legs::to_array`] order.
pub fn joint_state(w: &World) -> ([f64; 12], [f64; 12]) {
    let mut q = [0.0; 12];
    let mut qd = [0.0; 12];
    let Some((mb, _)) = w.physics.multibody_joints.get(w.joints[0].handle) else {
        return (q, qd);
    };
    for (i, j) in w.joints.iter().enumerate() {
        if let Some(link) = mb.link(j.link) {
            q[i] = link.joint().coords()[3] as f64;
            qd[i] = mb.joint_velocity(link)[0] as f64;
        }
    }
    (q, qd)
}

/// Whole-body CoM position (m) and total linear momentum Σ mᵢ vᵢ (kg·m/s), in W.
pub fn com_and_momentum(w: &World) -> ([f64; 3], [f64; 3]) {
    let mut c = [0.0; 3];
    let mut p = [0.0; 3];
    for &b in &w.bodies {
        let rb = &w.physics.bodies[b];
        let m = rb.mass() as f64;
        let ci = v3(rb.center_of_mass());
        let vi = v3(rb.linvel());
        for a in 0..3 {
            c[a] += m * ci[a];
            p[a] += m * vi[a];
        }
    }
    (c.map(|x| x / w.mass), p)
}

/// Sole centre (m) and attitude (w, x, y, z) of each foot, in W.
pub fn feet(w: &World) -> ([[f64; 3]; 2], [[f64; 4]; 2]) {
    let mut pos = [[0.0; 3]; 2];
    let mut rot = [[1.0, 0.0, 0.0, 0.0]; 2];
    for (i, f) in w.feet.iter().enumerate() {
        let pose = *w.physics.bodies[f.body].position() * f.sole;
        pos[i] = v3(pose.translation);
        rot[i] = quat(&pose.rotation);
    }
    (pos, rot)
}

/// Least normal force of the last physics step under a sole that counts as
/// touching the ground, N. Rapier also keeps speculative contacts for a sole
/// up to its prediction distance (2 cm) above the ground; they carry no load
/// and are not a touch-down.
pub const TOUCH_FORCE: f64 = 1.0;

/// The contact impulse the ground applied to each foot during the last
/// physics step (N·s, W), and whether the foot touches the ground (a normal
/// force of at least [`TOUCH_FORCE`]).
pub fn foot_contacts(w: &World) -> ([[f64; 3]; 2], [bool; 2]) {
    let dt = w.physics.integration_parameters.dt as f64;
    let mut imp = [[0.0; 3]; 2];
    let mut touch = [false; 2];
    for (i, f) in w.feet.iter().enumerate() {
        if let Some(pair) = w.physics.narrow_phase.contact_pair(f.collider, w.ground) {
            imp[i] = on_robot(pair, f.collider);
            touch[i] = pair.has_any_active_contact() && imp[i][2] >= TOUCH_FORCE * dt;
        }
    }
    (imp, touch)
}

/// The ground's normal impulses on each sole in the last physics step: their
/// moment Σ pᵢ Jᵢ (p in W, m·N·s) and their sum Σ Jᵢ (N·s), left then right.
pub fn sole_pressure(w: &World) -> [([f64; 3], f64); 2] {
    let mut out = [([0.0; 3], 0.0); 2];
    for (i, f) in w.feet.iter().enumerate() {
        if let Some(pair) = w.physics.narrow_phase.contact_pair(f.collider, w.ground) {
            let (moment, total) = pressure(w, pair, f.collider);
            out[i] = (v3(moment), total as f64);
        }
    }
    out
}

/// The normal impulses of one contact pair on its robot collider `robot`:
/// their moment Σ pᵢ Jᵢ (p in W) and their sum Σ Jᵢ.
fn pressure(w: &World, pair: &ContactPair, robot: ColliderHandle) -> (Vector, Real) {
    let first = pair.collider1 == robot;
    let pose = *w.physics.colliders[robot].position();
    let (mut moment, mut total): (Vector, Real) = (Vector::ZERO, 0.0);
    for m in pair.solver_manifolds() {
        for c in m.points.iter() {
            let local = if first { c.local_p1 } else { c.local_p2 };
            moment += pose.transform_point(local) * c.data.impulse;
            total += c.data.impulse;
        }
    }
    (moment, total)
}

/// Centre of pressure of the ground's normal impulses on the robot in the
/// last physics step (W, m) and the total normal impulse (N·s); the point is
/// zero when the impulse is.
pub fn center_of_pressure(w: &World) -> ([f64; 3], f64) {
    let mut moment = Vector::ZERO;
    let mut total: Real = 0.0;
    for pair in w.physics.narrow_phase.contact_pairs_with(w.ground) {
        let robot = if pair.collider1 == w.ground {
            pair.collider2
        } else {
            pair.collider1
        };
        let (m, j) = pressure(w, pair, robot);
        moment += m;
        total += j;
    }
    if total > 0.0 {
        (v3(moment / total), total as f64)
    } else {
        ([0.0; 3], 0.0)
    }
}

/// Sum of the contact impulses of the last physics step on every robot
/// collider, N·s in W.
pub fn robot_contact_impulse(w: &World) -> [f64; 3] {
    let mut total = [0.0; 3];
    for pair in w.physics.narrow_phase.contact_pairs_with(w.ground) {
        let other = if pair.collider1 == w.ground {
            pair.collider2
        } else {
            pair.collider1
        };
        let i = on_robot(pair, other);
        for a in 0..3 {
            total[a] += i[a];
        }
    }
    total
}

/// The impulse a contact pair applied to `collider` (one of its two), N·s in W.
/// As in rapier's contact solver: the force direction on collider 1 is
/// d = −normal, its friction basis t₁ = orthonormal_vector(d), t₂ = d × t₁
/// (deterministic, `compute_tangent_contact_directions`), and collider 2
/// receives the opposite impulse.
fn on_robot(pair: &ContactPair, collider: ColliderHandle) -> [f64; 3] {
    let mut total = Vector::ZERO;
    for m in pair.solver_manifolds() {
        let d = -m.data.normal;
        let t1 = d.orthonormal_vector();
        let t2 = d.cross(t1);
        for c in m.points.iter() {
            let t = c.data.tangent_impulse;
            total += d * c.data.impulse + t1 * t[0] + t2 * t[1];
        }
    }
    let sign: Real = if pair.collider1 == collider {
        1.0
    } else {
        -1.0
    };
    v3(total * sign)
}
