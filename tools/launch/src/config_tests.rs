//! Each error class of `launch.toml`, asserting file, line and key; and the
//! parsing of a good file and of the built-in one.

use std::path::{Path, PathBuf};

use capstep_interfaces::config::ConfigError;

use super::config::{LaunchConfig, Mode, Restart};
use super::plan::{plan, Pin, RunSettings, SIMULATOR};

fn parse(text: &str) -> Result<LaunchConfig, ConfigError> {
    LaunchConfig::parse("t/launch.toml", Path::new("."), text)
}

/// Asserts that `text` fails at `line` with `key`; returns the message.
fn fails(text: &str, line: usize, key: &str) -> String {
    let e = parse(text).expect_err("expected an error");
    assert_eq!(e.file, "t/launch.toml", "{e}");
    assert_eq!((e.line, e.key.as_str()), (line, key), "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("t/launch.toml:{line}: key '{key}': ")),
        "{e}"
    );
    e.message
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("capstep-cfgtest-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn good_file_parses_with_defaults_and_order() {
    let c = parse(
        "control_hz = 125\nphysics_hz = 500.0\nmode = \"realtime\"\ninstance = \"run-1\"\nduration = 2.5\n\
         [process.motion]\nargs = [\"--x\"]\nenv = { A = \"1\" }\nrestart = \"on-failure\"\nmax_restarts = 3\nrestart_window_s = 60\nbackoff_ms = 250\n\
         [process.motion.params]\nxi = 0.25\n\
         [process.helper]\nprogram = [\"sleep\", \"30\"]\nenabled = false\n",
    )
    .unwrap();
    assert_eq!(
        (c.control_hz, c.physics_hz, c.mode),
        (125.0, 500.0, Mode::Realtime)
    );
    assert_eq!(c.instance.as_deref(), Some("run-1"));
    assert_eq!(c.duration, Some(2.5));
    let names: Vec<_> = c.processes.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["motion", "helper"]);
    let m = &c.processes[0];
    assert_eq!(
        (m.line, m.restart, m.max_restarts, m.backoff_ms),
        (6, Restart::OnFailure, 3, 250)
    );
    assert_eq!(m.restart_window_s, 60.0);
    assert_eq!(c.processes[1].restart_window_s, 0.0);
    assert_eq!(m.args, ["--x"]);
    assert_eq!(m.env.get("A").map(String::as_str), Some("1"));
    assert_eq!(m.params, Some(serde_json::json!({"xi": 0.25})));
    let h = &c.processes[1];
    assert!(!h.enabled);
    assert_eq!(
        h.program.as_ref().map(|p| p.value.clone()),
        Some(vec!["sleep".into(), "30".into()])
    );
    assert_eq!(c.enabled().count(), 1);
    let d = parse("").unwrap();
    assert_eq!(
        (d.control_hz, d.physics_hz, d.mode),
        (100.0, 1000.0, Mode::Lockstep)
    );
}

#[test]
fn unknown_keys() {
    let m = fails("control_hz = 100\n\ncontrol_rate = 3\n", 3, "control_rate");
    assert!(m.contains("unknown key"), "{m}");
    fails(
        "[process.balance]\nenabled = true\nprogram_name = \"x\"\n",
        3,
        "program_name",
    );
    fails("[process.balance]\n[process.balance.env]\nA = 1\n", 3, "A");
    fails("[process.motion.params]\nxi = 0.1\nxy = 2\n", 3, "xy");
    fails("[procs.balance]\n", 1, "procs");
}

#[test]
fn wrong_types() {
    fails("control_hz = \"fast\"\n", 1, "control_hz");
    fails("\nmode = 1\n", 2, "mode");
    fails("[process.a]\nenabled = \"yes\"\n", 2, "enabled");
    fails("[process.a]\nargs = [1, 2]\n", 2, "args");
    fails("[process.a]\nmax_restarts = -1\n", 2, "max_restarts");
    fails("[process.a]\nbackoff_ms = 1.5\n", 2, "backoff_ms");
    fails("process = 3\n", 1, "process");
    fails("[process]\na = 3\n", 2, "a");
    fails("[process.a]\nparams = 3\n", 2, "params");
    fails("[process.motion.params]\nxi = \"half\"\n", 2, "xi");
}

