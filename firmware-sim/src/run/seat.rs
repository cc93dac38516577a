//! One vehicle's place in a run: its parameters (the file, its instance's
//! system id, its start beside the others), its links and gateway, its
//! logs; made into the [`Net`] shell that flies it.

use std::cell::Cell;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use nalgebra::Vector3;
use omni_control::params::{Params, HOME_LAT, HOME_LON, MAV_SYS_ID};
use omni_link::geo::Origin;
use omni_link::Gateway;

use super::log_server::{LogFolder, LogServer};
use super::net::{self, Io, LinkUrl, RoundRobin};
use super::pacer::Timing;
use super::param_store::ParamStore;
use super::recorder::{self, Input};
use super::shell::Net;

/// What one vehicle's shell is made of.
pub struct Seat<'a> {
    /// Its number in the run (the recording's vehicle id).
    pub vehicle: u8,
    /// PX4's instance number (None: MAV_SYS_ID's system id, instance 0's ports).
    pub instance: Option<u32>,
    /// Its links, in the order of their numbers.
    pub links: Vec<LinkUrl>,
    /// Feed PX4's 3-D viewer at the instance's port.
    pub hawkeye: bool,
    /// MAVLink 2 signing key file.
    pub signing_key: Option<&'a Path>,
    /// Its parameter file.
    pub params: Option<PathBuf>,
    /// Its telemetry log.
    pub tlog: Option<PathBuf>,
    /// The folder of .ulg files its log protocol serves.
    pub ulog_folder: Option<LogFolder>,
    /// Its inputs from a recording (None: live).
    pub replay: Option<Vec<Input>>,
    /// Whether its inputs are recorded.
    pub recording: bool,
    /// The tick before which its run ends.
    pub stop_at: Option<u64>,
    /// Set to end the run (a trajectory write failed).
    pub stop: Rc<Cell<bool>>,
    /// Its start north and east of the fleet's origin, m: its local origin
    /// (HOME_LAT, HOME_LON) moves there, as each PX4 instance's is where it
    /// started.
    pub start: [f64; 2],
}

impl Seat<'_> {
    /// The shell, `params` (the scenario's) loaded from the file and set
    /// for the instance and the start; simulation step `dt`, s.
    pub fn open(self, params: &mut Params, dt: f64) -> anyhow::Result<Net> {
        let replaying = self.replay.is_some();
        let (store, warning) = ParamStore::open(self.params.clone(), params, replaying);
        if let Some(i) = self.instance {
            params
                .set(MAV_SYS_ID, i as i32 + 1)
                .map_err(|e| anyhow::anyhow!("--instance {i}: {e}"))?;
        }
        if self.start != [0.0; 2] {
            let [north, east] = self.start;
            let (lat, lon, _) = Origin::of(params).global(&Vector3::new(north, east, 0.0));
            let set = params.set(HOME_LAT, lat).and(params.set(HOME_LON, lon));
            set.map_err(|e| anyhow::anyhow!("vehicle {}'s start: {e}", self.vehicle))?;
        }
        let (mut gw, io, feed) = self.gateway(params)?;
        if let Some(f) = &self.ulog_folder {
            gw.serve_logs(Box::new(f.clone()));
        }
        let links = io.len();
        Ok(Net {
            io,
            reading: RoundRobin::default(),
            gw,
            dt,
            stop_at: self.stop_at,
            until: None,
            timing: Timing::default(),
            tlog: recorder::create(&self.tlog)?,
            record: self.recording.then(Vec::new),
            vehicle: self.vehicle,
            replay: self.replay.unwrap_or_default().into_iter().peekable(),
            replaying,
            params: store,
            boot_warnings: warning.into_iter().collect(),
            step: 0,
            stop: self.stop,
            diverged: None,
            logs: LogServer::new(self.ulog_folder, links),
            feed,
        })
    }

    /// The gateway (our system id, signing, the viewer feed) and the links
    /// opened; the feed's link.
    fn gateway(&self, params: &Params) -> anyhow::Result<(Gateway, Io, Option<usize>)> {
        let mut urls = self.links.clone();
        if self.hawkeye {
            let port = net::url::hawkeye_port(self.instance.unwrap_or(0));
            let peer = SocketAddr::from(([127, 0, 0, 1], port));
            urls.push(LinkUrl::Udp { peer, bind: None });
        }
        let (io, slots) = Io::start(&urls)?;
        let mut gw = Gateway::new(io.len());
        // Vehicle k's streams k ms after vehicle 0's (within 50 ms, the
        // 20 Hz streams' period): a fleet's sends spread over the ticks.
        gw.set_phase(f64::from(self.vehicle % 50) * omni_link::streams::STAGGER_S);
        let system = params.get(MAV_SYS_ID);
        let id = u8::try_from(system).unwrap_or(0);
        gw.set_system(id)
            .map_err(|e| anyhow::anyhow!("MAV_SYS_ID {system}: {e}"))?;
        let feed = self.hawkeye.then(|| slots.last().copied().flatten());
        if let Some(k) = feed.flatten() {
            gw.feed(k);
        }
        if let Some(k) = self.signing_key {
            gw.require_signing(omni_link::signing::read_key(k)?);
            eprintln!("omni-sitl: MAVLink 2 signing required for anything that changes state");
        }
        eprintln!(
            "omni-sitl: vehicle {}: MAVLink system {id}, component {}",
            self.vehicle,
            omni_link::COMPONENT_ID
        );
        Ok((gw, io, feed.flatten()))
    }
}
