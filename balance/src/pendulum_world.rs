//! The ideal pendulum world: the 3D LIP of eq. (9) as the plant, closed
//! around [`Balance`] at a fixed control period.
//!
//! Between ticks the plant is integrated exactly, eqs. (2), (3), with the
//! pivot at the support foot centre shifted by the ZMP offset z. At the step
//! time T the support is exchanged instantly: the new pivot is CoM(T) + F,
//! λ flips and c is re-expressed in the new support frame, which is rotated
//! by f_θ. Pure: no clocks, no I/O.

use capstep_model::lip;

use crate::controller::{Balance, BalanceInput, BalanceOutput};
use crate::nominal::nominal;
use crate::params::Params;

/// One completed step of the walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// Support sign λ of the step.
    pub lambda: i8,
    /// Its duration, s.
    pub duration: f64,
    /// The footstep taken at its end, relative to the CoM, in its S, m.
    pub f: [f64; 2],
    /// Heading change of the footstep, rad.
    pub f_theta: f64,
    /// The pose (x, y, heading) in W of the foot it stepped onto, m, rad.
    pub foot: [f64; 3],
    /// CoM state at the exchange in the step's S.
    pub c_exchange: [f64; 4],
    /// Largest |z_x|, |z_y| commanded during the step, m.
    pub z_max: [f64; 2],
}

impl StepRecord {
    /// The CoM position in W at the exchange that ended the step, m.
    pub fn com_at_exchange(&self) -> [f64; 2] {
        let th = self.foot[2] - self.f_theta;
        let (s, c) = th.sin_cos();
        [
            self.foot[0] - (c * self.f[0] - s * self.f[1]),
            self.foot[1] - (s * self.f[0] + c * self.f[1]),
        ]
    }
}

/// Outcome of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tick {
    Walking,
    /// The CoM left the region a step could recover (|c| > 1 m from the
    /// support foot) or no exchange happened within 5 s.
    Fallen,
}

/// The closed loop: plant state and the controller.
#[derive(Debug, Clone)]
pub struct PendulumWorld {
    pub balance: Balance,
    /// Control period, s.
    pub dt: f64,
    /// CoM state in S of the support foot.
    pub c: [f64; 4],
    pub lambda: i8,
    /// Support foot pose in W: x, y (m), heading (rad).
    pub foot: [f64; 3],
    /// Time since the last support exchange, s.
    pub elapsed: f64,
    /// Sim time, s.
    pub t: f64,
    pub steps: Vec<StepRecord>,
    /// The last plan.
    pub plan: Option<BalanceOutput>,
    /// A placement error of the plant: each footstep lands this far off the
    /// plan, (forward, outward) in S, m. Zero: the ideal plant.
    pub footstep_error: [f64; 2],
    z_max: [f64; 2],
}

/// The CoM state at the start of a nominal step with support `lambda`: the
/// end of the previous nominal step expressed relative to the foot it placed.
pub fn nominal_start(p: &Params, lambda: i8, v: [f64; 3]) -> [f64; 4] {
    let prev = nominal(p, -f64::from(lambda), v);
    let s = prev.s;
    // F = (s_x, s_y) on the limit cycle: the CoM is at −F from the new foot.
    [-s[0], s[1], -s[2], s[3]]
}

impl PendulumWorld {
    pub fn new(balance: Balance, dt: f64, lambda: i8, c: [f64; 4]) -> Self {
        Self {
            balance,
            dt,
            c,
            lambda,
            foot: [0.0; 3],
            elapsed: 0.0,
            t: 0.0,
            steps: Vec::new(),
            plan: None,
            footstep_error: [0.0; 2],
            z_max: [0.0; 2],
        }
    }

    /// The CoM position in W, m.
    pub fn com_world(&self) -> [f64; 2] {
        let (sn, cs) = self.foot[2].sin_cos();
        [
            self.foot[0] + cs * self.c[0] - sn * self.c[2],
            self.foot[1] + sn * self.c[0] + cs * self.c[2],
        ]
    }

    /// Adds a velocity change (Δẋ, Δẏ) in S to the CoM, m/s.
    pub fn push(&mut self, dv: [f64; 2]) {
        self.c[1] += dv[0];
        self.c[3] += dv[1];
    }

    fn plan_now(&mut self, v: [f64; 3]) -> BalanceOutput {
        let out = self.balance.step(BalanceInput {
            c: self.c,
            lambda: self.lambda,
            v,
            elapsed: Some(self.elapsed),
        });
        self.plan = Some(out);
        self.z_max[0] = self.z_max[0].max(out.z[0].abs());
        self.z_max[1] = self.z_max[1].max(out.z[1].abs());
        out
    }

    /// Integrates the plant for `dt` with the pivot at z (in S).
    fn integrate(&mut self, z: [f64; 2], dt: f64) {
        let cc = self.balance.params().c;
        let (x, xd) = lip::propagate(cc, self.c[0] - z[0], self.c[1], dt);
        let (y, yd) = lip::propagate(cc, self.c[2] - z[1], self.c[3], dt);
        self.c = [x + z[0], xd, y + z[1], yd];
        self.elapsed += dt;
        self.t += dt;
    }

