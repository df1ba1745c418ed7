//! `capstep cmd` and `capstep push`: send a [`CommandRequest`] or a
//! [`PushRequest`] to a running instance. The simulator latches them: a
//! velocity command holds until the next one, a push is applied at the next
//! cycle. Both wait (up to [`CONFIRM_TIMEOUT`]) until the simulator's
//! `Command` / `Push` topic shows the request applied, which also keeps the
//! request's publisher alive until the simulator has read it.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use capstep_interfaces::bus::{Bus, InstanceName, Wake};
use capstep_interfaces::{exit, Command, CommandRequest, Message, Push, PushRequest};

/// How long to wait for the simulator to show the request applied.
pub const CONFIRM_TIMEOUT: Duration = Duration::from_secs(3);

/// Largest push `capstep push` sends, |J| in N·s: a velocity change of
/// 3.7 m/s of the 13.5 kg robot, far beyond any recoverable push (the
/// paper's are 3 and 6 N·s). A larger one is rejected (exit 2): it is a typo
/// or a unit mistake, and clamping it would still knock the robot over.
pub const MAX_PUSH_IMPULSE: f64 = 50.0;

/// `capstep cmd` options.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
Values beyond the balance layer's limits (vx_max, vy_max, vtheta_max of \
[process.balance.params] in the launch file) are clamped to them, with a \
warning, rather than rejected: the command still moves the robot the way \
asked, as fast as it can. Non-finite values are rejected (exit 2).")]
pub struct CmdArgs {
    /// Velocity command V = (Vx m/s, Vy m/s, Vθ rad/s) in the robot's heading frame.
    #[arg(long = "v", value_name = "VX,VY,VTHETA", allow_hyphen_values = true)]
    pub v: String,
    /// Bus instance of the running launch.
    #[arg(long, value_name = "NAME", default_value = capstep_interfaces::bus::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Launch file to read the balance limits from [default: ./launch.toml,
    /// else the built-in one].
    #[arg(long, value_name = "FILE")]
    pub launch: Option<PathBuf>,
}

/// `capstep push` options.
#[derive(Debug, Clone, clap::Args)]
#[command(
    after_help = "Non-finite values, and impulses larger than 50 N·s (MAX_PUSH_IMPULSE), are rejected (exit 2)."
)]
pub struct PushArgs {
    /// Impulse on the trunk, N·s, in the world frame W (x forward, y left, z up).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub impulse: String,
    /// Bus instance of the running launch.
    #[arg(long, value_name = "NAME", default_value = capstep_interfaces::bus::DEFAULT_INSTANCE)]
    pub instance: String,
}

/// Parses `a,b,c` into three finite numbers; `what` names the flag.
pub fn parse_triple(what: &str, s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "{what}: expected three comma-separated numbers, found {:?}",
            s
        ));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        let x: f64 = p
            .parse()
            .map_err(|_| format!("{what}: {p:?} is not a number"))?;
        if !x.is_finite() {
            return Err(format!("{what}: {p} is not finite"));
        }
        *o = x;
    }
    Ok(out)
}

/// Checks the size of a push impulse (N·s, W): |J| ≤ [`MAX_PUSH_IMPULSE`].
pub fn check_impulse(j: [f64; 3]) -> Result<[f64; 3], String> {
    let n = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt();
    if n > MAX_PUSH_IMPULSE {
        let m = capstep_model::robot::Robot::builtin().total_mass();
        return Err(format!(
            "--impulse: |J| = {n:.1} N·s is beyond the largest push, {MAX_PUSH_IMPULSE} N·s \
             (a velocity change of {:.1} m/s of the {m:.1} kg robot); rejected",
            MAX_PUSH_IMPULSE / m
        ));
    }
    Ok(j)
}

