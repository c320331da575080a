//! One transport trait, two implementations: iceoryx2 shared memory between processes
//! (`shm::ShmTransport`) and channels between threads (`inproc::InProcessTransport`).
//! The process loops (`crate::process`) are generic over `Transport`, so the same code runs
//! `tryon capture | sim | render` as three processes or `tryon demo --in-process` on threads.
//!
//! A message is a `FrameHeader` plus a slice of one element type (see `crate::payload`).
//! Topics are typed constants (`POSE`, `BODY`, `GARMENT`, `TOPOLOGY`): a topic cannot be
//! opened with the wrong element type.

pub mod inproc;
pub mod shm;
pub mod wait;

use std::fmt::Debug;
use std::marker::PhantomData;

use iceoryx2::prelude::ZeroCopySend;

use crate::payload::{BodyPayload, FrameHeader, PosePayload};

/// What a slice element must be to travel both ways.
pub trait Element: Copy + Debug + Default + ZeroCopySend + Send + Sync + 'static {}
impl<T: Copy + Debug + Default + ZeroCopySend + Send + Sync + 'static> Element for T {}

/// A named stream of `FrameHeader + [E]` messages.
#[derive(Debug)]
pub struct Topic<E> {
    /// Last part of the service name: `tryon/<session>/<name>`.
    pub name: &'static str,
    /// Messages kept for subscribers that connect later (0 = none).
    pub history: usize,
    /// Queue depth of a lossless subscriber (bounded: shared memory is sized from it).
    pub lossless_depth: usize,
    _e: PhantomData<fn() -> E>,
}

impl<E> Clone for Topic<E> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<E> Copy for Topic<E> {}

impl<E> Topic<E> {
    pub const fn new(name: &'static str, history: usize, lossless_depth: usize) -> Self {
        Self {
            name,
            history,
            lossless_depth,
            _e: PhantomData,
        }
    }
}

/// capture → sim: cleaned poses, one element per tracked body.
pub const POSE: Topic<PosePayload> = Topic::new("pose", 0, 256);
/// sim → render / recorder: the avatar's joint transforms.
pub const BODY: Topic<BodyPayload> = Topic::new("body", 0, 64);
/// sim → render: garment vertex positions then per-triangle strain.
pub const GARMENT: Topic<f32> = Topic::new("garment", 0, 16);
/// sim → render: the garment's triangle list, published once at start-up and kept
/// (history 1) so a renderer that starts or restarts later still gets it.
pub const TOPOLOGY: Topic<u32> = Topic::new("garment-topology", 1, QUEUE_DEPTH);

/// sim → render: a header alone, sent when the sim starts a step, so the renderer spins
/// for the garment frame that follows instead of waking late from a wait (measured on
/// 2 cores: a wake-up on the transport's signal takes 80-100 µs, a spin 20-30 µs).
pub const STEP_STARTED: Topic<u32> = Topic::new("sim-step-started", 0, QUEUE_DEPTH);

/// Messages a subscriber queues before the oldest is overwritten. Small on purpose: every
/// consumer wants the newest frame, a deep queue would only hold stale ones.
pub const QUEUE_DEPTH: usize = 8;
/// Subscribers per topic (render, recorder, a restarted one while the dead one is cleaned).
pub const MAX_SUBSCRIBERS: usize = 4;
/// Publishers per topic (a restarted sim while the dead one is cleaned).
pub const MAX_PUBLISHERS: usize = 2;

#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("session name {0:?}: use 1-64 characters of A-Z a-z 0-9 _ -")]
    BadSession(String),
    #[error("shared-memory node {node:?}: {message}")]
    Node { node: String, message: String },
    #[error("service {service}: {message}")]
    Service { service: String, message: String },
    #[error("service {service}: sending failed: {message}")]
    Send { service: String, message: String },
    #[error("service {service}: receiving failed: {message}")]
    Receive { service: String, message: String },
    #[error("service {service}: message of {len} elements exceeds the {max} it was sized for at start-up")]
    TooLarge {
        service: String,
        len: usize,
        max: usize,
    },
}

pub type Result<T> = std::result::Result<T, TransportError>;

/// Checks a `--session` name (it becomes part of shared-memory file names).
pub fn check_session(name: &str) -> Result<()> {
    let ok = (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if ok {
        Ok(())
    } else {
        Err(TransportError::BadSession(name.to_string()))
    }
}

/// The service name of a topic in a session.
pub fn service_name(session: &str, topic: &str) -> String {
    format!("tryon/{session}/{topic}")
}

/// Result of `Subscribe::receive_latest`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Latest<R> {
    /// What the callback returned for the newest message.
    pub value: R,
    /// Older messages that were waiting and were dropped unread.
    pub drained: usize,
}

/// Sending side of a topic.
pub trait Publish<E: Element> {
    /// Sends `header` with the concatenation of `parts` (so a garment's positions and strain
    /// go out as one message without an intermediate copy). Sets `header.element_count`.
    fn send(&mut self, header: &FrameHeader, parts: &[&[E]]) -> Result<()>;
    /// Delivers kept history to subscribers that connected since the last send. Call it
    /// every loop iteration on topics that are sent rarely (the topology).
    fn update_connections(&mut self) -> Result<()>;
    /// Subscribers currently connected (dead ones disappear once cleaned up).
    fn subscriber_count(&self) -> usize;
}

/// Receiving side of a topic.
pub trait Subscribe<E: Element> {
    /// Drains the queue to the newest message and hands it to `f` (borrowed, no copy);
    /// `None` when nothing arrived. The consumer never builds a backlog.
    fn receive_latest<R>(
        &mut self,
        f: impl FnOnce(&FrameHeader, &[E]) -> R,
    ) -> Result<Option<Latest<R>>>;
    /// Takes the oldest waiting message (for consumers that must see every message).
    fn receive_next<R>(&mut self, f: impl FnOnce(&FrameHeader, &[E]) -> R) -> Result<Option<R>>;
    /// Takes every waiting message, oldest first, handing each to `f` (a sim that fell
    /// behind moves the body through the poses it could not step one by one).
    fn receive_all<R>(&mut self, mut f: impl FnMut(&FrameHeader, &[E]) -> R) -> Result<Vec<R>> {
        let mut out = Vec::new();
        while let Some(r) = self.receive_next(&mut f)? {
            out.push(r);
        }
        Ok(out)
    }
    /// Publishers currently connected.
    fn publisher_count(&self) -> usize;
    /// Blocks until a publisher signals a new message or `timeout` passes; `true` when
    /// signalled. The default (a transport without signals) just sleeps.
    fn wait(&mut self, timeout: std::time::Duration) -> bool {
        std::thread::sleep(timeout);
        false
    }
}

/// A way to open publishers and subscribers of a session's topics.
pub trait Transport {
    type Pub<E: Element>: Publish<E>;
    type Sub<E: Element>: Subscribe<E>;
    /// The `--session` name that keeps two demos on one machine apart.
    fn session(&self) -> &str;
    /// Opens (creating if needed) a publisher able to send slices of up to `max_len`.
    fn publisher<E: Element>(&self, topic: Topic<E>, max_len: usize) -> Result<Self::Pub<E>>;
    /// Opens (creating if needed) a subscriber; `lossless` selects the deep queue
    /// (`Topic::lossless_depth`) for consumers that must see every message.
    fn subscriber<E: Element>(&self, topic: Topic<E>, lossless: bool) -> Result<Self::Sub<E>>;
}
