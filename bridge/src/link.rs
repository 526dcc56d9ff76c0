//! The zenoh session of a bridge: TLS with client certificates (mutual
//! TLS) always, multicast scouting always off, and only the one endpoint the
//! user gave. The learner's host listens (`tls/0.0.0.0:7447`), a remote host
//! connects (`tls/HOST:7447`) as a zenoh client, so it talks to that one
//! peer and to nothing else it might hear of.
//!
//! The credentials are three PEM files in one directory (`deploy/two-hosts.md`
//! shows how to make them with openssl): `ca.pem`, the certificate authority
//! every host trusts; `cert.pem` and `key.pem`, this host's certificate
//! (signed by that CA) and its key. The listener requires a client
//! certificate signed by the CA (zenoh's `enable_mtls`), so a peer without
//! one is refused at the TLS handshake, before it can see or send anything.

use std::path::{Path, PathBuf};

/// Why the session could not be configured or opened.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The endpoint is not a TLS one.
    #[error(
        "{flag} {endpoint}: a bridge speaks TLS only (tls/HOST:PORT, with --tls DIR); plain tcp/ would let anyone join (see deploy/two-hosts.md)"
    )]
    NotTls {
        /// `--listen` or `--connect`.
        flag: &'static str,
        /// What was given.
        endpoint: String,
    },
    /// A credential file is missing.
    #[error("--tls {dir}: {file} is missing ({reason}); see deploy/two-hosts.md for how to make the certificates")]
    Credentials {
        /// The directory.
        dir: String,
        /// The file.
        file: &'static str,
        /// The I/O error.
        reason: String,
    },
    /// zenoh refused the configuration or could not open the session.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// Which side of the link this bridge is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Side {
    /// Listen on the endpoint (the learner's host).
    Listen(String),
    /// Connect to the endpoint (a remote host).
    Connect(String),
}

/// The endpoint and credentials of a bridge.
#[derive(Debug, Clone)]
pub struct Link {
    /// Listen or connect, and where.
    pub side: Side,
    /// The directory with `ca.pem`, `cert.pem`, `key.pem`.
    pub tls: PathBuf,
}

impl Link {
    /// The link, its endpoint and credential files checked.
    ///
    /// # Errors
    /// A non-TLS endpoint, or a credential file that cannot be read.
    pub fn new(side: Side, tls: &Path) -> Result<Link, LinkError> {
        let (flag, endpoint) = match &side {
            Side::Listen(e) => ("--listen", e),
            Side::Connect(e) => ("--connect", e),
        };
        if !endpoint.starts_with("tls/") {
            return Err(LinkError::NotTls { flag, endpoint: endpoint.clone() });
        }
        for file in ["ca.pem", "cert.pem", "key.pem"] {
            if let Err(e) = std::fs::metadata(tls.join(file)) {
                return Err(LinkError::Credentials { dir: tls.display().to_string(), file, reason: e.to_string() });
            }
        }
        Ok(Link { side, tls: std::path::absolute(tls).unwrap_or_else(|_| tls.to_path_buf()) })
    }

    /// The zenoh configuration of this link.
    ///
    /// # Errors
    /// zenoh refused a key (it names it).
    pub fn config(&self) -> Result<zenoh::Config, LinkError> {
        let mut c = zenoh::Config::default();
        let file = |name: &str| serde_json::Value::String(self.tls.join(name).display().to_string()).to_string();
        let (mode, endpoints_key, endpoint) = match &self.side {
            Side::Listen(e) => ("peer", "listen/endpoints", e),
            Side::Connect(e) => ("client", "connect/endpoints", e),
        };
        let endpoints = serde_json::Value::Array(vec![serde_json::Value::String(endpoint.clone())]).to_string();
        let mut set = |key: &str, value: String| {
            c.insert_json5(key, &value).map_err(|e| LinkError::Zenoh(format!("config {key} = {value}: {e}")))
        };
        set("mode", format!("\"{mode}\""))?;
        set(endpoints_key, endpoints)?;
        set("scouting/multicast/enabled", "false".into())?;
        set("scouting/gossip/enabled", "false".into())?;
        set("transport/link/tls/root_ca_certificate", file("ca.pem"))?;
        set("transport/link/tls/enable_mtls", "true".into())?;
        match &self.side {
            Side::Listen(_) => {
                set("transport/link/tls/listen_certificate", file("cert.pem"))?;
                set("transport/link/tls/listen_private_key", file("key.pem"))?;
            }
            Side::Connect(_) => {
                set("transport/link/tls/connect_certificate", file("cert.pem"))?;
                set("transport/link/tls/connect_private_key", file("key.pem"))?;
            }
        }
        Ok(c)
    }

    /// Open the zenoh session.
    ///
    /// # Errors
    /// The configuration, or zenoh could not open (e.g. nothing listens at a
    /// `--connect` endpoint, or the TLS handshake failed).
    pub fn open(&self) -> Result<zenoh::Session, LinkError> {
        use zenoh::Wait;
        zenoh::open(self.config()?).wait().map_err(|e| LinkError::Zenoh(e.to_string()))
    }
}
