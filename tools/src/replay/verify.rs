//! `capstep replay LOG --verify LAYER`: re-runs a layer's pure core on the
//! logged inputs, cycle by cycle, and compares each output with the logged
//! one leaf by leaf, floats by their bits. The cores are rebuilt from the
//! parameters recorded in the log (`capstep.params`, see
//! [`crate::logger::meta`]).
//!
//! - estimator: `Estimator::step(&Sensors[k])` → State[k].
//! - balance: `BalanceLayer::step(&State[k], Command[k])` → StepPlan[k].
//! - motion: `MotionCore::step` on StepPlan[k] (closed loop only), State[k],
//!   the latched V of Command[k] and Sensors[k].foot_force → JointTargets[k]
//!   and MotionState[k].

use std::collections::HashMap;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use capstep_balance::controller::Balance;
use capstep_balance::layer::BalanceLayer;
use capstep_estimator::Estimator;
use capstep_interfaces::bus::HasHeader;
use capstep_interfaces::{Command, JointTargets, MotionState, Sensors, State, StepPlan};
use capstep_model::robot::Robot;
use capstep_motion::{MotionCore, MotionInput, MotionParams};
use serde::de::DeserializeOwned;
use serde::Serialize;

use super::leaves::{leaves, names, Leaf};
use super::read::Log;
use crate::logger::meta;

/// The layer to verify.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Layer {
    Estimator,
    Balance,
    Motion,
}

/// The first difference of an output topic.
#[derive(Debug, Clone)]
pub struct First {
    pub k: u64,
    pub field: usize,
    pub logged: Leaf,
    pub recomputed: Leaf,
    /// Fields that differ in that cycle.
    pub fields_differing: usize,
}

/// Comparison of one output topic over the run.
#[derive(Debug, Clone)]
pub struct Compare {
    pub topic: &'static str,
    /// Field paths, filled when the first difference is found.
    pub fields: Vec<String>,
    /// Largest |logged − recomputed| of each field.
    pub max_dev: Vec<f64>,
    /// Cycles in which each field differed.
    pub differ: Vec<u64>,
    pub first: Option<First>,
    pub compared: u64,
    pub differing_cycles: u64,
    a: Vec<Leaf>,
    b: Vec<Leaf>,
}

impl Compare {
    fn new(topic: &'static str) -> Self {
        Self {
            topic,
            fields: Vec::new(),
            max_dev: Vec::new(),
            differ: Vec::new(),
            first: None,
            compared: 0,
            differing_cycles: 0,
            a: Vec::with_capacity(64),
            b: Vec::with_capacity(64),
        }
    }

    /// True when the outputs are identical, bit for bit; records nothing.
    pub fn same<T: Serialize>(&mut self, logged: &T, recomputed: &T) -> anyhow::Result<bool> {
        leaves(logged, &mut self.a)?;
        leaves(recomputed, &mut self.b)?;
        Ok(self.a == self.b)
    }

    /// Compares cycle `k`'s logged and recomputed outputs.
    pub fn check<T: Serialize>(
        &mut self,
        k: u64,
        logged: &T,
        recomputed: &T,
    ) -> anyhow::Result<()> {
        self.compared += 1;
        leaves(logged, &mut self.a)?;
        leaves(recomputed, &mut self.b)?;
        if self.a == self.b {
            return Ok(());
        }
        if self.fields.is_empty() {
            self.fields = names(logged)?;
            self.max_dev = vec![0.0; self.fields.len()];
            self.differ = vec![0; self.fields.len()];
        }
        self.differing_cycles += 1;
        let mut n = 0;
        for (i, (x, y)) in self.a.iter().zip(&self.b).enumerate() {
            if x != y {
                n += 1;
                self.differ[i] += 1;
                self.max_dev[i] = self.max_dev[i].max(x.deviation(*y));
                if self.first.is_none() {
                    self.first = Some(First {
                        k,
                        field: i,
                        logged: *x,
                        recomputed: *y,
                        fields_differing: 0,
                    });
                }
            }
        }
        if let Some(f) = self.first.as_mut().filter(|f| f.k == k) {
            f.fields_differing = n;
        }
        Ok(())
    }

    /// Human-readable lines about the differences (empty when identical).
    pub fn report(&self) -> Vec<String> {
        let Some(f) = &self.first else {
            return Vec::new();
        };
        let mut out = vec![
            format!(
                "{}: {} of {} cycles differ; first at cycle k = {}, field {} ({} field(s) differ in that cycle)",
                self.topic, self.differing_cycles, self.compared, f.k, self.fields[f.field], f.fields_differing
            ),
            format!("  logged:     {}", f.logged),
            format!("  recomputed: {}", f.recomputed),
            "  max |logged - recomputed| per differing field (cycles differing):".to_owned(),
        ];
        for (i, name) in self.fields.iter().enumerate() {
            if self.differ[i] > 0 {
                out.push(format!(
                    "    {name:<24} {:<12.6e} ({})",
                    self.max_dev[i], self.differ[i]
                ));
            }
        }
        out
    }
}

