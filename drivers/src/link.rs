//! Opening zenoh sessions the way Cairn uses them: peer mode, multicast scouting off,
//! explicit endpoints (loopback by default), a 1 s transport lease so that a hung peer is
//! noticed; or a client of a zenohd router for deployments across hosts.

/// The zenoh session type, and the trait that resolves its builders synchronously (`.wait()`),
/// so that users need not name zenoh themselves.
pub use zenoh::{Session, Wait};
/// A subscriber whose samples go to a callback.
pub type Subscriber = zenoh::pubsub::Subscriber<()>;

/// Where a session listens and what it connects to.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkConfig {
    /// `peer` (default) or `client` (through a router).
    pub mode: LinkMode,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Transport lease, ms.
    pub lease_ms: u64,
}

/// The zenoh mode of a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkMode {
    /// A peer: talks directly to the peers it connects to or accepts.
    Peer,
    /// A client of a zenohd router (the deployment across hosts).
    Client,
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig { mode: LinkMode::Peer, listen: Vec::new(), connect: Vec::new(), lease_ms: 1000 }
    }
}

impl std::str::FromStr for LinkMode {
    type Err = LinkError;
    fn from_str(s: &str) -> Result<Self, LinkError> {
        match s {
            "peer" => Ok(LinkMode::Peer),
            "client" => Ok(LinkMode::Client),
            _ => Err(LinkError::Config(format!("mode `{s}`: want `peer` or `client` (of a zenohd router)"))),
        }
    }
}

impl LinkConfig {
    /// A peer listening on `endpoint`.
    pub fn listening(endpoint: &str) -> Self {
        LinkConfig { listen: vec![endpoint.to_owned()], ..Default::default() }
    }

    /// A peer connecting to `endpoint`.
    pub fn connecting(endpoint: &str) -> Self {
        LinkConfig { connect: vec![endpoint.to_owned()], ..Default::default() }
    }

    /// The zenoh configuration.
    pub fn to_zenoh(&self) -> Result<zenoh::Config, LinkError> {
        let mut c = zenoh::Config::default();
        let set = |c: &mut zenoh::Config, key: &str, value: String| {
            c.insert_json5(key, &value).map_err(|e| LinkError::Config(format!("{key} = {value}: {e}")))
        };
        let mode = match self.mode {
            LinkMode::Peer => "peer",
            LinkMode::Client => "client",
        };
        set(&mut c, "mode", format!("{mode:?}"))?;
        set(&mut c, "scouting/multicast/enabled", "false".into())?;
        let list = |v: &[String]| format!("[{}]", v.iter().map(|e| format!("{e:?}")).collect::<Vec<_>>().join(","));
        set(&mut c, "listen/endpoints", list(&self.listen))?;
        set(&mut c, "connect/endpoints", list(&self.connect))?;
        set(&mut c, "transport/link/tx/lease", self.lease_ms.to_string())?;
        Ok(c)
    }

    /// Opens the session.
    pub fn open(&self) -> Result<Session, LinkError> {
        for e in self.listen.iter().chain(&self.connect) {
            check_endpoint(e)?;
        }
        zenoh::open(self.to_zenoh()?).wait().map_err(|e| LinkError::Open(e.to_string()))
    }
}

/// Checks the shape of an endpoint (`tcp/HOST:PORT`) so that a typo gets a clear message
/// rather than zenoh's.
pub fn check_endpoint(e: &str) -> Result<(), LinkError> {
    let bad = || LinkError::Endpoint(format!("{e:?}: want tcp/HOST:PORT, e.g. tcp/127.0.0.1:7447"));
    let rest = e.strip_prefix("tcp/").ok_or_else(bad)?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(bad)?;
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Err(bad());
    }
    Ok(())
}

/// A loopback endpoint on a port that was free a moment ago (for tests and the embedded
/// in-process setup).
pub fn free_loopback_endpoint() -> Result<String, LinkError> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| LinkError::Open(e.to_string()))?;
    let port = l.local_addr().map_err(|e| LinkError::Open(e.to_string()))?.port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

/// Why a session could not be opened.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// A malformed endpoint.
    #[error("endpoint {0}")]
    Endpoint(String),
    /// A configuration value zenoh refused.
    #[error("zenoh configuration: {0}")]
    Config(String),
    /// zenoh could not open the session (port taken, router unreachable, ...).
    #[error("could not open the zenoh session: {0}")]
    Open(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked() {
        assert!(check_endpoint("tcp/127.0.0.1:7447").is_ok());
        assert!(check_endpoint("tcp/[::1]:7447").is_ok());
        for bad in ["udp/1.2.3.4:5", "tcp/127.0.0.1", "tcp/:80", "tcp/host:99999", "127.0.0.1:7447"] {
            assert!(check_endpoint(bad).is_err(), "{bad}");
        }
        assert!(LinkConfig::listening("tcp/127.0.0.1:7447").to_zenoh().is_ok());
        let router = LinkConfig { mode: "client".parse().unwrap(), ..LinkConfig::connecting("tcp/10.0.0.2:7447") };
        assert!(router.to_zenoh().is_ok());
        assert!("router".parse::<LinkMode>().is_err());
    }
}
