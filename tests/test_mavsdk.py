"""System tests: MAVSDK-Python from PyPI against a real `omni-sitl run`.

Both Python APIs: the classic gRPC one (`mavsdk-grpc`, `System()`, which
starts its own mavsdk_server) and the current native one (`mavsdk`, the C
library through ctypes). Each test starts its own SITL on a free port.
"""

import asyncio
import math

import omnigcs

SPEED = 2.0


async def first(gen, cond, timeout):
    """The first item of an async generator meeting cond, within timeout (s)."""
    async def scan():
        async for item in gen:
            if cond(item):
                return item
    return await asyncio.wait_for(scan(), timeout)


def test_classic_mavsdk_takeoff_offboard_with_a_30_degree_roll_land(start_sitl):
    from mavsdk_grpc import System
    from mavsdk_grpc.offboard import PositionNedYaw

    sitl = start_sitl(speed=SPEED, links=2)
    port, grpc = sitl.ports[0], omnigcs.sitl.free_port(tcp=True)
    # MAVSDK streams the position setpoints; a pymavlink client on a second
    # link streams the body attitude at the same time (MAVSDK's offboard
    # plugin sends one setpoint type at a time): the SITL combines them.
    # connect() waits for a heartbeat: a udpin connection learns where to
    # send from what it receives.
    att = sitl.connect(1, timeout=10.0, verbose=False, source=(254, 190))

    async def fly():
        drone = System(port=grpc)
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{port}"), 20)
        await first(drone.core.connection_state(), lambda s: s.is_connected, 20)
        health = await first(drone.telemetry.health(), lambda h: h.is_armable, 20)
        assert health.is_local_position_ok and health.is_global_position_ok and health.is_home_position_ok
        await drone.action.set_takeoff_altitude(2.0)
        assert abs(await drone.param.get_param_float("MIS_TAKEOFF_ALT") - 2.0) < 1e-6
        await drone.action.arm()
        await drone.action.takeoff()
        await first(drone.telemetry.position_velocity_ned(), lambda p: p.position.down_m < -2.2, 30)

        await drone.offboard.set_position_ned(PositionNedYaw(1.0, 1.0, -2.25, 0.0))
        await drone.offboard.start()
        roll = math.radians(30)
        q = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
        loop = asyncio.get_running_loop()
        end = loop.time() + 8.0 / SPEED
        while loop.time() < end:
            att.mav.set_attitude_target_send(0, 1, 1, 0b100_0111, q, 0, 0, 0, 0)
            await asyncio.sleep(0.02)
        pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 5)
        e = await first(drone.telemetry.attitude_euler(), lambda a: True, 5)
        assert math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m), (1, 1, -2.25)) < 0.05
        assert abs(e.roll_deg - 30.0) < 1.0 and abs(e.pitch_deg) < 1.0
        mode = await first(drone.telemetry.flight_mode(), lambda m: True, 5)
        assert mode.name == "OFFBOARD"

        await drone.offboard.stop()
        await drone.action.land()
        await first(drone.telemetry.armed(), lambda a: not a, 60)
        landed = await first(drone.telemetry.landed_state(), lambda s: True, 5)
        assert landed.name == "ON_GROUND"

    asyncio.run(asyncio.wait_for(fly(), 120))


def test_native_mavsdk_connect_arm_takeoff_land(start_sitl):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    port = start_sitl(speed=SPEED).ports[0]

    async def fly():
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await mavsdk.first_autopilot(timeout_s=20.0)
            assert system is not None, "no autopilot seen"
            action, telemetry = ActionAsync(system), TelemetryAsync(system)
            await first(telemetry.subscribe_health(), lambda h: h.is_armable, 20)
            await action.arm()
            await action.takeoff()
            await first(telemetry.subscribe_position_velocity_ned(), lambda p: p.position.down_m < -2.2, 30)
            await action.land()
            await first(telemetry.subscribe_armed(), lambda a: not a, 60)

    asyncio.run(asyncio.wait_for(fly(), 120))


