"""`tiltsim swarm --count 3`: a ground station on the GCS port sees three systems (as QGC does on
14550); MAVSDK on vehicle 2's own API port flies that one, and only that one takes off."""
import asyncio
import time

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from pymavlink import mavutil

from conftest import north_east
from test_mavsdk import connect, first, wait_disarmed, wait_health

SPEED = 3.0
COUNT = 3


def test_three_vehicles_one_gcs_port_mavsdk_flies_the_third(sitl_factory):
    sitl = sitl_factory(SPEED, count=COUNT)
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:%d" % sitl.gcs_port)
    latest = {}  # system id -> GLOBAL_POSITION_INT
    armed = {}

    def listen(seconds):
        end = time.time() + seconds
        while time.time() < end:
            m = gcs.recv_match(type=["GLOBAL_POSITION_INT", "HEARTBEAT"], blocking=True, timeout=0.2)
            if m is None:
                continue
            if m.get_type() == "HEARTBEAT":
                armed[m.get_srcSystem()] = bool(m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            else:
                latest[m.get_srcSystem()] = m

    listen(3.0)
    assert sorted(armed) == [1, 2, 3], "one system per vehicle on the GCS port: %s" % sorted(armed)
    # A grid of 2 columns, 2 m apart: vehicle 2 (system 3) starts the second row, 2 m along W's
    # y (West) from vehicle 0.
    n0, e0 = north_east(latest[1].lat * 1e-7, latest[1].lon * 1e-7)
    n2, e2 = north_east(latest[3].lat * 1e-7, latest[3].lon * 1e-7)
    assert abs((e2 - e0) + 2.0) < 0.05 and abs(n2 - n0) < 0.05, (n2 - n0, e2 - e0)

    async def fly():
        mavsdk, system = await connect(sitl.api_port + 2)
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        await wait_health(telemetry)
        await action.set_takeoff_altitude(2.0)
        await action.arm()
        await action.takeoff()
        async def up():
            async for p in telemetry.subscribe_position():
                if abs(p.relative_altitude_m - 2.0) < 0.1:
                    return
        await asyncio.wait_for(up(), 30.0)
        listen(0.5)
        heights = {s: latest[s].relative_alt / 1000.0 for s in latest}
        await action.land()
        await wait_disarmed(telemetry, 60.0)
        return heights

    heights = asyncio.run(fly())
    assert abs(heights[3] - 2.0) < 0.1, heights
    assert abs(heights[1]) < 0.05 and abs(heights[2]) < 0.05, "the others stay on the ground: %s" % heights
    listen(1.0)
    assert not any(armed.values()), armed
