//! The links on the network. Socket tasks run on tokio, on a thread of
//! their own ([`tasks`]), and meet the core through bounded queues; the
//! core drains them at tick boundaries ([`Io::recv`], read round robin
//! with bounds so that a flood cannot starve the loop), so what a client
//! sends takes effect at a defined tick and a recording replays bit for bit.
//!
//! A link is a slot with a number: the gateway's link and the recording's.
//! UDP links come first, in the order given, for the whole run; each TCP
//! connection (a client of a `tcpin://` server, or a `tcp://` link's
//! connection) takes the lowest free slot after them while it lasts.

pub mod reading;
pub mod stream;
pub mod tasks;
pub mod url;

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use anyhow::Context;
use tokio::sync::mpsc::{self, error::TryRecvError, error::TrySendError};
use tokio::sync::oneshot;

pub use reading::RoundRobin;
use tasks::{Datagram, Opened};
pub use url::LinkUrl;

/// At most this many datagrams (UDP) or frames (TCP) are taken per link per
/// tick (64,000 a second at 1 kHz): a flood waits in its queue instead of
/// starving the loop.
pub const DATAGRAMS_PER_TICK: usize = 64;

/// Links at most: the recording numbers them in a byte.
pub const MAX_LINKS: usize = 255;

/// How the core reaches a slot's other end.
enum Port {
    /// A UDP socket (the core sends on it directly) and whom it answers.
    Udp {
        socket: UdpSocket,
        /// The default peer, then whoever last sent an authentic frame.
        peer: Option<SocketAddr>,
        /// Nobody has talked to it yet.
        silent: bool,
    },
    /// A TCP connection's writer queue.
    Stream {
        tx: mpsc::Sender<Vec<u8>>,
        peer: SocketAddr,
    },
    /// A TCP connection that ended: the slot is free.
    Closed,
}

struct Slot {
    port: Port,
    rx: Option<mpsc::Receiver<Datagram>>,
}

/// What a link had for this tick.
#[derive(Debug)]
pub enum Recv {
    /// A datagram, or one frame of a stream.
    Got(Datagram),
    /// Nothing waits.
    Empty,
    /// The connection ended (its slot is free now); its peer.
    Closed(SocketAddr),
}

/// Every link of the run, and the socket tasks' thread.
pub struct Io {
    slots: Vec<Slot>,
    /// Slots 0..udp are UDP links.
    udp: usize,
    opened: mpsc::UnboundedReceiver<Opened>,
    /// Datagrams the UDP queues had no room for.
    dropped: Arc<AtomicU64>,
    /// Frames a slow TCP client had no room for, and clients refused for want of a slot.
    refused: u64,
    shutdown: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl Io {
    /// Opens every link (binding now, so that a port in use is an error at
    /// start) and starts the socket tasks. Returns each URL's slot (TCP
    /// ones have none until they connect).
    pub fn start(urls: &[LinkUrl]) -> anyhow::Result<(Io, Vec<Option<usize>>)> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .enable_time()
            .build()
            .context("cannot start the network runtime")?;
        let handle = rt.handle().clone();
        let _entered = handle.enter();
        let (opened_tx, opened) = mpsc::unbounded_channel();
        let dropped = Arc::new(AtomicU64::new(0));
        let mut slots = Vec::new();
        let mut of_url = Vec::new();
        for (k, url) in urls.iter().enumerate() {
            let udp = match *url {
                LinkUrl::Udp { peer, bind } => {
                    Some((bind.unwrap_or_else(|| any_port(peer)), Some(peer)))
                }
                LinkUrl::UdpIn(at) => Some((at, None)),
                LinkUrl::Tcp(to) => {
                    eprintln!(
                        "omni-sitl: link tcp -> {to} (connecting; again every {} s)",
                        tasks::RECONNECT_S
                    );
                    handle.spawn(tasks::connect(to, k, opened_tx.clone()));
                    None
                }
                LinkUrl::TcpIn(at) => {
                    let l = std::net::TcpListener::bind(at)
                        .with_context(|| format!("cannot serve TCP on {at}"))?;
                    l.set_nonblocking(true)?;
                    eprintln!(
                        "omni-sitl: link tcpin {} (each client a link of its own)",
                        l.local_addr()?
                    );
                    let l = tokio::net::TcpListener::from_std(l)?;
                    handle.spawn(tasks::serve(l, k, opened_tx.clone()));
                    None
                }
            };
            let Some((bind, peer)) = udp else {
                of_url.push(None);
                continue;
            };
            let socket = UdpSocket::bind(bind).with_context(|| {
                format!("cannot open UDP port {bind} (another omni-sitl or PX4 on it? --instance N numbers ports as PX4 does)")
            })?;
            socket.set_nonblocking(true)?;
            match peer {
                Some(p) => eprintln!("omni-sitl: link {} -> {p}", socket.local_addr()?),
                None => eprintln!(
                    "omni-sitl: link udpin {} (answers whoever talks to it)",
                    socket.local_addr()?
                ),
            }
            let (tx, rx) = mpsc::channel(tasks::QUEUE);
            let reader = socket.try_clone()?;
            handle.spawn(tasks::udp_reader(reader, tx, dropped.clone()));
            of_url.push(Some(slots.len()));
            slots.push(Slot {
                port: Port::Udp {
                    socket,
                    peer,
                    silent: true,
                },
                rx: Some(rx),
            });
        }
        let (shutdown, stop) = oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("omni-sitl-net".into())
            .spawn(move || {
                rt.block_on(async move {
                    let _ = stop.await;
                    // What the core sent last (a final STATUSTEXT) gets out.
                    tokio::time::sleep(std::time::Duration::from_millis(50)).await;
                })
            })
            .context("cannot start the network thread")?;
        let udp = slots.len();
        let io = Io {
            slots,
            udp,
            opened,
            dropped,
            refused: 0,
            shutdown: Some(shutdown),
            thread: Some(thread),
        };
        Ok((io, of_url))
    }

