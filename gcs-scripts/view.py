#!/usr/bin/env python3
"""A 3-D view of a flight in Rerun: the vehicle's body (beams and rotors
from its vehicle file) at its pose, each rotor's thrust as an arrow (scaled
by thrust; blue pushing along its axis, orange reversed, red at its limit),
the path, the setpoint pose as a ghost, and time series beside it (position,
attitude, rotor speeds), on the vehicle's clock. From a run's CSV
(`omni-sitl sim/run --out`), a tlog (`run --tlog`), a ULog (`--ulog`), or a
live `omni-sitl run` over MAVLink (--live). --save FILE.rrd writes the
recording instead of opening the viewer. Exits non-zero on a file it cannot
read.

    gcs-scripts/view.py out/takeoff-hover.csv --save hover.rrd
    gcs-scripts/view.py flight.ulg
    gcs-scripts/view.py --live udpin:127.0.0.1:14550 --duration 30 --save live.rrd
"""

import argparse
import csv
import math
import os
import sys
import time
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import omnigcs  # noqa: E402
from omnigcs import GcsError  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_VEHICLE = os.path.join(REPO, "crates", "omni-model", "vehicles", "paper-octorotor.toml")
PROPELLERS = os.path.join(REPO, "crates", "omni-model", "data", "apc-propellers.toml")
ARROW_M_PER_N = 0.03  # arrow length per newton of thrust
BLUE, ORANGE, RED, GHOST = (40, 110, 255), (255, 150, 30), (230, 20, 20), (160, 160, 160, 90)


class Vehicle:
    """The body as drawn: rotor positions and axes (body FRD, m, about the
    centre of mass) and each rotor's thrust limits (N, forward, reversed)."""

    def __init__(self, path):
        try:
            with open(path, "rb") as fh:
                spec = tomllib.load(fh)
            with open(PROPELLERS, "rb") as fh:
                props = tomllib.load(fh)
        except (OSError, tomllib.TOMLDecodeError) as e:
            raise GcsError(f"cannot read the vehicle {path}: {e}") from None
        props.update(spec.get("propellers", {}))
        flip = (1, -1, -1) if spec.get("frame", "frd") == "flu" else (1, 1, 1)
        com = spec.get("centre_of_mass", [0.0, 0.0, 0.0])
        rho = spec.get("air_density", 1.225)
        self.positions, self.axes, self.limits, self.k = [], [], [], []
        for k, r in enumerate(spec.get("rotors", []), 1):
            try:
                p = [(r["position"][i] - com[i]) * flip[i] for i in range(3)]
                a = [r["axis"][i] * flip[i] for i in range(3)]
                prop = props[r["propeller"]]
                n = prop["rpm_range"][1] / 60.0
                top = max(prop["ct_range"]) * rho * n * n * prop["diameter"] ** 4
                reverse = top * prop.get("reverse_ct_ratio", 1.0)
            except (KeyError, IndexError, TypeError) as e:
                raise GcsError(f"{path}: rotor {k}: missing or bad {e}") from None
            norm = math.sqrt(sum(x * x for x in a)) or 1.0
            self.positions.append(p)
            self.axes.append([x / norm for x in a])
            self.limits.append((top, reverse))
            self.k.append(top / prop["rpm_range"][1] ** 2)  # forward thrust per rpm^2
        if not self.positions:
            raise GcsError(f"{path}: no [[rotors]]")

    def thrust_of_rpm(self, i, rpm):
        """A rotor's thrust (N, signed) at a signed speed (rpm), by its top C_T."""
        f = self.k[i] * rpm * abs(rpm)
        return f if rpm >= 0 else f * self.limits[i][1] / self.limits[i][0]


def blueprint(paused, start):
    """The layout: the 3-D view (the camera 1.6 m from the vehicle's first
    position `start`, NED, following it) beside the position, attitude,
    thrust and rotor-speed plots; `paused`: the time panel barely moves (a
    window shown from its start, as for a screenshot)."""
    import rerun.blueprint as rrb
    eye = rrb.EyeControls3D(position=[start[0] - 1.1, start[1] + 0.9, start[2] - 0.8], look_target=start,
                            eye_up=[0.0, 0.0, -1.0], tracking_entity="/world/vehicle")
    plots = [rrb.TimeSeriesView(origin=f"plots/{k}", name=k) for k in ("position", "attitude", "thrust", "rpm")]
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(origin="world", name="vehicle", eye_controls=eye), rrb.Vertical(*plots),
                       column_shares=[3, 2]),
        rrb.TimePanel(timeline="sim_time", playback_speed=0.001 if paused else 1.0),
        collapse_panels=True)


