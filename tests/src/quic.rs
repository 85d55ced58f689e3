//! Helpers for tests over real QUIC on 127.0.0.1.

use std::net::SocketAddr;
use std::time::Duration;

use quinn::{Connection, Endpoint};
use rustls::pki_types::CertificateDer;
use teleecho_console::ConsoleOptions;
use teleecho_link::{
    CertificateAuthority, FrameReader, FrameWriter, Identity, IdentityRequest, LinkSettings,
    client_config, server_config,
};
use teleecho_master_core::MasterConfig;
use teleecho_protocol::{Hello, HelloAck, Message, PROTOCOL_VERSION, Role};
use teleecho_slave_agent::{Agent, AgentHandle, AgentOptions};
use teleecho_slave_core::{Hardware, SlaveConfig};

/// The ambulance name the test fleet uses.
pub const AMBULANCE: &str = "ambulance-test";
/// Deadline for every await in these tests.
pub const DEADLINE: Duration = Duration::from_secs(10);

/// A fleet CA with a running agent.
pub struct TestFleet {
    /// The CA.
    pub ca: CertificateAuthority,
    /// The agent.
    pub agent: AgentHandle,
}

impl TestFleet {
    /// A fresh CA and an agent on 127.0.0.1 with `config`, over the default simulated
    /// ambulance.
    pub async fn start(config: SlaveConfig) -> TestFleet {
        TestFleet::start_with(config, crate::sim_hardware()).await
    }

    /// A fresh CA and an agent on 127.0.0.1 with `config`, driving `hardware`.
    pub async fn start_with(config: SlaveConfig, hardware: Hardware) -> TestFleet {
        let ca = CertificateAuthority::generate("test", 1).expect("CA");
        let ambulance = issue(&ca, Role::Ambulance, AMBULANCE);
        let agent = Agent::spawn(
            AgentOptions {
                listen: "127.0.0.1:0".parse().expect("addr"),
                ca: ca.cert_der(),
                identity: ambulance,
                core: SlaveConfig {
                    ambulance_id: AMBULANCE.into(),
                    ..config
                },
                link: LinkSettings::default(),
                controller: Default::default(),
                data_plane: None,
                cloud: None,
            },
            hardware,
        )
        .await
        .expect("agent starts");
        TestFleet { ca, agent }
    }

    /// Console options to reach the agent with `identity` (None: no certificate).
    pub fn console(&self, identity: Option<Identity>, session: MasterConfig) -> ConsoleOptions {
        ConsoleOptions {
            remote: self.agent.local_addr(),
            ambulance: AMBULANCE.into(),
            ca: self.ca.cert_der(),
            identity,
            session,
            link: LinkSettings::default(),
            connect_timeout: Duration::from_secs(5),
        }
    }

    /// A valid identity of `role` from this fleet's CA.
    pub fn identity(&self, role: Role, name: &str) -> Identity {
        issue(&self.ca, role, name)
    }
}

/// Issues a one-day identity.
pub fn issue(ca: &CertificateAuthority, role: Role, name: &str) -> Identity {
    ca.issue(&IdentityRequest::valid_for_days(role, name, 1))
        .expect("issue")
        .identity()
}

/// A console speaking raw frames: it does the handshake, then sends whatever the test
/// wants, including replays and forgeries the real session would never produce.
pub struct RawConsole {
    /// The connection.
    pub connection: Connection,
    /// The ambulance's answer to our hello.
    pub ack: HelloAck,
    writer: FrameWriter,
    reader: FrameReader,
    _endpoint: Endpoint,
}

