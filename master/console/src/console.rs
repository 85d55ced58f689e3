//! [`Console`]: one QUIC connection to an ambulance, driving a [`MasterSession`].
//!
//! A reader task and a writer task own the two halves of the control stream and talk to the
//! driver through bounded channels, so a timer firing never cancels a half-read frame and a
//! stalled ambulance cannot block heartbeat handling. Heartbeats go out while the caller is
//! inside [`Console::next_event`] (or [`Console::wait_for`]): an application must keep
//! calling it, e.g. from its own task, or the ambulance will count it as lost.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use quinn::{Connection, ConnectionError, Endpoint, VarInt};
use rustls::pki_types::CertificateDer;
use teleecho_link::{
    FrameReader, FrameWriter, Identity, LinkError, LinkSettings, certified_peer, client_config,
    clock, explain_connection_error,
};
use teleecho_master_core::{LinkSummary, MasterConfig, MasterEvent, MasterSession, SessionError};
use teleecho_protocol::{CloseCode, HelloAck, HelloReject, Message, Role};
use tokio::sync::mpsc;

/// Frames buffered between the driver and each stream task.
const QUEUE: usize = 256;

/// Where and as whom to connect.
pub struct ConsoleOptions {
    /// The ambulance's control address.
    pub remote: SocketAddr,
    /// The ambulance's name, which its certificate must carry (TLS server name).
    pub ambulance: String,
    /// The fleet CA.
    pub ca: CertificateDer<'static>,
    /// Our certificate and key; `None` presents none (the ambulance will refuse).
    pub identity: Option<Identity>,
    /// Session settings (role, heartbeat, approval validity).
    pub session: MasterConfig,
    /// QUIC transport settings.
    pub link: LinkSettings,
    /// How long to wait for the QUIC and TLS handshake.
    pub connect_timeout: Duration,
}

/// Why the console could not connect or the session ended, each with advice.
#[derive(Debug, thiserror::Error)]
pub enum ConsoleError {
    /// Nothing answered in time.
    #[error(
        "no answer from {addr} within {timeout:?}: check the address, that teleecho-slave is running, and that UDP to its port is allowed"
    )]
    Unreachable {
        /// The address tried.
        addr: SocketAddr,
        /// How long we waited.
        timeout: Duration,
    },
    /// TLS failed: a certificate was refused by one side.
    #[error("certificate refused{}: {detail}", alert.map(|a| format!(" (TLS alert {a})")).unwrap_or_default())]
    CertificateRefused {
        /// The TLS alert number, when the peer sent one (116 certificate required,
        /// 48 unknown CA, 45 certificate expired, 42 bad certificate).
        alert: Option<u8>,
        /// What happened and what to do.
        detail: String,
    },
    /// We did not accept the ambulance's certificate (wrong name, other fleet, expired),
    /// or it does not hold the ambulance role.
    #[error(
        "the ambulance's certificate is not trusted ({detail}): check that --ambulance names the ambulance as its certificate does and that ca.crt is this fleet's"
    )]
    AmbulanceNotTrusted {
        /// What failed.
        detail: String,
    },
    /// The ambulance refused the session in the handshake.
    #[error("the ambulance refused the session: {}", .0.detail)]
    Rejected(HelloReject),
    /// The handshake did not complete in time.
    #[error("the ambulance did not answer our hello in time")]
    HandshakeTimeout,
    /// The connection ended.
    #[error("{explanation}")]
    Closed {
        /// Operator-facing explanation.
        explanation: String,
        /// The application close code, if the peer sent one.
        code: Option<CloseCode>,
    },
    /// The ambulance sent something it must not.
    #[error("protocol violation by the ambulance: {0}")]
    ProtocolViolation(String),
    /// An expected event did not come in time.
    #[error("timed out after {after:?} waiting for {what}")]
    Timeout {
        /// What we waited for.
        what: &'static str,
        /// How long.
        after: Duration,
    },
    /// Setting up the endpoint failed.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The session refused an operator action.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// A local socket error.
    #[error("socket: {0}")]
    Io(#[from] std::io::Error),
}