class View:
    """What is logged to Rerun, on the `sim_time` timeline (s)."""

    def __init__(self, vehicle, save, window=(-math.inf, math.inf)):
        import rerun as rr
        self.rr, self.v, self.window = rr, vehicle, window
        rr.init("omni-sitl", spawn=save is None)
        if save is not None:
            rr.save(save)
        rr.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        self.body("world/vehicle/body", (220, 220, 220))
        self.path = []
        self.frames = 0
        self.ghost = False

    def body(self, name, colour):
        """The beams (centre to each rotor) and the rotors, in the body frame."""
        rr, v = self.rr, self.v
        beams = [[[0.0, 0.0, 0.0], p] for p in v.positions]
        rr.log(name, rr.LineStrips3D(beams, colors=[colour], radii=[0.008]), static=True)
        rr.log(name + "/rotors", rr.Points3D(v.positions, colors=[colour], radii=[0.03],
                                             labels=[str(i + 1) for i in range(len(beams))]), static=True)

    def finish(self):
        """The whole path, and the layout (once the first position is known)."""
        rr = self.rr
        rr.log("world/path", rr.LineStrips3D([self.path], colors=[(255, 255, 255)], radii=[0.004]), static=True)
        rr.send_blueprint(blueprint(self.window[0] > -math.inf, self.path[0]), make_active=True, make_default=True)

    def at(self, t):
        """Sets the time; False if it is outside the window shown."""
        self.rr.set_time("sim_time", duration=t)
        return self.window[0] <= t <= self.window[1]

    def pose(self, t, pos, q, rpy=None):
        """The vehicle at NED `pos` (m), attitude q = (w, x, y, z) body FRD to
        NED; `rpy`: its Euler angles as plotted (rad; default: from q, wrapped)."""
        rr = self.rr
        if not self.at(t):
            return
        rr.log("world/vehicle", rr.Transform3D(translation=pos, quaternion=rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]])))
        self.path.append(list(pos))
        for k, axis in enumerate("xyz"):
            rr.log(f"plots/position/{axis}", rr.Scalars(pos[k]))
        if rpy is None:  # each angle moved by whole turns to the nearest of the last
            last = getattr(self, "rpy", (0.0, 0.0, 0.0))
            rpy = [a + math.tau * round((b - a) / math.tau) for a, b in zip(omnigcs.euler_from_quat(q), last)]
            self.rpy = rpy
        roll, pitch, yaw = rpy
        for name, a in (("roll", roll), ("pitch", pitch), ("yaw", yaw)):
            rr.log(f"plots/attitude/{name}", rr.Scalars(math.degrees(a)))
        self.frames += 1

    def setpoint(self, t, pos, q):
        """The setpoint pose as a ghost (pos None: where the vehicle is)."""
        rr = self.rr
        if not self.at(t):
            return
        if not self.ghost:
            self.body("world/setpoint/body", GHOST)
            self.ghost = True
        tr = {"quaternion": rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]])}
        if pos is not None and all(math.isfinite(x) for x in pos):
            tr["translation"] = pos
        elif self.path:
            tr["translation"] = self.path[-1]
        rr.log("world/setpoint", rr.Transform3D(**tr))

    def thrusts(self, t, forces, rpms=None):
        """Each rotor's thrust (N, signed) as an arrow along its axis."""
        rr, v = self.rr, self.v
        if not self.at(t):
            return
        vectors, colours = [], []
        for i, f in enumerate(forces[:len(v.axes)]):
            top, reverse = v.limits[i]
            colours.append(RED if (f >= 0.98 * top or f <= -0.98 * reverse) else BLUE if f >= 0 else ORANGE)
            vectors.append([a * f * ARROW_M_PER_N for a in v.axes[i]])
        rr.log("world/vehicle/thrust", rr.Arrows3D(origins=v.positions[:len(vectors)], vectors=vectors,
                                                    colors=colours, radii=[0.006]))
        for i, f in enumerate(forces):
            rr.log(f"plots/thrust/{i + 1}", rr.Scalars(f))
        for i, n in enumerate(rpms or []):
            rr.log(f"plots/rpm/{i + 1}", rr.Scalars(n))