    /// Slots so far (open or not).
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Whether sending on `link` reaches anyone (a UDP link with a peer, an open connection).
    pub fn reachable(&self, link: usize) -> bool {
        match self.slots.get(link).map(|s| &s.port) {
            Some(Port::Udp { peer, .. }) => peer.is_some(),
            Some(Port::Stream { .. }) => true,
            _ => false,
        }
    }

    /// The TCP connections that opened since the last call, each given a
    /// slot: (slot, peer, URL index). With `take` false (a replay) they
    /// are closed at once.
    pub fn accept(&mut self, take: bool) -> Vec<(usize, SocketAddr, usize)> {
        let mut out = Vec::new();
        while let Ok(conn) = self.opened.try_recv() {
            let free =
                (self.udp..self.slots.len()).find(|k| matches!(self.slots[*k].port, Port::Closed));
            let k = match free {
                Some(k) if take => k,
                None if take && self.slots.len() < MAX_LINKS => {
                    self.slots.push(Slot {
                        port: Port::Closed,
                        rx: None,
                    });
                    self.slots.len() - 1
                }
                _ => {
                    self.refused += 1;
                    continue;
                }
            };
            self.slots[k] = Slot {
                port: Port::Stream {
                    tx: conn.tx,
                    peer: conn.peer,
                },
                rx: Some(conn.rx),
            };
            out.push((k, conn.peer, conn.url));
        }
        out
    }

    /// What waits on `link`.
    pub fn recv(&mut self, link: usize) -> Recv {
        let Some(slot) = self.slots.get_mut(link) else {
            return Recv::Empty;
        };
        let Some(rx) = slot.rx.as_mut() else {
            return Recv::Empty;
        };
        match rx.try_recv() {
            Ok(d) => Recv::Got(d),
            Err(TryRecvError::Empty) => Recv::Empty,
            Err(TryRecvError::Disconnected) => {
                // A UDP reader never ends while the run lasts.
                let Port::Stream { peer, .. } = slot.port else {
                    return Recv::Empty;
                };
                slot.port = Port::Closed;
                slot.rx = None;
                Recv::Closed(peer)
            }
        }
    }

    /// Sends bytes on a link: to `to` or the peer (UDP), or to the
    /// connection. Nobody listening is normal for a SITL: send errors are
    /// ignored; a TCP client too slow to take them loses them (counted).
    pub fn send(&mut self, link: usize, bytes: &[u8], to: Option<SocketAddr>) {
        match self.slots.get(link).map(|s| &s.port) {
            Some(Port::Udp { socket, peer, .. }) => {
                if let Some(to) = to.or(*peer) {
                    let _ = socket.send_to(bytes, to);
                }
            }
            Some(Port::Stream { tx, .. }) => {
                if let Err(TrySendError::Full(_)) = tx.try_send(bytes.to_vec()) {
                    self.refused += 1;
                }
            }
            _ => {}
        }
    }

    /// `from` sent an authentic frame on UDP link `link`: it becomes the
    /// peer. True if it is the link's first.
    pub fn heard(&mut self, link: usize, from: SocketAddr) -> bool {
        let Some(Slot {
            port: Port::Udp { peer, silent, .. },
            ..
        }) = self.slots.get_mut(link)
        else {
            return false;
        };
        let first = *silent;
        *peer = Some(from);
        *silent = false;
        first
    }

    /// Datagrams and frames lost in the queues (a flood, a slow TCP client)
    /// and TCP clients refused.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed) + self.refused
    }
}

impl Io {
    /// Tells the socket tasks to end (what was sent last still goes out);
    /// the drop waits for them. A fleet tells every vehicle's first, so
    /// that they end together.
    pub fn close(&mut self) {
        if let Some(s) = self.shutdown.take() {
            let _ = s.send(());
        }
    }
}

impl Drop for Io {
    fn drop(&mut self) {
        self.close();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A free local port on the side of `peer`: loopback for a loopback peer.
fn any_port(peer: SocketAddr) -> SocketAddr {
    if peer.ip().is_loopback() {
        SocketAddr::from(([127, 0, 0, 1], 0))
    } else {
        SocketAddr::from(([0, 0, 0, 0], 0))
    }
}
