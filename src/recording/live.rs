//! A live Foxglove view: a server speaking the Foxglove WebSocket protocol
//! (`foxglove.websocket.v1`: `serverInfo`, `advertise`, `subscribe`/`unsubscribe`, binary
//! message data) with `tungstenite` over std TCP (no async runtime). `tryon sim|demo --foxglove-ws ADDR:PORT` serves the
//! channels a `--record-out` file holds ([`super::sim_output::channels`]), message for
//! message, and two of its own (`/body`, the skinned body mesh, and `/latency`, the sim's
//! step times over its last frames; [`crate::pipeline::LiveStages`]) to the Foxglove app ("Open connection", Foxglove WebSocket, `ws://ADDR:PORT`).
//!
//! The sim pays one atomic load per step while nobody subscribes: encoding happens only
//! for a subscribed channel, and a client's socket is served by a thread of its own that
//! takes the sim's messages from a bounded queue (a slow client loses messages, never
//! stalls the sim).

use crossbeam_channel::{bounded, RecvTimeoutError, Sender};
use std::collections::HashMap;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Error as WsError, Message};

/// How long a client's thread waits for the sim's next message before it reads what the
/// client sent (subscriptions): the first bounds a message's wait in the queue, the
/// second the socket's read.
const SEND_WAIT: Duration = Duration::from_millis(2);
const READ_WAIT: Duration = Duration::from_millis(1);

/// The subprotocol spoken.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// A channel the server advertises.
#[derive(Clone, Debug)]
pub struct LiveChannel {
    pub topic: String,
    pub schema_name: String,
    pub schema: String,
}

struct Client {
    /// Binary message payloads (opcode, subscription, time, data) for the socket.
    tx: Sender<Vec<u8>>,
    /// channel id → subscription id
    subs: HashMap<u32, u32>,
}

#[derive(Default)]
struct Shared {
    clients: Mutex<HashMap<u64, Client>>,
    /// Subscriptions over all clients (the sim's cheap test).
    subscriptions: AtomicUsize,
}

/// The server: bound, accepting on a thread of its own.
pub struct LiveServer {
    shared: Arc<Shared>,
    pub addr: SocketAddr,
}

/// `ADDR:PORT`, or a bare `PORT` meaning loopback.
pub fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    if let Ok(port) = s.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    s.parse::<SocketAddr>()
        .map_err(|e| format!("--foxglove-ws `{s}`: {e} (give ADDR:PORT, or PORT for loopback)"))
}

impl LiveServer {
    /// Binds `addr` and starts accepting; `channels` get ids 1, 2, … in order.
    pub fn start(addr: SocketAddr, channels: Vec<LiveChannel>) -> std::io::Result<LiveServer> {
        let listener = TcpListener::bind(addr)?;
        let addr = listener.local_addr()?;
        let shared = Arc::new(Shared::default());
        let sh = shared.clone();
        let advertise = serde_json::json!({
            "op": "advertise",
            "channels": channels.iter().enumerate().map(|(i, c)| serde_json::json!({
                "id": i + 1, "topic": c.topic, "encoding": "json",
                "schemaName": c.schema_name, "schema": c.schema, "schemaEncoding": "jsonschema",
            })).collect::<Vec<_>>(),
        })
        .to_string();
        std::thread::Builder::new()
            .name("foxglove-ws".into())
            .spawn(move || {
                let mut next = 0u64;
                for stream in listener.incoming().flatten() {
                    next += 1;
                    let (sh, adv, id) = (sh.clone(), advertise.clone(), next);
                    let _ = std::thread::Builder::new()
                        .name("foxglove-ws-client".into())
                        .spawn(move || {
                            match serve(stream, &sh, &adv, id) {
                                // A client that left, with or without a close frame.
                                Ok(())
                                | Err(WsError::ConnectionClosed)
                                | Err(WsError::AlreadyClosed)
                                | Err(WsError::Protocol(_)) => {}
                                Err(WsError::Io(e))
                                    if matches!(
                                        e.kind(),
                                        std::io::ErrorKind::UnexpectedEof
                                            | std::io::ErrorKind::ConnectionReset
                                            | std::io::ErrorKind::BrokenPipe
                                    ) => {}
                                Err(e) => eprintln!("foxglove-ws: client {id}: {e}"),
                            }
                            if let Some(c) = sh.clients.lock().expect("not poisoned").remove(&id) {
                                sh.subscriptions.fetch_sub(c.subs.len(), Ordering::Relaxed);
                            }
                        });
                }
            })?;
        Ok(LiveServer { shared, addr })
    }

