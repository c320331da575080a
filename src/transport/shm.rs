//! iceoryx2 shared-memory transport: zero-copy publish-subscribe between processes.
//!
//! Every service is `tryon/<session>/<topic>` with `FrameHeader` as user header and a slice
//! payload sized at start-up (`initial_max_slice_len`). Safe overflow is on: a slow
//! subscriber loses its oldest samples, the publisher never blocks. Any process may start
//! first (`open_or_create`); resources left by killed processes are removed when a node is
//! created (`try_cleanup_dead_nodes`), and a service left half made by a process killed
//! while creating it is removed by the next opener ([`remove_half_made`]), so a killed
//! process never blocks the next start.
//!
//! Beside each topic an event service `<topic>.ready`: the publisher signals every send,
//! so a subscriber with nothing to do blocks in [`Subscribe::wait`] instead of polling
//! (measured on 2 cores: a spinning renderer delayed the capture sharing its core).

use std::mem::MaybeUninit;

use iceoryx2::node::NodeState;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PsFactory;

use super::{
    Element, Latest, Publish, Result, Subscribe, Topic, Transport, TransportError, MAX_PUBLISHERS,
    MAX_SUBSCRIBERS, QUEUE_DEPTH,
};
use crate::payload::FrameHeader;

type Factory<E> = PsFactory<ipc::Service, [E], FrameHeader>;
type EventFactory = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// One iceoryx2 node (one per process) and the session its services belong to.
pub struct ShmTransport {
    node: Node<ipc::Service>,
    session: String,
    /// Dead nodes whose resources were removed when this node started.
    pub cleaned_dead_nodes: u64,
}

impl std::fmt::Debug for ShmTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShmTransport")
            .field("session", &self.session)
            .field("node", &self.node.name().as_str())
            .finish()
    }
}