impl ConsoleError {
    fn from_connection(error: ConnectionError) -> ConsoleError {
        match &error {
            ConnectionError::ConnectionClosed(close) => {
                let code = u64::from(close.error_code);
                if (0x100..0x200).contains(&code) {
                    return ConsoleError::CertificateRefused {
                        alert: u8::try_from(code - 0x100).ok(),
                        detail: explain_connection_error(&error),
                    };
                }
            }
            ConnectionError::TransportError(e) => {
                return ConsoleError::AmbulanceNotTrusted {
                    detail: e.to_string(),
                };
            }
            _ => {}
        }
        let code = match &error {
            ConnectionError::ApplicationClosed(close) => {
                CloseCode::from_code(u64::from(close.error_code))
            }
            _ => None,
        };
        ConsoleError::Closed {
            explanation: explain_connection_error(&error),
            code,
        }
    }
}

/// A connected console session.
pub struct Console {
    endpoint: Endpoint,
    connection: Connection,
    session: MasterSession,
    incoming: mpsc::Receiver<Result<Message, LinkError>>,
    outgoing: mpsc::Sender<Message>,
}

impl Console {
    /// Connects, authenticates, and completes the handshake; fails with advice if refused.
    pub async fn connect(options: ConsoleOptions) -> Result<Console, ConsoleError> {
        let bind: SocketAddr = if options.remote.is_ipv6() {
            "[::]:0"
                .parse()
                .map_err(|_| std::io::Error::other("bind address"))?
        } else {
            "0.0.0.0:0"
                .parse()
                .map_err(|_| std::io::Error::other("bind address"))?
        };
        let mut endpoint = Endpoint::client(bind)?;
        endpoint.set_default_client_config(client_config(
            &options.ca,
            options.identity,
            &options.link,
        )?);
        let connecting = endpoint
            .connect(options.remote, &options.ambulance)
            .map_err(|e| ConsoleError::Closed {
                explanation: format!("cannot connect to {}: {e}", options.remote),
                code: None,
            })?;
        let connection = match tokio::time::timeout(options.connect_timeout, connecting).await {
            Ok(Ok(connection)) => connection,
            Ok(Err(ConnectionError::TimedOut)) | Err(_) => {
                return Err(ConsoleError::Unreachable {
                    addr: options.remote,
                    timeout: options.connect_timeout,
                });
            }
            Ok(Err(e)) => return Err(ConsoleError::from_connection(e)),
        };
        let peer = connection
            .peer_identity()
            .and_then(|any| any.downcast::<Vec<CertificateDer<'static>>>().ok())
            .ok_or_else(|| "no certificate".to_owned())
            .and_then(|chain| certified_peer(&chain).map_err(|e| e.to_string()));
        match peer {
            Ok(peer) if peer.role == Role::Ambulance => {}
            Ok(peer) => {
                let detail = format!("{} holds the {} role", peer.name, peer.role);
                connection.close(
                    VarInt::from_u32(CloseCode::Refused.code()),
                    detail.as_bytes(),
                );
                return Err(ConsoleError::AmbulanceNotTrusted { detail });
            }
            Err(detail) => {
                connection.close(
                    VarInt::from_u32(CloseCode::Refused.code()),
                    detail.as_bytes(),
                );
                return Err(ConsoleError::AmbulanceNotTrusted { detail });
            }
        }
        let (send, recv) = connection
            .open_bi()
            .await
            .map_err(ConsoleError::from_connection)?;
        let (incoming_tx, incoming) = mpsc::channel(QUEUE);
        let (outgoing, outgoing_rx) = mpsc::channel(QUEUE);
        tokio::spawn(read_loop(FrameReader::new(recv), incoming_tx));
        tokio::spawn(write_loop(FrameWriter::new(send), outgoing_rx));
        let now = clock::now();
        let session = MasterSession::new(options.session, now, now);
        let mut console = Console {
            endpoint,
            connection,
            session,
            incoming,
            outgoing,
        };
        console.flush()?;
        loop {
            match console.next_event().await? {
                MasterEvent::Connected(_) => return Ok(console),
                MasterEvent::Rejected(reject) => {
                    // The close that follows carries the same reason; prefer the typed one.
                    return Err(ConsoleError::Rejected(reject));
                }
                MasterEvent::HandshakeTimedOut => return Err(ConsoleError::HandshakeTimeout),
                _ => {}
            }
        }
    }

    /// The ambulance's HelloAck (always present once connected).
    pub fn hello_ack(&self) -> Option<&HelloAck> {
        self.session.hello_ack()
    }

    /// The next session event, driving heartbeats and timeouts meanwhile.
    pub async fn next_event(&mut self) -> Result<MasterEvent, ConsoleError> {
        loop {
            if let Some(event) = self.session.poll_event() {
                if let MasterEvent::ProtocolViolation(what) = &event {
                    self.connection.close(
                        VarInt::from_u32(CloseCode::ProtocolViolation.code()),
                        what.as_bytes(),
                    );
                    return Err(ConsoleError::ProtocolViolation(what.clone()));
                }
                return Ok(event);
            }
            let deadline = self
                .session
                .poll_timeout()
                .unwrap_or_else(|| clock::now() + Duration::from_secs(3600));
            tokio::select! {
                received = self.incoming.recv() => match received {
                    Some(Ok(message)) => self.session.handle_message(clock::now(), message),
                    Some(Err(e)) => return Err(self.stream_error(e).await),
                    None => return Err(self.closed().await),
                },
                () = tokio::time::sleep_until(tokio::time::Instant::from_std(deadline)) => {
                    self.session.handle_timeout(clock::now());
                }
            }
            self.flush()?;
        }
    }

    /// Waits up to `timeout` for the first event `pick` accepts; other events are dropped.
    pub async fn wait_for<T>(
        &mut self,
        what: &'static str,
        timeout: Duration,
        mut pick: impl FnMut(MasterEvent) -> Option<T>,
    ) -> Result<T, ConsoleError> {
        let waiting = async {
            loop {
                if let Some(found) = pick(self.next_event().await?) {
                    return Ok(found);
                }
            }
        };
        tokio::time::timeout(timeout, waiting)
            .await
            .unwrap_or(Err(ConsoleError::Timeout {
                what,
                after: timeout,
            }))
    }

    /// Runs an operator action on the session, then sends what it queued.
    pub fn act<T>(
        &mut self,
        action: impl FnOnce(&mut MasterSession, Instant) -> Result<T, SessionError>,
    ) -> Result<T, ConsoleError> {
        let result = action(&mut self.session, clock::now())?;
        self.flush()?;
        Ok(result)
    }

    /// Link health now.
    pub fn link(&self) -> Option<LinkSummary> {
        self.session.link(clock::now())
    }

    /// The QUIC connection (for statistics).
    pub fn connection(&self) -> &Connection {
        &self.connection
    }

    /// Ends the session cleanly.
    pub async fn close(self) {
        self.connection.close(
            VarInt::from_u32(CloseCode::Normal.code()),
            b"console closed",
        );
        self.endpoint.wait_idle().await;
    }

    fn flush(&mut self) -> Result<(), ConsoleError> {
        while let Some(message) = self.session.poll_transmit() {
            if self.outgoing.try_send(message).is_err() {
                return Err(ConsoleError::Closed {
                    explanation: "the ambulance stopped reading our messages".into(),
                    code: None,
                });
            }
        }
        Ok(())
    }

    async fn stream_error(&mut self, error: LinkError) -> ConsoleError {
        match error {
            LinkError::Decode(e) => {
                self.connection.close(
                    VarInt::from_u32(CloseCode::ProtocolViolation.code()),
                    e.to_string().as_bytes(),
                );
                ConsoleError::ProtocolViolation(e.to_string())
            }
            _ => self.closed().await,
        }
    }

    async fn closed(&mut self) -> ConsoleError {
        ConsoleError::from_connection(self.connection.closed().await)
    }
}

async fn read_loop(mut reader: FrameReader, incoming: mpsc::Sender<Result<Message, LinkError>>) {
    loop {
        match reader.next().await {
            Ok(Some(message)) => {
                if incoming.send(Ok(message)).await.is_err() {
                    return;
                }
            }
            Ok(None) => return,
            Err(e) => {
                let _ = incoming.send(Err(e)).await;
                return;
            }
        }
    }
}

async fn write_loop(mut writer: FrameWriter, mut outgoing: mpsc::Receiver<Message>) {
    while let Some(message) = outgoing.recv().await {
        if writer.send(&message).await.is_err() {
            return;
        }
    }
}