/// What a verification found.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub layer: Layer,
    pub cycles: u64,
    pub compares: Vec<Compare>,
    /// Input cycles without a logged output to compare with.
    pub missing: u64,
    /// Time of the core steps and comparisons (first pass), excluding decoding.
    pub elapsed: Duration,
    /// Cycles per second over all passes.
    pub rate: f64,
    pub decode: Duration,
    /// Facts found on the way (e.g. the inputs a node ran without).
    pub notes: Vec<String>,
}

impl Outcome {
    pub fn identical(&self) -> bool {
        self.compares.iter().all(|c| c.first.is_none())
            && self.compares.iter().any(|c| c.compared > 0)
    }
}

/// Parameters of `layer` as recorded in the log.
fn params<T: DeserializeOwned + Default>(log: &Log, layer: &str) -> anyhow::Result<T> {
    match log.meta(meta::PARAMS, layer) {
        None => bail!(
            "{}: no '{layer}' entry in the {} metadata: cannot rebuild the {layer} core",
            log.path.display(),
            meta::PARAMS
        ),
        Some(meta::DEFAULT) => Ok(T::default()),
        Some(j) => serde_json::from_str(j).with_context(|| {
            format!(
                "{}: the recorded {layer} params do not parse",
                log.path.display()
            )
        }),
    }
}

fn by_k<T: HasHeader + Copy>(v: &[T]) -> HashMap<u64, T> {
    v.iter().map(|m| (m.header().k, *m)).collect()
}

/// Runs the verification; `repeat` ≥ 1 passes for the throughput measurement.
pub fn verify(log: &Log, layer: Layer, repeat: u32) -> anyhow::Result<Outcome> {
    let t0 = Instant::now();
    let passes = repeat.max(1);
    match layer {
        Layer::Estimator => {
            let p: capstep_estimator::Params = params(log, "estimator")?;
            let sensors = log.required::<Sensors>("the estimator's input")?;
            let logged = by_k(&log.required::<State>("the estimator's output")?);
            let inputs: Vec<(Sensors, Option<State>)> = sensors
                .iter()
                .map(|s| (*s, logged.get(&s.header.k).copied()))
                .collect();
            let decode = t0.elapsed();
            run_passes(layer, passes, decode, inputs.len(), |first| {
                let mut est = Estimator::new(Robot::builtin(), p)
                    .map_err(|e| anyhow::anyhow!("estimator params: {e}"))?;
                let mut c = Compare::new("/state");
                let mut missing = 0;
                for (s, l) in &inputs {
                    let out = est.step(s);
                    match l {
                        Some(l) => c.check(s.header.k, l, &out)?,
                        None => missing += 1,
                    }
                }
                Ok((vec![c], missing, first))
            })
        }
        Layer::Balance => {
            let p: capstep_balance::Params = params(log, "balance")?;
            let states = log.required::<State>("the balance layer's input")?;
            let commands = by_k(&log.messages::<Command>()?);
            let logged = by_k(&log.required::<StepPlan>("the balance layer's output")?);
            let inputs: Vec<(State, Option<Command>, Option<StepPlan>)> = states
                .iter()
                .map(|s| {
                    let k = s.header.k;
                    (*s, commands.get(&k).copied(), logged.get(&k).copied())
                })
                .collect();
            let decode = t0.elapsed();
            run_passes(layer, passes, decode, inputs.len(), |first| {
                let balance =
                    Balance::new(p).map_err(|e| anyhow::anyhow!("balance params: {e}"))?;
                let mut layer = BalanceLayer::new(balance);
                let mut c = Compare::new("/step_plan");
                let mut missing = 0;
                for (s, cmd, l) in &inputs {
                    let out = layer.step(s, cmd.as_ref());
                    match l {
                        Some(l) => c.check(s.header.k, l, &out)?,
                        None => missing += 1,
                    }
                }
                Ok((vec![c], missing, first))
            })
        }
        Layer::Motion => {
            let p: MotionParams = params(log, "motion")?;
            p.validate()
                .map_err(|e| anyhow::anyhow!("recorded motion params: {e}"))?;
            let bp: capstep_balance::Params = params(log, "balance")?;
            let hz: f64 = log
                .meta(meta::RUN, "control_hz")
                .and_then(|v| v.parse().ok())
                .filter(|v: &f64| v.is_finite() && *v > 0.0)
                .context("the log records no valid control_hz: cannot rebuild the motion core")?;
            let sensors = log.required::<Sensors>("the motion layer's cycle")?;
            let commands = by_k(&log.messages::<Command>()?);
            let states = by_k(&log.messages::<State>()?);
            let plans = by_k(&log.messages::<StepPlan>()?);
            let targets = by_k(&log.required::<JointTargets>("the motion layer's output")?);
            let mstates = by_k(&log.required::<MotionState>("the motion layer's output")?);
            type In = (
                Sensors,
                Option<Command>,
                Option<State>,
                Option<StepPlan>,
                Option<(JointTargets, MotionState)>,
            );
            let inputs: Vec<In> = sensors
                .iter()
                .map(|s| {
                    let k = s.header.k;
                    let out = targets.get(&k).copied().zip(mstates.get(&k).copied());
                    (
                        *s,
                        commands.get(&k).copied(),
                        states.get(&k).copied(),
                        plans.get(&k).copied(),
                        out,
                    )
                })
                .collect();
            let decode = t0.elapsed();
            let notes = std::cell::RefCell::new(Vec::new());
            let mut o = run_passes(layer, passes, decode, inputs.len(), |first| {
                let balance =
                    Balance::new(bp).map_err(|e| anyhow::anyhow!("balance params: {e}"))?;
                let mut core = MotionCore::new(p, balance, 1.0 / hz, Robot::builtin());
                let mut ct = Compare::new("/joint_targets");
                let mut cm = Compare::new("/motion_state");
                let mut missing = 0;
                let mut v = [0.0; 3];
                let mut inferred = Inferred::default();
                for (s, cmd, state, plan, logged) in &inputs {
                    if let Some(c) = cmd {
                        v = c.v;
                    }
                    let plan = if p.open_loop { None } else { *plan };
                    let input = |measured: Option<State>, plan: Option<StepPlan>| MotionInput {
                        header: s.header,
                        plan,
                        measured,
                        v,
                        foot_force: s.foot_force,
                    };
                    let Some((jt, ms)) = logged else {
                        core.step(&input(*state, plan));
                        missing += 1;
                        continue;
                    };
                    // The node takes State[k] and StepPlan[k] only if they
                    // have arrived in time: try the logged inputs first, then
                    // the node's fallbacks without them.
                    let before = core.clone();
                    let mut out = core.step(&input(*state, plan));
                    let mut variant = 0;
                    if !(ct.same(jt, &out.targets)? && cm.same(ms, &out.state)?) {
                        let alternatives = [(None, plan), (*state, None), (None, None)];
                        for (i, (m, pl)) in alternatives.into_iter().enumerate() {
                            if m.is_some() == state.is_some() && pl.is_some() == plan.is_some() {
                                continue; // the input already tried
                            }
                            let mut trial = before.clone();
                            let o = trial.step(&input(m, pl));
                            if ct.same(jt, &o.targets)? && cm.same(ms, &o.state)? {
                                core = trial;
                                out = o;
                                variant = i + 1;
                                break;
                            }
                        }
                    }
                    inferred.count(variant);
                    ct.check(s.header.k, jt, &out.targets)?;
                    cm.check(s.header.k, ms, &out.state)?;
                }
                if first {
                    *notes.borrow_mut() = inferred.notes();
                }
                Ok((vec![ct, cm], missing, first))
            })?;
            o.notes = notes.into_inner();
            Ok(o)
        }
    }
}

