"""Starting omni-sitl: the binary ($OMNI_SITL, else the repository's
target/release/omni-sitl), `run` for a command that runs to its end (sim,
alloc, analyze, a refused start), and `Sitl` for a live `omni-sitl run` on
links of its own.

    with omnigcs.sitl.Sitl("--duration", 60, speed=5) as s:
        v = s.connect()            # a Link, its heartbeat seen
        v.arm()
"""

import os
import socket
import subprocess
import tempfile
from pathlib import Path

from .link import GcsError, connect

REPO = Path(__file__).resolve().parents[2]


def binary():
    """Path of the omni-sitl binary: $OMNI_SITL, else target/release/omni-sitl
    in the repository; GcsError when it is not there."""
    env = os.environ.get("OMNI_SITL")
    path = Path(env) if env else REPO / "target" / "release" / "omni-sitl"
    if not path.is_file():
        raise GcsError(f"omni-sitl binary not found at {path} "
                       f"({'from $OMNI_SITL' if env else 'set $OMNI_SITL or build it'})")
    return path


def free_port(tcp=False):
    """A port on 127.0.0.1 that is free at the time of asking (UDP, or TCP)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM if tcp else socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(*args, timeout=60):
    """`omni-sitl ARGS` run to its end in the repository: the CompletedProcess,
    stdout and stderr as text."""
    return subprocess.run([str(binary()), *map(str, args)], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO)


class Sitl:
    """A running `omni-sitl run --no-default-links` with `links` UDP links
    on free ports (`ports`), and with `tcp` a TCP server (`tcpin://`) on a
    free port (`tcp_port`), at `speed`, with `extra` arguments after them.
    With `count` > 1 it flies that many vehicles (`--count`, instances 0 to
    count - 1), each with its own `links` (ports[vehicle * links + k]).
    Its stderr is kept (`stderr`); stop() or the end of a `with` block ends
    it and closes the Links made by connect()."""

    def __init__(self, *extra, speed=1.0, links=1, tcp=False, count=1):
        self.speed, self.count, self.per_vehicle = speed, count, links
        self.ports = [free_port() for _ in range(links * count)]
        self.tcp_port = free_port(tcp=True) if tcp else None
        self.links = []
        self._stderr = tempfile.TemporaryFile()
        argv = [str(binary()), "run", "--no-default-links"]
        if count > 1:
            argv += ["--count", str(count)]
        for k, port in enumerate(self.ports):
            whose = f"{k // links}=" if count > 1 else ""
            argv += ["--link", f"{whose}udp://127.0.0.1:{port}"]
        if tcp:
            argv += ["--link", f"{'0=' if count > 1 else ''}tcpin://127.0.0.1:{self.tcp_port}"]
        argv += ["--speed", str(speed), *map(str, extra)]
        self.proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=self._stderr, cwd=REPO)

    def url(self, k=0):
        """The pymavlink connection string of UDP link k."""
        return f"udpin:127.0.0.1:{self.ports[k]}"

    def tcp_url(self):
        """The pymavlink (and MAVProxy) connection string of the TCP server."""
        if self.tcp_port is None:
            raise GcsError("this SITL serves no TCP (start it with tcp=True)")
        return f"tcp:127.0.0.1:{self.tcp_port}"

    def connect(self, k=0, vehicle=0, **kw):
        """omnigcs.connect to UDP link k of `vehicle` (k = "tcp": a new client
        of the TCP server), at this SITL's speed, addressing that vehicle
        (system vehicle + 1)."""
        url = self.tcp_url() if k == "tcp" else self.url(vehicle * self.per_vehicle + k)
        if self.count > 1:
            kw.setdefault("target", (vehicle + 1, 1))
        link = connect(url, speed=self.speed, **kw)
        self.links.append(link)
        return link

    def wait(self, timeout):
        """Waits for the SITL to end by itself (--duration, or an error); its exit status."""
        return self.proc.wait(timeout=timeout)

    @property
    def stderr(self):
        """What the SITL has written to stderr so far."""
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")

    def stop(self):
        """Closes the Links, ends the SITL (terminate; kill after 5 s) and returns its stderr."""
        for link in self.links:
            link.close()
        self.links = []
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        return self.stderr

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
