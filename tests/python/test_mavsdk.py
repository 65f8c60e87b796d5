"""MAVSDK 4.x (native binding, mavsdk.asyncio) against the SITL on its API link, at 5x real time."""
import asyncio
import math
import time

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.failure import FailureAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.failure import FailureError, FailureType, FailureUnit
from mavsdk.plugins.mission import MissionItem, MissionPlan
from mavsdk.plugins.offboard import PositionNedYaw

from conftest import lat_lon, north_east, wait_until

SPEED = 5.0


async def connect(port):
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    mavsdk = Mavsdk(config)
    await mavsdk.add_any_connection("udpin://127.0.0.1:%d" % port)
    system = await mavsdk.first_autopilot(timeout_s=15.0)
    assert system is not None, "MAVSDK found no autopilot"
    return mavsdk, system


async def first(gen, timeout_s=10.0):
    async def get():
        async for x in gen:
            return x
    return await asyncio.wait_for(get(), timeout_s)


async def wait_health(telemetry, timeout_s=20.0):
    async def ok():
        async for h in telemetry.subscribe_health():
            if h.is_global_position_ok and h.is_home_position_ok and h.is_armable:
                return
    await asyncio.wait_for(ok(), timeout_s)


async def wait_disarmed(telemetry, timeout_s):
    async def down():
        async for armed in telemetry.subscribe_armed():
            if not armed:
                return
    await asyncio.wait_for(down(), timeout_s)


def item(north, east, alt):
    lat, lon = lat_lon(north, east)
    return MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=alt, speed_m_s=2.0,
                       is_fly_through=False, acceptance_radius_m=0.5)


def test_mavsdk_four_waypoint_mission_then_rtl(sitl_factory, listener_factory):
    sitl = sitl_factory(SPEED)
    gcs = listener_factory(sitl.gcs_port)

    async def fly():
        mavsdk, system = await connect(sitl.api_port)
        telemetry, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
        await wait_health(telemetry)
        await action.set_return_to_launch_altitude(3.0)
        square = [(4.0, 0.0, 2.5), (4.0, 4.0, 2.5), (0.0, 4.0, 3.0), (0.0, 0.0, 2.5)]
        await mission.upload_mission(MissionPlan([item(*w) for w in square]))
        await action.arm()
        await mission.start_mission()
        t0 = time.time()
        positions = []
        while not await mission.is_mission_finished():
            p = await first(telemetry.subscribe_position())
            positions.append((p.latitude_deg, p.longitude_deg, p.relative_altitude_m))
            assert time.time() - t0 < 60, "mission did not finish"
            await asyncio.sleep(0.05)
        progress = await mission.mission_progress()
        await action.return_to_launch()
        await wait_disarmed(telemetry, 60.0)
        final = await first(telemetry.subscribe_position())
        in_air = await first(telemetry.subscribe_in_air())
        mavsdk.destroy()
        return square, positions, progress, final, in_air

    square, positions, progress, final, in_air = asyncio.run(fly())
    # MAVSDK uploads 8 MAVLink items (a DO_CHANGE_SPEED after each waypoint) but counts its own 4.
    assert progress.current == progress.total == 4, progress
    for n, e, alt in square:
        best = min(math.dist((n, e, alt), (*north_east(la, lo), a)) for la, lo, a in positions)
        assert best < 0.5, "waypoint (%s, %s, %s) missed by %.2f m" % (n, e, alt, best)
    fn, fe = north_east(final.latitude_deg, final.longitude_deg)
    assert math.hypot(fn, fe) < 0.2 and abs(final.relative_altitude_m) < 0.1, "landed at home: %s" % final
    assert not in_air
    e = gcs.energy
    assert len(e) > 5 and e[-1] > 1.0 and all(b >= a for a, b in zip(e, e[1:])), "energy grows: %s" % e[-3:]
    assert any("Mission finished" in t for t in gcs.texts)