/// Which inputs the motion node had in each cycle, as inferred.
#[derive(Debug, Default)]
struct Inferred {
    without_state: u64,
    without_plan: u64,
    without_both: u64,
}

impl Inferred {
    fn count(&mut self, variant: usize) {
        match variant {
            1 => self.without_state += 1,
            2 => self.without_plan += 1,
            3 => self.without_both += 1,
            _ => {}
        }
    }

    fn notes(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (n, what) in [
            (
                self.without_state,
                "without State[k] (not yet arrived when the node took it)",
            ),
            (
                self.without_plan,
                "without StepPlan[k] (past the plan deadline: inner loop)",
            ),
            (self.without_both, "without State[k] and StepPlan[k]"),
        ] {
            if n > 0 {
                out.push(format!(
                    "the motion node ran {n} cycle(s) {what}; verified with that input"
                ));
            }
        }
        out
    }
}

type Pass = anyhow::Result<(Vec<Compare>, u64, bool)>;

fn run_passes(
    layer: Layer,
    passes: u32,
    decode: Duration,
    cycles: usize,
    mut pass: impl FnMut(bool) -> Pass,
) -> anyhow::Result<Outcome> {
    let t = Instant::now();
    let (compares, missing, _) = pass(true)?;
    let elapsed = t.elapsed();
    for _ in 1..passes {
        pass(false)?;
    }
    let all = t.elapsed().as_secs_f64();
    let rate = if all > 0.0 {
        cycles as f64 * f64::from(passes) / all
    } else {
        f64::INFINITY
    };
    Ok(Outcome {
        layer,
        cycles: cycles as u64,
        compares,
        missing,
        elapsed,
        rate,
        decode,
        notes: Vec::new(),
    })
}
