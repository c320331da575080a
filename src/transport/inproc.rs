//! In-process transport: the same topics between threads, over crossbeam channels.
//!
//! It mirrors the iceoryx2 semantics the process loops rely on: every subscriber gets every
//! message until its bounded queue is full, then the oldest is overwritten (safe overflow);
//! `history` messages are kept for late subscribers; the publisher never blocks.
//! Messages are `Arc`ed, so fan-out costs one copy at send, none per subscriber.

use std::any::Any;
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard};

use crossbeam_channel::{Receiver, Sender, TrySendError};

use super::{
    Element, Latest, Publish, Result, Subscribe, Topic, Transport, TransportError, QUEUE_DEPTH,
};
use crate::payload::FrameHeader;

struct Message<E> {
    header: FrameHeader,
    data: Vec<E>,
}

struct Queue<E> {
    id: u64,
    tx: Sender<Arc<Message<E>>>,
    /// The publisher's handle on the same queue, to drop the oldest when it is full.
    rx: Receiver<Arc<Message<E>>>,
}

struct Bus<E> {
    queues: Vec<Queue<E>>,
    history: VecDeque<Arc<Message<E>>>,
    history_size: usize,
    publishers: usize,
    next_id: u64,
}

type Shared<E> = Arc<Mutex<Bus<E>>>;

fn lock<E>(bus: &Shared<E>) -> MutexGuard<'_, Bus<E>> {
    // A thread that panicked while holding the lock left the bus consistent (every
    // operation on it is a few pushes), so carry on with it.
    bus.lock().unwrap_or_else(|p| p.into_inner())
}

/// All topics of one session, shared by the threads of one process. Clone it per thread.
#[derive(Clone)]
pub struct InProcessTransport {
    session: String,
    buses: Arc<Mutex<HashMap<&'static str, Box<dyn Any + Send>>>>,
}

impl std::fmt::Debug for InProcessTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InProcessTransport")
            .field("session", &self.session)
            .finish()
    }
}

impl InProcessTransport {
    pub fn new(session: &str) -> Result<Self> {
        super::check_session(session)?;
        Ok(Self {
            session: session.to_string(),
            buses: Arc::default(),
        })
    }

    fn bus<E: Element>(&self, topic: Topic<E>) -> Result<Shared<E>> {
        let mut buses = self.buses.lock().unwrap_or_else(|p| p.into_inner());
        let entry = buses.entry(topic.name).or_insert_with(|| {
            Box::new(Arc::new(Mutex::new(Bus::<E> {
                queues: Vec::new(),
                history: VecDeque::new(),
                history_size: topic.history,
                publishers: 0,
                next_id: 0,
            })))
        });
        entry
            .downcast_ref::<Shared<E>>()
            .cloned()
            .ok_or_else(|| TransportError::Service {
                service: super::service_name(&self.session, topic.name),
                message: format!(
                    "opened with element type {} but it carries another type",
                    std::any::type_name::<E>()
                ),
            })
    }
}

pub struct InProcessPublisher<E: Element> {
    service: String,
    bus: Shared<E>,
    max_len: usize,
}

pub struct InProcessSubscriber<E: Element> {
    bus: Shared<E>,
    id: u64,
    rx: Receiver<Arc<Message<E>>>,
}

impl Transport for InProcessTransport {
    type Pub<E: Element> = InProcessPublisher<E>;
    type Sub<E: Element> = InProcessSubscriber<E>;

    fn session(&self) -> &str {
        &self.session
    }

    fn publisher<E: Element>(&self, topic: Topic<E>, max_len: usize) -> Result<Self::Pub<E>> {
        let bus = self.bus(topic)?;
        lock(&bus).publishers += 1;
        Ok(InProcessPublisher {
            service: super::service_name(&self.session, topic.name),
            bus,
            max_len: max_len.max(1),
        })
    }

    fn subscriber<E: Element>(&self, topic: Topic<E>, lossless: bool) -> Result<Self::Sub<E>> {
        let bus = self.bus(topic)?;
        let depth = if lossless {
            topic.lossless_depth
        } else {
            QUEUE_DEPTH
        };
        let (tx, rx) = crossbeam_channel::bounded(depth.max(topic.history).max(1));
        let id = {
            let mut b = lock(&bus);
            for m in &b.history {
                let _ = tx.try_send(m.clone());
            }
            b.next_id += 1;
            let id = b.next_id;
            b.queues.push(Queue {
                id,
                tx,
                rx: rx.clone(),
            });
            id
        };
        Ok(InProcessSubscriber { bus, id, rx })
    }
}

impl<E: Element> Publish<E> for InProcessPublisher<E> {
    fn send(&mut self, header: &FrameHeader, parts: &[&[E]]) -> Result<()> {
        let len: usize = parts.iter().map(|p| p.len()).sum();
        if len > self.max_len {
            return Err(TransportError::TooLarge {
                service: self.service.clone(),
                len,
                max: self.max_len,
            });
        }
        let mut data = Vec::with_capacity(len);
        parts.iter().for_each(|p| data.extend_from_slice(p));
        let mut header = *header;
        header.element_count = len as u32;
        let msg = Arc::new(Message { header, data });
        let mut bus = lock(&self.bus);
        for q in &bus.queues {
            let mut m = msg.clone();
            loop {
                match q.tx.try_send(m) {
                    Ok(()) => break,
                    Err(TrySendError::Full(back)) => {
                        let _ = q.rx.try_recv(); // overwrite the oldest
                        m = back;
                    }
                    Err(TrySendError::Disconnected(_)) => break,
                }
            }
        }
        if bus.history_size > 0 {
            if bus.history.len() == bus.history_size {
                bus.history.pop_front();
            }
            bus.history.push_back(msg);
        }
        Ok(())
    }

    fn update_connections(&mut self) -> Result<()> {
        Ok(()) // history is handed over when a subscriber is created
    }

    fn subscriber_count(&self) -> usize {
        lock(&self.bus).queues.len()
    }
}

impl<E: Element> Drop for InProcessPublisher<E> {
    fn drop(&mut self) {
        lock(&self.bus).publishers -= 1;
    }
}

impl<E: Element> Subscribe<E> for InProcessSubscriber<E> {
    fn receive_latest<R>(
        &mut self,
        f: impl FnOnce(&FrameHeader, &[E]) -> R,
    ) -> Result<Option<Latest<R>>> {
        let Ok(mut newest) = self.rx.try_recv() else {
            return Ok(None);
        };
        let mut drained = 0;
        while let Ok(m) = self.rx.try_recv() {
            newest = m;
            drained += 1;
        }
        let value = f(&newest.header, &newest.data);
        Ok(Some(Latest { value, drained }))
    }

    fn receive_next<R>(&mut self, f: impl FnOnce(&FrameHeader, &[E]) -> R) -> Result<Option<R>> {
        Ok(self.rx.try_recv().ok().map(|m| f(&m.header, &m.data)))
    }

    fn publisher_count(&self) -> usize {
        lock(&self.bus).publishers
    }
}

impl<E: Element> Drop for InProcessSubscriber<E> {
    fn drop(&mut self) {
        let id = self.id;
        lock(&self.bus).queues.retain(|q| q.id != id);
    }
}
