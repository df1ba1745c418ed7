//! In-process tests of ports and waiters on a real iceoryx2 bus (each test its
//! own instance, so they run in parallel).

use std::time::{Duration, Instant};

use super::*;
use crate::messages::{CommandRequest, Sensors, State};

fn bus(tag: &str) -> Bus {
    let name = format!("unit-{}-{tag}", std::process::id());
    Bus::open(&InstanceName::new(&name).unwrap(), "test").unwrap()
}

fn sensors(k: u64) -> Sensors {
    let mut s = Sensors::default();
    s.header.k = k;
    s.header.t = k as f64 * 0.001;
    s
}

#[test]
fn recv_cycle_discards_older_cycles_and_keeps_a_later_one() {
    let bus = bus("cycle");
    let sub = bus.subscriber::<Sensors>().unwrap();
    let publisher = bus.publisher::<Sensors>().unwrap();
    let ws = bus.waitset().unwrap();
    let waiter = ws.waiter(&[&sub]).unwrap();
    for k in [3, 4, 5, 7] {
        assert_eq!(publisher.publish(&sensors(k)).unwrap(), 1);
    }
    let t = Duration::from_secs(1);
    // 3 and 4 are older than 5: discarded.
    assert_eq!(waiter.recv_cycle(&sub, 5, t).unwrap().unwrap().header.k, 5);
    // 6 was skipped: the 7 is reported, and kept.
    match waiter.recv_cycle(&sub, 6, t) {
        Err(BusError::CycleAhead {
            want: 6,
            got: 7,
            topic: "sensors",
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    let (m, origin) = sub.try_recv_from().unwrap().unwrap();
    assert_eq!((m.header.k, origin), (7, publisher.id()));
    assert_eq!(sub.try_recv().unwrap(), None);
}

#[test]
fn a_wait_without_messages_times_out_after_the_timeout() {
    let bus = bus("timeout");
    let sub = bus.subscriber::<State>().unwrap();
    let ws = bus.waitset().unwrap();
    let waiter = ws.waiter(&[&sub]).unwrap();
    let t0 = Instant::now();
    assert_eq!(
        waiter.wait(Duration::from_millis(30)).unwrap(),
        Wake::Timeout
    );
    let dt = t0.elapsed();
    assert!(
        dt >= Duration::from_millis(30) && dt < Duration::from_millis(500),
        "{dt:?}"
    );
    assert_eq!(
        waiter
            .recv_cycle(&sub, 0, Duration::from_millis(10))
            .unwrap(),
        None
    );
}

#[test]
fn a_publish_wakes_the_waiter_and_the_notification_is_drained() {
    let bus = bus("wake");
    let sub = bus.subscriber::<Sensors>().unwrap();
    let publisher = bus.publisher::<Sensors>().unwrap();
    let ws = bus.waitset().unwrap();
    let waiter = ws.waiter(&[&sub]).unwrap();
    publisher.publish(&sensors(1)).unwrap();
    assert_eq!(waiter.wait(Duration::from_secs(1)).unwrap(), Wake::Ready);
    // Drained: the next wait sleeps its full timeout although the message
    // is still pending in the subscriber.
    let t0 = Instant::now();
    assert_eq!(
        waiter.wait(Duration::from_millis(20)).unwrap(),
        Wake::Timeout
    );
    assert!(t0.elapsed() >= Duration::from_millis(20));
    // A timeout of "forever" with a message pending returns at once.
    assert_eq!(
        waiter.recv(&sub, Duration::MAX).unwrap().unwrap().header.k,
        1
    );
}

#[test]
fn waiting_on_a_subscriber_that_is_not_attached_is_an_error() {
    let bus = bus("attach");
    let a = bus.subscriber::<Sensors>().unwrap();
    let b = bus.subscriber::<CommandRequest>().unwrap();
    let ws = bus.waitset().unwrap();
    let waiter = ws.waiter(&[&a]).unwrap();
    let err = waiter.recv(&b, Duration::ZERO).unwrap_err();
    assert!(
        matches!(
            err,
            BusError::NotAttached {
                topic: "cmd_request",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn a_polled_subscriber_receives_without_a_listener_and_cannot_be_waited_on() {
    let bus = bus("polled");
    let polled = bus.polled_subscriber::<Sensors>().unwrap();
    let woken = bus.subscriber::<Sensors>().unwrap();
    let publisher = bus.publisher::<Sensors>().unwrap();
    assert_eq!(publisher.publish(&sensors(3)).unwrap(), 2);
    assert_eq!(polled.try_recv().unwrap().map(|m| m.header.k), Some(3));
    assert_eq!(woken.try_recv().unwrap().map(|m| m.header.k), Some(3));
    let ws = bus.waitset().unwrap();
    let err = ws.waiter(&[&woken, &polled]).err().unwrap();
    assert!(
        matches!(
            err,
            BusError::NotWakeable {
                topic: "sensors",
                ..
            }
        ),
        "{err}"
    );
    // Only the wakeable subscriber's listener is on the topic's event service.
    assert_eq!(publisher.listener_count(), 1);
}

#[test]
fn a_polled_subscriber_made_wakeable_is_notified_from_then_on() {
    let bus = bus("wakeable");
    let sub = bus.polled_subscriber::<Sensors>().unwrap();
    let publisher = bus.publisher::<Sensors>().unwrap();
    publisher.publish(&sensors(1)).unwrap();
    assert_eq!(publisher.listener_count(), 0);
    sub.make_wakeable().unwrap();
    sub.make_wakeable().unwrap();
    assert_eq!(publisher.listener_count(), 1);
    assert_eq!(sub.listener_count(), 1);
    // What came before stays, un-notified.
    assert_eq!(sub.try_recv().unwrap().map(|m| m.header.k), Some(1));
    let ws = bus.waitset().unwrap();
    let waiter = ws.waiter(&[&sub]).unwrap();
    assert_eq!(
        waiter.wait(Duration::from_millis(1)).unwrap(),
        Wake::Timeout
    );
    publisher.publish(&sensors(2)).unwrap();
    assert_eq!(waiter.wait(Duration::from_secs(1)).unwrap(), Wake::Ready);
    assert_eq!(sub.try_recv().unwrap().map(|m| m.header.k), Some(2));
}

#[test]
fn latest_returns_the_newest_and_empties_the_queue() {
    let bus = bus("latest");
    let sub = bus.subscriber::<CommandRequest>().unwrap();
    let publisher = bus.publisher::<CommandRequest>().unwrap();
    for seq in 1..=3 {
        let r = CommandRequest {
            seq,
            v: [0.1 * seq as f64, 0.0, -0.2],
        };
        publisher.publish(&r).unwrap();
    }
    assert_eq!(sub.latest().unwrap().unwrap().seq, 3);
    assert_eq!(sub.latest().unwrap(), None);
    assert_eq!(
        (publisher.subscriber_count(), sub.publisher_count()),
        (1, 1)
    );
}

#[test]
fn a_late_subscriber_gets_the_last_sample_from_the_history() {
    let bus = bus("history");
    let publisher = bus.publisher::<Sensors>().unwrap();
    publisher.publish(&sensors(8)).unwrap();
    publisher.publish(&sensors(9)).unwrap();
    let late = bus.subscriber::<Sensors>().unwrap();
    publisher.connect_late_subscribers().unwrap();
    assert_eq!(late.try_recv().unwrap().unwrap().header.k, 9);
    assert_eq!(late.try_recv().unwrap(), None);
}

#[test]
fn take_cycle_sent_waits_for_a_message_still_on_its_way() {
    let name = format!("unit-{}-sent", std::process::id());
    let bus = bus("sent");
    let sub = bus.polled_subscriber::<Sensors>().unwrap();
    // Without a publisher nothing can be on its way: at once.
    let t0 = Instant::now();
    let far = t0 + Duration::from_secs(5);
    assert_eq!(sub.take_cycle_sent(1, far).unwrap(), None);
    assert!(t0.elapsed() < Duration::from_secs(1));
    let (connected, done) = (std::sync::Barrier::new(2), std::sync::Barrier::new(2));
    std::thread::scope(|s| {
        s.spawn(|| {
            let bus = Bus::open(&InstanceName::new(&name).unwrap(), "test").unwrap();
            let publisher = bus.publisher::<Sensors>().unwrap();
            connected.wait();
            // Delivered 20 ms late, as by a preempted publisher.
            std::thread::sleep(Duration::from_millis(20));
            publisher.publish(&sensors(1)).unwrap();
            done.wait();
        });
        connected.wait();
        assert_eq!(sub.take_cycle_sent(1, far).unwrap().unwrap().header.k, 1);
        // A cycle that is never sent: until the deadline.
        let t0 = Instant::now();
        let soon = t0 + Duration::from_millis(30);
        assert_eq!(sub.take_cycle_sent(2, soon).unwrap(), None);
        assert!(t0.elapsed() >= Duration::from_millis(30));
        done.wait();
    });
}

#[test]
fn a_short_timeout_ends_on_time_not_at_epochs_next_millisecond() {
    let bus = bus("timer");
    let sub = bus.subscriber::<Sensors>().unwrap();
    let ws = bus.waitset().unwrap();
    let waiter = ws.waiter(&[&sub]).unwrap();
    let timeout = Duration::from_micros(200);
    let mut took: Vec<Duration> = (0..21)
        .map(|_| {
            let t0 = Instant::now();
            assert_eq!(waiter.wait(timeout).unwrap(), Wake::Timeout);
            t0.elapsed()
        })
        .collect();
    // Never before the timeout...
    assert!(took.iter().all(|&d| d >= timeout), "{took:?}");
    // ...and not at epoll's next whole millisecond, where every one of them
    // would end without the timer.
    took.sort();
    assert!(took[10] < Duration::from_millis(1), "{took:?}");
    // A notification still wakes it at once, and a long timeout still waits.
    let publisher = bus.publisher::<Sensors>().unwrap();
    publisher.publish(&sensors(1)).unwrap();
    assert_eq!(waiter.wait(Duration::from_secs(5)).unwrap(), Wake::Ready);
    assert_eq!(
        waiter.wait(Duration::from_millis(3)).unwrap(),
        Wake::Timeout
    );
}
