"""flight.mcap opens and decodes with the `mcap` Python package (not our writer's code): every
documented channel with its schema, and the JSON channels' values equal to flight.csv's."""
import csv
import json
import subprocess

from mcap.reader import make_reader

from conftest import BINARY


def test_flight_1_recording_decodes_with_the_mcap_package(tmp_path):
    subprocess.run(
        [str(BINARY), "scenario", "flight1", "--setup", "reference", "--out", str(tmp_path)],
        check=True, capture_output=True, timeout=300,
    )
    run = tmp_path / "flight1" / "reference"
    with open(run / "flight.csv") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    by_time = {round(float(r["t"]), 6): r for r in rows}

    topics, schemas, rotor_messages = {}, {}, 0
    with open(run / "flight.mcap", "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            topics[channel.topic] = topics.get(channel.topic, 0) + 1
            schemas[channel.topic] = (schema.name, channel.message_encoding)
            if channel.topic == "/rotors":
                row = by_time[round(message.log_time * 1e-9, 6)]
                data = json.loads(message.data)
                for i in range(6):
                    assert abs(data["omega_rad_s"][i] - float(row[f"omega_{i + 1}"])) < 1e-9
                    assert abs(data["alpha_rad"][i] - float(row[f"alpha_{i + 1}"])) < 1e-12
                    assert abs(data["lambda"][i] - float(row[f"lambda_{i + 1}"])) < 1e-12
                rotor_messages += 1

    assert schemas == {
        "/tf": ("foxglove.FrameTransforms", "protobuf"),
        "/scene": ("foxglove.SceneUpdate", "protobuf"),
        "/rotors": ("tiltsim.Rotors", "json"),
        "/vehicle": ("tiltsim.Vehicle", "json"),
    }
    assert topics["/tf"] == topics["/rotors"] == topics["/vehicle"] == len(rows) == rotor_messages
