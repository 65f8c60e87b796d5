"""MAVLink 2 signing against pymavlink: `tiltsim run --signing-key FILE` with a passphrase,
the key derived as MAVProxy does (SHA-256). Unsigned arm is ignored; after
`setup_signing(key)` pymavlink accepts the vehicle's frames (it drops badly signed and, with no
allow-unsigned callback, unsigned ones) and a signed arm is accepted."""
import hashlib
import time

from pymavlink import mavutil

PASSPHRASE = "tiltsim-pytest"


def ack(conn, command, timeout_s):
    end = time.time() + timeout_s
    while time.time() < end:
        m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.3)
        if m is not None and m.command == command:
            return m
    return None


def armed(conn, timeout_s=5):
    end = time.time() + timeout_s
    while time.time() < end:
        m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if m is not None and m.get_srcSystem() == 1:
            return bool(m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    raise AssertionError("no heartbeat")


def arm(conn):
    conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)


def test_signed_arm_works_unsigned_arm_does_not(sitl_factory, tmp_path):
    key_file = tmp_path / "signing.key"
    key_file.write_text(PASSPHRASE + "\n")
    sitl = sitl_factory(5.0, extra_args=["--signing-key", str(key_file)])
    conn = mavutil.mavlink_connection("udpin:127.0.0.1:%d" % sitl.gcs_port, source_system=255)
    conn.wait_heartbeat(timeout=15)
    assert conn.mav.signing.sig_count > 0, "the vehicle signs its frames"

    arm(conn)
    assert ack(conn, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 2.0) is None, "unsigned arm answered"
    assert not armed(conn)

    conn.setup_signing(hashlib.sha256(PASSPHRASE.encode()).digest(), sign_outgoing=True)
    # from here pymavlink only passes frames whose signature checks with the key
    assert armed(conn) is False
    assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=3).get_signed()
    arm(conn)
    a = ack(conn, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 5.0)
    assert a is not None and a.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, a
    assert armed(conn)
    s = conn.mav.signing
    assert s.goodsig_count > 0 and s.badsig_count == 0, (s.goodsig_count, s.badsig_count)