def from_csv(view, path, zup=False):
    """A CSV of `sim`/`run --out` (NED, or the paper's z-up frames with zup)."""
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as e:
        raise GcsError(f"cannot read {path}: {e}") from None
    if not rows or rows[0][:4] != ["t", "px", "py", "pz"]:
        raise GcsError(f"{path}: line 1: not a trajectory CSV (t,px,py,pz,...)")
    head = rows[0]
    n = sum(1 for h in head if h.startswith("f") and h[1:].isdigit())
    for line, row in enumerate(rows[1:], 2):
        try:
            x = dict(zip(head, map(float, row)))
        except ValueError as e:
            raise GcsError(f"{path}: line {line}: {e}") from None
        pos, rpy = [x["px"], x["py"], x["pz"]], [x["roll"], x["pitch"], x["yaw"]]
        if zup:  # world z up, body z up -> NED, FRD: T R T with T = diag(1, -1, -1)
            pos, rpy = [pos[0], -pos[1], -pos[2]], [rpy[0], -rpy[1], -rpy[2]]
        view.pose(x["t"], pos, omnigcs.quat_from_euler(*rpy), rpy)
        view.thrusts(x["t"], [x[f"f{i}"] for i in range(1, n + 1)], [x[f"n{i}"] for i in range(1, n + 1)])


def from_ulog(view, path):
    """A ULog of `--ulog` (PX4's topics)."""
    from pyulog import ULog
    try:
        log = ULog(path)
    except Exception as e:  # pyulog raises bare exceptions on a file that is not ULog
        raise GcsError(f"cannot read {path} as ULog: {e}") from None

    def topic(name):
        hits = [d.data for d in log.data_list if d.name == name]
        if not hits:
            raise GcsError(f"{path}: no {name} topic")
        return hits[0]

    pos, att = topic("vehicle_local_position_groundtruth"), topic("vehicle_attitude_groundtruth")
    esc, sp_att, sp_pos = topic("esc_status"), topic("vehicle_attitude_setpoint"), topic("trajectory_setpoint")
    n = min(len(view.v.positions), 8)
    for k, ts in enumerate(pos["timestamp"]):
        t = ts * 1e-6
        view.pose(t, [float(pos[a][k]) for a in "xyz"], [float(att[f"q[{i}]"][k]) for i in range(4)])
        rpm = [float(esc[f"esc[{i}].esc_rpm"][k]) for i in range(n)]
        view.thrusts(t, [view.v.thrust_of_rpm(i, r) for i, r in enumerate(rpm)], rpm)
        view.setpoint(t, [float(sp_pos[f"position[{i}]"][k]) for i in range(3)],
                      [float(sp_att[f"q_d[{i}]"][k]) for i in range(4)])


class MavlinkSource:
    """The state from MAVLink messages (a tlog, or live), as they come:
    the rotors from ESC_STATUS if the dialect parses it, else from
    ACTUATOR_OUTPUT_STATUS (the speed commands)."""

    def __init__(self, view):
        self.view, self.pos, self.q, self.sp_pos = view, None, None, None

    def take(self, m):
        kind, v = m.get_type(), self.view
        t = getattr(m, "time_boot_ms", None)
        t = t / 1000.0 if t is not None else getattr(m, "time_usec", 0) * 1e-6
        if kind == "LOCAL_POSITION_NED":
            self.pos = [m.x, m.y, m.z]
        elif kind == "ATTITUDE_QUATERNION":
            self.q = [m.q1, m.q2, m.q3, m.q4]
            if self.pos is not None:
                v.pose(t, self.pos, self.q)
        elif kind == "ESC_STATUS":  # measured speeds (not in pymavlink's common dialect)
            self.esc = True
            self.rpm = getattr(self, "rpm", [0] * len(v.v.positions))
            for i, r in enumerate(m.rpm):
                if m.index + i < len(self.rpm):
                    self.rpm[m.index + i] = r
            v.thrusts(t, [v.v.thrust_of_rpm(i, r) for i, r in enumerate(self.rpm)], self.rpm)
        elif kind == "ACTUATOR_OUTPUT_STATUS" and not getattr(self, "esc", False):  # commanded speeds, rpm
            rpm = list(m.actuator[:min(m.active, len(v.v.positions))])
            v.thrusts(t, [v.v.thrust_of_rpm(i, r) for i, r in enumerate(rpm)], rpm)
        elif kind == "POSITION_TARGET_LOCAL_NED":
            self.sp_pos = [m.x, m.y, m.z]
        elif kind == "ATTITUDE_TARGET":
            v.setpoint(t, self.sp_pos, list(m.q))


