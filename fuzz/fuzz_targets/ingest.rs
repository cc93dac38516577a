//! Raw UDP bytes -> MAVLink 2 frames -> every gateway handler -> one tick.
//! See `firmware_sim::harness`. A panic or a broken invariant is a finding.
#![no_main]

use std::sync::Mutex;

use firmware_sim::harness::Harness;
use libfuzzer_sys::fuzz_target;

/// One SITL for the whole run: state carries from input to input, as it
/// does on the network (a mission upload, then its items, then a start).
static SITL: Mutex<Option<Harness>> = Mutex::new(None);

fuzz_target!(|data: &[u8]| {
    let mut guard = SITL.lock().unwrap_or_else(|p| p.into_inner());
    let h = guard.get_or_insert_with(Harness::new);
    if let Err(e) = h.feed(data) {
        panic!("invariant broken: {e}");
    }
});