    /// Whether any client subscribes to anything (one atomic load).
    pub fn wanted(&self) -> bool {
        self.shared.subscriptions.load(Ordering::Relaxed) > 0
    }

    /// Whether some client subscribes to channel `index` (from 0): a channel that costs
    /// work to encode (the body mesh) is encoded only then.
    pub fn wants(&self, index: usize) -> bool {
        index < 64 && self.subscribed() & (1 << index) != 0
    }

    /// The channels some client subscribes to, bit `index` (from 0) per channel: one
    /// lock for all of a step's channels.
    pub fn subscribed(&self) -> u64 {
        let clients = self.shared.clients.lock().expect("not poisoned");
        let mut bits = 0u64;
        for c in clients.values() {
            for &ch in c.subs.keys() {
                if (1..=64).contains(&ch) {
                    bits |= 1 << (ch - 1);
                }
            }
        }
        bits
    }

    /// Sends message `data` of channel `index` (from 0) with log time `ns` to every client
    /// that subscribes to it.
    pub fn publish(&self, index: usize, ns: u64, data: &[u8]) {
        let ch = index as u32 + 1;
        let clients = self.shared.clients.lock().expect("not poisoned");
        for c in clients.values() {
            if let Some(&sub) = c.subs.get(&ch) {
                let mut m = Vec::with_capacity(13 + data.len());
                m.push(1u8);
                m.extend_from_slice(&sub.to_le_bytes());
                m.extend_from_slice(&ns.to_le_bytes());
                m.extend_from_slice(data);
                // A full queue: the client is behind, the message is dropped for it.
                let _ = c.tx.try_send(m);
            }
        }
    }
}

/// Picks the Foxglove subprotocol in the handshake, or refuses a client that does not
/// offer it.
#[allow(clippy::result_large_err)] // tungstenite's callback type
fn pick_subprotocol(req: &Request, mut resp: Response) -> Result<Response, ErrorResponse> {
    let offered = req
        .headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == SUBPROTOCOL);
    if !offered {
        let mut e = ErrorResponse::new(Some(format!("the client does not speak {SUBPROTOCOL}")));
        *e.status_mut() = StatusCode::BAD_REQUEST;
        return Err(e);
    }
    resp.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        HeaderValue::from_static(SUBPROTOCOL),
    );
    Ok(resp)
}

