//! The same behaviour checks on both transports: iceoryx2 shared memory and in-process.

use tryon::payload::{FrameHeader, PosePayload};
use tryon::transport::inproc::InProcessTransport;
use tryon::transport::shm::ShmTransport;
use tryon::transport::{
    Publish, Subscribe, Topic, Transport, TransportError, GARMENT, POSE, QUEUE_DEPTH, TOPOLOGY,
};

fn header(seq: u64) -> FrameHeader {
    FrameHeader {
        sequence: seq,
        ..FrameHeader::default()
    }
}

fn receive_latest_drains_to_the_newest(t: &impl Transport) {
    let mut p = t.publisher(GARMENT, 8).unwrap();
    let mut s = t.subscriber(GARMENT, false).unwrap();
    for seq in 0..3u64 {
        let a = [seq as f32; 3];
        let b = [-(seq as f32); 2];
        p.send(&header(seq), &[&a, &b]).unwrap();
    }
    let got = s
        .receive_latest(|h, d| (h.sequence, h.element_count, d.to_vec()))
        .unwrap()
        .unwrap();
    assert_eq!(got.value, (2, 5, vec![2.0, 2.0, 2.0, -2.0, -2.0]));
    assert_eq!(got.drained, 2);
    assert!(
        s.receive_latest(|_, _| ()).unwrap().is_none(),
        "no backlog left"
    );
}

fn a_slow_subscriber_loses_the_oldest_not_the_newest(t: &impl Transport) {
    let mut p = t.publisher(GARMENT, 8).unwrap();
    let mut s = t.subscriber(GARMENT, false).unwrap();
    for seq in 0..(QUEUE_DEPTH as u64 + 5) {
        p.send(&header(seq), &[&[1.0]]).unwrap();
    }
    let mut seqs = Vec::new();
    while let Some(seq) = s.receive_next(|h, _| h.sequence).unwrap() {
        seqs.push(seq);
    }
    let last = QUEUE_DEPTH as u64 + 4;
    assert_eq!(seqs.last(), Some(&last));
    assert!(seqs.len() <= QUEUE_DEPTH, "{seqs:?}");
}

fn a_late_subscriber_gets_the_kept_history(t: &impl Transport) {
    let mut p = t.publisher(TOPOLOGY, 6).unwrap();
    p.send(&header(1), &[&[0, 1, 2, 0, 2, 3]]).unwrap();
    let mut s = t.subscriber(TOPOLOGY, false).unwrap();
    p.update_connections().unwrap();
    let got = s.receive_latest(|h, d| (h.sequence, d.to_vec())).unwrap();
    assert_eq!(got.unwrap().value, (1, vec![0, 1, 2, 0, 2, 3]));
}

fn a_message_larger_than_sized_at_start_up_is_refused(t: &impl Transport) {
    let mut p = t.publisher(GARMENT, 4).unwrap();
    let e = p.send(&header(0), &[&[0.0; 5]]).unwrap_err();
    assert!(
        matches!(e, TransportError::TooLarge { len: 5, max: 4, .. }),
        "{e}"
    );
}

fn counts_see_the_other_side(t: &impl Transport) {
    let p = t.publisher(POSE, 1).unwrap();
    assert_eq!(p.subscriber_count(), 0);
    let s = t.subscriber(POSE, true).unwrap();
    assert_eq!(p.subscriber_count(), 1);
    assert_eq!(s.publisher_count(), 1);
    drop(s);
    assert_eq!(p.subscriber_count(), 0);
}

fn unique(name: &str) -> String {
    format!("tt-{name}-{}", std::process::id())
}

macro_rules! on_both {
    ($($check:ident),*) => {
        mod shm {
            $(#[test] fn $check() { super::$check(&super::ShmTransport::new(&super::unique(stringify!($check)), "t").unwrap()); })*
        }
        mod in_process {
            $(#[test] fn $check() { super::$check(&super::InProcessTransport::new("t").unwrap()); })*
        }
    };
}

on_both!(
    receive_latest_drains_to_the_newest,
    a_slow_subscriber_loses_the_oldest_not_the_newest,
    a_late_subscriber_gets_the_kept_history,
    a_message_larger_than_sized_at_start_up_is_refused,
    counts_see_the_other_side
);

#[test]
fn a_session_name_that_cannot_be_a_file_name_is_refused() {
    assert!(matches!(
        InProcessTransport::new("a/b"),
        Err(TransportError::BadSession(_))
    ));
    assert!(ShmTransport::new("", "x").is_err());
}

#[test]
fn one_topic_cannot_be_opened_with_two_element_types() {
    const WRONG: Topic<u32> = Topic::new("pose", 0, 4);
    let s = unique("types");
    let shm = ShmTransport::new(&s, "t").unwrap();
    let _ok = shm.publisher(POSE, 1).unwrap();
    assert!(shm.subscriber(WRONG, false).is_err());
    let inproc = InProcessTransport::new("t").unwrap();
    let _ok = inproc.subscriber(POSE, false).unwrap();
    assert!(inproc.publisher(WRONG, 1).is_err());
    let _ = PosePayload::default();
}
