"""MAVProxy headless on the GCS link: fetch the parameters, set one, arm, take off and land.
Commands go in on stdin; MAVProxy 1.8.75 only reads stdin without --non-interactive.
MAVProxy forwards the vehicle's traffic to a pymavlink listener (--out), which checks the outcome."""
from conftest import free_port, wait_until

SPEED = 5.0


def test_mavproxy_loads_params_arms_and_takes_off(sitl_factory, listener_factory, mavproxy_factory):
    sitl = sitl_factory(SPEED)
    out_port = free_port()
    watch = listener_factory(out_port)
    mp = mavproxy_factory(sitl.gcs_port, "link,param,mode,arm,cmdlong,wp", ["--out=udp:127.0.0.1:%d" % out_port])
    said, cmd = mp.said, mp.cmd

    try:
        wait_until(lambda: said("online system 1"), 30, "MAVProxy to see the vehicle")
        wait_until(lambda: said("Received") and said("parameters"), 60, "the parameter list")
        # 10 s of sim before the pre-flight auto-disarm is only 2 s of wall time at 5x: widen it
        cmd("param set COM_DISARM_PRFLT 30")
        cmd("param set MIS_TAKEOFF_ALT 3.5")
        wait_until(lambda: "PARAM_VALUE" in watch.latest and watch.latest["PARAM_VALUE"].param_id == "MIS_TAKEOFF_ALT"
                   and abs(watch.latest["PARAM_VALUE"].param_value - 3.5) < 1e-6, 20, "the param echo")
        cmd("arm throttle")
        wait_until(lambda: "HEARTBEAT" in watch.latest and watch.latest["HEARTBEAT"].base_mode & 128, 20, "armed")
        cmd("takeoff 3")  # NAV_TAKEOFF param7 = 3: relative (the spec's heuristic)
        wait_until(lambda: "GLOBAL_POSITION_INT" in watch.latest and abs(watch.latest["GLOBAL_POSITION_INT"].relative_alt - 3000) < 50,
                   60, "3 m above home")
        cmd("long NAV_LAND")  # COMMAND_LONG MAV_CMD_NAV_LAND
        wait_until(lambda: not (watch.latest["HEARTBEAT"].base_mode & 128), 60, "landed and auto-disarmed")
        assert abs(watch.latest["GLOBAL_POSITION_INT"].relative_alt) < 100, "on the ground"
        assert watch.latest["EXTENDED_SYS_STATE"].landed_state == 1, "ON_GROUND"
        e = watch.energy
        assert e and e[-1] > 1.0 and all(b >= a for a, b in zip(e, e[1:])), "energy grows: %s" % e[-3:]
        received = [l for l in mp.lines if "Received" in l and "parameters" in l]
        assert received, mp.lines[-20:]
    except AssertionError:
        print("".join(mp.lines[-40:]))
        raise
