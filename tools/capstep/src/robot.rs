//! `capstep robot URDF [--config ROBOT.toml] [--json]`: checks a robot
//! description and prints what capstep derives from it
//! ([`capstep_model::robot::profile`]). An unusable one exits 2 with the
//! element named.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use capstep_model::robot::profile::{Profile, RoundTrip};
use capstep_model::robot::{Robot, RobotConfig};

/// Flags of `capstep robot`.
#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    /// The robot description (URDF).
    pub urdf: PathBuf,
    /// A robot config completing the URDF: leg joint names, limits, the foot box.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the profile as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: RobotArgs) -> anyhow::Result<ExitCode> {
    let config = match &args.config {
        Some(p) => RobotConfig::load(p).map_err(|e| anyhow::anyhow!("{e}"))?,
        None => RobotConfig::default(),
    };
    // The error's text already holds its cause.
    let robot =
        Robot::from_urdf_file_with(&args.urdf, &config).map_err(|e| anyhow::anyhow!("{e}"))?;
    let r = Report {
        profile: Profile::of(&robot),
        ik_round_trip: RoundTrip::over_workspace(&robot),
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&r).context("profile as JSON")?
        );
    } else {
        print!("{}", text(&r, &args.urdf.display().to_string()));
    }
    Ok(ExitCode::SUCCESS)
}

/// The profile and the IK check, as printed.
#[derive(serde::Serialize)]
struct Report {
    #[serde(flatten)]
    profile: Profile,
    ik_round_trip: RoundTrip,
}

fn text(r: &Report, file: &str) -> String {
    let (p, rt) = (&r.profile, &r.ik_round_trip);
    let hip = if p.spherical_hip {
        "the three hip axes meet: closed-form IK"
    } else {
        "the hip axes are offset: closed-form IK refined against FK"
    };
    format!(
        "robot {name} ({file})\n\
         \x20 mass {mass:.3} kg, trunk {trunk:.3} kg ({share:.0} %), {links} links\n\
         \x20 left leg  {l}\n\
         \x20 right leg {r}\n\
         \x20 {hip}\n\
         \x20 thigh {thigh:.4} m, shank {shank:.4} m, hip spacing {hs:.4} m\n\
         \x20 foot box {fl:.4} x {fw:.4} x {ft:.4} m, ankle {ah:.4} m above the sole, sole centre {sa:.4} m ahead of it\n\
         \x20 standing pose: CoM {h:.4} m above the soles, CoM reference point {b:.4} m\n\
         derived\n\
         \x20 C = sqrt(g / h) = {c:.4} 1/s (eq. 1)\n\
         \x20 ZMP bounds: x [{zx0:.4}, {zx1:.4}] m, y [{zy0:.4}, {zy1:.4}] m about the sole centre\n\
         \x20 reach ahead at the standing hip height {reach:.4} m: step_x [{sx0:.4}, {sx1:.4}] m\n\
         \x20 IK∘FK over the workspace: {poses} poses, {refused} refused, worst error {worst:.1e}\n",
        name = p.name,
        mass = p.mass,
        trunk = p.trunk_mass,
        share = 100.0 * p.trunk_mass / p.mass,
        links = p.links,
        l = p.legs[0].join(" "),
        r = p.legs[1].join(" "),
        thigh = p.thigh,
        shank = p.shank,
        hs = p.hip_spacing,
        fl = p.foot[0],
        fw = p.foot[1],
        ft = p.foot[2],
        ah = p.ankle_height,
        sa = p.sole_ahead,
        h = p.com_height,
        b = p.reference_height,
        c = p.c,
        zx0 = p.zmp_x[0],
        zx1 = p.zmp_x[1],
        zy0 = p.zmp_y[0],
        zy1 = p.zmp_y[1],
        reach = p.reach,
        sx0 = p.step_x[0],
        sx1 = p.step_x[1],
        poses = rt.poses,
        refused = rt.refused,
        worst = rt.worst,
    )
}
