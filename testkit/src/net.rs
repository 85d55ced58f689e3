//! Loopback ports for tests that start real servers (QUIC on UDP, zenoh on TCP).

use std::net::{TcpListener, UdpSocket};

/// A loopback port that was free for both TCP and UDP a moment ago: bound on port 0 for
/// TCP, then checked for UDP, both released before returning. Another process may take it
/// before the caller binds; tests that can ask the server for its port should (port 0).
pub fn free_port() -> u16 {
    for _ in 0..64 {
        let tcp = TcpListener::bind("127.0.0.1:0").expect("bind a loopback TCP port");
        let port = tcp.local_addr().expect("local address").port();
        if UdpSocket::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
    panic!("no loopback port free for both TCP and UDP in 64 tries")
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_port_binds_both_ways() {
        let port = super::free_port();
        assert_ne!(port, 0);
        let _tcp = std::net::TcpListener::bind(("127.0.0.1", port)).unwrap();
        let _udp = std::net::UdpSocket::bind(("127.0.0.1", port)).unwrap();
    }
}
