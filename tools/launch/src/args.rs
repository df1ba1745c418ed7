//! `capstep launch`'s command line, and how long a node may take to start.

use std::path::PathBuf;
use std::time::Duration;

/// How long a node may take to print `ready`.
pub const READY_TIMEOUT: Duration = Duration::from_secs(20);

/// `capstep launch` options. Flags override the launch file.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
Exit status: 0 the run completed and the robot did not fall; 1 it fell; \
2 bad input (launch file, flags), a process failed to start or died \
unexpectedly; 130 interrupted (SIGINT/SIGTERM) before the run completed.

With no arguments: ./launch.toml, or the built-in launch file, which runs \
the paper's experiment (scenarios/paper-fig5.toml, realtime).")]
pub struct LaunchArgs {
    /// Launch file [default: ./launch.toml, else the built-in one].
    pub launch_file: Option<PathBuf>,
    /// Scenario file (velocity commands, pushes); overrides `scenario`.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Run duration in sim seconds; overrides `duration`.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Step only when the joint targets of the cycle have arrived.
    #[arg(long, conflicts_with = "realtime")]
    pub lockstep: bool,
    /// Pace to the wall clock; late targets are missed deadlines.
    #[arg(long)]
    pub realtime: bool,
    /// MCAP log of every topic (written by the logger process).
    #[arg(long, value_name = "FILE.mcap")]
    pub log: Option<PathBuf>,
    /// Serve every topic live to Foxglove (WebSocket, from the logger
    /// process) on HOST:PORT [default address: 127.0.0.1:8765].
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = capstep_logger::live::DEFAULT_ADDR)]
    pub foxglove: Option<String>,
    /// Where to write the run report [default: a file in the temp directory].
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Bus instance (service prefix capstep/<NAME>/); overrides `instance`.
    #[arg(long, value_name = "NAME")]
    pub instance: Option<String>,
    /// Walk another robot (URDF): its own C, ZMP and step bounds and CoM
    /// height from the description, the launch file's other lengths, times,
    /// forces and gains scaled to it (`capstep robot URDF` shows them).
    #[arg(long, value_name = "URDF")]
    pub robot: Option<PathBuf>,
    /// A robot config completing the URDF (leg joints, limits, foot box).
    #[arg(long, value_name = "ROBOT.toml")]
    pub robot_config: Option<PathBuf>,
    /// Run motion without its hot standby (`standby = false` for every
    /// process): the experiments' trials, which have no faults to survive.
    #[arg(long)]
    pub no_standby: bool,
    /// Lockstep: give each process the launch file's `cpus` as they are
    /// (CPU affinity only; `priority` and `mlock` stay realtime-only).
    /// Without it, a lockstep run leases one free CPU for its chain (the
    /// launch file's `cpus` moved there), so that runs side by side each
    /// get their own (BENCHMARKS.md, "Speed").
    #[arg(long, conflicts_with_all = ["realtime", "no_pin"])]
    pub pin: bool,
    /// Lockstep: no CPU affinity at all (the scheduler places every process).
    #[arg(long, conflicts_with = "realtime")]
    pub no_pin: bool,
}
