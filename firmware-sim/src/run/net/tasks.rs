//! The socket tasks (tokio): each reads its socket into a bounded queue
//! that the core drains at tick boundaries, and each TCP connection has a
//! writer fed by a bounded queue. Nothing here touches the core.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use tokio::io::unix::AsyncFd;
use tokio::io::{AsyncReadExt, AsyncWriteExt, Interest};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::mpsc::{self, error::TrySendError};

use super::stream::Framer;

/// Datagrams (UDP) or frames (TCP) queued per connection for the core:
/// 64 ticks' worth of its per-tick bound. A UDP flood beyond it is
/// dropped and counted; a TCP sender beyond it waits (TCP's own flow
/// control holds it back).
pub const QUEUE: usize = 64 * super::DATAGRAMS_PER_TICK;

/// How long a `tcp://` link waits before it tries to connect again, s.
pub const RECONNECT_S: f64 = 1.0;

/// What a socket received: the bytes (a datagram, or one frame of a stream) and their sender.
#[derive(Debug)]
pub struct Datagram {
    /// The datagram, or one whole frame cut from a stream.
    pub bytes: Vec<u8>,
    /// Who sent it.
    pub from: SocketAddr,
}

/// A TCP connection that opened: its queues, its peer, the URL it is of.
#[derive(Debug)]
pub struct Opened {
    /// Its frames, in order; closed when the connection ends.
    pub rx: mpsc::Receiver<Datagram>,
    /// What to write to it.
    pub tx: mpsc::Sender<Vec<u8>>,
    /// The other end.
    pub peer: SocketAddr,
    /// Index of the link URL it belongs to.
    pub url: usize,
}

/// Reads a UDP socket into `tx` for ever; a full queue drops and counts.
/// The socket is watched for reading only: the core sends on a clone of
/// it, and a socket watched for writing too (as tokio's `UdpSocket` is)
/// would wake this thread at every datagram the core sends (each freed
/// send buffer signals write space): 1.5 % of the CPU per vehicle.
pub async fn udp_reader(
    socket: std::net::UdpSocket,
    tx: mpsc::Sender<Datagram>,
    dropped: Arc<AtomicU64>,
) {
    // SAFETY: a std UdpSocket owns its descriptor until it is dropped, and
    // the AsyncFd owns the socket: the descriptor stays open and the same.
    let Ok(fd) = (unsafe { AsyncFd::register_with_interest(socket, Interest::READABLE) }) else {
        return;
    };
    let mut buf = vec![0u8; 65536];
    loop {
        let Ok(mut ready) = fd.readable().await else {
            return;
        };
        // Nothing waiting clears the readiness; an error (an ICMP report
        // of an absent peer) skips one datagram.
        let Ok(Ok((n, from))) = ready.try_io(|s| s.get_ref().recv_from(&mut buf)) else {
            continue;
        };
        let d = Datagram {
            bytes: buf[..n].to_vec(),
            from,
        };
        match tx.try_send(d) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                dropped.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Closed(_)) => return,
        }
    }
}

/// Serves TCP on `listener`: every client is handed to the core as it connects.
pub async fn serve(listener: TcpListener, url: usize, opened: mpsc::UnboundedSender<Opened>) {
    loop {
        match listener.accept().await {
            Ok((stream, peer)) => {
                let (conn, reading) = open(stream, peer, url);
                tokio::spawn(reading);
                if opened.send(conn).is_err() {
                    return;
                }
            }
            // Out of descriptors, say: try again shortly.
            Err(_) => tokio::time::sleep(Duration::from_millis(10)).await,
        }
    }
}

/// Connects to `addr` and keeps connecting: at once, then again
/// [`RECONNECT_S`] after each refusal or end of the connection.
pub async fn connect(addr: SocketAddr, url: usize, opened: mpsc::UnboundedSender<Opened>) {
    loop {
        if let Ok(stream) = TcpStream::connect(addr).await {
            let (conn, reading) = open(stream, addr, url);
            if opened.send(conn).is_err() {
                return;
            }
            reading.await;
        }
        tokio::time::sleep(Duration::from_secs_f64(RECONNECT_S)).await;
    }
}

/// A connection's queues, its writer started; the reader to run (it ends
/// with the connection, and its end closes the core's queue).
fn open(stream: TcpStream, peer: SocketAddr, url: usize) -> (Opened, impl Future<Output = ()>) {
    let _ = stream.set_nodelay(true);
    let (read, write) = stream.into_split();
    let (data_tx, rx) = mpsc::channel(QUEUE);
    let (tx, out_rx) = mpsc::channel(QUEUE);
    tokio::spawn(write_frames(write, out_rx));
    let conn = Opened { rx, tx, peer, url };
    (conn, read_frames(read, peer, data_tx))
}

/// Cuts a connection's stream into frames for the core until it ends.
async fn read_frames(mut read: OwnedReadHalf, peer: SocketAddr, tx: mpsc::Sender<Datagram>) {
    let mut framer = Framer::default();
    let mut buf = vec![0u8; 16384];
    loop {
        let n = match read.read(&mut buf).await {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        framer.push(&buf[..n]);
        while let Some(bytes) = framer.next_frame() {
            if tx.send(Datagram { bytes, from: peer }).await.is_err() {
                return;
            }
        }
    }
}

/// Writes what the core sends a connection until the core lets it go or a write fails.
async fn write_frames(mut write: OwnedWriteHalf, mut rx: mpsc::Receiver<Vec<u8>>) {
    while let Some(bytes) = rx.recv().await {
        if write.write_all(&bytes).await.is_err() {
            return;
        }
    }
}
