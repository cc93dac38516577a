"""The log protocol (LOG_REQUEST_LIST / LOG_ENTRY, LOG_REQUEST_DATA /
LOG_DATA, LOG_REQUEST_END): list the vehicle's logs and download one,
asking again for what did not arrive."""

import collections
import time

from .link import GcsError, Timeout

DATA_LEN = 90  # bytes a LOG_DATA carries
Entry = collections.namedtuple("Entry", "id size time_utc")


def entries(link, timeout=5.0):
    """The vehicle's logs as Entry(id, size bytes, time_utc s), by id (none: [])."""
    link.m.mav.log_request_list_send(link.target_system, link.target_component, 0, 0xFFFF)
    found, end = {}, time.time() + timeout
    while True:
        left = end - time.time()
        if left <= 0:
            raise Timeout(f"LOG_ENTRY: {len(found)} of the logs within {timeout:g} s")
        m = link.recv("LOG_ENTRY", timeout=left)
        if m.num_logs == 0:
            return []
        found[m.id] = Entry(m.id, m.size, m.time_utc)
        if len(found) == m.num_logs:
            return [found[k] for k in sorted(found)]


def download(link, entry, timeout=30.0, chunk=64, quiet=0.3):
    """The bytes of log `entry` (its first entry.size), asked for `chunk`
    LOG_DATAs at a time (the next when those came, as MAVSDK does, so a
    fast vehicle never overruns the socket), a chunk's gaps asked for
    again after `quiet` s without data."""
    got = bytearray(entry.size)
    have = [False] * -(-entry.size // DATA_LEN)
    end = time.time() + timeout

    def ask(first):
        """The pieces from `first` to the next one held, at most a chunk."""
        last = next((k for k in range(first, min(first + chunk, len(have))) if have[k]),
                    min(first + chunk, len(have)))
        count = min(last * DATA_LEN, entry.size) - first * DATA_LEN
        link.m.mav.log_request_data_send(link.target_system, link.target_component, entry.id,
                                         first * DATA_LEN, count)

    base = 0  # the first piece not yet held
    if have:
        ask(0)
    while base < len(have):
        if time.time() > end:
            raise Timeout(f"log {entry.id}: {sum(have)} of {len(have)} pieces within {timeout:g} s")
        try:
            m = link.recv("LOG_DATA", timeout=quiet, cond=lambda m: m.id == entry.id)
        except Timeout:
            ask(base)
            continue
        if m.count == 0 and m.ofs < entry.size:
            raise GcsError(f"log {entry.id}: the vehicle has no data at byte {m.ofs} of {entry.size}")
        k = m.ofs // DATA_LEN
        if m.ofs % DATA_LEN or k >= len(have):
            continue
        n = min(m.count, entry.size - m.ofs)
        got[m.ofs:m.ofs + n] = bytes(m.data[:n])
        have[k] = True
        chunk_end = min((base // chunk + 1) * chunk, len(have))
        if all(have[base:chunk_end]):
            base = chunk_end
            if base < len(have):
                ask(base)
    link.m.mav.log_request_end_send(link.target_system, link.target_component)
    return bytes(got)
