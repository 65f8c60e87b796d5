"""A mission flown with raw pymavlink messages on the GCS link (as a script would)."""
import math
import time

from pymavlink import mavutil

from conftest import lat_lon, north_east

SPEED = 5.0


def wait(conn, types, timeout_s, cond=lambda m: True):
    end = time.time() + timeout_s
    while time.time() < end:
        m = conn.recv_match(type=types, blocking=True, timeout=0.5)
        if m is not None and cond(m):
            return m
    raise AssertionError("timed out waiting for %s" % types)


def test_pymavlink_mission_upload_fly_rtl(sitl_factory):
    sitl = sitl_factory(SPEED)
    conn = mavutil.mavlink_connection("udpin:127.0.0.1:%d" % sitl.gcs_port)
    hb = conn.wait_heartbeat(timeout=15)
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4 and hb.type == mavutil.mavlink.MAV_TYPE_HEXAROTOR
    assert conn.target_system == 1
    assert conn.flightmode == "LOITER", "PX4 HOLD is named LOITER by pymavlink: %s" % conn.flightmode

    wps = [(3.0, 0.0, 2.0), (3.0, -2.0, 2.0), (0.0, -2.0, 2.5)]
    items = []
    for i, (n, e, alt) in enumerate(wps):
        lat, lon = lat_lon(n, e)
        items.append(conn.mav.mission_item_int_encode(
            1, 1, i, mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavutil.mavlink.MAV_CMD_NAV_WAYPOINT,
            int(i == 0), 1, 1.0, 0.3, 0, float("nan"), int(lat * 1e7), int(lon * 1e7), alt))
    conn.mav.mission_count_send(1, 1, len(items), 0)
    while True:
        m = wait(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], 10)
        if m.get_type() == "MISSION_ACK":
            assert m.type == mavutil.mavlink.MAV_MISSION_ACCEPTED, m
            break
        assert m.get_type() == "MISSION_REQUEST_INT", "only MISSION_REQUEST_INT is used"
        conn.mav.send(items[m.seq])

    conn.arducopter_arm()
    ack = wait(conn, "COMMAND_ACK", 5, lambda m: m.command == mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM)
    assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    conn.set_mode_auto()  # MISSION_START: the vehicle takes off by itself
    ack = wait(conn, "COMMAND_ACK", 5, lambda m: m.command == mavutil.mavlink.MAV_CMD_MISSION_START)
    assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    reached, best = [], [math.inf] * len(wps)
    energy = []
    end = time.time() + 60
    while len(reached) < len(wps):
        assert time.time() < end, "mission not completed, reached %s" % reached
        m = conn.recv_match(type=["MISSION_ITEM_REACHED", "GLOBAL_POSITION_INT", "NAMED_VALUE_FLOAT"], blocking=True, timeout=1)
        if m is None:
            continue
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.append(m.seq)
        elif m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "energy_j":
            energy.append(m.value)
        elif m.get_type() == "GLOBAL_POSITION_INT":
            p = (*north_east(m.lat * 1e-7, m.lon * 1e-7), m.relative_alt / 1000.0)
            best = [min(b, math.dist(p, w)) for b, w in zip(best, wps)]
    assert reached == [0, 1, 2]
    assert max(best) < 0.3, "every waypoint passed within 0.3 m: %s" % best
    state = wait(conn, "MISSION_CURRENT", 5)
    assert state.mission_state == mavutil.mavlink.MISSION_STATE_COMPLETE
    assert energy and energy[-1] > energy[0], energy[-3:]

    conn.set_mode_rtl()  # NAV_RETURN_TO_LAUNCH
    ack = wait(conn, "COMMAND_ACK", 5, lambda m: m.command == mavutil.mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    wait(conn, "HEARTBEAT", 90, lambda m: m.get_srcSystem() == 1 and not (m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED))
    pos = wait(conn, "GLOBAL_POSITION_INT", 5)
    n, e = north_east(pos.lat * 1e-7, pos.lon * 1e-7)
    assert math.hypot(n, e) < 0.2 and abs(pos.relative_alt) < 100, "landed at home"
    landed = wait(conn, "EXTENDED_SYS_STATE", 5)
    assert landed.landed_state == mavutil.mavlink.MAV_LANDED_STATE_ON_GROUND
    conn.close()