/// One client: the handshake, `serverInfo` and `advertise`, then the sim's messages out
/// and the client's subscriptions in, on this thread, until the client leaves.
fn serve(stream: TcpStream, sh: &Shared, advertise: &str, id: u64) -> Result<(), WsError> {
    // The client's own messages are small JSON; the bound keeps a bad one from allocating.
    let config = WebSocketConfig::default()
        .max_message_size(Some(16 << 20))
        .max_frame_size(Some(16 << 20));
    let mut ws = tungstenite::accept_hdr_with_config(stream, pick_subprotocol, Some(config))
        .map_err(|e| match e {
            tungstenite::HandshakeError::Failure(e) => e,
            tungstenite::HandshakeError::Interrupted(_) => {
                WsError::Io(std::io::ErrorKind::WouldBlock.into())
            }
        })?;
    let info = serde_json::json!({
        "op": "serverInfo", "name": "tryon", "capabilities": [],
        "supportedEncodings": [], "metadata": {}, "sessionId": id.to_string(),
    });
    ws.send(Message::text(info.to_string()))?;
    ws.send(Message::text(advertise))?;
    ws.get_ref().set_read_timeout(Some(READ_WAIT))?;
    let (tx, rx) = bounded::<Vec<u8>>(32);
    sh.clients.lock().expect("not poisoned").insert(
        id,
        Client {
            tx,
            subs: HashMap::new(),
        },
    );
    loop {
        // Out: what the sim queued (waiting a little for the next one), sent at once.
        match rx.recv_timeout(SEND_WAIT) {
            Ok(m) => {
                ws.write(Message::binary(m))?;
                while let Ok(m) = rx.try_recv() {
                    ws.write(Message::binary(m))?;
                }
                ws.flush()?;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        }
        // In: subscriptions (tungstenite answers pings and closes itself).
        match ws.read() {
            Ok(Message::Text(t)) => on_text(sh, id, t.as_bytes()),
            Ok(Message::Close(_)) => {
                let _ = ws.flush();
                return Ok(());
            }
            Ok(_) => {}
            Err(WsError::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => return Err(e),
        }
    }
}

fn on_text(sh: &Shared, id: u64, payload: &[u8]) {
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(payload) else {
        return;
    };
    let mut clients = sh.clients.lock().expect("not poisoned");
    let Some(c) = clients.get_mut(&id) else {
        return;
    };
    let before = c.subs.len();
    match v["op"].as_str() {
        Some("subscribe") => {
            for s in v["subscriptions"].as_array().into_iter().flatten() {
                if let (Some(sub), Some(ch)) = (s["id"].as_u64(), s["channelId"].as_u64()) {
                    c.subs.insert(ch as u32, sub as u32);
                }
            }
        }
        Some("unsubscribe") => {
            let gone: Vec<u64> = v["subscriptionIds"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|x| x.as_u64())
                .collect();
            c.subs.retain(|_, sub| !gone.contains(&(*sub as u64)));
        }
        _ => {}
    }
    let after = c.subs.len();
    if after > before {
        sh.subscriptions
            .fetch_add(after - before, Ordering::Relaxed);
    } else {
        sh.subscriptions
            .fetch_sub(before - after, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bare_port_means_loopback_and_a_bad_address_names_the_form_wanted() {
        assert_eq!(parse_addr("8765").unwrap().to_string(), "127.0.0.1:8765");
        assert_eq!(parse_addr("0.0.0.0:9").unwrap().to_string(), "0.0.0.0:9");
        assert!(parse_addr("host").unwrap_err().contains("ADDR:PORT"));
    }

    /// A client offering `protocol`: the handshake's result.
    fn connect(
        addr: SocketAddr,
        protocol: Option<&str>,
    ) -> Result<tungstenite::WebSocket<TcpStream>, String> {
        use tungstenite::client::IntoClientRequest;
        let mut req = format!("ws://{addr}").into_client_request().unwrap();
        if let Some(p) = protocol {
            req.headers_mut()
                .insert("Sec-WebSocket-Protocol", HeaderValue::from_str(p).unwrap());
        }
        let stream = TcpStream::connect(addr).unwrap();
        tungstenite::client(req, stream)
            .map(|(ws, _)| ws)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn a_subscribed_client_gets_the_message_with_its_subscription_id_and_others_are_refused() {
        let server = LiveServer::start(
            "127.0.0.1:0".parse().unwrap(),
            vec![LiveChannel {
                topic: "/t".into(),
                schema_name: "s".into(),
                schema: "{}".into(),
            }],
        )
        .unwrap();
        assert!(
            connect(server.addr, None).is_err(),
            "no subprotocol offered"
        );
        let mut ws = connect(server.addr, Some(SUBPROTOCOL)).unwrap();
        let text = |ws: &mut tungstenite::WebSocket<TcpStream>| -> serde_json::Value {
            serde_json::from_str(ws.read().unwrap().to_text().unwrap()).unwrap()
        };
        assert_eq!(text(&mut ws)["op"], "serverInfo");
        let adv = text(&mut ws);
        assert_eq!(adv["channels"][0]["topic"], "/t");
        assert!(!server.wanted());
        let sub = serde_json::json!({"op": "subscribe",
            "subscriptions": [{"id": 42, "channelId": adv["channels"][0]["id"]}]});
        ws.send(Message::text(sub.to_string())).unwrap();
        let t0 = std::time::Instant::now();
        while !server.wants(0) {
            assert!(
                t0.elapsed() < Duration::from_secs(5),
                "subscription not seen"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        server.publish(0, 7, b"{}");
        let m = ws.read().unwrap().into_data();
        assert_eq!(m[0], 1, "message data opcode");
        assert_eq!(u32::from_le_bytes(m[1..5].try_into().unwrap()), 42);
        assert_eq!(u64::from_le_bytes(m[5..13].try_into().unwrap()), 7);
        assert_eq!(&m[13..], b"{}");
        // Leaving takes the subscription with it.
        ws.close(None).unwrap();
        let t0 = std::time::Instant::now();
        while server.wanted() {
            assert!(t0.elapsed() < Duration::from_secs(5), "subscription kept");
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}
