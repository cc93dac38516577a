"""Unit helpers: angles, NED <-> lat/lon around home, quaternions, PX4 int params."""

import math
import struct

HOME_LAT = 473977420  # HOME_LAT default, 1e-7 deg
HOME_LON = 85455940   # HOME_LON default, 1e-7 deg
HOME_ALT = 488.0      # HOME_ALT default, m AMSL
EARTH_R = 6378137.0   # m, the flat-earth radius the SITL's tests use
REST_Z = -0.25        # NED z of the vehicle centre resting on the ground, m


def deg(rad):
    return math.degrees(rad)


def rad(degrees):
    return math.radians(degrees)


def ned_to_latlon(north, east, lat0=HOME_LAT, lon0=HOME_LON):
    """(north, east) m from home -> (lat, lon) as int 1e-7 deg."""
    la0, lo0 = lat0 * 1e-7, lon0 * 1e-7
    lat = la0 + math.degrees(north / EARTH_R)
    lon = lo0 + math.degrees(east / (EARTH_R * math.cos(math.radians(la0))))
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def latlon_to_ned(lat, lon, lat0=HOME_LAT, lon0=HOME_LON):
    """(lat, lon) as int 1e-7 deg -> (north, east) m from home."""
    la0 = lat0 * 1e-7
    north = math.radians((lat - lat0) * 1e-7) * EARTH_R
    east = math.radians((lon - lon0) * 1e-7) * EARTH_R * math.cos(math.radians(la0))
    return north, east


def ned_to_up(x, y, z):
    """NED -> (north, east, up)."""
    return x, y, -z


def quat_from_euler(roll, pitch, yaw):
    """[w, x, y, z] of the ZYX (yaw, pitch, roll) rotation, radians."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


def euler_from_quat(q):
    """(roll, pitch, yaw) radians of [w, x, y, z]."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def int_to_param(i):
    """An int32 as the float whose bits it is (PX4's bytewise param encoding)."""
    return struct.unpack("<f", struct.pack("<i", int(i)))[0]


def param_to_int(f):
    return struct.unpack("<i", struct.pack("<f", f))[0]


def param_to_float32(f):
    """A float rounded to float32, as it comes back over the wire."""
    return struct.unpack("<f", struct.pack("<f", f))[0]
