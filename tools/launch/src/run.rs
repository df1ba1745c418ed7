//! One run: plan, start in order, watch, stop, clean the bus, report.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use capstep_interfaces::exit;

use super::args::{LaunchArgs, READY_TIMEOUT};
use super::child::{describe_exit, spawn, stop_all, Running, STOP_GRACE};
use super::cleanup::{clean_instance, describe_node};
use super::config::{LaunchConfig, Mode};
use super::faults::Faults;
use super::lease::{self, CpuLease};
use super::node_flags::LOGGER;
use super::output::Console;
use super::plan::{plan, Pin, Planned, RunSettings, SIMULATOR};
use super::report::{LaunchInfo, LaunchReport, LogInfo, SimReport};
use super::status_line::StatusLine;
use super::supervisor::Supervisor;

/// Exit status when SIGINT/SIGTERM ended the run early (128 + SIGINT).
pub const INTERRUPTED: u8 = 130;

const STATUS_EVERY: Duration = Duration::from_millis(250);

/// SIGINT/SIGTERM seen by our handler or by iceoryx2's (the bus installs
/// its own capture, which may replace ours).
fn stopping(stop: &AtomicBool) -> bool {
    stop.load(Ordering::SeqCst) || capstep_interfaces::bus::stop_requested()
}

/// How a run ended, before the report is read.
#[derive(Debug, Clone, PartialEq)]
enum End {
    /// The simulator exited by itself (or, without a simulator, every
    /// process exited with status 0 or the wall duration elapsed).
    Completed,
    Interrupted,
    /// A process failed to start, exited early or was killed: why.
    Failed(String),
}

/// The values of this run: command-line flags over the launch file; and the
/// CPU lease its placement holds, to keep for the run ([`pin_for`]).
fn run_settings(cfg: &LaunchConfig, args: &LaunchArgs) -> (RunSettings, Option<CpuLease>) {
    let instance = args
        .instance
        .clone()
        .or_else(|| cfg.instance.clone())
        .unwrap_or_else(|| capstep_interfaces::bus::DEFAULT_INSTANCE.to_owned());
    let mode = if args.lockstep {
        Mode::Lockstep
    } else if args.realtime {
        Mode::Realtime
    } else {
        cfg.mode
    };
    let sim_report = std::env::temp_dir().join(format!(
        "capstep-{instance}-{}-sim-report.json",
        std::process::id()
    ));
    let (pin, lease) = pin_for(cfg, args, mode);
    let settings = RunSettings {
        instance,
        control_hz: cfg.control_hz,
        physics_hz: cfg.physics_hz,
        mode,
        scenario: args.scenario.clone().or_else(|| cfg.scenario.clone()),
        duration: args.duration.or(cfg.duration),
        sim_report,
        log: args.log.clone().or_else(|| cfg.log.clone()),
        foxglove: args.foxglove.clone(),
        nodes: crate::NODES.iter().map(|n| n.to_string()).collect(),
        pin,
    };
    (settings, lease)
}

/// The CPU the launch file gives the chain: the simulator's first in
/// `cpus`, else the first of any process; `None` when no process has `cpus`.
fn chain_home(cfg: &LaunchConfig) -> Option<usize> {
    let first =
        |p: &super::config::ProcessSpec| p.rt.cpus.as_ref().and_then(|c| c.first().copied());
    let sim = cfg.processes.iter().find(|p| p.name == SIMULATOR);
    sim.and_then(first)
        .or_else(|| cfg.processes.iter().filter(|p| p.enabled).find_map(first))
}

/// Where this run's processes may run, and the CPU lease that holds it
/// (see [`lease`]). A realtime run or `--pin` only marks the chain's CPU as
/// taken, when it is free, so that lockstep runs beside it go elsewhere.
fn pin_for(cfg: &LaunchConfig, args: &LaunchArgs, mode: Mode) -> (Pin, Option<CpuLease>) {
    let Some(home) = chain_home(cfg) else {
        return (Pin::Off, None);
    };
    match mode {
        Mode::Realtime => (Pin::Off, lease::take(home, &[home])),
        Mode::Lockstep if args.no_pin => (Pin::Off, None),
        Mode::Lockstep if args.pin => (Pin::LaunchFile, lease::take(home, &[home])),
        Mode::Lockstep => match lease::take(home, &lease::allowed_cpus()) {
            Some(l) => (Pin::Leased { home, cpu: l.cpu }, Some(l)),
            None => (Pin::Off, None),
        },
    }
}

