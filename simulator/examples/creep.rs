//! SCRATCH: creep of a loaded sole under rapier settings (env knobs in world.rs).
use capstep_simulator::{sim::default_standing, CycleInput, Sim, SimConfig};
fn horizontal_distance(a: [f64; 3], b: [f64; 3]) -> f64 { ((a[0]-b[0]).powi(2)+(a[1]-b[1]).powi(2)).sqrt() }
/// Joint angles that stand on the left sole alone: the whole-body CoM over
/// its centre, the right sole `lift` m above the ground.
fn one_leg_pose(lift: f64) -> capstep_interfaces::Legs {
    use capstep_model::robot::{Robot, Side};
    use nalgebra::{Isometry3, Translation3, Vector3};
    let r = Robot::builtin();
    let standing = r.fk(&r.standing_pose());
    let h = standing.com_reference_in_sole(Side::Left).z;
    let right = standing.other_sole_in_sole(Side::Left);
    let mut shift = Vector3::zeros();
    let mut q = r.standing_pose();
    for _ in 0..20 {
        // Trunk at `shift` over the left sole; both soles relative to it.
        let trunk = Isometry3::from(Translation3::from(
            standing.com_reference_in_sole(Side::Left) + shift,
        ));
        let lifted = Translation3::new(0.0, 0.0, lift) * right;
        q = r
            .ik(&trunk.inverse(), &(trunk.inverse() * lifted))
            .expect("reachable");
        let com = r.fk(&q).com_in_sole(Side::Left);
        shift.x -= com.x;
        shift.y -= com.y;
    }
    let _ = h;
    q
}


fn main() {
    let env = |k: &str, d: f64| std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(d);
    let mut sim = Sim::new(SimConfig { kp: 1500.0, kd: 10.0, control_hz: 200.0, contact_hz: env("CHZ", 500.0), solver_iterations: env("ITER", 4.0) as usize, pgs_iterations: env("PGS", 4.0) as usize, friction: env("MU", 1.0), ..SimConfig::default() }, default_standing()).unwrap();
    let (start, over, end) = (sim.standing(), one_leg_pose(0.0), one_leg_pose(0.03));
    let blend = |a: &capstep_interfaces::Legs, b: &capstep_interfaces::Legs, s: f64| {
        let s = s.clamp(0.0, 1.0); let s = s * s * (3.0 - 2.0 * s);
        let (a, b) = (a.to_array(), b.to_array());
        capstep_interfaces::Legs::from_array(std::array::from_fn(|i| a[i] + s * (b[i] - a[i])))
    };
    for k in 0..600 { let t = k as f64 / 200.0; let q = if t < 1.0 { blend(&start, &over, t) } else { blend(&over, &end, t - 1.0) }; sim.step(&CycleInput { q, ..Default::default() }).unwrap(); }
    let o0 = sim.observe();
    let t0 = std::time::Instant::now();
    let mut o = o0;
    for _ in 0..1000 { o = sim.step(&CycleInput { q: end, ..Default::default() }).unwrap(); }
    let (p0, p) = (o0.truth.foot_pos[0], o.truth.foot_pos[0]);
    let turn = capstep_model::angle::yaw(&o.truth.foot_quat[0]) - capstep_model::angle::yaw(&o0.truth.foot_quat[0]);
    println!("contact {:?} slide {:.4} mm turn {:.3} mrad sink {:.4} mm  us/step {:.0}", o0.truth.contact, horizontal_distance(p, p0)*1e3, turn*1e3, -p[2]*1e3, t0.elapsed().as_secs_f64()*1e6/5000.0);
}
