//! `omni-sitl run`: the SITL on the network. One loop ticks plant and
//! controller at 1 kHz in simulation time, paced against the wall clock by
//! the speed factor. Each tick first drains every link's UDP socket (non-
//! blocking), so what a client sent takes effect at that tick boundary, then
//! steps the controller and the plant, then sends what is due. No threads,
//! no async runtime: the sockets meet the core only at tick boundaries.

use std::io::Write;
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use mavlink::common::MavMessage;
use mavlink::{MavHeader, MavlinkVersion, Message};
use omni_control::params::Params;
use omni_control::FlightController;
use omni_link::{Gateway, Vitals};
use omni_model::Vehicle;
use omni_plant::battery::Battery;
use omni_plant::sensors::{SensorConfig, Sensors};
use omni_plant::{Plant, PlantConfig, State};

/// What `omni-sitl run` was asked for.
pub struct RunConfig {
    /// The vehicle flown.
    pub vehicle: Vehicle,
    /// Simulation time per wall time.
    pub speed: f64,
    /// Where each link sends until someone talks to it.
    pub links: Vec<SocketAddr>,
    /// Telemetry log of every message sent and received.
    pub tlog: Option<PathBuf>,
    /// Stop after this much simulation time, s.
    pub duration: Option<f64>,
    /// Parameter file to load at start.
    pub params: Option<PathBuf>,
}

struct Link {
    socket: UdpSocket,
    peer: SocketAddr,
    sequence: u8,
}

fn tlog_write(tlog: &mut Option<std::io::BufWriter<std::fs::File>>, bytes: &[u8]) {
    if let Some(w) = tlog {
        let us = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_micros() as u64);
        // A failing log must not stop the flight; the error shows at the end.
        let _ = w
            .write_all(&us.to_be_bytes())
            .and_then(|_| w.write_all(bytes));
    }
}

fn send(link: &mut Link, msg: &MavMessage, tlog: &mut Option<std::io::BufWriter<std::fs::File>>) {
    let mut buf = Vec::with_capacity(280);
    let header = Gateway::header(link.sequence);
    link.sequence = link.sequence.wrapping_add(1);
    if mavlink::write_v2_msg(&mut buf, header, msg).is_ok() {
        tlog_write(tlog, &buf);
        // Nobody listening is normal for a SITL: ignore send errors.
        let _ = link.socket.send_to(&buf, link.peer);
    }
}

/// Every MAVLink 2 message in one datagram (bad CRCs and junk skipped).
fn parse(datagram: &[u8]) -> Vec<(MavHeader, MavMessage, Vec<u8>)> {
    let mut reader = mavlink::peek_reader::PeekReader::new(datagram);
    let mut out = Vec::new();
    while let Ok(raw) = mavlink::read_v2_raw_message::<MavMessage, _>(&mut reader) {
        let header = MavHeader {
            system_id: raw.system_id(),
            component_id: raw.component_id(),
            sequence: raw.sequence(),
        };
        if let Ok(msg) = MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload()) {
            out.push((header, msg, raw.payload().to_vec()));
        }
    }
    out
}

/// Runs the SITL until the duration (or forever).
pub fn run(cfg: RunConfig) -> anyhow::Result<()> {
    if !(cfg.speed > 0.0 && cfg.speed.is_finite()) {
        anyhow::bail!("--speed must be a positive number, got {}", cfg.speed);
    }
    let mut params = Params::default();
    if let Some(p) = &cfg.params {
        params.load(p)?;
    }
    let dt = 0.001;
    let v = cfg.vehicle;
    let mut plant = Plant::new(
        v.clone(),
        PlantConfig {
            dt,
            ..PlantConfig::default()
        },
        State::resting(&v),
    )?;
    let mut sensors = Sensors::new(SensorConfig::default(), dt);
    let mut fc = FlightController::new(&v, params);
    let mut gw = Gateway::new(cfg.links.len());
    let mut links = Vec::new();
    for peer in &cfg.links {
        let socket = UdpSocket::bind("127.0.0.1:0").context("cannot open a UDP socket")?;
        socket.set_nonblocking(true)?;
        eprintln!("omni-sitl: link {} -> {peer}", socket.local_addr()?);
        links.push(Link {
            socket,
            peer: *peer,
            sequence: 0,
        });
    }
    let mut tlog = match &cfg.tlog {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => None,
    };
    let mut battery = Battery::default();
    // Boot: the controller sees the sensors once before the first input, so
    // that a client's first command meets a healthy estimate.
    let mut reading = sensors.sample(&plant);
    fc.step(&reading);
    let start = Instant::now();
    let mut buf = [0u8; 2048];
    let mut step: u64 = 0;
    loop {
        let t = step as f64 * dt;
        if cfg.duration.is_some_and(|d| t >= d) {
            break;
        }
        let vitals = Vitals {
            t,
            gyro: reading.imu.gyro,
            accel: reading.imu.accel,
            esc: reading.rotor_speeds,
            voltage: battery.voltage(),
            current: battery.current,
            consumed_mah: battery.used_mah,
            remaining: battery.remaining(),
        };
        // Inputs of this tick.
        for (i, link) in links.iter_mut().enumerate() {
            // Until WouldBlock (or any error: a bad datagram is dropped).
            while let Ok((n, from)) = link.socket.recv_from(&mut buf) {
                link.peer = from;
                tlog_write(&mut tlog, &buf[..n]);
                for (header, msg, payload) in parse(&buf[..n]) {
                    let replies = gw.on_message(i, &header, &msg, &payload, &mut fc, &vitals);
                    for r in &replies {
                        send(link, r, &mut tlog);
                    }
                }
            }
        }
        // Control and physics.
        reading = sensors.sample(&plant);
        let out = fc.step(&reading);
        let mut events = omni_link::events(&fc.take_events());
        events.extend(gw.broadcast(&fc));
        plant.step(&out.speeds);
        battery.drain(v.power(&plant.state().rotor_speeds), dt);
        // Outputs due.
        for (i, link) in links.iter_mut().enumerate() {
            for m in events.iter().chain(gw.periodic(i, &fc, &vitals).iter()) {
                send(link, m, &mut tlog);
            }
        }
        step += 1;
        // Flush the tlog ten times a second, so that a killed SITL loses little.
        if step.is_multiple_of(100) {
            if let Some(w) = tlog.as_mut() {
                let _ = w.flush();
            }
        }
        // Pace: simulation time runs `speed` times faster than wall time.
        let due = Duration::from_secs_f64(step as f64 * dt / cfg.speed);
        let now = start.elapsed();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
    if let Some(mut w) = tlog {
        w.flush().context("cannot write the tlog")?;
    }
    Ok(())
}