impl ShmTransport {
    /// Creates this process's node, e.g. `ShmTransport::new("demo", "sim")`. Signal
    /// handling is left to the caller (ctrlc), iceoryx2 installs none.
    pub fn new(session: &str, node_name: &str) -> Result<Self> {
        super::check_session(session)?;
        // Quiet the "no config file" notice and the info lines; real failures still print.
        iceoryx2::prelude::set_log_level_from_env_or(LogLevel::Error);
        let full = format!("tryon-{session}-{node_name}");
        let node_err = |message: String| TransportError::Node {
            node: full.clone(),
            message,
        };
        let name = NodeName::new(&full).map_err(|e| node_err(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| node_err(format!("{e:?}")))?;
        let cleaned = node.try_cleanup_dead_nodes();
        Ok(Self {
            node,
            session: session.to_string(),
            cleaned_dead_nodes: cleaned.cleanups,
        })
    }

    fn factory<E: Element>(&self, topic: Topic<E>) -> Result<(String, Factory<E>)> {
        let service = super::service_name(&self.session, topic.name);
        let f = open_or_create(&service, |name| {
            self.node
                .service_builder(name)
                .publish_subscribe::<[E]>()
                .user_header::<FrameHeader>()
                .enable_safe_overflow(true)
                .history_size(topic.history)
                .subscriber_max_buffer_size(topic.lossless_depth.max(QUEUE_DEPTH))
                .subscriber_max_borrowed_samples(2)
                .max_subscribers(MAX_SUBSCRIBERS)
                .max_publishers(MAX_PUBLISHERS)
                .max_nodes(16)
                .open_or_create()
        })?;
        Ok((service, f))
    }

    /// The `<topic>.ready` event service beside a topic's publish-subscribe service.
    fn event_factory(&self, service: &str) -> Result<EventFactory> {
        open_or_create(&format!("{service}.ready"), |name| {
            self.node
                .service_builder(name)
                .event()
                .max_notifiers(MAX_PUBLISHERS)
                .max_listeners(MAX_SUBSCRIBERS)
                .max_nodes(16)
                .open_or_create()
        })
    }
}

/// Opens or creates the service `service` with `open`, retrying briefly: another process
/// may be creating the same service right now.
fn open_or_create<T, E: std::fmt::Debug>(
    service: &str,
    open: impl Fn(&ServiceName) -> std::result::Result<T, E>,
) -> Result<T> {
    let err = |message: String| TransportError::Service {
        service: service.to_string(),
        message,
    };
    let name: ServiceName = service.try_into().map_err(|e| err(format!("{e:?}")))?;
    let mut last = String::new();
    for _ in 0..50 {
        match open(&name) {
            Ok(f) => return Ok(f),
            Err(e) => last = format!("{e:?}"),
        }
        // iceoryx2 waited its creation timeout on a service still marked as being made:
        // its creator died while making it (nothing else takes that long).
        if last.contains("HangsInCreation") {
            let removed = remove_half_made(service, Config::global_config());
            if removed > 0 {
                eprintln!(
                    "transport: removed {removed} half-made copy of {service} left by a process \
                     killed while it created it"
                );
                continue;
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    Err(err(last))
}

/// Each static config file in iceoryx2's service directory (one per service), with its
/// metadata and the name of the service it describes.
fn static_configs(config: &Config) -> Vec<(std::path::PathBuf, std::fs::Metadata, String)> {
    let dir = std::path::PathBuf::from(config.global.service_dir().to_string());
    let suffix = config
        .global
        .service
        .static_config_storage_suffix
        .to_string();
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let name_of = |text: String| {
        text.lines().find_map(|l| {
            let v = l.trim().strip_prefix("service_name = \"")?;
            Some(v.strip_suffix('"')?.to_string())
        })
    };
    entries
        .flatten()
        .filter(|e| e.path().to_string_lossy().ends_with(&suffix))
        .filter_map(|e| {
            let meta = e.metadata().ok()?;
            let name = name_of(std::fs::read_to_string(e.path()).ok()?)?;
            Some((e.path(), meta, name))
        })
        .collect()
}

/// Removes the static config of `service` when it is still marked as being made (iceoryx2
/// makes it owner read-write while it creates the service and read-only once done) and
/// older than the creation timeout: its creator was killed in between, and every later
/// open would wait for it and fail with `HangsInCreation`. Returns the files removed.
fn remove_half_made(service: &str, config: &Config) -> usize {
    use std::os::unix::fs::PermissionsExt;
    static_configs(config)
        .into_iter()
        .filter(|(_, meta, name)| {
            let age = meta.modified().ok().and_then(|m| m.elapsed().ok());
            name == service
                && meta.permissions().mode() & 0o777 == 0o600
                && age.is_some_and(|a| a >= config.global.creation_timeout)
        })
        .filter(|(path, _, _)| std::fs::remove_file(path).is_ok())
        .count()
}

/// The static config files of the services whose name starts with `prefix` (for
/// instance `tryon/<session>/`): one per service, in iceoryx2's service directory.
pub fn static_config_files(prefix: &str) -> Vec<std::path::PathBuf> {
    static_configs(Config::global_config())
        .into_iter()
        .filter(|(_, _, name)| name.starts_with(prefix))
        .map(|(path, _, _)| path)
        .collect()
}

/// Counts nodes of any session whose process died (the next node creation removes them).
pub fn dead_node_count() -> usize {
    let mut dead = 0;
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(_) = state {
            dead += 1;
        }
        CallbackProgression::Continue
    });
    dead
}

pub struct ShmPublisher<E: Element> {
    service: String,
    factory: Factory<E>,
    port: Publisher<ipc::Service, [E], FrameHeader>,
    ready: Notifier<ipc::Service>,
    max_len: usize,
}

pub struct ShmSubscriber<E: Element> {
    service: String,
    factory: Factory<E>,
    port: Subscriber<ipc::Service, [E], FrameHeader>,
    ready: Listener<ipc::Service>,
}

impl Transport for ShmTransport {
    type Pub<E: Element> = ShmPublisher<E>;
    type Sub<E: Element> = ShmSubscriber<E>;

    fn session(&self) -> &str {
        &self.session
    }

    fn publisher<E: Element>(&self, topic: Topic<E>, max_len: usize) -> Result<ShmPublisher<E>> {
        let (service, factory) = self.factory(topic)?;
        let port = factory
            .publisher_builder()
            .initial_max_slice_len(max_len.max(1))
            .max_loaned_samples(2)
            .create()
            .map_err(|e| TransportError::Service {
                service: service.clone(),
                message: format!("publisher: {e:?}"),
            })?;
        let ready = self
            .event_factory(&service)?
            .notifier_builder()
            .create()
            .map_err(|e| TransportError::Service {
                service: service.clone(),
                message: format!("notifier: {e:?}"),
            })?;
        Ok(ShmPublisher {
            service,
            factory,
            port,
            ready,
            max_len: max_len.max(1),
        })
    }

    fn subscriber<E: Element>(&self, topic: Topic<E>, lossless: bool) -> Result<ShmSubscriber<E>> {
        let (service, factory) = self.factory(topic)?;
        let depth = if lossless {
            topic.lossless_depth
        } else {
            QUEUE_DEPTH
        };
        let port = factory
            .subscriber_builder()
            .buffer_size(depth.max(topic.history).max(1))
            .history_request(topic.history)
            .create()
            .map_err(|e| TransportError::Service {
                service: service.clone(),
                message: format!("subscriber: {e:?}"),
            })?;
        let ready = self
            .event_factory(&service)?
            .listener_builder()
            .create()
            .map_err(|e| TransportError::Service {
                service: service.clone(),
                message: format!("listener: {e:?}"),
            })?;
        Ok(ShmSubscriber {
            service,
            factory,
            port,
            ready,
        })
    }
}

impl<E: Element> Publish<E> for ShmPublisher<E> {
    fn send(&mut self, header: &FrameHeader, parts: &[&[E]]) -> Result<()> {
        let len: usize = parts.iter().map(|p| p.len()).sum();
        if len > self.max_len {
            return Err(TransportError::TooLarge {
                service: self.service.clone(),
                len,
                max: self.max_len,
            });
        }
        let send_err = |message: String| TransportError::Send {
            service: self.service.clone(),
            message,
        };
        let mut sample = self
            .port
            .loan_slice_uninit(len)
            .map_err(|e| send_err(format!("loan of {len} elements: {e:?}")))?;
        let mut h = *header;
        h.element_count = len as u32;
        *sample.user_header_mut() = h;
        let dst: &mut [MaybeUninit<E>] = sample.payload_mut();
        let mut at = 0;
        for part in parts {
            for (d, s) in dst[at..at + part.len()].iter_mut().zip(part.iter()) {
                d.write(*s);
            }
            at += part.len();
        }
        // SAFETY: the loop above wrote all `len` elements (`at == len`).
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(|e| send_err(format!("{e:?}")))?;
        // The sample is delivered; a failed wake-up only costs the listener its poll period.
        let _ = self.ready.notify();
        Ok(())
    }

    fn update_connections(&mut self) -> Result<()> {
        self.port
            .update_connections()
            .map_err(|e| TransportError::Send {
                service: self.service.clone(),
                message: format!("update connections: {e:?}"),
            })
    }

    fn subscriber_count(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }
}

impl<E: Element> ShmSubscriber<E> {
    fn recv(&self) -> Result<Option<iceoryx2::sample::Sample<ipc::Service, [E], FrameHeader>>> {
        self.port.receive().map_err(|e| TransportError::Receive {
            service: self.service.clone(),
            message: format!("{e:?}"),
        })
    }
}

impl<E: Element> Subscribe<E> for ShmSubscriber<E> {
    fn receive_latest<R>(
        &mut self,
        f: impl FnOnce(&FrameHeader, &[E]) -> R,
    ) -> Result<Option<Latest<R>>> {
        let Some(mut newest) = self.recv()? else {
            return Ok(None);
        };
        let mut drained = 0;
        while let Some(s) = self.recv()? {
            newest = s; // the older sample goes back to the publisher here
            drained += 1;
        }
        let value = f(newest.user_header(), newest.payload());
        Ok(Some(Latest { value, drained }))
    }

    fn receive_next<R>(&mut self, f: impl FnOnce(&FrameHeader, &[E]) -> R) -> Result<Option<R>> {
        Ok(self.recv()?.map(|s| f(s.user_header(), s.payload())))
    }

    fn publisher_count(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    fn wait(&mut self, timeout: std::time::Duration) -> bool {
        // `Listener::timed_wait` wakes no sooner than 8 ms here whatever the timeout
        // (measured), so the listener's descriptor is polled with ppoll's own timeout.
        use iceoryx2_bb_posix::file_descriptor::FileDescriptorBased;
        // SAFETY: the raw descriptor is only polled, never closed or kept; the listener
        // owns it for as long as `self` lives.
        let fd = unsafe { self.ready.file_descriptor().native_handle() };
        let mut pfd = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        let ts = libc::timespec {
            tv_sec: timeout.as_secs() as libc::time_t,
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: one pollfd on a live descriptor, a valid timespec, no signal mask.
        let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
        if r > 0 {
            let _ = self.ready.try_wait(|_| {}); // drain the signals
            true
        } else {
            false
        }
    }
}