/// Clamps each component of V to ±limit; returns the clamped V and one
/// warning per clamped component.
pub fn clamp_velocity(v: [f64; 3], limits: [f64; 3]) -> ([f64; 3], Vec<String>) {
    const NAMES: [(&str, &str, &str); 3] = [
        ("Vx", "vx_max", "m/s"),
        ("Vy", "vy_max", "m/s"),
        ("Vθ", "vtheta_max", "rad/s"),
    ];
    let mut out = v;
    let mut warnings = Vec::new();
    for i in 0..3 {
        let m = limits[i].abs();
        if v[i].abs() > m {
            out[i] = m.copysign(v[i]);
            let (sym, key, unit) = NAMES[i];
            warnings.push(format!(
                "{sym} = {} {unit} is beyond the balance limit {key} = {m} {unit}: clamped to {}",
                v[i], out[i]
            ));
        }
    }
    (out, warnings)
}

/// The balance limits (vx_max, vy_max, vtheta_max): those of the launch
/// file's `[process.balance.params]`, each defaulting to the balance layer's
/// own default.
///
/// A launch file named with `--launch` must be valid; the implicit one
/// (`./launch.toml` or the built-in one) only warns when it is not.
fn balance_limits(launch: Option<&std::path::Path>) -> anyhow::Result<[f64; 3]> {
    let cfg = match crate::load(launch) {
        Ok(c) => Some(c),
        Err(e) if launch.is_none() => {
            eprintln!("capstep cmd: warning: {e}; using the balance layer's default limits");
            None
        }
        Err(e) => return Err(e.into()),
    };
    let params = cfg
        .as_ref()
        .and_then(|c| c.processes.iter().find(|p| p.name == "balance"))
        .and_then(|p| p.params.as_ref());
    let d = capstep_balance::Params::default();
    let get = |k: &str, default: f64| {
        params
            .and_then(|j| j.get(k))
            .and_then(|x| x.as_f64())
            .unwrap_or(default)
    };
    Ok([
        get("vx_max", d.vx_max),
        get("vy_max", d.vy_max),
        get("vtheta_max", d.vtheta_max),
    ])
}

fn instance(name: &str) -> anyhow::Result<InstanceName> {
    InstanceName::new(name).with_context(|| "--instance".to_owned())
}

/// Runs `capstep cmd`.
pub fn cmd(args: CmdArgs) -> anyhow::Result<ExitCode> {
    let v = parse_triple("--v", &args.v).map_err(anyhow::Error::msg)?;
    let inst = instance(&args.instance)?;
    let (v, warnings) = clamp_velocity(v, balance_limits(args.launch.as_deref())?);
    for w in warnings {
        eprintln!("capstep cmd: warning: {w}");
    }
    let req = CommandRequest { seq: seq(), v };
    let applied = send::<CommandRequest, Command>(&inst, "cmd", &req, |c| c.v == v)?;
    report(
        "cmd",
        &inst,
        &format!("V = ({}, {}, {})", v[0], v[1], v[2]),
        applied,
    )
}

/// Runs `capstep push`.
pub fn push(args: PushArgs) -> anyhow::Result<ExitCode> {
    let impulse = parse_triple("--impulse", &args.impulse)
        .and_then(check_impulse)
        .map_err(anyhow::Error::msg)?;
    let inst = instance(&args.instance)?;
    let req = PushRequest {
        seq: seq(),
        impulse,
    };
    let applied =
        send::<PushRequest, Push>(&inst, "push", &req, |p| p.active && p.impulse == impulse)?;
    let what = format!(
        "impulse ({}, {}, {}) N·s",
        impulse[0], impulse[1], impulse[2]
    );
    report("push", &inst, &what, applied)
}

fn report(
    tool: &str,
    inst: &InstanceName,
    what: &str,
    applied: Option<(u64, f64)>,
) -> anyhow::Result<ExitCode> {
    match applied {
        Some((k, t)) => {
            println!(
                "capstep {tool}: {what} applied on instance '{inst}' at cycle {k} (t = {t:.3} s)"
            );
            Ok(ExitCode::from(exit::OK))
        }
        None => {
            eprintln!(
                "capstep {tool}: warning: {what} sent to instance '{inst}', but the simulator did not show it \
                 applied within {} s",
                CONFIRM_TIMEOUT.as_secs()
            );
            Ok(ExitCode::from(exit::OK))
        }
    }
}

