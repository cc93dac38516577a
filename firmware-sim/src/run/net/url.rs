//! What a link is: a URL (`udp://`, `udpin://`, `tcp://`, `tcpin://`) and
//! PX4 SITL's numbering of an instance's default links.

use std::net::{SocketAddr, ToSocketAddrs};

/// A link as the command line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkUrl {
    /// Sends to this address from `bind` (None: a free local port) until
    /// someone talks to it, then to whoever last did.
    Udp {
        /// Where it sends until someone talks to it.
        peer: SocketAddr,
        /// Its local address (PX4's default links have fixed ones).
        bind: Option<SocketAddr>,
    },
    /// Listens on this address; silent until someone talks to it.
    UdpIn(SocketAddr),
    /// Connects to a TCP server at this address (again every second while
    /// it cannot, and after the server drops it).
    Tcp(SocketAddr),
    /// Serves TCP at this address: each client is its own link.
    TcpIn(SocketAddr),
}

/// Why a link URL was refused.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum UrlError {
    /// No scheme this SITL knows.
    #[error("`{0}`: expected udp://, udpin://, tcp:// or tcpin:// and HOST:PORT")]
    Scheme(String),
    /// The address after the scheme does not resolve.
    #[error("`{0}`: `{1}` is not a HOST:PORT")]
    Address(String, String),
    /// An instance out of PX4's range.
    #[error("instance {0}: PX4's numbering gives instances 0 to 253 (system ids 1 to 254)")]
    Instance(u32),
    /// A fleet's link that does not say whose it is.
    #[error("`{0}`: in a fleet a link says whose it is: I=URL, I the vehicle's instance")]
    Whose(String),
    /// A link for an instance the run does not have.
    #[error("`{0}`: no instance {1} in this run")]
    NoInstance(String, u32),
}

impl LinkUrl {
    /// Parses `udp://HOST:PORT` (also `udpout:` or a bare `HOST:PORT`, as
    /// before), `udpin://`, `tcp://`, `tcpin://` (also with one colon, as
    /// pymavlink and MAVProxy write them: `tcpin:HOST:PORT`).
    pub fn parse(url: &str) -> Result<LinkUrl, UrlError> {
        let schemes: [(&str, Make); 5] = [
            ("udpin", LinkUrl::UdpIn),
            ("udpout", |peer| LinkUrl::Udp { peer, bind: None }),
            ("udp", |peer| LinkUrl::Udp { peer, bind: None }),
            ("tcpin", LinkUrl::TcpIn),
            ("tcp", LinkUrl::Tcp),
        ];
        for (scheme, make) in schemes {
            let Some(rest) = url.strip_prefix(scheme) else {
                continue;
            };
            let Some(rest) = rest.strip_prefix("://").or_else(|| rest.strip_prefix(':')) else {
                continue;
            };
            return Ok(make(address(url, rest)?));
        }
        if url.contains("://") {
            return Err(UrlError::Scheme(url.into()));
        }
        let peer = address(url, url).map_err(|_| UrlError::Scheme(url.into()))?;
        Ok(LinkUrl::Udp { peer, bind: None })
    }
}

/// How a scheme makes its link from the address.
type Make = fn(SocketAddr) -> LinkUrl;

/// The first address `text` resolves to.
fn address(url: &str, text: &str) -> Result<SocketAddr, UrlError> {
    text.to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| UrlError::Address(url.into(), text.into()))
}

/// PX4 SITL's default links of instance `i`: the ground-station link from
/// local port 18570 + i to 14550 (shared by every instance), the API link
/// from 14580 + i to 14540 + i, or to 14549 from instance 10 on.
pub fn px4_links(instance: u32) -> Result<[LinkUrl; 2], UrlError> {
    let i = u16::try_from(instance)
        .ok()
        .filter(|i| *i <= 253)
        .ok_or(UrlError::Instance(instance))?;
    let local = |port: u16| Some(SocketAddr::from(([0, 0, 0, 0], port)));
    let to = |port: u16| SocketAddr::from(([127, 0, 0, 1], port));
    let api = if i < 10 { 14540 + i } else { 14549 };
    Ok([
        LinkUrl::Udp {
            peer: to(14550),
            bind: local(18570 + i),
        },
        LinkUrl::Udp {
            peer: to(api),
            bind: local(14580 + i),
        },
    ])
}

