//! MAVLink v2 over UDP: one socket, its peer, and the counts of what came in.
//!
//! The `mavlink` crate frames and parses (`read_v2`, `write_v2_msg`); the socket is ours, so
//! that the bridge can wait on it for a millisecond between reading its iceoryx2 services,
//! bind port 0 in tests, and count datagrams that hold no MAVLink instead of stopping.
//!
//! Addresses follow MAVLink's usual spelling: `udpin:HOST:PORT` binds there and answers the
//! sender of the newest valid message (a companion on PX4 SITL's `udpin:0.0.0.0:14540`);
//! `udpout:HOST:PORT` binds an ephemeral port and sends there.

use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::str::FromStr;
use std::time::Duration;

use mavlink::dialects::common::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message};

/// Where the MAVLink peer is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Address {
    /// Bind here, answer whoever sends.
    In(SocketAddr),
    /// Bind an ephemeral port, send here.
    Out(SocketAddr),
}

/// An address that is not `udpin:HOST:PORT` or `udpout:HOST:PORT`.
#[derive(Debug, thiserror::Error)]
pub enum AddressError {
    /// Neither `udpin:` nor `udpout:`.
    #[error("{0:?}: expected udpin:HOST:PORT or udpout:HOST:PORT")]
    Scheme(String),
    /// The host and port do not resolve.
    #[error("{text:?}: {source}")]
    Resolve {
        /// The address.
        text: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// They resolve to nothing.
    #[error("{0:?}: resolves to no address")]
    Nothing(String),
}

impl FromStr for Address {
    type Err = AddressError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let (make, rest): (fn(SocketAddr) -> Address, &str) =
            if let Some(rest) = text.strip_prefix("udpin:") {
                (Address::In, rest)
            } else if let Some(rest) = text.strip_prefix("udpout:") {
                (Address::Out, rest)
            } else {
                return Err(AddressError::Scheme(text.to_owned()));
            };
        let addr = rest
            .to_socket_addrs()
            .map_err(|source| AddressError::Resolve {
                text: text.to_owned(),
                source,
            })?
            .next()
            .ok_or_else(|| AddressError::Nothing(text.to_owned()))?;
        Ok(make(addr))
    }
}

/// The socket could not be opened.
#[derive(Debug, thiserror::Error)]
#[error("cannot bind a UDP socket on {addr}: {source}")]
pub struct OpenError {
    /// The address bound.
    pub addr: SocketAddr,
    /// Why.
    #[source]
    pub source: std::io::Error,
}

/// A datagram could not be sent or received.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// Sending.
    #[error("cannot send {message} to {peer}: {source}")]
    Send {
        /// The message's name.
        message: &'static str,
        /// Where to.
        peer: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Receiving.
    #[error("cannot receive: {0}")]
    Receive(#[source] std::io::Error),
    /// Setting the socket's timeout.
    #[error("cannot set the socket's timeout: {0}")]
    Timeout(#[source] std::io::Error),
}

/// What came in and went out, counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Datagrams received.
    pub datagrams: u64,
    /// Messages decoded.
    pub messages: u64,
    /// Datagrams with bytes that are no valid MAVLink v2 message of the common dialect
    /// (wholly or in part).
    pub garbage: u64,
    /// Messages sent.
    pub sent: u64,
}

/// The largest datagram read (a UDP payload on loopback can hold several frames).
const DATAGRAM_BYTES: usize = 65_536;

/// A MAVLink v2 endpoint on one UDP socket.
pub struct Endpoint {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    answer_sender: bool,
    header: MavHeader,
    counts: Counts,
    buffer: Vec<u8>,
}

/// Messages decoded from `datagram`, and whether any of its bytes were not MAVLink v2
/// (noise before, between or after frames, a frame with a bad checksum or an unknown
/// message, a message with an invalid enum value).
pub fn decode(datagram: &[u8]) -> (Vec<(MavHeader, MavMessage)>, bool) {
    let mut reader = MavlinkReader::new(datagram);
    let mut messages = Vec::new();
    let mut framed = 0usize;
    let mut bad = false;
    // Each frame read consumes bytes: the datagram's length bounds the loop.
    for _ in 0..=datagram.len() {
        let raw = match reader.read_raw_message::<MavMessage>(MavlinkVersion::V2) {
            Ok(MAVLinkMessageRaw::V2(raw)) => raw,
            Ok(MAVLinkMessageRaw::V1(_)) | Err(MessageReadError::Parse(_)) => {
                bad = true;
                continue;
            }
            Err(MessageReadError::Io(_)) => break,
        };
        framed += raw.raw_bytes().len();
        let header = MavHeader {
            system_id: raw.system_id(),
            component_id: raw.component_id(),
            sequence: raw.sequence(),
        };
        match MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload()) {
            Ok(message) => messages.push((header, message)),
            Err(_) => bad = true,
        }
    }
    // Bytes the reader skipped over (noise, frames with bad checksums) show as a shortfall.
    if framed < datagram.len() {
        bad = true;
    }
    (messages, bad)
}

