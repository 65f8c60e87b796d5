"""The live view of `tiltsim run --foxglove`: a plain WebSocket client speaking the documented
Foxglove WebSocket protocol (subprotocol foxglove.sdk.v1) subscribes to /scene and /rotors and decodes
what arrives; a client that sends garbage and drops the connection mid-message leaves the vehicle
flying and the server serving the next client."""
import json
import socket
import struct
import time

from websockets.sync.client import connect

from conftest import Listener

SUBPROTOCOL = "foxglove.sdk.v1"  # the Foxglove SDK's name of the WebSocket protocol


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_client(port, deadline_s=30.0):
    """Connects (retrying while the SITL starts) and returns (client, channels by topic)."""
    end = time.time() + deadline_s
    while True:
        try:
            ws = connect("ws://127.0.0.1:%d" % port, subprotocols=[SUBPROTOCOL], open_timeout=2)
            break
        except OSError:
            if time.time() > end:
                raise
            time.sleep(0.2)
    channels = {}
    while not {"/scene", "/rotors"} <= channels.keys():
        msg = ws.recv(timeout=10)
        if isinstance(msg, str):
            m = json.loads(msg)
            if m.get("op") == "advertise":
                channels.update({c["topic"]: c for c in m["channels"]})
    return ws, channels


def receive(ws, wanted_ids, count, timeout_s=20.0):
    """`count` binary MessageData frames per subscription id: {id: [(log_time_ns, payload)]}."""
    got = {i: [] for i in wanted_ids}
    end = time.time() + timeout_s
    while any(len(v) < count for v in got.values()):
        assert time.time() < end, "only %s messages" % {k: len(v) for k, v in got.items()}
        msg = ws.recv(timeout=10)
        if isinstance(msg, bytes) and msg[0] == 0x01:
            sub, log_time = struct.unpack_from("<IQ", msg, 1)
            if sub in got:
                got[sub].append((log_time, msg[13:]))
    return got


def test_live_view_serves_scene_and_rotors_and_survives_a_bad_client(sitl_factory):
    port = free_tcp_port()
    sitl = sitl_factory(speed=2.0, extra_args=["--foxglove", "127.0.0.1:%d" % port])
    gcs = Listener(sitl.gcs_port)

    # a client that sends garbage, half a frame of a subscription, and goes away
    bad, _ = open_client(port)
    bad.send("this is not JSON")
    bad.send(b"\x00\x01\x02 not a client op")
    bad.socket.sendall(b"\x81\x7e\x01")  # a text frame header promising 256 bytes, then nothing
    bad.socket.close()

    ws, channels = open_client(port)
    assert channels["/scene"]["schemaName"] == "foxglove.SceneUpdate"
    assert channels["/scene"]["encoding"] == "protobuf"
    assert channels["/rotors"]["encoding"] == "json"
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": 1, "channelId": channels["/scene"]["id"]},
        {"id": 2, "channelId": channels["/rotors"]["id"]},
    ]}))
    got = receive(ws, [1, 2], count=10)
    ws.close()

    # the scene is a protobuf SceneUpdate: non-empty; the rotors' JSON has six of everything
    assert all(len(payload) > 50 for _, payload in got[1])
    for _, payload in got[2]:
        r = json.loads(payload)
        assert len(r["omega_rad_s"]) == len(r["alpha_rad"]) == len(r["lambda"]) == 6
        # standing on the ground at idle: lambda >= 1 (thesis eq. 5.1), finite speeds
        assert all(l >= 1.0 for l in r["lambda"])
    times = [t for t, _ in got[2]]
    assert times == sorted(times), "log times in order"
    # 30 Hz of sim time: consecutive samples about 1/30 s apart
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert all(0.02e9 < g < 0.1e9 for g in gaps), gaps

    # the vehicle kept flying its loop: its heartbeats still come
    start = time.time()
    while "HEARTBEAT" not in gcs.latest and time.time() - start < 10:
        time.sleep(0.1)
    assert "HEARTBEAT" in gcs.latest
    assert sitl.proc.poll() is None, "the SITL is still running"
