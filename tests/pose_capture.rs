//! Capture: replay pacing, looping, UDP input, cleaning in the loop.

use std::time::Duration;
use tryon::capture::{run_capture, Pace, Replay, UdpListener};
use tryon::clean::{CleanConfig, Cleaner};
use tryon::recording::frame_to_json;
use tryon::synth::{synthesize, Motion, SynthOptions};

#[test]
fn replay_keeps_the_recorded_pace_scaled_by_speed() {
    let frames = synthesize(Motion::Walk, 0.5, 30.0, &SynthOptions::default()); // 15 frames, 0.467 s
    let span = frames[14].timestamp_ns - frames[0].timestamp_ns;
    // Each frame is due at its recorded offset over the speed (what the replay sleeps
    // until): the schedule, not the clock, is what a test can assert.
    let mut r = Replay::new(frames.clone(), Pace::Recorded { speed: 4.0 }, false).unwrap();
    let mut due = Vec::new();
    while let Some(f) = r.next() {
        let want =
            Duration::from_nanos(((f.timestamp_ns - frames[0].timestamp_ns) as f64 / 4.0) as u64);
        due.push((r.last_due(), want));
    }
    assert_eq!(due.len(), 15);
    for (got, want) in &due {
        assert_eq!(*got, Some(*want));
    }
    assert_eq!(due[14].1, Duration::from_nanos((span as f64 / 4.0) as u64));
    assert_eq!(
        Pace::Recorded { speed: 1.0 }.due(span),
        Some(Duration::from_nanos(span))
    );
    // As fast as possible: no frame waits.
    let mut r = Replay::new(frames, Pace::AsFastAsPossible, false).unwrap();
    let mut n = 0;
    while r.next().is_some() {
        assert_eq!(r.last_due(), None);
        n += 1;
    }
    assert_eq!(n, 15);
}

#[test]
fn the_capture_loop_cleans_and_hands_frames_to_the_sink() {
    let mut frames = synthesize(Motion::Squat, 1.0, 30.0, &SynthOptions::default());
    frames[10].timestamp_ns = frames[9].timestamp_ns; // a duplicate
    let mut replay = Replay::new(frames, Pace::AsFastAsPossible, false).unwrap();
    let mut source = || replay.next();
    let mut got = Vec::new();
    let mut cleaner = Cleaner::new(CleanConfig::default());
    let s = run_capture(
        &mut source,
        &mut cleaner,
        &mut |f| got.push(f),
        &|| false,
        &mut |_| {},
    );
    assert_eq!(s.frames_in, 30);
    assert_eq!(s.frames_published, 29);
    assert_eq!(got.len(), 29);
    assert_eq!(s.clean.dropped_duplicate_timestamp, 1);
}

#[test]
fn udp_json_datagrams_become_frames_and_garbage_is_counted() {
    let mut l = UdpListener::bind("udp://127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap();
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let frames = synthesize(Motion::TPose, 0.1, 30.0, &SynthOptions::default());
    tx.send_to(b"{not json", addr).unwrap();
    for f in &frames {
        tx.send_to(&frame_to_json(f), addr).unwrap();
    }
    let mut got = Vec::new();
    while let Some(f) = l.recv(Duration::from_millis(500)).unwrap() {
        got.push(f);
        if got.len() == frames.len() {
            break;
        }
    }
    assert_eq!(got, frames);
    assert_eq!(l.stats.rejected, 1);
    assert!(l.last_error.as_deref().unwrap().contains("datagram from"));
}