impl Endpoint {
    /// A socket for `address`, sending as `system_id`/`component_id`.
    pub fn open(address: Address, system_id: u8, component_id: u8) -> Result<Self, OpenError> {
        let (bind, peer, answer_sender) = match address {
            Address::In(addr) => (addr, None, true),
            Address::Out(addr) => {
                let any: SocketAddr = if addr.ip().is_loopback() {
                    ([127, 0, 0, 1], 0).into()
                } else {
                    ([0, 0, 0, 0], 0).into()
                };
                (any, Some(addr), false)
            }
        };
        let socket = UdpSocket::bind(bind).map_err(|source| OpenError { addr: bind, source })?;
        Ok(Self {
            socket,
            peer,
            answer_sender,
            header: MavHeader {
                system_id,
                component_id,
                sequence: 0,
            },
            counts: Counts::default(),
            buffer: vec![0; DATAGRAM_BYTES],
        })
    }

    /// The address bound (the port chosen, when it was 0).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The peer messages go to: the `udpout` address, or the sender of the newest valid
    /// message (`udpin`); `None` before one.
    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// The counts so far.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Sends `message` to the peer; `Ok(false)` when there is none yet.
    pub fn send(&mut self, message: &MavMessage) -> Result<bool, IoError> {
        let Some(peer) = self.peer else {
            return Ok(false);
        };
        let mut bytes = Vec::with_capacity(300);
        let name = message.message_name();
        mavlink::write_v2_msg(&mut bytes, self.header, message).map_err(|e| IoError::Send {
            message: name,
            peer,
            source: std::io::Error::other(format!("{e:?}")),
        })?;
        self.header.sequence = self.header.sequence.wrapping_add(1);
        self.socket
            .send_to(&bytes, peer)
            .map_err(|source| IoError::Send {
                message: name,
                peer,
                source,
            })?;
        self.counts.sent += 1;
        Ok(true)
    }

    /// Every message that comes in within `timeout` of waiting for the first datagram
    /// (zero: what is there now), the rest read without waiting.
    pub fn receive(&mut self, timeout: Duration) -> Result<Vec<(MavHeader, MavMessage)>, IoError> {
        let mut messages = Vec::new();
        let mut wait = timeout;
        loop {
            if wait.is_zero() {
                self.socket
                    .set_nonblocking(true)
                    .map_err(IoError::Timeout)?;
            } else {
                self.socket
                    .set_nonblocking(false)
                    .map_err(IoError::Timeout)?;
                self.socket
                    .set_read_timeout(Some(wait))
                    .map_err(IoError::Timeout)?;
            }
            match self.socket.recv_from(&mut self.buffer) {
                Ok((len, from)) => {
                    self.counts.datagrams += 1;
                    let (decoded, bad) = decode(&self.buffer[..len]);
                    if bad {
                        self.counts.garbage += 1;
                    }
                    if !decoded.is_empty() && self.answer_sender {
                        self.peer = Some(from);
                    }
                    self.counts.messages += decoded.len() as u64;
                    messages.extend(decoded);
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    return Ok(messages)
                }
                // A port that refused an earlier datagram (no one listening yet): not this
                // socket's failure.
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => {}
                Err(e) => return Err(IoError::Receive(e)),
            }
            wait = Duration::ZERO;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::HEARTBEAT_DATA;

    #[test]
    fn addresses_parse_and_bad_ones_name_themselves() {
        assert_eq!(
            "udpin:0.0.0.0:14540".parse::<Address>().unwrap(),
            Address::In(([0, 0, 0, 0], 14540).into())
        );
        assert_eq!(
            "udpout:127.0.0.1:14580".parse::<Address>().unwrap(),
            Address::Out(([127, 0, 0, 1], 14580).into())
        );
        let e = "tcp:1.2.3.4:5".parse::<Address>().unwrap_err();
        assert!(e.to_string().contains("expected udpin"), "{e}");
        assert!("udpin:nohost".parse::<Address>().is_err());
    }

    #[test]
    fn garbage_is_counted_and_frames_around_it_still_decode() {
        let mut frame = Vec::new();
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        mavlink::write_v2_msg(&mut frame, MavHeader::default(), &hb).unwrap();
        let (clean, bad) = decode(&frame);
        assert_eq!(clean.len(), 1);
        assert!(!bad);
        let mut noisy = b"\x00\xfdnoise".to_vec();
        noisy.extend(&frame);
        noisy.extend(b"\xfd\x09\x00");
        let (decoded, bad) = decode(&noisy);
        assert_eq!(decoded.len(), 1);
        assert!(bad);
        // A flipped checksum byte: the frame is refused.
        let mut broken = frame.clone();
        let last = broken.len() - 1;
        broken[last] ^= 0xff;
        let (decoded, bad) = decode(&broken);
        assert!(decoded.is_empty() && bad);
        for len in 0..64 {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 37 + 0xfd) as u8).collect();
            let _ = decode(&bytes);
        }
    }

    #[test]
    fn two_endpoints_talk_over_loopback() {
        let mut a = Endpoint::open("udpin:127.0.0.1:0".parse().unwrap(), 1, 1).unwrap();
        let port = a.local_addr().unwrap().port();
        let mut b =
            Endpoint::open(format!("udpout:127.0.0.1:{port}").parse().unwrap(), 1, 191).unwrap();
        // a knows no peer until b speaks.
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        assert!(!a.send(&hb).unwrap());
        assert!(b.send(&hb).unwrap());
        let got = a.receive(Duration::from_secs(2)).unwrap();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].0.component_id, 191);
        assert!(a.send(&hb).unwrap());
        assert_eq!(b.receive(Duration::from_secs(2)).unwrap().len(), 1);
        assert_eq!(a.counts().garbage, 0);
    }
}