impl RawConsole {
    /// Connects with `identity` and completes the handshake as `role`.
    pub async fn connect(
        addr: SocketAddr,
        ca: &CertificateDer<'static>,
        identity: Identity,
        role: Role,
    ) -> RawConsole {
        let mut endpoint = Endpoint::client("127.0.0.1:0".parse().expect("addr")).expect("bind");
        endpoint.set_default_client_config(
            client_config(ca, Some(identity), &LinkSettings::default()).expect("client config"),
        );
        let connection = tokio::time::timeout(
            DEADLINE,
            endpoint.connect(addr, AMBULANCE).expect("connect"),
        )
        .await
        .expect("connect in time")
        .expect("connected");
        let (send, recv) = connection.open_bi().await.expect("stream");
        let mut raw = RawConsole {
            connection,
            ack: HelloAck {
                protocol_version: 0,
                software_version: String::new(),
                ambulance_id: String::new(),
                granted_role: role,
                session_nonce: teleecho_protocol::SessionNonce([0; 16]),
                heartbeat_interval_ms: 0,
                peer_timeout_ms: 0,
                ambulance: teleecho_robot_model::RobotModel::default().describe(),
            },
            writer: FrameWriter::new(send),
            reader: FrameReader::new(recv),
            _endpoint: endpoint,
        };
        raw.send(&Message::Hello(Hello {
            protocol_version: PROTOCOL_VERSION,
            role,
            software_version: "raw-test".into(),
        }))
        .await;
        raw.ack = raw
            .wait_for(|m| match m {
                Message::HelloAck(ack) => Some(ack.clone()),
                _ => None,
            })
            .await;
        raw
    }

    /// Sends one message.
    pub async fn send(&mut self, message: &Message) {
        tokio::time::timeout(DEADLINE, self.writer.send(message))
            .await
            .expect("send in time")
            .expect("sent");
    }

    /// Sends raw bytes.
    pub async fn send_raw(&mut self, bytes: &[u8]) {
        tokio::time::timeout(DEADLINE, self.writer.send_raw(bytes))
            .await
            .expect("send in time")
            .expect("sent");
    }

    /// The next message, `None` when the stream or connection ended.
    pub async fn next(&mut self) -> Option<Message> {
        tokio::time::timeout(DEADLINE, self.reader.next())
            .await
            .expect("a message or the end in time")
            .ok()
            .flatten()
    }

    /// Reads until `pick` accepts a message (panics at the deadline or the stream's end).
    pub async fn wait_for<T>(&mut self, mut pick: impl FnMut(&Message) -> Option<T>) -> T {
        loop {
            let message = self.next().await.expect("stream ended while waiting");
            if let Some(found) = pick(&message) {
                return found;
            }
        }
    }
}

/// An ambulance that completes TLS and the handshake, then falls silent (no heartbeats,
/// no telemetry) while keeping the connection open: a hung agent.
pub struct SilentAmbulance {
    /// Where it listens.
    pub addr: SocketAddr,
    /// The CA that signed it.
    pub ca: CertificateAuthority,
    _task: tokio::task::JoinHandle<()>,
}

impl SilentAmbulance {
    /// Starts it on 127.0.0.1.
    pub fn start() -> SilentAmbulance {
        let ca = CertificateAuthority::generate("silent", 1).expect("CA");
        let identity = issue(&ca, Role::Ambulance, AMBULANCE);
        let config =
            server_config(&ca.cert_der(), identity, &LinkSettings::default()).expect("config");
        let endpoint =
            Endpoint::server(config, "127.0.0.1:0".parse().expect("addr")).expect("bind");
        let addr = endpoint.local_addr().expect("addr");
        let task = tokio::spawn(async move {
            let Some(incoming) = endpoint.accept().await else {
                return;
            };
            let Ok(connection) = incoming.await else {
                return;
            };
            let Ok((send, recv)) = connection.accept_bi().await else {
                return;
            };
            let mut reader = FrameReader::new(recv);
            let mut writer = FrameWriter::new(send);
            let Ok(Some(Message::Hello(_))) = reader.next().await else {
                return;
            };
            let ack = Message::HelloAck(HelloAck {
                protocol_version: PROTOCOL_VERSION,
                software_version: "silent".into(),
                ambulance_id: AMBULANCE.into(),
                granted_role: Role::Console,
                session_nonce: teleecho_protocol::SessionNonce([9; 16]),
                heartbeat_interval_ms: 50,
                peer_timeout_ms: 200,
                ambulance: teleecho_robot_model::RobotModel::default().describe(),
            });
            let _ = writer.send(&ack).await;
            // Read and ignore everything until the console goes away.
            while let Ok(Some(_)) = reader.next().await {}
            drop(endpoint);
        });
        SilentAmbulance {
            addr,
            ca,
            _task: task,
        }
    }
}