def test_mavsdk_offboard_square_tracks_positions(sitl_factory, listener_factory):
    sitl = sitl_factory(SPEED)
    gcs = listener_factory(sitl.gcs_port)

    async def fly():
        mavsdk, system = await connect(sitl.api_port)
        telemetry, action, offboard = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        await wait_health(telemetry)
        await action.set_takeoff_altitude(2.0)
        await action.arm()
        await action.takeoff()

        async def climbed():
            async for p in telemetry.subscribe_position():
                if abs(p.relative_altitude_m - 2.0) < 0.05:
                    return
        await asyncio.wait_for(climbed(), 30)
        down = -2.1  # NED z of the CoM 2 m above home (the CoM stands 0.1 m above the ground)
        await offboard.set_position_ned(PositionNedYaw(0.0, 0.0, down, 0.0))
        await offboard.start()
        errors = []
        for n, e in [(2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)]:
            await offboard.set_position_ned(PositionNedYaw(n, e, down, 90.0))
            await asyncio.sleep(8.0 / SPEED)  # 8 s of sim per corner
            pv = await first(telemetry.subscribe_position_velocity_ned())
            errors.append(math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m), (n, e, down)))
        heading = await first(telemetry.subscribe_heading())
        await offboard.stop()
        mode = await first(telemetry.subscribe_flight_mode())
        await action.land()
        await wait_disarmed(telemetry, 60.0)
        final = await first(telemetry.subscribe_position())
        mavsdk.destroy()
        return errors, heading, mode, final

    errors, heading, mode, final = asyncio.run(fly())
    assert max(errors) < 0.05, "each corner reached within 5 cm: %s" % errors
    assert abs(heading.heading_deg - 90.0) < 1.0, "yaw 90 deg NED = facing East: %s" % heading
    assert mode.name == "HOLD", mode
    assert abs(final.relative_altitude_m) < 0.1, "landed: %s" % final
    e = gcs.energy
    assert len(e) > 5 and e[-1] > 1.0 and all(b >= a for a, b in zip(e, e[1:])), "energy grows: %s" % e[-3:]


def test_mavsdk_failure_plugin_stops_motor_3_in_hover_and_the_vehicle_still_lands(sitl_factory, listener_factory):
    sitl = sitl_factory(SPEED)
    gcs = listener_factory(sitl.gcs_port)

    async def fly():
        mavsdk, system = await connect(sitl.api_port)
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        failure, param = FailureAsync(system), ParamAsync(system)
        await wait_health(telemetry)
        try:  # MAVSDK reads SYS_FAILURE_EN (0) and refuses locally; the vehicle would DENY
            await failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 3)
            refused = None
        except FailureError as e:
            refused = e.result
        await param.set_param_int("SYS_FAILURE_EN", 1)
        # the plugin reads SYS_FAILURE_EN when it is created, so make a new one
        failure.destroy()
        failure = FailureAsync(system)
        await action.set_takeoff_altitude(3.0)
        await action.arm()
        await action.takeoff()

        async def hovering():
            async for p in telemetry.subscribe_position():
                if abs(p.relative_altitude_m - 3.0) < 0.05:
                    return
        await asyncio.wait_for(hovering(), 30)
        await asyncio.sleep(4.0 / SPEED)  # settle in HOLD
        before = await first(telemetry.subscribe_position_velocity_ned())
        await failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 3)
        t0, drift = time.time(), 0.0
        while time.time() - t0 < 10.0 / SPEED:  # 10 s of sim on five rotors
            pv = await first(telemetry.subscribe_position_velocity_ned())
            drift = max(drift, math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m),
                                         (before.position.north_m, before.position.east_m, before.position.down_m)))
        rotor3 = gcs.latest["ACTUATOR_OUTPUT_STATUS"].actuator[2]
        await action.land()
        await wait_disarmed(telemetry, 60.0)
        final = await first(telemetry.subscribe_position())
        mavsdk.destroy()
        return refused, drift, rotor3, final

    refused, drift, rotor3, final = asyncio.run(fly())
    print("five-rotor hover drift %.4f m" % drift)
    assert refused is not None and refused.name == "DISABLED", refused
    assert any(t == "Fault: rotor 3 failed" for t in gcs.texts), gcs.texts
    assert rotor3 == 0.0, "rotor 3 stopped: %s rad/s" % rotor3
    assert drift < 0.05, "held the hover on five rotors within 5 cm: %.3f m" % drift
    assert abs(final.relative_altitude_m) < 0.1, "landed: %s" % final
