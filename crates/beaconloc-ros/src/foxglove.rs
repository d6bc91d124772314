//! The live view: the node's messages served over the Foxglove WebSocket
//! protocol (`foxglove.websocket.v1`), so Foxglove shows the beacons,
//! particles, pose and tf without ROS.
//!
//! Requires the cargo feature `foxglove`. The server is the workspace's one
//! Foxglove server path, [`beaconloc_foxglove::server::TopicServer`] (the
//! one `beaconloc view` starts its own from); this module only says what
//! goes on it: each topic is a channel with the message encoding `cdr` and
//! a `ros2msg` schema (the same schema text as the MCAP bags), which
//! Foxglove decodes as it decodes a ROS 2 bag.

use beaconloc_foxglove::server::{ServeOptions, TopicServer};
use foxglove::Schema;

use crate::error::{NodeError, Result};
use crate::node::{Out, Sink};

/// A Foxglove WebSocket server with one channel per topic.
pub struct FoxgloveSink {
    server: TopicServer,
}

impl FoxgloveSink {
    /// Starts the server on `addr` (`HOST:PORT`; port 0 picks a free one).
    pub fn start(addr: &str) -> Result<FoxgloveSink> {
        let (host, port) = addr
            .rsplit_once(':')
            .and_then(|(h, p)| Some((h.trim_matches(['[', ']']), p.parse::<u16>().ok()?)))
            .ok_or_else(|| NodeError::Param { name: "--foxglove", value: addr.into(), why: "expected HOST:PORT, e.g. 127.0.0.1:8765".into() })?;
        let server = TopicServer::start(&ServeOptions { host: host.to_string(), port, ..ServeOptions::default() })?;
        Ok(FoxgloveSink { server })
    }

    /// The port the server listens on.
    pub fn port(&self) -> u16 {
        self.server.port()
    }

    /// Stops the server.
    pub fn stop(self) {
        self.server.stop();
    }
}

impl Sink for FoxgloveSink {
    fn send(&mut self, topic: &str, out: &Out) -> Result<()> {
        let schema = || -> Result<Schema> {
            let text = beaconloc_bag::msg::schema_text(out.type_name())?;
            Ok(Schema::new(out.type_name(), "ros2msg", text.into_bytes()))
        };
        self.server.log(topic, "cdr", schema, &out.to_cdr()?)
    }
}
