//! `capstep replay LOG --verify LAYER`: re-runs a layer's pure core on the
//! logged inputs, cycle by cycle, and compares each output with the logged
//! one leaf by leaf, floats by their bits. The cores are rebuilt from the
//! parameters recorded in the log (`capstep.params`, see
//! [`capstep_logger::meta`]).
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

pub use super::compare::Compare;
use super::read::Log;
use capstep_logger::meta;

/// The layer to verify.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Layer {
    Estimator,
    Balance,
    Motion,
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

/// The parameters of `layer` recorded in the log, read by `parse` (which
/// leaves out the layer's keys since retired, so that a log of an earlier
/// version still rebuilds a core, which may then differ from the logged one).
fn recorded_params<T: DeserializeOwned + Default>(
    log: &Log,
    layer: &str,
    parse: fn(&str) -> serde_json::Result<T>,
) -> anyhow::Result<T> {
    match log.meta(meta::PARAMS, layer) {
        Some(j) if j != meta::DEFAULT => parse(j).with_context(|| {
            format!(
                "{}: the recorded {layer} params do not parse",
                log.path.display()
            )
        }),
        _ => params(log, layer),
    }
}

fn balance_params(log: &Log) -> anyhow::Result<capstep_balance::Params> {
    recorded_params(log, "balance", capstep_balance::Params::from_recorded_json)
}

fn motion_params(log: &Log) -> anyhow::Result<MotionParams> {
    recorded_params(log, "motion", MotionParams::from_recorded_json)
}

fn by_k<T: HasHeader + Copy>(v: &[T]) -> HashMap<u64, T> {
    v.iter().map(|m| (m.header().k, *m)).collect()
}