pub fn run(mut cfg: LaunchConfig, args: LaunchArgs) -> anyhow::Result<ExitCode> {
    // Here rather than in `main`, so that `run_config` (`capstep bench`)
    // honours `--no-standby` as `--pin` (in `RunSettings`) is.
    if args.no_standby {
        for p in &mut cfg.processes {
            p.standby = false;
        }
    }
    let (settings, _lease) = run_settings(&cfg, &args);
    let (instance, mode) = (settings.instance.clone(), settings.mode);
    let sim_report = settings.sim_report.clone();
    let _ = std::fs::remove_file(&sim_report);
    let exe = std::env::current_exe()?;
    let planned = plan(&cfg, &settings, &exe)?;
    if planned.is_empty() {
        anyhow::bail!("{}: no enabled process to launch", cfg.file);
    }
    let report_path = args
        .report
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join(format!("capstep-{instance}-report.json")));

    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())?;
    }
    let console = Console::new();
    if planned.iter().any(|p| p.console_input) {
        // The logger records what the console shows (`/log`).
        console.expect_input();
    }
    console.note(&format!(
        "launch file {}; instance '{instance}', {} mode, control {} Hz, physics {} Hz",
        cfg.file,
        if mode == Mode::Lockstep {
            "lockstep"
        } else {
            "realtime"
        },
        cfg.control_hz,
        cfg.physics_hz
    ));
    if mode == Mode::Lockstep {
        if let Pin::Leased { cpu, .. } = settings.pin {
            console.note(&format!(
                "lockstep: the chain on CPU {cpu} (leased; --no-pin: any CPU)"
            ));
        }
    }
    if let Some(l) = &settings.log {
        if !planned.iter().any(|p| p.name == LOGGER) {
            console.note(&format!(
                "log {}: no logger process is enabled in this launch file; nothing will be recorded",
                l.display()
            ));
        }
    }
    // Stale resources of a previous run of this instance would make the
    // services fail to open (see the bus notes): clean them first.
    match clean_instance(&instance) {
        Ok(nodes) if nodes.iter().any(|n| n.alive) => {
            let list: Vec<_> = nodes.iter().map(describe_node).collect();
            anyhow::bail!(
                "instance '{instance}' is in use by {}; pick another with --instance",
                list.join(", ")
            );
        }
        Ok(_) => {}
        Err(e) => console.note(&e),
    }
    let process_faults = match &settings.scenario {
        Some(p) => capstep_interfaces::scenario::Scenario::load(p)?.process_faults,
        None => Vec::new(),
    };
    let mut children: Vec<Running> = Vec::new();
    let mut sup = Supervisor::new(
        &cfg,
        &planned,
        &instance,
        mode,
        &process_faults,
        console.clone(),
    );
    // A delay fault goes to the process started first, not to a restart.
    let first: Vec<Planned> = planned
        .iter()
        .map(|p| Faults::first_start(&process_faults, p))
        .collect();
    let end = start_and_watch(&first, &settings, &console, &stop, &mut children, &mut sup);
    sup.finish(&mut children);
    stop_all(&mut children, STOP_GRACE, &console);
    sup.close_bus();
    console.finish();
    match clean_instance(&instance) {
        Ok(nodes) => {
            for n in nodes {
                console.note(&format!(
                    "after the run, bus node {} remains",
                    describe_node(&n)
                ));
            }
        }
        Err(e) => console.note(&e),
    }

    let mut report = LaunchReport::new(LaunchInfo {
        file: cfg.file.clone(),
        instance: instance.clone(),
        mode,
        control_hz: cfg.control_hz,
        physics_hz: cfg.physics_hz,
    });
    report.processes = children.iter().map(Running::record).collect();
    report.swaps = sup.swaps.iter().filter(|s| s.ok).count() as u64;
    report.swap_log = std::mem::take(&mut sup.swaps);
    report.restarts = std::mem::take(&mut sup.restarts);
    report.process_faults = std::mem::take(&mut sup.faults.records);
    drop(sup);
    let has_sim = planned.iter().any(|p| p.name == SIMULATOR && p.is_node);
    let (code, outcome) = match &end {
        // The simulator writes its report when stopped too: keep what it saw.
        End::Interrupted => {
            report.sim = SimReport::read(&sim_report).ok();
            (INTERRUPTED, "interrupted".to_owned())
        }
        End::Failed(why) => {
            report.sim = SimReport::read(&sim_report).ok();
            (exit::BAD_INPUT, format!("failed: {why}"))
        }
        End::Completed if !has_sim => (exit::OK, "completed".to_owned()),
        End::Completed => match SimReport::read(&sim_report) {
            Ok(s) => {
                let code = if s.fell { exit::FAILED } else { exit::OK };
                report.sim = Some(s);
                (code, "completed".to_owned())
            }
            Err(e) => (
                exit::BAD_INPUT,
                format!("failed: the simulator wrote no readable report: {e}"),
            ),
        },
    };
    let _ = std::fs::remove_file(&sim_report);
    report.outcome = outcome.clone();
    if let Some(path) = settings
        .log
        .as_ref()
        .filter(|_| planned.iter().any(|p| p.name == LOGGER))
    {
        match LogInfo::read(path) {
            Ok(mut info) => {
                info.logger_ended = children
                    .iter()
                    .filter(|c| c.name == LOGGER && !c.stopped)
                    .find_map(|c| c.exit.as_ref().map(logger_ended));
                console.note(&info.summary());
                report.log = Some(info);
            }
            Err(e) => console.note(&format!("the log is not readable: {e}")),
        }
    }
    summarise(&console, &report, &outcome);
    match report.write(&report_path) {
        Ok(()) => console.note(&format!("report written to {}", report_path.display())),
        Err(e) => {
            console.note(&format!("cannot write the report: {e}"));
            return Ok(ExitCode::from(exit::BAD_INPUT));
        }
    }
    Ok(ExitCode::from(code))
}