#[test]
fn bad_values() {
    for v in ["0", "-100", "nan", "inf", "-inf"] {
        fails(&format!("# rates\ncontrol_hz = {v}\n"), 2, "control_hz");
        fails(&format!("\n\nphysics_hz = {v}\n"), 3, "physics_hz");
    }
    let m = fails("control_hz = 300\nphysics_hz = 1000\n", 2, "physics_hz");
    assert!(m.contains("whole multiple"), "{m}");
    fails("control_hz = 1000\nphysics_hz = 100\n", 2, "physics_hz");
    // Only control_hz given: the default physics rate (1000 Hz) is checked against it.
    fails("control_hz = 300\n", 1, "physics_hz");
    fails("mode = \"fast\"\n", 1, "mode");
    fails("instance = \"a/b\"\n", 1, "instance");
    fails("duration = 0\n", 1, "duration");
    fails("[process.a]\nrestart = \"sometimes\"\n", 2, "restart");
    fails("[process.a]\nprogram = []\n", 2, "program");
    fails("[process.\"a b\"]\n", 1, "a b");
    fails("[process.motion.params]\n\nxi = 2.0\n", 3, "xi");
    fails(
        "[process.simulator.params]\nkp = 1\nphysics_hz = 10\n",
        3,
        "physics_hz",
    );
}

#[test]
fn duplicate_process_names_name_the_second_table() {
    let m = fails(
        "control_hz = 100\n[process.balance]\nargs = []\n\n[process.balance]\nargs = [\"x\"]\n",
        5,
        "balance",
    );
    assert!(m.contains("invalid TOML"), "{m}");
    fails("[process.a]\nargs = []\nargs = [\"x\"]\n", 3, "args");
}

#[test]
fn missing_files() {
    let m = fails("\nscenario = \"no/such/scenario.toml\"\n", 2, "scenario");
    assert!(m.contains("no such file"), "{m}");
    let d = tmpdir("scn");
    std::fs::write(d.join("s.toml"), "duration = 1.0\n").unwrap();
    let c = LaunchConfig::parse("l.toml", &d, "scenario = \"s.toml\"\n").unwrap();
    assert_eq!(c.scenario, Some(d.join("s.toml")));
    let _ = std::fs::remove_dir_all(&d);
}

fn settings() -> RunSettings {
    RunSettings {
        instance: "t1".into(),
        control_hz: 100.0,
        physics_hz: 1000.0,
        mode: Mode::Lockstep,
        scenario: None,
        duration: Some(1.5),
        sim_report: PathBuf::from("/tmp/r.json"),
        log: None,
        foxglove: None,
        nodes: ["simulator", "estimator", "balance", "motion", "logger"]
            .map(String::from)
            .to_vec(),
        pin: Pin::Off,
    }
}

#[test]
fn missing_programs_name_the_program_key() {
    let c =
        parse("[process.a]\nenabled = true\nprogram = \"capstep-no-such-program-xyz\"\n").unwrap();
    let e = plan(&c, &settings(), Path::new("/bin/true")).unwrap_err();
    assert_eq!(
        (e.file.as_str(), e.line, e.key.as_str()),
        ("t/launch.toml", 3, "program"),
        "{e}"
    );
    let c = parse("[process.a]\nprogram = [\"./nope/run.sh\", \"x\"]\n").unwrap();
    let e = plan(&c, &settings(), Path::new("/bin/true")).unwrap_err();
    assert_eq!((e.line, e.key.as_str()), (2, "program"), "{e}");
}