def test_classic_mavsdk_mission_plugin_uploads_and_finishes_a_mission(start_sitl):
    from mavsdk_grpc import System
    from mavsdk_grpc.mission import MissionItem, MissionPlan

    port, grpc = start_sitl(speed=SPEED).ports[0], omnigcs.sitl.free_port(tcp=True)

    def wp(north, east, alt):
        lat, lon = (v * 1e-7 for v in omnigcs.ned_to_latlon(north, east))
        return MissionItem(lat, lon, alt, 2.0, False, float("nan"), float("nan"),
                           MissionItem.CameraAction.NONE, 0.5, float("nan"), 0.2, float("nan"),
                           float("nan"), MissionItem.VehicleAction.NONE)

    async def fly():
        drone = System(port=grpc)
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{port}"), 20)
        await first(drone.core.connection_state(), lambda s: s.is_connected, 20)
        await first(drone.telemetry.health(), lambda h: h.is_armable, 20)
        plan = MissionPlan([wp(0, 0, 2.0), wp(2.0, 0, 2.0), wp(2.0, 2.0, 2.5)])
        await drone.mission.set_return_to_launch_after_mission(False)
        await drone.mission.upload_mission(plan)
        downloaded = await drone.mission.download_mission()
        assert len(downloaded.mission_items) == 3
        for a, b in zip(plan.mission_items, downloaded.mission_items):
            assert abs(a.latitude_deg - b.latitude_deg) < 1e-7 and abs(a.relative_altitude_m - b.relative_altitude_m) < 1e-3
        await drone.action.arm()
        await drone.mission.start_mission()
        progress = await first(drone.mission.mission_progress(), lambda p: p.current == p.total, 60)
        assert progress.total == 3
        assert await drone.mission.is_mission_finished()
        pv = await first(drone.telemetry.position_velocity_ned(), lambda p: True, 5)
        assert math.dist((pv.position.north_m, pv.position.east_m), (2.0, 2.0)) < 0.3
        await drone.action.land()
        await first(drone.telemetry.armed(), lambda a: not a, 60)

    asyncio.run(asyncio.wait_for(fly(), 150))


def test_classic_mavsdk_ftp_lists_downloads_and_compares_and_logs_are_an_empty_list(start_sitl, tmp_path):
    """MAVLink FTP (AUTOPILOT_VERSION says FTP): the root holds `logs/`
    and `parameters.params` (QGroundControl's format), which MAVSDK
    downloads (burst and plain reads) and checks by CRC32; unknown paths are
    refused at once. The log protocol answers a list with none (PX4's
    LOG_ENTRY of num_logs 0), which MAVSDK reports as NO_LOGFILES."""
    from mavsdk_grpc import System
    from mavsdk_grpc.ftp import FilesystemEntry, FtpError
    from mavsdk_grpc.log_files import LogFilesError

    sitl = start_sitl(speed=SPEED, links=2)
    port, grpc = sitl.ports[0], omnigcs.sitl.free_port(tcp=True)
    watch = sitl.connect(1, timeout=10.0, verbose=False)
    expected = {name: watch.param_get(name) for name in ("POS_KP", "SYS_AUTOSTART", "BAT1_V_EMPTY")}

    async def use():
        drone = System(port=grpc)
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{port}"), 20)
        await first(drone.core.connection_state(), lambda s: s.is_connected, 20)
        root = await asyncio.wait_for(drone.ftp.list_directory("/"), 10)
        entries = {e.name: e for e in root.entries}
        assert set(entries) == {"logs", "parameters.params"}, entries
        assert entries["logs"].entry_type == FilesystemEntry.EntryType.DIRECTORY
        size = entries["parameters.params"].size_bytes
        assert (await asyncio.wait_for(drone.ftp.list_directory("/logs"), 10)).entries == []
        for burst in (True, False):
            out = tmp_path / ("burst" if burst else "plain")
            out.mkdir()
            async for p in drone.ftp.download("/parameters.params", str(out), burst):
                assert p.bytes_transferred <= p.total_bytes == size
            text = (out / "parameters.params").read_text()
            assert len(text.encode()) == size
            rows = {r[2]: r for r in (line.split("\t") for line in text.splitlines() if not line.startswith("#"))}
            for name, value in expected.items():
                assert abs(float(rows[name][3]) - value) < 1e-6, (name, rows[name], value)
            assert rows["SYS_AUTOSTART"][4] == "6" and rows["POS_KP"][4] == "9"  # INT32, REAL32
            assert await drone.ftp.are_files_identical(str(out / "parameters.params"), "/parameters.params")
        try:
            await asyncio.wait_for(drone.ftp.list_directory("/fs/microsd"), 10)
            raise AssertionError("an unknown folder was listed")
        except FtpError as e:
            assert "FILE_DOES_NOT_EXIST" in str(e) or "PROTOCOL_ERROR" in str(e), e
        try:
            await asyncio.wait_for(drone.log_files.get_entries(), 10)
            raise AssertionError("logs listed")
        except LogFilesError as e:
            assert "NO_LOGFILES" in str(e), e

    asyncio.run(asyncio.wait_for(use(), 90))
