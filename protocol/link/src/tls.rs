//! QUIC endpoint configurations with mutual TLS 1.3 against the fleet CA.
//!
//! Both sides: TLS 1.3 only, the ring provider passed explicitly (no process-wide default
//! needed), ALPN [`crate::ALPN`], no session resumption and so no 0-RTT: early data is
//! replayable, and a replayed command must never reach the robot. quinn's
//! `ServerConfig::with_single_cert` would enable early data; we build rustls ourselves.

use std::sync::Arc;
use std::time::Duration;

use quinn::crypto::rustls::{QuicClientConfig, QuicServerConfig};
use quinn::{IdleTimeout, TransportConfig, VarInt};
use rustls::RootCertStore;
use rustls::client::Resumption;
use rustls::crypto::CryptoProvider;
use rustls::pki_types::{CertificateDer, PrivateKeyDer};
use rustls::server::{NoServerSessionStorage, WebPkiClientVerifier};

use crate::error::LinkError;

/// A certificate chain (leaf first) and its private key.
#[derive(Debug)]
pub struct Identity {
    /// Leaf first.
    pub chain: Vec<CertificateDer<'static>>,
    /// The leaf's private key.
    pub key: PrivateKeyDer<'static>,
}

/// Transport settings of the control link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkSettings {
    /// QUIC idle timeout: the transport's own backstop behind the 200 ms heartbeat timeout.
    pub idle_timeout: Duration,
    /// QUIC keep-alive interval (PING frames), well inside the idle timeout.
    pub keep_alive: Duration,
    /// Receive buffer for QUIC datagrams, reserved for high-rate live setpoints.
    pub datagram_receive_buffer: usize,
}

impl Default for LinkSettings {
    fn default() -> Self {
        LinkSettings {
            idle_timeout: Duration::from_secs(5),
            keep_alive: Duration::from_secs(1),
            datagram_receive_buffer: 64 * 1024,
        }
    }
}

/// ring's provider: builds without cmake, and with it a missing client certificate fails
/// the handshake itself (aws-lc-rs would only report it at the first stream read).
#[allow(
    deprecated,
    reason = "rustls marks ring deprecated for lacking post-quantum key exchange; aws-lc-rs needs cmake and is the planned move"
)]
fn provider() -> Arc<CryptoProvider> {
    Arc::new(rustls::crypto::ring::default_provider())
}

fn transport(settings: &LinkSettings) -> Result<Arc<TransportConfig>, LinkError> {
    let mut transport = TransportConfig::default();
    let idle = IdleTimeout::try_from(settings.idle_timeout)
        .map_err(|_| LinkError::Certificate("idle timeout out of range".into()))?;
    transport
        .max_idle_timeout(Some(idle))
        .keep_alive_interval(Some(settings.keep_alive))
        .datagram_receive_buffer_size(Some(settings.datagram_receive_buffer))
        // One control stream per session; allow a spare for future use, no more.
        .max_concurrent_bidi_streams(VarInt::from_u32(2))
        .max_concurrent_uni_streams(VarInt::from_u32(0));
    Ok(Arc::new(transport))
}

fn roots(ca: &CertificateDer<'static>) -> Result<Arc<RootCertStore>, LinkError> {
    let mut roots = RootCertStore::empty();
    roots.add(ca.clone())?;
    Ok(Arc::new(roots))
}

/// The ambulance's endpoint configuration: presents `identity`, demands a client
/// certificate signed by `ca`.
pub fn server_config(
    ca: &CertificateDer<'static>,
    identity: Identity,
    settings: &LinkSettings,
) -> Result<quinn::ServerConfig, LinkError> {
    let verifier = WebPkiClientVerifier::builder_with_provider(roots(ca)?, provider()).build()?;
    let mut tls = rustls::ServerConfig::builder_with_provider(provider())
        .with_protocol_versions(&[&rustls::version::TLS13])?
        .with_client_cert_verifier(verifier)
        .with_single_cert(identity.chain, identity.key)?;
    tls.alpn_protocols = vec![crate::ALPN.to_vec()];
    tls.max_early_data_size = 0;
    tls.send_half_rtt_data = false;
    tls.session_storage = Arc::new(NoServerSessionStorage {});
    tls.send_tls13_tickets = 0;
    let mut config = quinn::ServerConfig::with_crypto(Arc::new(QuicServerConfig::try_from(tls)?));
    config.transport_config(transport(settings)?);
    Ok(config)
}

/// A console's endpoint configuration: trusts only `ca`, presents `identity`. `None` sends
/// no client certificate (only useful to test that the ambulance refuses it).
pub fn client_config(
    ca: &CertificateDer<'static>,
    identity: Option<Identity>,
    settings: &LinkSettings,
) -> Result<quinn::ClientConfig, LinkError> {
    let builder = rustls::ClientConfig::builder_with_provider(provider())
        .with_protocol_versions(&[&rustls::version::TLS13])?
        .with_root_certificates(roots(ca)?);
    let mut tls = match identity {
        Some(identity) => builder.with_client_auth_cert(identity.chain, identity.key)?,
        None => builder.with_no_client_auth(),
    };
    tls.alpn_protocols = vec![crate::ALPN.to_vec()];
    tls.enable_early_data = false;
    tls.resumption = Resumption::disabled();
    let mut config = quinn::ClientConfig::new(Arc::new(QuicClientConfig::try_from(tls)?));
    config.transport_config(transport(settings)?);
    Ok(config)
}