/// Runs the verification; `repeat` ≥ 1 passes for the throughput measurement.
/// The robot the log was recorded with: its attached `robot.urdf`, with its
/// `robot.toml` if attached (the builtin robot when it has none, as logs
/// before `launch --robot`).
fn recorded_robot(log: &Log) -> anyhow::Result<Robot> {
    match log.urdf.as_deref() {
        Some(text) if text != capstep_model::robot::DEFAULT_URDF => {
            let config = capstep_model::robot::RobotConfig::from_text(
                "the log's robot.toml",
                log.robot_config.as_deref(),
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            Robot::from_urdf_str_with(text, "the log's robot.urdf", &config)
                .map_err(|e| anyhow::anyhow!("{e}"))
        }
        _ => Ok(Robot::builtin()),
    }
}

pub fn verify(log: &Log, layer: Layer, repeat: u32) -> anyhow::Result<Outcome> {
    let t0 = Instant::now();
    let passes = repeat.max(1);
    match layer {
        Layer::Estimator => verify_estimator(log, passes, t0),
        Layer::Balance => verify_balance(log, passes, t0),
        Layer::Motion => verify_motion(log, passes, t0),
    }
}

/// `--verify estimator`: the core re-run over the logged inputs `passes` times; the
/// first pass is compared with the logged outputs.
fn verify_estimator(log: &Log, passes: u32, t0: Instant) -> anyhow::Result<Outcome> {
    let layer = Layer::Estimator;
    let p: capstep_estimator::Params = params(log, "estimator")?;
    let sensors = log.required::<Sensors>("the estimator's input")?;
    let logged = by_k(&log.required::<State>("the estimator's output")?);
    let inputs: Vec<(Sensors, Option<State>)> = sensors
        .iter()
        .map(|s| (*s, logged.get(&s.header.k).copied()))
        .collect();
    let decode = t0.elapsed();
    let robot = recorded_robot(log)?;
    run_passes(layer, passes, decode, inputs.len(), |first| {
        let mut est = Estimator::new(robot.clone(), p)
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

/// `--verify balance`: the core re-run over the logged inputs `passes` times; the
/// first pass is compared with the logged outputs.
fn verify_balance(log: &Log, passes: u32, t0: Instant) -> anyhow::Result<Outcome> {
    let layer = Layer::Balance;
    let p = balance_params(log)?;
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
    let notes = std::cell::RefCell::new(Vec::new());
    let mut o = run_passes(layer, passes, decode, inputs.len(), |first| {
        let balance = Balance::new(p).map_err(|e| anyhow::anyhow!("balance params: {e}"))?;
        let mut layer = BalanceLayer::new(balance);
        let mut c = Compare::new("/step_plan");
        let mut missing = 0;
        let mut inferred = Inferred::default();
        for (s, cmd, l) in &inputs {
            let Some(l) = l else {
                layer.step(s, cmd.as_ref());
                missing += 1;
                continue;
            };
            // StepPlan.v is the V the plan was made for: when it is
            // Command[k]'s, the node had it (no alternative to keep).
            let same_v = |c: &Command| {
                c.v.iter()
                    .zip(&l.v)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            };
            let before = match cmd {
                Some(c) if !same_v(c) => Some(layer.clone()),
                _ => None,
            };
            let mut out = layer.step(s, cmd.as_ref());
            let mut mask = 0;
            if let Some(mut trial) = before.filter(|_| !c.same(l, &out).unwrap_or(false)) {
                let o = trial.step(s, None);
                if c.same(l, &o)? {
                    (layer, out, mask) = (trial, o, NO_COMMAND);
                }
            }
            inferred.count(mask);
            c.check(s.header.k, l, &out)?;
        }
        if first {
            *notes.borrow_mut() = inferred.notes();
        }
        Ok((vec![c], missing, first))
    })?;
    o.notes = notes.into_inner();
    Ok(o)
}

/// `--verify motion`: the core re-run over the logged inputs `passes` times; the
/// first pass is compared with the logged outputs.
fn verify_motion(log: &Log, passes: u32, t0: Instant) -> anyhow::Result<Outcome> {
    let layer = Layer::Motion;
    let p = motion_params(log)?;
    p.validate()
        .map_err(|e| anyhow::anyhow!("recorded motion params: {e}"))?;
    let bp = balance_params(log)?;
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
    let robot = recorded_robot(log)?;
    let mut o = run_passes(layer, passes, decode, inputs.len(), |first| {
        let balance = Balance::new(bp).map_err(|e| anyhow::anyhow!("balance params: {e}"))?;
        let core = MotionCore::new(p, balance, 1.0 / hz, robot.clone());
        let mut ct = Compare::new("/joint_targets");
        let mut cm = Compare::new("/motion_state");
        let mut missing = 0;
        let mut inferred = Inferred::default();
        // The states the node may be in (core, latched V): more than
        // one only after a command change that the node may have
        // seen a cycle late, until the outputs tell them apart.
        let mut candidates = vec![(core, [0.0f64; 3])];
        for (s, cmd, state, plan, logged) in &inputs {
            let plan = if p.open_loop { None } else { *plan };
            let input = |mask: u8, v: [f64; 3]| MotionInput {
                header: s.header,
                plan: plan.filter(|_| mask & NO_PLAN == 0),
                measured: state.filter(|_| mask & NO_STATE == 0),
                v: match cmd {
                    Some(c) if mask & NO_COMMAND == 0 => c.v,
                    _ => v,
                },
                foot_force: s.foot_force,
            };
            let Some((jt, ms)) = logged else {
                for (core, v) in &mut candidates {
                    let i = input(0, *v);
                    core.step(&i);
                    *v = i.v;
                }
                missing += 1;
                continue;
            };
            let present = [
                (state.is_some(), NO_STATE),
                (plan.is_some(), NO_PLAN),
                (cmd.is_some(), NO_COMMAND),
            ]
            .into_iter()
            .filter(|(p, _)| *p)
            .fold(0, |acc, (_, bit)| acc | bit);
            let mut next = Vec::new();
            let mut chosen = None;
            for (core, v) in &candidates {
                let changed = cmd.is_some_and(|c| c.v != *v);
                // When V changes, the node may take it this cycle or
                // later: keep the first match of each.
                let (mut with_cmd, mut without_cmd) = (false, false);
                let masks = std::iter::once(0).chain(MASKS);
                for m in masks.filter(|m| m & !present == 0) {
                    let drops_cmd = m & NO_COMMAND != 0;
                    if drops_cmd && !changed {
                        continue; // same input as without the flag
                    }
                    if (drops_cmd && without_cmd) || (!drops_cmd && with_cmd) {
                        continue;
                    }
                    let mut trial = core.clone();
                    let i = input(m, *v);
                    let o = trial.step(&i);
                    if ct.same(jt, &o.targets)? && cm.same(ms, &o.state)? {
                        chosen.get_or_insert((o, m));
                        next.push((trial, i.v));
                        with_cmd |= !drops_cmd || !changed;
                        without_cmd |= drops_cmd || !changed;
                        if with_cmd && without_cmd {
                            break;
                        }
                    }
                }
            }
            // Bounded: the hypotheses of an early take of the new V
            // come first, the one that has not taken it yet last.
            if next.len() > MAX_CANDIDATES {
                let last = next.pop();
                next.truncate(MAX_CANDIDATES - 1);
                next.extend(last);
            }
            let (out, mask) = match chosen {
                Some(c) => c,
                None => {
                    // No input reproduces the log: report the
                    // difference with the full input, go on from it.
                    let (mut core, v) = candidates.swap_remove(0);
                    let i = input(0, v);
                    let o = core.step(&i);
                    next = vec![(core, i.v)];
                    (o, 0)
                }
            };
            candidates = next;
            inferred.count(mask);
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

/// Input masks: which of a cycle's logged inputs a node ran without.
const NO_STATE: u8 = 1;
const NO_PLAN: u8 = 2;
const NO_COMMAND: u8 = 4;
/// Motion states verify follows at once after a command change.
const MAX_CANDIDATES: usize = 16;
/// The masks to try after the full input, fewest inputs missing first.
const MASKS: [u8; 7] = [1, 2, 4, 3, 5, 6, 7];

/// Which inputs a node ran without, as inferred: a node takes State[k],
/// StepPlan[k] and Command[k] only if they have arrived when it looks, so
/// when the full input does not reproduce the logged output, verify tries
/// the node's fallbacks without them (fewest missing first) and counts
/// the one that does.
#[derive(Debug, Default)]
struct Inferred {
    by_mask: [u64; 8],
}

impl Inferred {
    fn count(&mut self, mask: u8) {
        self.by_mask[usize::from(mask & 7)] += 1;
    }

    fn notes(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (mask, n) in self.by_mask.iter().enumerate().skip(1) {
            if *n == 0 {
                continue;
            }
            let m = mask as u8;
            let names: Vec<&str> = [
                (NO_STATE, "State[k]"),
                (NO_PLAN, "StepPlan[k]"),
                (NO_COMMAND, "Command[k]"),
            ]
            .into_iter()
            .filter(|(b, _)| m & b != 0)
            .map(|(_, n)| n)
            .collect();
            out.push(format!(
                "the node ran {n} cycle(s) without {} (not yet arrived when it took its inputs); verified with that input",
                names.join(" and ")
            ));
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
