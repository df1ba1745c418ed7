//! The live view: every channel of the log served over the Foxglove
//! WebSocket protocol by the Foxglove SDK's server, with sim time.
//!
//! Off the real-time path: the server runs on the SDK's tokio threads in the
//! logger process, which has no real-time priority and no deadline. The
//! logger hands it the bytes it has already encoded for the file; the SDK
//! queues them per subscribed client and drops the oldest when a client is
//! slow (`message_backlog_size`), so a slow, stuck or malicious client never
//! holds the logger back, and the pipeline never waits for the logger's
//! clients (in lockstep it waits only for the file, within `LOG_LAG`).
//! A client that subscribes to `/robot_description` gets the URDF at once.

use std::collections::HashMap;
use std::sync::Arc;

use anyhow::Context as _;
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use super::channels::ROBOT_DESCRIPTION_TOPIC;
use super::writer::ChannelSpec;

/// Default address of `capstep launch --foxglove`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Messages queued per client before the oldest are dropped.
const BACKLOG: usize = 4096;

/// `HOST:PORT` of the server.
pub fn parse_addr(addr: &str) -> Result<(String, u16), String> {
    let (host, port) = addr
        .rsplit_once(':')
        .ok_or_else(|| format!("expected HOST:PORT, got {addr:?}"))?;
    let port: u16 = port
        .parse()
        .map_err(|_| format!("expected HOST:PORT with a port 0-65535, got {addr:?}"))?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        return Err(format!("expected HOST:PORT, got {addr:?}"));
    }
    Ok((host.to_owned(), port))
}

/// Sends the URDF to each client that subscribes to `/robot_description`.
struct Urdf {
    channel: Arc<RawChannel>,
    message: Vec<u8>,
}

impl ServerListener for Urdf {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        if channel.topic() == ROBOT_DESCRIPTION_TOPIC {
            self.channel.log_to_sink(&self.message, client.sink_id());
        }
    }
}

/// The running server and its channels.
pub struct Live {
    server: foxglove::WebSocketServerHandle,
    channels: HashMap<String, Arc<RawChannel>>,
    _ctx: Arc<Context>,
    time: u64,
}

impl Live {
    /// Serves `specs` on `addr` (`HOST:PORT`); `urdf` is the
    /// `/robot_description` message.
    pub fn start(addr: &str, specs: &[ChannelSpec], urdf: Vec<u8>) -> anyhow::Result<Self> {
        let (host, port) = parse_addr(addr).map_err(|e| anyhow::anyhow!("--foxglove: {e}"))?;
        let ctx = Context::new();
        let mut channels = HashMap::new();
        for s in specs {
            let ch = ChannelBuilder::new(&s.topic)
                .context(&ctx)
                .message_encoding(&s.message_encoding)
                .schema(Schema::new(
                    &s.schema_name,
                    &s.schema_encoding,
                    s.schema_data.clone(),
                ))
                .metadata(s.metadata.clone())
                .build_raw()
                .with_context(|| format!("live channel {}", s.topic))?;
            channels.insert(s.topic.clone(), ch);
        }
        let urdf_channel = channels
            .get(ROBOT_DESCRIPTION_TOPIC)
            .cloned()
            .context("no /robot_description channel")?;
        let server = WebSocketServer::new()
            .name(format!("capstep {}", env!("CARGO_PKG_VERSION")))
            .context(&ctx)
            .bind(host, port)
            .capabilities([Capability::Time])
            .message_backlog_size(BACKLOG)
            .listener(Arc::new(Urdf {
                channel: urdf_channel,
                message: urdf,
            }))
            .start_blocking()
            .map_err(|e| anyhow::anyhow!("--foxglove: cannot serve on {addr}: {e}"))?;
        Ok(Self {
            server,
            channels,
            _ctx: ctx,
            time: 0,
        })
    }

    /// The port it listens on (useful with port 0).
    pub fn port(&self) -> u16 {
        self.server.port()
    }

    /// Sends one message of `topic` to the clients subscribed to it.
    pub fn log(&self, topic: &str, log_time: u64, data: &[u8]) {
        if let Some(ch) = self.channels.get(topic) {
            if ch.has_sinks() {
                ch.log_with_meta(data, PartialMetadata::with_log_time(log_time));
            }
        }
    }

    /// Broadcasts sim time `ns` when it moved forward.
    pub fn time(&mut self, ns: u64) {
        if ns > self.time {
            self.time = ns;
            self.server.broadcast_time(ns);
        }
    }

    /// Stops the server, closing its connections.
    pub fn stop(self) {
        let _ = self.server.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses() {
        assert_eq!(parse_addr("127.0.0.1:8765"), Ok(("127.0.0.1".into(), 8765)));
        assert_eq!(parse_addr("[::1]:0"), Ok(("::1".into(), 0)));
        assert!(parse_addr("8765").is_err());
        assert!(parse_addr("host:99999").is_err());
        assert!(parse_addr(":80").is_err());
    }
}