#[test]
fn unknown_nodes_name_their_table() {
    let c = parse("[process.simulator]\n\n[process.recorder]\nargs = []\n").unwrap();
    let e = plan(&c, &settings(), Path::new("/x/capstep")).unwrap_err();
    assert_eq!((e.line, e.key.as_str()), (3, "recorder"), "{e}");
    assert!(e.message.contains("no `node recorder`"), "{e}");
    let c = parse("[process.recorder]\nenabled = false\n[process.helper]\nprogram = \"sleep\"\n")
        .unwrap();
    assert_eq!(
        plan(&c, &settings(), Path::new("/x/capstep"))
            .unwrap()
            .len(),
        1
    );
}

#[test]
fn plan_puts_the_simulator_last_with_the_node_flags() {
    let c = parse(
        "[process.simulator]\nargs = [\"--hold\"]\n[process.simulator.params]\nkp = 300\n\
         [process.sleeper]\nprogram = [\"sleep\", \"30\"]\n",
    )
    .unwrap();
    let p = plan(&c, &settings(), Path::new("/x/capstep")).unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(p[0].name, "sleeper");
    assert!(!p[0].is_node);
    assert_eq!(p[0].args, ["30"]);
    assert_eq!(
        p[0].env.get("CAPSTEP_INSTANCE").map(String::as_str),
        Some("t1")
    );
    let s = &p[1];
    assert_eq!(s.name, SIMULATOR);
    assert_eq!(s.program, Path::new("/x/capstep"));
    assert_eq!(
        s.display(),
        "/x/capstep node simulator --instance t1 --control-hz 100 --physics-hz 1000 --lockstep \
         --params-json {\"kp\":300} --duration 1.5 --report /tmp/r.json --hold"
    );
}

#[test]
fn real_time_keys_apply_in_realtime_mode_only() {
    let c = parse("[process.estimator]\npriority = 80\ncpus = [1]\nmlock = true\n").unwrap();
    let est = |mode| {
        let s = RunSettings { mode, ..settings() };
        let p = plan(&c, &s, Path::new("/x/capstep")).unwrap();
        p.into_iter().find(|q| q.name == "estimator").unwrap()
    };
    let rt = est(Mode::Realtime);
    assert_eq!(rt.rt.priority, Some(80));
    assert_eq!(rt.rt.cpus, Some(vec![1]));
    assert!(rt.env.contains_key(super::rt::MLOCK_ENV));
    let ls = est(Mode::Lockstep);
    assert!(ls.rt.is_empty(), "{:?}", ls.rt);
    assert!(!ls.env.contains_key(super::rt::MLOCK_ENV));
}

#[test]
fn pin_keeps_only_the_affinity_in_lockstep() {
    let c = parse("[process.estimator]\npriority = 80\ncpus = [1]\nmlock = true\n").unwrap();
    let s = RunSettings {
        mode: Mode::Lockstep,
        pin: Pin::LaunchFile,
        ..settings()
    };
    let p = plan(&c, &s, Path::new("/x/capstep")).unwrap();
    let est = p.into_iter().find(|q| q.name == "estimator").unwrap();
    assert_eq!(
        est.rt,
        super::rt::RtSpec {
            cpus: Some(vec![1]),
            ..Default::default()
        }
    );
    assert!(!est.env.contains_key(super::rt::MLOCK_ENV));
}

#[test]
fn a_leased_cpu_moves_the_chain_there_and_the_rest_to_its_home() {
    let c = parse(
        "[process.estimator]\npriority = 80\ncpus = [1]\n\
         [process.balance]\ncpus = [0]\n",
    )
    .unwrap();
    let s = RunSettings {
        pin: Pin::Leased { home: 1, cpu: 0 },
        ..settings()
    };
    let p = plan(&c, &s, Path::new("/x/capstep")).unwrap();
    let cpus = |n: &str| p.iter().find(|q| q.name == n).unwrap().rt.clone();
    let only = |c: usize| super::rt::RtSpec {
        cpus: Some(vec![c]),
        ..Default::default()
    };
    assert_eq!(cpus("estimator"), only(0));
    assert_eq!(cpus("balance"), only(1));
    // Realtime ignores the lease: the launch file's keys as they are.
    let rt = plan(
        &c,
        &RunSettings {
            mode: Mode::Realtime,
            ..s
        },
        Path::new("/x/capstep"),
    )
    .unwrap();
    let est = rt.into_iter().find(|q| q.name == "estimator").unwrap();
    assert_eq!((est.rt.priority, est.rt.cpus), (Some(80), Some(vec![1])));
}

