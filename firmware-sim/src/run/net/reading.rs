//! The order a tick reads its links' queues in.

use std::time::Instant;

use super::DATAGRAMS_PER_TICK;

/// The order a tick reads its links in: round robin, one datagram each per
/// round, until every queue is empty, or DATAGRAMS_PER_TICK rounds, or
/// (after the first round) the input budget is spent. Kept between ticks:
/// no allocation per tick.
#[derive(Debug, Default)]
pub struct RoundRobin {
    open: Vec<bool>,
    round: usize,
    next: usize,
    until: Option<Instant>,
}

impl RoundRobin {
    /// A new tick's reading of `links` links (none if `live` is false),
    /// until `until` (None: no time limit).
    pub fn start(&mut self, links: usize, live: bool, until: Option<Instant>) {
        self.open.clear();
        self.open.resize(links, live);
        self.round = 0;
        self.next = 0;
        self.until = until;
    }

    /// The link to read next, or None when the tick's reading is over.
    pub fn next_link(&mut self) -> Option<usize> {
        loop {
            if self.next == 0 {
                // At least one round, however short the slot (a very high --speed).
                let spent = self.round > 0 && self.until.is_some_and(|b| Instant::now() > b);
                if self.round >= DATAGRAMS_PER_TICK || spent || !self.open.iter().any(|o| *o) {
                    return None;
                }
            }
            while self.next < self.open.len() {
                self.next += 1;
                if self.open[self.next - 1] {
                    return Some(self.next - 1);
                }
            }
            self.next = 0;
            self.round += 1;
        }
    }

    /// A link's queue is empty for this tick.
    pub fn close(&mut self, link: usize) {
        self.open[link] = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_robin_visits_open_links_in_rounds_and_stops() {
        let mut rr = RoundRobin::default();
        rr.start(3, true, None);
        let mut seen = Vec::new();
        while let Some(k) = rr.next_link() {
            seen.push(k);
            if seen.len() == 4 {
                rr.close(1);
            }
            if seen.len() == 7 {
                rr.close(0);
                rr.close(2);
            }
        }
        assert_eq!(seen, [0, 1, 2, 0, 2, 0, 2]);
        rr.start(2, true, None);
        assert_eq!(
            std::iter::from_fn(|| rr.next_link()).count(),
            2 * DATAGRAMS_PER_TICK
        );
        rr.start(2, false, None);
        assert_eq!(rr.next_link(), None);
    }
}