    fn exchange(&mut self, plan: &BalanceOutput) {
        let [x, xd, y, yd] = self.c;
        let e = self.footstep_error;
        let f = [plan.f[0] + e[0], plan.f[1] + e[1] * plan.f[1].signum()];
        let th = plan.f_theta;
        let (sn, cs) = th.sin_cos();
        // CoM relative to the new foot, rotated into its frame by −f_θ.
        let rot = |a: f64, b: f64| [cs * a + sn * b, -sn * a + cs * b];
        let p = rot(-f[0], -f[1]);
        let v = rot(xd, yd);
        let (fs, fc) = self.foot[2].sin_cos();
        let fx_s = x + f[0];
        let fy_s = y + f[1];
        self.foot = [
            self.foot[0] + fc * fx_s - fs * fy_s,
            self.foot[1] + fs * fx_s + fc * fy_s,
            self.foot[2] + th,
        ];
        self.steps.push(StepRecord {
            lambda: self.lambda,
            duration: self.elapsed,
            f,
            f_theta: th,
            foot: self.foot,
            c_exchange: self.c,
            z_max: self.z_max,
        });
        self.c = [p[0], v[0], p[1], v[1]];
        self.lambda = -self.lambda;
        self.elapsed = 0.0;
        self.z_max = [0.0; 2];
    }

    /// One control period with command V.
    pub fn tick(&mut self, v: [f64; 3]) -> Tick {
        let mut left = self.dt;
        for _ in 0..8 {
            let plan = self.plan_now(v);
            if plan.t_used <= left {
                self.integrate(plan.z, plan.t_used);
                left -= plan.t_used;
                self.exchange(&plan);
            } else {
                self.integrate(plan.z, left);
                break;
            }
        }
        let far = self.c[0].abs() > 1.0 || self.c[2].abs() > 1.0;
        if far || self.elapsed > 5.0 || !self.c.iter().all(|x| x.is_finite()) {
            Tick::Fallen
        } else {
            Tick::Walking
        }
    }

    /// Mean CoM velocity in W over the last `n` steps (an even `n` spans
    /// whole gait cycles), m/s: the displacement between the exchanges that
    /// bound them over their summed durations. `None` before `n + 1` steps.
    pub fn mean_velocity(&self, n: usize) -> Option<[f64; 2]> {
        let r = &self.steps[self.steps.len().checked_sub(n + 1)?..];
        let (a, b) = (r[0].com_at_exchange(), r[n].com_at_exchange());
        let t: f64 = r[1..].iter().map(|s| s.duration).sum();
        Some([(b[0] - a[0]) / t, (b[1] - a[1]) / t])
    }

    /// Ticks until `n` more steps are complete or the walker falls.
    pub fn run_steps(&mut self, v: [f64; 3], n: usize) -> Tick {
        let target = self.steps.len() + n;
        while self.steps.len() < target {
            if self.tick(v) == Tick::Fallen {
                return Tick::Fallen;
            }
        }
        Tick::Walking
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CoM position and velocity in W.
    fn com_state_world(w: &PendulumWorld) -> [f64; 4] {
        let (sn, cs) = w.foot[2].sin_cos();
        let p = w.com_world();
        [
            p[0],
            p[1],
            cs * w.c[1] - sn * w.c[3],
            sn * w.c[1] + cs * w.c[3],
        ]
    }

    #[test]
    fn exchange_keeps_the_com_where_it_is_and_rotates_the_frame() {
        let p = Params::default();
        let b = Balance::new(p).unwrap();
        let v = [0.1, 0.0, 0.4];
        let mut w = PendulumWorld::new(b, 0.01, 1, [0.07, 0.3, 0.08, 0.25]);
        w.foot = [0.3, -0.2, 0.7];
        for (f, th) in [
            ([0.05, 0.09], 0.3),
            ([-0.02, -0.1], -0.2),
            ([0.0, 0.08], 0.0),
        ] {
            let mut plan = w.plan_now(v);
            plan.f = f;
            plan.f_theta = th;
            let before = com_state_world(&w);
            let (heading, lambda) = (w.foot[2], w.lambda);
            w.exchange(&plan);
            let after = com_state_world(&w);
            for i in 0..4 {
                assert!((before[i] - after[i]).abs() < 1e-12, "{before:?} {after:?}");
            }
            assert!((w.foot[2] - heading - th).abs() < 1e-15);
            assert_eq!(w.lambda, -lambda);
            // the new foot is F from the CoM, and −F in the rotated frame
            let (sn, cs) = th.sin_cos();
            assert!((w.c[0] - (-cs * f[0] - sn * f[1])).abs() < 1e-12);
            assert!((w.c[2] - (sn * f[0] - cs * f[1])).abs() < 1e-12);
            assert_eq!(w.elapsed, 0.0);
        }
        assert_eq!(w.steps.len(), 3);
    }

    #[test]
    fn plant_between_exchanges_is_the_lip_about_the_zmp() {
        let p = Params::default();
        let b = Balance::new(p).unwrap();
        let mut w = PendulumWorld::new(b, 0.01, -1, [0.01, 0.2, -0.06, 0.1]);
        let z = [0.02, -0.01];
        let e0 = lip::orbital_energy(p.c, w.c[2] - z[1], w.c[3]);
        for _ in 0..20 {
            w.integrate(z, 0.01);
        }
        let e1 = lip::orbital_energy(p.c, w.c[2] - z[1], w.c[3]);
        assert!((e0 - e1).abs() < 1e-12);
        let (x, _) = lip::propagate(p.c, 0.01 - z[0], 0.2, 0.2);
        assert!((w.c[0] - (x + z[0])).abs() < 1e-12);
        assert!((w.elapsed - 0.2).abs() < 1e-12);
    }
}