/// Each vehicle's links, for these instances: PX4's of its instance (if
/// `defaults`), then each of `given` that is its own (`I=URL`: instance
/// I's; a bare URL: the only vehicle's, refused in a fleet).
pub fn fleet_links(
    instances: &[u32],
    defaults: bool,
    given: &[String],
) -> Result<Vec<Vec<LinkUrl>>, UrlError> {
    let mut out = Vec::new();
    for &i in instances {
        let own = px4_links(i)?;
        out.push(if defaults { own.to_vec() } else { Vec::new() });
    }
    for g in given {
        let (whose, url) = match g.split_once('=') {
            Some((i, url)) if !i.is_empty() && i.bytes().all(|b| b.is_ascii_digit()) => {
                let i: u32 = i.parse().map_err(|_| UrlError::Whose(g.clone()))?;
                (Some(i), url)
            }
            _ if instances.len() == 1 => (None, g.as_str()),
            _ => return Err(UrlError::Whose(g.clone())),
        };
        let k = match whose {
            Some(i) => instances
                .iter()
                .position(|j| *j == i)
                .ok_or_else(|| UrlError::NoInstance(g.clone(), i))?,
            None => 0,
        };
        out[k].push(LinkUrl::parse(url)?);
    }
    Ok(out)
}

/// The port PX4 sends its 3-D viewer's (Hawkeye's) feed to for instance `i`.
pub fn hawkeye_port(instance: u32) -> u16 {
    19410u16.saturating_add(instance.min(253) as u16)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(port: u16) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], port))
    }

    #[test]
    fn every_scheme_and_its_short_form_parse() {
        let udp = LinkUrl::Udp {
            peer: at(14550),
            bind: None,
        };
        for u in [
            "udp://127.0.0.1:14550",
            "udp:127.0.0.1:14550",
            "udpout:127.0.0.1:14550",
            "127.0.0.1:14550",
        ] {
            assert_eq!(LinkUrl::parse(u), Ok(udp), "{u}");
        }
        assert_eq!(
            LinkUrl::parse("udpin://127.0.0.1:14551"),
            Ok(LinkUrl::UdpIn(at(14551)))
        );
        assert_eq!(
            LinkUrl::parse("tcp:127.0.0.1:5760"),
            Ok(LinkUrl::Tcp(at(5760)))
        );
        assert_eq!(
            LinkUrl::parse("tcpin://127.0.0.1:5760"),
            Ok(LinkUrl::TcpIn(at(5760)))
        );
    }

    #[test]
    fn bad_urls_name_what_is_wrong() {
        for u in ["serial:///dev/ttyS0", "http://x:1", "tcpin", "nothing"] {
            assert_eq!(LinkUrl::parse(u), Err(UrlError::Scheme(u.into())), "{u}");
        }
        for u in ["tcp://127.0.0.1", "udpin://:x", "tcpin://127.0.0.1:99999"] {
            assert!(
                matches!(LinkUrl::parse(u), Err(UrlError::Address(..))),
                "{u}"
            );
        }
    }

    #[test]
    fn instances_are_numbered_as_px4_sitl_numbers_them() {
        for i in 0..254u32 {
            let [gcs, api] = px4_links(i).unwrap();
            let p = i as u16;
            let LinkUrl::Udp { peer, bind } = gcs else {
                panic!("{gcs:?}")
            };
            assert_eq!((peer.port(), bind.unwrap().port()), (14550, 18570 + p));
            let LinkUrl::Udp { peer, bind } = api else {
                panic!("{api:?}")
            };
            let to = if i < 10 { 14540 + p } else { 14549 };
            assert_eq!((peer.port(), bind.unwrap().port()), (to, 14580 + p));
            // No instance sends to another's local port, nor its API link to 14550.
            assert!(peer.port() != 14550 && !(18570..18824).contains(&peer.port()));
            assert!(!(14580..14834).contains(&peer.port()));
        }
        assert_eq!(px4_links(254), Err(UrlError::Instance(254)));
    }

    #[test]
    fn a_fleets_links_go_to_the_instance_they_name() {
        let given = [
            "3=udp://127.0.0.1:15003".to_string(),
            "2=tcpin:127.0.0.1:5762".into(),
        ];
        let links = fleet_links(&[2, 3], true, &given).unwrap();
        assert_eq!(links[0].len(), 3);
        assert_eq!(links[0][2], LinkUrl::TcpIn(at(5762)));
        assert_eq!(links[1][..2], px4_links(3).unwrap());
        assert_eq!(
            links[1][2],
            LinkUrl::Udp {
                peer: at(15003),
                bind: None
            }
        );
        let bare = ["udp://127.0.0.1:15000".to_string()];
        assert_eq!(
            fleet_links(&[0], false, &bare).unwrap(),
            [[LinkUrl::Udp {
                peer: at(15000),
                bind: None
            }]]
        );
        assert_eq!(
            fleet_links(&[0, 1], false, &bare),
            Err(UrlError::Whose(bare[0].clone()))
        );
        let other = ["5=udp://127.0.0.1:15000".to_string()];
        assert_eq!(
            fleet_links(&[0, 1], false, &other),
            Err(UrlError::NoInstance(other[0].clone(), 5))
        );
        assert_eq!(
            fleet_links(&[250, 254], true, &[]),
            Err(UrlError::Instance(254))
        );
        assert_eq!(hawkeye_port(3), 19413);
    }
}
