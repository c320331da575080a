//! A live Foxglove view: a server speaking the Foxglove WebSocket protocol
//! (`foxglove.websocket.v1`: `serverInfo`, `advertise`, `subscribe`/`unsubscribe`, binary
//! message data) over plain std TCP. `tryon sim|demo --foxglove-ws ADDR:PORT` serves the
//! channels a `--record-out` file holds ([`super::sim_output::channels`]), message for
//! message, and two of its own (`/body`, the skinned body mesh, and `/latency`, the sim's
//! step times over its last frames; [`crate::pipeline::LiveStages`]) to the Foxglove app ("Open connection", Foxglove WebSocket, `ws://ADDR:PORT`).
//!
//! The sim pays one atomic load per step while nobody subscribes: encoding happens only
//! for a subscribed channel, and a client's socket is written by a thread of its own
//! through a bounded queue (a slow client loses messages, never stalls the sim).

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, SyncSender};
use std::sync::{Arc, Mutex};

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
    tx: SyncSender<Vec<u8>>,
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
                                // A client that goes without a close frame.
                                Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {}
                                Err(e) => eprintln!("foxglove-ws: client {id}: {e}"),
                                Ok(()) => {}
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
        let ch = index as u32 + 1;
        let clients = self.shared.clients.lock().expect("not poisoned");
        clients.values().any(|c| c.subs.contains_key(&ch))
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
                let _ = c.tx.try_send(frame(0x2, &m));
            }
        }
    }
}

/// One unmasked WebSocket frame (server → client), FIN set.
fn frame(opcode: u8, payload: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(payload.len() + 10);
    f.push(0x80 | opcode);
    match payload.len() {
        n if n < 126 => f.push(n as u8),
        n if n <= u16::MAX as usize => {
            f.push(126);
            f.extend_from_slice(&(n as u16).to_be_bytes());
        }
        n => {
            f.push(127);
            f.extend_from_slice(&(n as u64).to_be_bytes());
        }
    }
    f.extend_from_slice(payload);
    f
}

/// The handshake's `Sec-WebSocket-Accept` for `key` (RFC 6455).
pub fn accept_key(key: &str) -> String {
    let mut h = sha1_smol::Sha1::new();
    h.update(key.trim().as_bytes());
    h.update(b"258EAFA5-E914-47DA-95CA-C5AB0DC85B11");
    super::foxglove::base64_encode(&h.digest().bytes())
}

fn serve(stream: TcpStream, sh: &Shared, advertise: &str, id: u64) -> std::io::Result<()> {
    let bad = |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, what.to_string());
    let mut r = BufReader::new(stream.try_clone()?);
    let (mut key, mut protocols) = (None, String::new());
    loop {
        let mut line = String::new();
        if r.read_line(&mut line)? == 0 {
            return Err(bad("closed during the handshake"));
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':') {
            match k.trim().to_ascii_lowercase().as_str() {
                "sec-websocket-key" => key = Some(v.trim().to_string()),
                "sec-websocket-protocol" => protocols = v.to_string(),
                _ => {}
            }
        }
    }
    let mut w = stream.try_clone()?;
    let Some(key) = key else {
        w.write_all(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")?;
        return Err(bad("not a WebSocket request"));
    };
    if !protocols.split(',').any(|p| p.trim() == SUBPROTOCOL) {
        w.write_all(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")?;
        return Err(bad("the client does not speak foxglove.websocket.v1"));
    }
    write!(
        w,
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {}\r\nSec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n",
        accept_key(&key)
    )?;
    let info = serde_json::json!({
        "op": "serverInfo", "name": "tryon", "capabilities": [],
        "supportedEncodings": [], "metadata": {}, "sessionId": id.to_string(),
    });
    w.write_all(&frame(0x1, info.to_string().as_bytes()))?;
    w.write_all(&frame(0x1, advertise.as_bytes()))?;
    // The socket's writer: frames from the sim (and pongs) through a bounded queue.
    let (tx, rx) = sync_channel::<Vec<u8>>(32);
    std::thread::Builder::new()
        .name("foxglove-ws-send".into())
        .spawn(move || {
            for f in rx {
                if w.write_all(&f).is_err() {
                    break;
                }
            }
        })?;
    sh.clients.lock().expect("not poisoned").insert(
        id,
        Client {
            tx: tx.clone(),
            subs: HashMap::new(),
        },
    );
    loop {
        let (opcode, payload) = read_frame(&mut r)?;
        match opcode {
            0x1 => on_text(sh, id, &payload),
            0x8 => {
                let _ = tx.try_send(frame(0x8, &[]));
                return Ok(());
            }
            0x9 => {
                let _ = tx.try_send(frame(0xA, &payload));
            }
            _ => {}
        }
    }
}

/// One client frame (masked, as RFC 6455 wants of clients), continuation frames joined.
fn read_frame(r: &mut impl Read) -> std::io::Result<(u8, Vec<u8>)> {
    let mut out = Vec::new();
    let mut first_op = None;
    loop {
        let mut h = [0u8; 2];
        r.read_exact(&mut h)?;
        let fin = h[0] & 0x80 != 0;
        let op = h[0] & 0x0F;
        let mut len = (h[1] & 0x7F) as u64;
        if len == 126 {
            let mut b = [0u8; 2];
            r.read_exact(&mut b)?;
            len = u16::from_be_bytes(b) as u64;
        } else if len == 127 {
            let mut b = [0u8; 8];
            r.read_exact(&mut b)?;
            len = u64::from_be_bytes(b);
        }
        if len > 16 << 20 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("a client frame of {len} bytes"),
            ));
        }
        let mut mask = [0u8; 4];
        if h[1] & 0x80 != 0 {
            r.read_exact(&mut mask)?;
        }
        let start = out.len();
        out.resize(start + len as usize, 0);
        r.read_exact(&mut out[start..])?;
        for (i, b) in out[start..].iter_mut().enumerate() {
            *b ^= mask[i % 4];
        }
        first_op.get_or_insert(op);
        if fin {
            return Ok((first_op.unwrap_or(op), out));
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
    fn the_accept_key_is_rfc_6455s_and_a_bare_port_means_loopback() {
        assert_eq!(
            accept_key("dGhlIHNhbXBsZSBub25jZQ=="),
            "s3pPLMBiTxaQ9kYGzzhZRbK+xOo="
        );
        assert_eq!(parse_addr("8765").unwrap().to_string(), "127.0.0.1:8765");
        assert_eq!(parse_addr("0.0.0.0:9").unwrap().to_string(), "0.0.0.0:9");
        assert!(parse_addr("host").unwrap_err().contains("ADDR:PORT"));
    }
}
