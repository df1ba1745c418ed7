//! `capstep`: one executable for every process of the pipeline and every tool.
//!
//! Exit codes (see `capstep_interfaces::exit`): 0 success, 1 the robot fell or
//! a verification found a difference, 2 bad input or a process failed to start.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use capstep_bench::{self as bench, bus_probe, echo};
use capstep_experiment as experiment;
use capstep_launch::{self as launch, cmd, control_client};
use capstep_logger as logger;
use capstep_replay::{self as replay, balance_eval, plot};

mod robot;

#[derive(Parser)]
#[command(
    name = "capstep",
    version,
    about = "Omnidirectional capture-step walking (Missura & Behnke)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one process of the pipeline (spawned by `capstep launch`).
    #[command(subcommand)]
    Node(NodeCmd),
    /// Start the process set of a launch file, watch it, stop it, report.
    Launch(launch::LaunchArgs),
    /// Send a velocity command V to a running instance.
    #[command(name = "cmd")]
    Velocity(cmd::CmdArgs),
    /// Push the robot of a running instance: an impulse on the trunk.
    Push(cmd::PushArgs),
    /// Print each message of a topic as one JSON line.
    Echo(echo::EchoArgs),
    /// One cycle of the balance law per JSON line on stdin (debugging window).
    BalanceEval(balance_eval::BalanceEvalArgs),
    /// Republish a log on the bus, or re-run a layer on it and compare (--verify).
    Replay(replay::ReplayArgs),
    /// Draw the paper's Fig. 5 from a log: CoM, ZMP and footsteps over time.
    Plot(plot::PlotArgs),
    /// Replace the running motion process of a launched run while it walks.
    Swap(control_client::SwapArgs),
    /// The processes of a launched run: PID, state, uptime, restarts, last cycle.
    Status(control_client::StatusArgs),
    /// Check a robot description (URDF) and print what capstep derives from it.
    Robot(robot::RobotArgs),
    /// Push-recovery experiments of many real lockstep runs: push-map, random-pushes.
    #[command(subcommand)]
    Experiment(experiment::ExperimentCmd),
    /// Measure the process pipeline: realtime latency and CPU, or lockstep speed (--speed).
    Bench(bench::BenchArgs),
    /// End-to-end probes of the bus (for tests), and its floor latency (`bus-probe ring`).
    #[command(subcommand, hide = true)]
    BusProbe(bus_probe::ProbeCmd),
}

#[derive(Subcommand)]
enum NodeCmd {
    /// The estimator: sensors → CoM state c and support sign λ.
    Estimator(capstep_estimator::node::Args),
    /// The balance controller: c, λ, V → step parameters (paper §VI–VII).
    Balance(capstep_balance::node::Args),
    /// The motion generator: step parameters → joint targets (paper §VIII).
    Motion(capstep_motion::node::Args),
    /// The rapier3d simulator: publishes Sensors, Command, Push, GroundTruth; applies JointTargets.
    Simulator(capstep_simulator::node::Args),
    /// The logger: every message of every topic to an MCAP file.
    Logger(logger::Args),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                // The live view's server logs an error for every bad message
                // of a client (and tells that client): a garbage-sending
                // client must not flood the console and the log with them.
                .unwrap_or_else(|_| {
                    tracing_subscriber::EnvFilter::new(
                        "info,foxglove::websocket::connected_client=off",
                    )
                }),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    if let Some(w) = launch::rt::mlock_from_env() {
        tracing::warn!("{w}");
    }
    let cli = Cli::parse();
    let result: anyhow::Result<ExitCode> = match cli.cmd {
        Cmd::Node(node) => match node {
            NodeCmd::Estimator(args) => {
                capstep_estimator::node::run(args).map(|()| ExitCode::SUCCESS)
            }
            NodeCmd::Balance(args) => capstep_balance::node::run(args).map(|()| ExitCode::SUCCESS),
            NodeCmd::Motion(args) => capstep_motion::node::run(args).map(|()| ExitCode::SUCCESS),
            NodeCmd::Simulator(args) => {
                capstep_simulator::node::run(args).map_err(anyhow::Error::from)
            }
            NodeCmd::Logger(args) => logger::run(args, launch::launch_file_for_log),
        },
        Cmd::Launch(args) => launch::main(args),
        Cmd::Velocity(args) => cmd::cmd(args),
        Cmd::Push(args) => cmd::push(args),
        Cmd::Echo(args) => echo::run(args),
        Cmd::BalanceEval(args) => balance_eval::run(args),
        Cmd::Replay(args) => replay::run(args),
        Cmd::Plot(args) => plot::run(args),
        Cmd::Swap(args) => control_client::swap(args),
        Cmd::Status(args) => control_client::status(args),
        Cmd::Robot(args) => robot::run(args),
        Cmd::Experiment(cmd) => experiment::run(cmd),
        Cmd::Bench(args) => bench::run(args),
        Cmd::BusProbe(cmd) => bus_probe::run(cmd),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("capstep: error: {e:#}");
            ExitCode::from(capstep_interfaces::exit::BAD_INPUT)
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    /// The launcher spawns `capstep node NAME` for the names it knows.
    #[test]
    fn the_launchers_node_names_are_this_binarys() {
        let cli = super::Cli::command();
        let node = cli.find_subcommand("node").unwrap();
        let names: Vec<&str> = node.get_subcommands().map(|c| c.get_name()).collect();
        assert_eq!(names, capstep_launch::NODES);
    }
}
