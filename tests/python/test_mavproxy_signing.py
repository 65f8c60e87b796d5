"""MAVProxy `signing setup <passphrase>` against `tiltsim run --signing-key FILE` (the same
passphrase; both derive the key as SHA-256). MAVProxy sends SETUP_SIGNING unsigned, then signs
with the key itself. The vehicle already has a key, so that unsigned SETUP_SIGNING is refused by
the signing check like any unsigned frame (it never reaches the handler, which the config would
refuse anyway: allow_setup_signing = false). Before the setup MAVProxy's arm is refused, after it
the signed arm is accepted. The observer is pymavlink on the API link, verifying with the key."""
import hashlib
import time

from conftest import wait_until

PASSPHRASE = "tiltsim-mavproxy"
ARM_ACK = "Got COMMAND_ACK: COMPONENT_ARM_DISARM"


def test_mavproxy_signing_setup_then_signed_arm_works(sitl_factory, listener_factory, mavproxy_factory, tmp_path):
    key_file = tmp_path / "signing.key"
    key_file.write_text(PASSPHRASE + "\n")
    sitl = sitl_factory(5.0, extra_args=["--signing-key", str(key_file)])
    watch = listener_factory(sitl.api_port)
    watch.conn.setup_signing(hashlib.sha256(PASSPHRASE.encode()).digest(), sign_outgoing=False)
    mp = mavproxy_factory(sitl.gcs_port, "link,arm,cmdlong,signing")
    said, cmd = mp.said, mp.cmd

    def armed():
        hb = watch.latest.get("HEARTBEAT")
        return hb is not None and bool(hb.base_mode & 128)

    try:
        wait_until(lambda: said("online system 1"), 30, "MAVProxy to see the vehicle (unsigned HEARTBEATs pass)")
        cmd("arm throttle")
        time.sleep(2.0)  # 10 s of sim at 5x: an accepted arm would have been acked long since
        assert not said(ARM_ACK), "the unsigned arm was answered"
        assert "Armed" not in watch.texts and not armed()
        dropped = [t for t in watch.texts if t.startswith("Dropped:")]
        assert dropped and " 0 unsigned" not in dropped[-1], "unsigned frames counted: %s" % dropped[-1:]

        cmd("signing setup " + PASSPHRASE)
        wait_until(lambda: said("Setup signing key"), 10, "MAVProxy to sign")
        cmd("arm throttle")
        wait_until(lambda: said(ARM_ACK + ": ACCEPTED"), 10, "the signed arm to be accepted")
        wait_until(armed, 5, "the armed HEARTBEAT")
        assert "Armed" in watch.texts
        # the unsigned SETUP_SIGNING did not reach the handler: the key is the one from the file
        assert not any("Signing" in t or "SETUP_SIGNING" in t for t in watch.texts), watch.texts
        s = watch.conn.mav.signing
        assert s.goodsig_count > 0 and s.badsig_count == 0, (s.goodsig_count, s.badsig_count)
    except AssertionError:
        print("".join(mp.lines[-40:]))
        print(watch.texts[-10:])
        raise
