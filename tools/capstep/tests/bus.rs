//! The bus between real processes: `capstep bus-probe` and `capstep echo`
//! started as children, talking over iceoryx2 under per-test instance names.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant};

use capstep_interfaces::bus::probe::{ProbeSamples, SampleVisitor};
use capstep_interfaces::bus::{nodes, InstanceName};
use capstep_interfaces::{Message, TOPICS};
use serde_json::Value;

const STEP: Duration = Duration::from_secs(20);

/// A unique instance name per test and process, so parallel tests and
/// parallel runs never share a topic.
fn instance(tag: &str) -> String {
    format!("bus-test-{}-{tag}", std::process::id())
}

/// A child process, SIGKILLed on drop so a failing test leaves nothing running.
struct Proc {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
}

impl Proc {
    fn start(args: &[&str]) -> Proc {
        let mut child = Command::new(env!("CARGO_BIN_EXE_capstep"))
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn capstep");
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Proc {
            stdin: child.stdin.take(),
            child,
            lines,
        }
    }

    /// Waits for the next stdout line, failing the test after `STEP`.
    fn expect_line(&self, want: &str) {
        let line = self
            .lines
            .recv_timeout(STEP)
            .expect("no line within the timeout");
        assert_eq!(line, want);
    }

    /// Waits for the exit (failing after `STEP`); returns the exit code and
    /// every remaining stdout line.
    fn finish(mut self) -> (i32, Vec<String>) {
        self.stdin.take(); // EOF on stdin ends a holding publisher
        let deadline = Instant::now() + STEP;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(
                Instant::now() < deadline,
                "capstep did not exit within {STEP:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        let lines = self.lines.iter().collect();
        (status.code().unwrap_or(-1), lines)
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn receiver(inst: &str) -> Proc {
    let p = Proc::start(&[
        "bus-probe",
        "receive",
        "--instance",
        inst,
        "--count",
        "10",
        "--timeout",
        "20",
        "--linger",
        "0.5",
    ]);
    p.expect_line("ready");
    p
}

fn publisher(inst: &str, variant: u64) -> Proc {
    let v = variant.to_string();
    let p = Proc::start(&[
        "bus-probe",
        "publish",
        "--instance",
        inst,
        "--variant",
        &v,
        "--hold",
        "20",
    ]);
    p.expect_line("published");
    p
}

/// Compares each received message with the sample of its type, bit for bit.
struct Expect<'a> {
    received: &'a BTreeMap<String, Value>,
}

impl SampleVisitor for Expect<'_> {
    type Error = String;
    fn visit<T: Message>(&mut self, sample: &T) -> Result<(), String> {
        let json = self
            .received
            .get(T::TOPIC)
            .ok_or(format!("no {} message", T::TOPIC))?;
        let got: T =
            serde_json::from_value(json.clone()).map_err(|e| format!("{}: {e}", T::TOPIC))?;
        // Equal shortest round-trip texts of every float mean equal bits
        // (== would also take -0.0 for 0.0). The message types need not be
        // PartialEq, so this is the whole comparison.
        let (g, w) = (
            serde_json::to_string(&got).unwrap(),
            serde_json::to_string(sample).unwrap(),
        );
        if g != w {
            return Err(format!(
                "{}: not bit-exact:\n got {got:?}\nwant {sample:?}",
                T::TOPIC
            ));
        }
        Ok(())
    }
}

/// Checks that `lines` are exactly one message per topic, each equal to
/// `ProbeSamples::new(variant)`, from ten distinct publishers.
fn assert_samples(lines: &[String], variant: u64) {
    assert_eq!(lines.len(), TOPICS.len(), "{lines:#?}");
    let mut received = BTreeMap::new();
    let mut origins = Vec::new();
    for line in lines {
        let v: Value = serde_json::from_str(line).unwrap();
        let topic = v["topic"].as_str().unwrap().to_owned();
        let origin = v["origin"].as_str().unwrap().to_owned();
        assert_eq!(origin.len(), 32, "{origin}");
        origins.push(origin);
        assert!(
            received.insert(topic.clone(), v["msg"].clone()).is_none(),
            "{topic} twice"
        );
    }
    origins.sort();
    origins.dedup();
    assert_eq!(origins.len(), TOPICS.len());
    ProbeSamples::new(variant)
        .for_each(&mut Expect {
            received: &received,
        })
        .unwrap();
}

#[test]
fn a_message_of_every_type_arrives_bit_exact() {
    let inst = instance("all");
    let rx = receiver(&inst);
    let tx = publisher(&inst, 0);
    let (code, lines) = rx.finish();
    assert_eq!(code, 0);
    assert_samples(&lines, 0);
    assert_eq!(tx.finish().0, 0);
}

#[test]
fn two_instances_never_see_each_others_messages() {
    let (a, b) = (instance("iso-a"), instance("iso-b"));
    let (rx_a, rx_b) = (receiver(&a), receiver(&b));
    let (tx_a, tx_b) = (publisher(&a, 0), publisher(&b, 1));
    // Each receiver lingers 0.5 s after its ten messages: any message of the
    // other instance would show up as an eleventh line.
    let (code_a, lines_a) = rx_a.finish();
    let (code_b, lines_b) = rx_b.finish();
    assert_eq!((code_a, code_b), (0, 0));
    assert_samples(&lines_a, 0);
    assert_samples(&lines_b, 1);
    assert_eq!(tx_a.finish().0, 0);
    assert_eq!(tx_b.finish().0, 0);
}

#[test]
fn echo_prints_the_last_sample_of_a_live_publisher_as_json() {
    let inst = instance("echo");
    let tx = publisher(&inst, 2);
    // Started after the sample was sent: it arrives from the history.
    let echo = Proc::start(&[
        "echo",
        "command",
        "--instance",
        &inst,
        "--count",
        "1",
        "--timeout",
        "20",
    ]);
    let (code, lines) = echo.finish();
    assert_eq!(code, 0);
    let want = ProbeSamples::new(2).command;
    assert_eq!(lines, [serde_json::to_string(&want).unwrap()]);
    assert_eq!(tx.finish().0, 0);

    // Nothing published: exit code 1 after the timeout, no output.
    let idle = Proc::start(&[
        "echo",
        "state",
        "--instance",
        &inst,
        "--count",
        "1",
        "--timeout",
        "0.3",
    ]);
    assert_eq!(idle.finish(), (1, vec![]));
}

#[test]
fn bad_instance_names_and_topics_are_rejected_without_a_panic() {
    for args in [
        ["echo", "state", "--instance", "a/b"],
        ["echo", "state", "--instance", ""],
        ["echo", "no_such_topic", "--instance", "x"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_capstep"))
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("invalid instance name") || err.contains("unknown topic"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn a_relaunch_after_sigkill_cleans_up_and_works() {
    let inst = instance("kill");
    let name = InstanceName::new(&inst).unwrap();
    // A subscriber of every topic, and a publisher whose samples (variant 4)
    // a new subscriber would get from the history if the dead were still known.
    let mut victims = [
        Proc::start(&[
            "bus-probe",
            "receive",
            "--instance",
            &inst,
            "--timeout",
            "20",
        ]),
        Proc::start(&[
            "bus-probe",
            "publish",
            "--instance",
            &inst,
            "--variant",
            "4",
            "--hold",
            "20",
        ]),
    ];
    victims[0].expect_line("ready");
    victims[1].expect_line("published");
    assert_eq!(nodes(&name).unwrap().iter().filter(|n| n.alive).count(), 2);
    for v in &mut victims {
        v.child.kill().unwrap(); // SIGKILL: no chance to clean up
        v.child.wait().unwrap();
    }

    let rx = receiver(&inst);
    let tx = publisher(&inst, 3);
    let (code, lines) = rx.finish();
    assert_eq!(code, 0);
    // Exactly the ten samples of the new publisher, nothing of the dead one.
    assert_samples(&lines, 3);
    assert_eq!(tx.finish().0, 0);
    // The relaunched processes removed the dead node's resources on start-up.
    let left = nodes(&name).unwrap();
    assert!(left.iter().all(|n| n.alive), "{left:?}");
}

#[test]
fn sigint_and_sigterm_stop_a_waiting_process_cleanly() {
    for signal in ["-INT", "-TERM"] {
        let inst = instance(&format!("sig{signal}"));
        let name = InstanceName::new(&inst).unwrap();
        // Blocked in its WaitSet for up to 20 s.
        let p = Proc::start(&[
            "bus-probe",
            "receive",
            "--instance",
            &inst,
            "--timeout",
            "20",
        ]);
        p.expect_line("ready");
        let t0 = Instant::now();
        let pid = p.child.id().to_string();
        let kill = Command::new("kill").args([signal, &pid]).status().unwrap();
        assert!(kill.success());
        let (code, lines) = p.finish();
        assert_eq!((code, lines), (0, vec![]), "{signal}");
        assert!(
            t0.elapsed() < Duration::from_secs(2),
            "{signal}: {:?}",
            t0.elapsed()
        );
        // A clean exit leaves no node behind, not even a dead one.
        assert_eq!(nodes(&name).unwrap(), vec![], "{signal}");
    }
}