/// How a logger that exited by itself ended, for the report.
fn logger_ended(st: &std::process::ExitStatus) -> String {
    let how = describe_exit(st);
    match st.code() {
        Some(c) if c == i32::from(exit::LOG_DISK_FULL) => format!("{how}: its disk is full"),
        _ => how,
    }
}

fn summarise(console: &Console, r: &LaunchReport, outcome: &str) {
    let mut s = format!("run {outcome}");
    if let Some(sim) = &r.sim {
        s += &format!(
            "; sim time {:.3} s, {} cycles, {} missed deadlines, {}",
            sim.sim_time,
            sim.cycles,
            sim.missed_deadlines,
            match sim.fall_time {
                Some(t) if sim.fell => format!("FELL at {t:.3} s"),
                _ if sim.fell => "FELL".to_owned(),
                _ => "did not fall".to_owned(),
            }
        );
    }
    console.note(&s);
}

/// Starts the processes (simulator last, after the others are ready) and
/// watches them until the run ends.
fn start_and_watch(
    planned: &[Planned],
    settings: &RunSettings,
    console: &Arc<Console>,
    stop: &AtomicBool,
    children: &mut Vec<Running>,
    sup: &mut Supervisor,
) -> End {
    let (ready_tx, ready_rx) = mpsc::channel::<String>();
    let mut waiting: Vec<String> = Vec::new();
    let mut sim_started = false;
    for (i, p) in planned.iter().enumerate() {
        let is_sim = p.name == SIMULATOR;
        if is_sim {
            // Everyone else must be subscribed before cycle 0 is published.
            if let Err(end) = wait_ready(&mut waiting, &ready_rx, stop, children) {
                return end;
            }
        }
        let needs_ready = p.wait_ready;
        let tx = needs_ready.then(|| ready_tx.clone());
        match spawn(p, i, console, tx) {
            Ok(r) => {
                if p.env
                    .contains_key(capstep_interfaces::scenario::DelayFaults::ENV)
                {
                    sup.faults.started(&p.name, r.child.id());
                }
                console.note(&format!(
                    "started {} (pid {}): {}",
                    p.name,
                    r.child.id(),
                    p.summary()
                ));
                console.record(&format!("command of {}: {}", p.name, p.display()));
                children.push(r);
            }
            Err(e) => {
                return End::Failed(format!(
                    "{} failed to start: {} ({e})",
                    p.name,
                    p.program.display()
                ))
            }
        }
        if needs_ready {
            waiting.push(p.name.clone());
        }
        sim_started |= is_sim;
    }
    if let Err(end) = wait_ready(&mut waiting, &ready_rx, stop, children) {
        return end;
    }
    sup.open_bus();
    watch(settings, console, stop, children, sim_started, sup)
}