#[test]
fn nodes_get_only_the_flags_they_accept() {
    let c = parse(
        "[process.estimator.params]\nvelocity_window = 4\n\
         [process.balance.params]\nvx_max = 0.2\n\
         [process.motion.params]\nxi = 0.5\n",
    )
    .unwrap();
    let p = plan(&c, &settings(), Path::new("/x/capstep")).unwrap();
    let line = |n: &str| p.iter().find(|q| q.name == n).unwrap().display();
    assert_eq!(
        line("estimator"),
        "/x/capstep node estimator --instance t1 --params-json {\"velocity_window\":4}"
    );
    assert_eq!(
        line("balance"),
        "/x/capstep node balance --instance t1 --params-json {\"vx_max\":0.2}"
    );
    assert_eq!(
        line("motion"),
        "/x/capstep node motion --instance t1 --control-hz 100 --lockstep --params-json {\"xi\":0.5} \
         --balance-params-json {\"vx_max\":0.2}"
    );
    // The console's line: each parameter object as its number of keys.
    let motion = p.iter().find(|q| q.name == "motion").unwrap();
    assert_eq!(
        motion.summary(),
        "/x/capstep node motion --instance t1 --control-hz 100 --lockstep --params-json {1 key} \
         --balance-params-json {1 key}"
    );
    assert!(p.iter().all(|q| q.wait_ready && q.is_node));
    assert!(p
        .iter()
        .all(|q| q.env.get("CAPSTEP_CONTROL_HZ").map(String::as_str) == Some("100")));
}

#[test]
fn the_logger_runs_only_with_a_log_file_and_records_every_layers_params() {
    let c = parse("[process.logger]\n[process.motion.params]\nxi = 0.5\n[process.simulator]\n")
        .unwrap();
    let p = plan(&c, &settings(), Path::new("/x/capstep")).unwrap();
    assert!(p.iter().all(|q| q.name != "logger"));
    let mut s = settings();
    s.log = Some(PathBuf::from("/tmp/run.mcap"));
    s.scenario = Some(PathBuf::from("/s/push.toml"));
    let p = plan(&c, &s, Path::new("/x/capstep")).unwrap();
    assert_eq!(p[0].name, "logger");
    assert!(p[0].wait_ready);
    assert!(p[0].console_input);
    assert_eq!(
        p[0].display(),
        "/x/capstep node logger --instance t1 --control-hz 100 --physics-hz 1000 --lockstep \
         --log /tmp/run.mcap --console-stdin --launch-file t/launch.toml --scenario /s/push.toml \
         --params motion={\"xi\":0.5}"
    );
    assert!(p[1..].iter().all(|q| !q.console_input));
}

/// `--foxglove` alone starts the logger too (the live view, no file); its
/// own params go as --params-json, and are not passed on as a layer's.
#[test]
fn the_live_view_starts_the_logger_without_a_log_file() {
    let c = parse(
        "[process.logger]\n[process.logger.params]\ndisplay_hz = 25.0\n\
         [process.motion.params]\nxi = 0.5\n[process.simulator]\n",
    )
    .unwrap();
    let mut s = settings();
    s.foxglove = Some("127.0.0.1:9000".into());
    let p = plan(&c, &s, Path::new("/x/capstep")).unwrap();
    assert_eq!(p[0].name, "logger");
    assert_eq!(
        p[0].display(),
        "/x/capstep node logger --instance t1 --control-hz 100 --physics-hz 1000 --lockstep \
         --params-json {\"display_hz\":25.0} --foxglove 127.0.0.1:9000 --console-stdin \
         --launch-file t/launch.toml --params motion={\"xi\":0.5}"
    );
    // A bad display rate names its key.
    let e = parse("[process.logger]\n[process.logger.params]\ndisplay_hz = 0.0\n").unwrap_err();
    assert!(e.to_string().contains("display_hz"), "{e}");
    let e = parse("[process.logger]\n[process.logger.params]\nrate = 1.0\n").unwrap_err();
    assert!(e.to_string().contains("rate"), "{e}");
}

