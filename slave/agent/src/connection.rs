//! One connection: verify the certificate, accept the control stream, then pump frames
//! between the stream and the core task.

use std::sync::Arc;
use std::time::Duration;

use quinn::{Connection, Incoming, VarInt};
use rustls::pki_types::CertificateDer;
use teleecho_link::{FrameReader, FrameWriter, LinkError, certified_peer};
use teleecho_protocol::{CloseCode, DecodeError, Message, SessionNonce};
use teleecho_slave_core::{PeerIdentity, SessionId};
use tokio::sync::mpsc;
use tracing::{debug, warn};

/// Messages queued per connection before it counts as too slow and is closed.
const WRITER_QUEUE_LEN: usize = 256;

/// What connection tasks tell the core task.
pub(crate) enum CoreInput {
    /// A connection passed TLS and opened its control stream.
    Opened {
        id: SessionId,
        peer: PeerIdentity,
        nonce: SessionNonce,
        connection: Connection,
        writer: mpsc::Sender<WriterCommand>,
    },
    /// A decoded message.
    Message { id: SessionId, message: Message },
    /// Bytes that did not decode; the reader stopped.
    Undecodable { id: SessionId, error: DecodeError },
    /// The connection is gone.
    Closed { id: SessionId },
}

/// What the core task tells a connection's writer, in order.
pub(crate) enum WriterCommand {
    Send(Message),
    /// Flush what was queued before, then close with this code.
    Close {
        code: CloseCode,
        reason: Arc<str>,
    },
}

/// How long a closing writer waits for the peer to take its last frames.
const CLOSE_FLUSH: Duration = Duration::from_millis(500);

pub(crate) async fn serve(
    incoming: Incoming,
    id: SessionId,
    inputs: mpsc::Sender<CoreInput>,
    handshake: Duration,
) {
    let remote = incoming.remote_address();
    let connection = match incoming.await {
        Ok(connection) => connection,
        Err(e) => {
            // Bad, missing or expired certificates end here, inside the TLS handshake.
            warn!(%remote, error = %e, "handshake failed");
            return;
        }
    };
    let peer = match peer_identity(&connection) {
        Ok(peer) => peer,
        Err(e) => {
            warn!(%remote, error = %e, "refusing peer");
            connection.close(
                VarInt::from_u32(CloseCode::Refused.code()),
                e.to_string().as_bytes(),
            );
            return;
        }
    };
    let (send, recv) = match tokio::time::timeout(handshake, connection.accept_bi()).await {
        Ok(Ok(streams)) => streams,
        Ok(Err(e)) => {
            debug!(%remote, error = %e, "closed before opening the control stream");
            return;
        }
        Err(_) => {
            connection.close(
                VarInt::from_u32(CloseCode::HandshakeTimeout.code()),
                b"no control stream opened in time",
            );
            return;
        }
    };
    let (writer_tx, writer_rx) = mpsc::channel(WRITER_QUEUE_LEN);
    let opened = CoreInput::Opened {
        id,
        peer,
        nonce: SessionNonce(rand::random()),
        connection: connection.clone(),
        writer: writer_tx,
    };
    if inputs.send(opened).await.is_err() {
        return;
    }
    tokio::spawn(write_loop(
        FrameWriter::new(send),
        writer_rx,
        connection.clone(),
    ));
    read_loop(FrameReader::new(recv), id, &inputs).await;
    // A session is its control stream: when the console's side of it ends (finished,
    // reset, or cut by an undecodable frame) the session ends, even if QUIC keep-alives
    // would hold the connection open. The core closes with a reason first when it can.
    let _ = inputs.send(CoreInput::Closed { id }).await;
    // Give a closing writer (which flushes for up to CLOSE_FLUSH) time to close with its
    // own code first.
    let reason = tokio::time::timeout(CLOSE_FLUSH * 2, connection.closed()).await;
    if reason.is_err() {
        connection.close(
            VarInt::from_u32(CloseCode::Normal.code()),
            b"control stream ended",
        );
    }
    debug!(session = id.0, "connection ended");
}

fn peer_identity(connection: &Connection) -> Result<PeerIdentity, LinkError> {
    let chain = connection
        .peer_identity()
        .and_then(|any| any.downcast::<Vec<CertificateDer<'static>>>().ok())
        .ok_or_else(|| LinkError::Certificate("no client certificate".into()))?;
    let certified = certified_peer(&chain)?;
    Ok(PeerIdentity {
        role: certified.role,
        name: certified.name,
    })
}

async fn read_loop(mut reader: FrameReader, id: SessionId, inputs: &mpsc::Sender<CoreInput>) {
    loop {
        let input = match reader.next().await {
            Ok(Some(message)) => CoreInput::Message { id, message },
            Ok(None) => return,
            Err(LinkError::Decode(error)) => CoreInput::Undecodable { id, error },
            Err(e) => {
                debug!(session = id.0, error = %e, "control stream ended");
                return;
            }
        };
        let stop = matches!(input, CoreInput::Undecodable { .. });
        // Awaiting here is the backpressure: a flooding peer waits, the core does not.
        if inputs.send(input).await.is_err() || stop {
            return;
        }
    }
}

async fn write_loop(
    mut writer: FrameWriter,
    mut commands: mpsc::Receiver<WriterCommand>,
    connection: Connection,
) {
    while let Some(command) = commands.recv().await {
        match command {
            WriterCommand::Send(message) => match writer.send(&message).await {
                Ok(()) => {}
                // A message this side cannot encode is a bug here, not the peer's fault:
                // log it, drop that message, keep the session.
                Err(LinkError::Encode(e)) => {
                    warn!(error = %e, kind = message.kind(), "message not sent")
                }
                Err(e) => {
                    debug!(error = %e, "write failed");
                    return;
                }
            },
            WriterCommand::Close { code, reason } => {
                let _ = writer.finish();
                let _ = tokio::time::timeout(CLOSE_FLUSH, writer.stopped()).await;
                connection.close(VarInt::from_u32(code.code()), reason.as_bytes());
                return;
            }
        }
    }
}