/// Waits until every process in `waiting` has printed `ready`.
fn wait_ready(
    waiting: &mut Vec<String>,
    ready: &mpsc::Receiver<String>,
    stop: &AtomicBool,
    children: &mut [Running],
) -> Result<(), End> {
    let deadline = Instant::now() + READY_TIMEOUT;
    while !waiting.is_empty() {
        if stopping(stop) {
            return Err(End::Interrupted);
        }
        if let Some(end) = early_exit(children) {
            return Err(end);
        }
        if Instant::now() > deadline {
            return Err(End::Failed(format!(
                "{} did not print 'ready' within {} s",
                waiting.join(", "),
                READY_TIMEOUT.as_secs()
            )));
        }
        if let Ok(name) = ready.recv_timeout(Duration::from_millis(20)) {
            waiting.retain(|w| *w != name);
        }
    }
    Ok(())
}

/// Any child that exited while it should be running.
fn early_exit(children: &mut [Running]) -> Option<End> {
    for c in children.iter_mut() {
        if c.poll() {
            let how = c.exit.as_ref().map(describe_exit).unwrap_or_default();
            return Some(End::Failed(format!(
                "{} exited unexpectedly ({how})",
                c.name
            )));
        }
    }
    None
}

fn watch(
    settings: &RunSettings,
    console: &Arc<Console>,
    stop: &AtomicBool,
    children: &mut Vec<Running>,
    has_sim: bool,
    sup: &mut Supervisor,
) -> End {
    let started = Instant::now();
    let mut status = StatusLine::new(&settings.instance);
    let mut last_status = Instant::now();
    loop {
        if stopping(stop) {
            console.note("interrupted: stopping every process");
            return End::Interrupted;
        }
        if has_sim {
            if let Some(sim) = children.iter_mut().find(|c| c.name == SIMULATOR) {
                if sim.poll() {
                    let st = sim.exit.expect("polled");
                    // 0: ran to the end; 1: ran to the end and the robot fell.
                    return match st.code() {
                        Some(0) | Some(1) => End::Completed,
                        _ => End::Failed(format!(
                            "{} exited unexpectedly ({})",
                            SIMULATOR,
                            describe_exit(&st)
                        )),
                    };
                }
            }
            if let Some(why) = sup.tick(children) {
                return End::Failed(why);
            }
        } else {
            if let Some(why) = sup.tick(children) {
                return End::Failed(why);
            }
            let mut all_done = true;
            for c in children.iter_mut().filter(|c| c.retired.is_none()) {
                if !c.poll() {
                    all_done = false;
                } else if let Some(st) = c.exit.filter(|s| !s.success()) {
                    return End::Failed(format!(
                        "{} exited unexpectedly ({})",
                        c.name,
                        describe_exit(&st)
                    ));
                }
            }
            let timed_out = settings
                .duration
                .is_some_and(|d| started.elapsed().as_secs_f64() >= d);
            if all_done || timed_out {
                return End::Completed;
            }
        }
        if last_status.elapsed() >= STATUS_EVERY {
            last_status = Instant::now();
            console.status(status.line(started.elapsed()));
        }
        std::thread::sleep(sup.tick_period());
    }
}