def from_tlog(view, path):
    try:
        mav = omnigcs.mavutil.mavlink_connection(path, dialect="common")
    except OSError as e:
        raise GcsError(f"cannot read {path}: {e}") from None
    src = MavlinkSource(view)
    while (m := mav.recv_match()) is not None:
        if m.get_type() != "BAD_DATA" and m.get_srcSystem() == 1:
            src.take(m)


def from_live(view, url, duration, timeout):
    """A running SITL until `duration` vehicle seconds (None: until Ctrl-C,
    which ends it as its end would: what came is kept)."""
    link = omnigcs.connect(url, timeout=timeout, verbose=False)
    try:
        follow(view, link, url, duration, timeout)
    except KeyboardInterrupt:
        pass


def follow(view, link, url, duration, timeout):
    src = MavlinkSource(view)
    start, wall = None, time.time()
    while True:
        m = link.read(timeout=0.5)
        if time.time() - wall > timeout and view.frames == 0:
            raise GcsError(f"no attitude or position from {url} within {timeout:g} s")
        if m is None:
            continue
        if m.get_srcSystem() == link.target_system:
            src.take(m)
        if link.t is not None:
            start = link.t if start is None else start
            if duration is not None and link.t - start >= duration:
                return


def run(args):
    view = View(Vehicle(args.vehicle), args.save, (args.from_t, args.to_t))
    if args.live:
        from_live(view, args.live, args.duration, args.timeout)
    elif args.source is None:
        raise GcsError("give a CSV, tlog or ULog file, or --live URL")
    elif args.source.endswith(".csv"):
        from_csv(view, args.source, args.zup)
    elif args.source.endswith((".ulg", ".ulog")):
        from_ulog(view, args.source)
    elif args.source.endswith(".tlog"):
        from_tlog(view, args.source)
    else:
        raise GcsError(f"{args.source}: not .csv, .tlog or .ulg")
    if view.frames == 0:
        raise GcsError("nothing to show: no poses in the source (or in the --from/--to window)")
    view.finish()
    print(f"{view.frames} poses" + (f" saved to {args.save}" if args.save else " sent to the viewer"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("source", nargs="?", help="a .csv, .tlog or .ulg of a run")
    ap.add_argument("--live", metavar="URL", help="a running SITL instead (pymavlink URL, e.g. udpin:127.0.0.1:14550)")
    ap.add_argument("--duration", type=float, help="with --live: stop after this many vehicle seconds")
    ap.add_argument("--timeout", type=float, default=10.0, help="with --live: longest wait for the vehicle, s (default 10)")
    ap.add_argument("--vehicle", default=DEFAULT_VEHICLE, help="the vehicle file (default: the embedded paper octorotor)")
    ap.add_argument("--zup", action="store_true", help="the CSV is in the paper's z-up frames (frame = \"zup\")")
    ap.add_argument("--from", dest="from_t", type=float, default=-math.inf,
                    help="show from this vehicle time, s (the viewer opens paused there)")
    ap.add_argument("--to", dest="to_t", type=float, default=math.inf, help="show up to this vehicle time, s")
    ap.add_argument("--save", metavar="FILE.rrd", help="write the recording to FILE.rrd instead of opening the viewer")
    args = ap.parse_args(argv)
    return omnigcs.run("view", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