#[test]
fn the_built_in_launch_file_parses() {
    // Resolved against a directory holding the scenario it names.
    let d = tmpdir("embedded");
    std::fs::create_dir_all(d.join("scenarios")).unwrap();
    std::fs::write(d.join("scenarios/paper-fig5.toml"), "duration = 1.0\n").unwrap();
    let c = LaunchConfig::parse(super::EMBEDDED_NAME, &d, super::EMBEDDED_LAUNCH).unwrap();
    assert_eq!(c.mode, Mode::Realtime);
    assert_eq!(c.scenario, Some(d.join("scenarios/paper-fig5.toml")));
    let enabled: Vec<_> = c.enabled().map(|p| p.name.as_str()).collect();
    assert_eq!(
        enabled,
        ["simulator", "estimator", "balance", "motion", "logger"]
    );
    let bal = c.processes.iter().find(|p| p.name == "balance").unwrap();
    let j = bal.params.as_ref().unwrap();
    assert_eq!(
        (
            j["vx_max"].as_f64(),
            j["vy_max"].as_f64(),
            j["vtheta_max"].as_f64()
        ),
        (Some(0.3), Some(0.15), Some(0.5))
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// The keys of a params struct's serialized default.
fn keys_of<P: serde::Serialize + Default>() -> Vec<String> {
    let j = serde_json::to_value(P::default()).unwrap();
    let mut k: Vec<String> = j.as_object().unwrap().keys().cloned().collect();
    k.sort();
    k
}

#[test]
fn the_built_in_launch_file_lists_every_layer_parameter() {
    let d = tmpdir("every");
    std::fs::create_dir_all(d.join("scenarios")).unwrap();
    std::fs::write(d.join("scenarios/paper-fig5.toml"), "duration = 1.0\n").unwrap();
    let c = LaunchConfig::parse(super::EMBEDDED_NAME, &d, super::EMBEDDED_LAUNCH).unwrap();
    let listed = |name: &str| {
        let j = c
            .processes
            .iter()
            .find(|p| p.name == name)
            .unwrap()
            .params
            .clone()
            .unwrap();
        let mut k: Vec<String> = j.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    // Rates come from the global settings; paths and poses default to the
    // shared robot model (`launch --robot` sets `urdf` and `robot_config`),
    // and the torque limit to each joint's URDF effort.
    let not_listed = [
        "control_hz",
        "physics_hz",
        "urdf",
        "robot_config",
        "standing",
        "effort",
    ];
    let mut sim = keys_of::<capstep_simulator::SimConfig>();
    sim.retain(|k| !not_listed.contains(&k.as_str()));
    let want = [
        ("simulator", sim),
        ("estimator", keys_of::<capstep_estimator::Params>()),
        ("balance", keys_of::<capstep_balance::Params>()),
        ("motion", keys_of::<capstep_motion::MotionParams>()),
    ];
    for (name, keys) in want {
        assert_eq!(
            listed(name),
            keys,
            "[process.{name}.params] of launch.toml vs the layer's params struct"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The balance layer's defaults are the shipped robot's profile: unit tests
/// of the balance crate run what `launch.toml` ships.
#[test]
fn the_built_in_balance_params_are_the_balance_defaults() {
    let d = tmpdir("balance-defaults");
    std::fs::create_dir_all(d.join("scenarios")).unwrap();
    std::fs::write(d.join("scenarios/paper-fig5.toml"), "duration = 1.0\n").unwrap();
    let c = LaunchConfig::parse(super::EMBEDDED_NAME, &d, super::EMBEDDED_LAUNCH).unwrap();
    let bal = c.processes.iter().find(|p| p.name == "balance").unwrap();
    let p: capstep_balance::Params = serde_json::from_value(bal.params.clone().unwrap()).unwrap();
    assert_eq!(p, capstep_balance::Params::default());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn retired_balance_keys_are_unknown_keys() {
    for key in capstep_balance::params::RETIRED_KEYS {
        let m = fails(
            &format!("[process.balance.params]\nalpha = 0.07\n{key} = 1\n"),
            3,
            key,
        );
        assert!(m.contains("unknown"), "{key}: {m}");
    }
}

#[test]
fn bad_numbers_of_every_kind_name_their_key() {
    for v in ["-1", "-0.5", "nan", "inf", "-inf", "0"] {
        fails(&format!("\nduration = {v}\n"), 2, "duration");
    }
    for v in ["nan", "inf", "-inf"] {
        fails(&format!("[process.motion.params]\nxi = {v}\n"), 2, "xi");
        fails(
            &format!("[process.balance.params]\n\nalpha = {v}\n"),
            3,
            "alpha",
        );
    }
    fails("[process.a]\nbackoff_ms = -5\n", 2, "backoff_ms");
    fails("[process.a]\nmax_restarts = nan\n", 2, "max_restarts");
    fails(
        "[process.a]\nrestart_window_s = -1\n",
        2,
        "restart_window_s",
    );
    fails(
        "[process.a]\nrestart_window_s = \"1m\"\n",
        2,
        "restart_window_s",
    );
}

#[test]
fn a_log_in_a_missing_directory_is_named_before_anything_starts() {
    let m = fails("\n\nlog = \"no/such/dir/run.mcap\"\n", 3, "log");
    assert!(m.contains("no such directory"), "{m}");
    let d = tmpdir("log");
    let c = LaunchConfig::parse("l.toml", &d, "log = \"run.mcap\"\n").unwrap();
    assert_eq!(c.log, Some(d.join("run.mcap")));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_bad_scenario_named_by_the_launch_file_is_named_with_its_own_line_and_key() {
    let d = tmpdir("badscn");
    let cases = [
        (
            "duration = 5\n[[push]]\nat = -1.0\nimpulse = [0, 1, 0]\n",
            3,
            "at",
        ),
        (
            "duration = 5\n[[push]]\nat = 1.0\nimpulse = [0, nan, 0]\n",
            4,
            "impulse",
        ),
        ("duration = -2\n", 1, "duration"),
        ("duration = nan\n", 1, "duration"),
        (
            "duration = 5\n\n[[velocity]]\nat = 1\nv = [0.1, 0]\n",
            5,
            "v",
        ),
        ("duration = 5\nbogus = 1\n", 2, "bogus"),
        (
            "duration = 5\n[[sensor_fault]]\nat = 1\ncycles = -3\nvalue = nan\n",
            4,
            "cycles",
        ),
    ];
    for (text, line, key) in cases {
        let f = d.join("s.toml");
        std::fs::write(&f, text).unwrap();
        let e = LaunchConfig::parse("l.toml", &d, "control_hz = 100\nscenario = \"s.toml\"\n")
            .unwrap_err();
        assert_eq!(
            (e.file.as_str(), e.line, e.key.as_str()),
            (f.display().to_string().as_str(), line, key),
            "{text}: {e}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn only_motion_has_a_standby() {
    let ok = parse("[process.motion]\nrestart = \"on-failure\"\nstandby = true\n").unwrap();
    assert!(ok.processes[0].standby);
    let m = fails("[process.motion]\nstandby = true\n", 2, "standby");
    assert!(m.contains("restart"), "{m}");
    assert!(!parse("[process.motion]\n").unwrap().processes[0].standby);
    let m = fails("[process.balance]\n\nstandby = true\n", 3, "standby");
    assert!(m.contains("only the motion layer"), "{m}");
    fails(
        "[process.motion]\nprogram = [\"/bin/true\"]\nstandby = true\n",
        3,
        "standby",
    );
    fails(
        "[process.motion]\nrestart = \"always\"\nstandby = 1\n",
        3,
        "standby",
    );
}