/// A sequence number that differs between requests: the wall clock, ns.
fn seq() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Publishes `req` on instance `inst` and waits for a message of topic `E`
/// that satisfies `applied`; returns its (cycle, sim time).
fn send<R: Message, E: Message + capstep_interfaces::bus::HasHeader>(
    inst: &InstanceName,
    role: &str,
    req: &R,
    applied: impl Fn(&E) -> bool,
) -> anyhow::Result<Option<(u64, f64)>> {
    let bus = Bus::open(inst, &format!("{role}-{}", std::process::id()))?;
    let echo = bus.subscriber::<E>()?;
    let publisher = bus.publisher::<R>()?;
    if publisher.subscriber_count() == 0 {
        bail!(
            "no running instance '{inst}': nobody subscribes to {} (start one with `capstep launch --instance {inst}`)",
            inst.service_name(R::TOPIC)
        );
    }
    let ws = bus.waitset()?;
    let waiter = ws.waiter(&[&echo])?;
    // What was published before this request (history) is not a confirmation.
    while echo.try_recv()?.is_some() {}
    publisher.publish(req)?;
    let deadline = Instant::now() + CONFIRM_TIMEOUT;
    while Instant::now() < deadline {
        match waiter.wait(deadline.saturating_duration_since(Instant::now()))? {
            Wake::Stop => break,
            _ => {
                while let Some(m) = echo.try_recv()? {
                    if applied(&m) {
                        let h = m.header();
                        return Ok(Some((h.k, h.t)));
                    }
                }
            }
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triples_parse_and_reject_non_finite() {
        assert_eq!(
            parse_triple("--v", "0.1, -0.05,0").unwrap(),
            [0.1, -0.05, 0.0]
        );
        assert_eq!(parse_triple("--impulse", "1,0,0").unwrap(), [1.0, 0.0, 0.0]);
        for bad in ["inf,0,0", "0,NaN,0", "0,0,-inf", "1e999,0,0"] {
            let e = parse_triple("--v", bad).unwrap_err();
            assert!(e.contains("not finite"), "{bad}: {e}");
        }
        assert!(parse_triple("--v", "1,2").unwrap_err().contains("three"));
        assert!(parse_triple("--v", "1,2,3,4")
            .unwrap_err()
            .contains("three"));
        assert!(parse_triple("--v", "1,x,3")
            .unwrap_err()
            .contains("not a number"));
    }

    #[test]
    fn impulses_beyond_the_largest_push_are_rejected() {
        assert_eq!(check_impulse([0.0, 6.0, 0.0]), Ok([0.0, 6.0, 0.0]));
        assert_eq!(check_impulse([30.0, -40.0, 0.0]), Ok([30.0, -40.0, 0.0]));
        let e = check_impulse([30.0, -40.0, 0.1]).unwrap_err();
        assert!(e.contains("50 N·s") && e.contains("rejected"), "{e}");
        assert!(check_impulse([1e300, 1e300, 0.0]).is_err());
    }

    #[test]
    fn velocities_beyond_the_limits_are_clamped_with_a_warning() {
        let (v, w) = clamp_velocity([0.5, -0.2, 0.1], [0.3, 0.15, 0.5]);
        assert_eq!(v, [0.3, -0.15, 0.1]);
        assert_eq!(w.len(), 2);
        assert!(w[0].contains("vx_max") && w[1].contains("vy_max"), "{w:?}");
        let (v, w) = clamp_velocity([0.3, 0.0, -0.5], [0.3, 0.15, 0.5]);
        assert_eq!(v, [0.3, 0.0, -0.5]);
        assert!(w.is_empty());
    }
}
