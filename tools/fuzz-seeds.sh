#!/usr/bin/env bash
# Writes the seed corpora of the mavlink and flight_log fuzz targets into fuzz/corpus/ (which
# .gitignore keeps out of git, as the corpora grow): a few real frames in the mavlink target's
# op format, and the first 4 KB of real flight logs. Needs target/release/tiltsim.
set -euo pipefail
cd "$(dirname "$0")/.."

m=fuzz/corpus/mavlink
mkdir -p "$m" fuzz/corpus/flight_log
# ops (fuzz/fuzz_targets/mavlink.rs): 1 <index in HANDLED_MESSAGE_IDS> <len> <payload>, 2 <k> steps.
# HEARTBEAT (index 0) of a GCS: custom_mode 0, type 6, autopilot 8, base_mode 0, status 0, version 3
hb='\x01\x00\x09\x00\x00\x00\x00\x06\x08\x00\x00\x03'
# COMMAND_LONG (index 16) ARM: param1 1.0, param2..7 0, command 400, target 1/1
arm='\x01\x10\x21\x00\x00\x80\x3f'$(printf '\\x00%.0s' {1..24})'\x90\x01\x01\x01\x00'
# MISSION_COUNT (index 10): count 1, target 1/1, mission type 0
count='\x01\x0a\x05\x01\x00\x01\x01\x00'
# MISSION_ITEM_INT (index 14) seq 0: NAV_WAYPOINT at home, 5 m above home (frame 6)
item='\x01\x0e\x26'$(printf '\\x00%.0s' {1..16})'\x4c\x52\x40\x1c\x44\xf4\x17\x05\x00\x00\xa0\x40\x00\x00\x10\x00\x01\x01\x06\x00\x01\x00'
steps='\x02\xff'
printf "$hb" > "$m/heartbeat"
printf "$hb$arm$steps" > "$m/arm"
printf "$hb$count$steps$item$steps$steps" > "$m/mission_upload"
printf "$hb$count$steps$steps$steps$steps" > "$m/mission_upload_times_out"

out=$(mktemp -d)
./target/release/tiltsim scenario flight1 --setup reference --out "$out" > /dev/null
./target/release/tiltsim scenario flight2 --setup extended-control --fault rotor3@t=5s --out "$out" > /dev/null
find "$out" -name '*.csv' | while read -r f; do
    head -c 4096 "$f" > "fuzz/corpus/flight_log/$(echo "${f#"$out"/}" | tr / _)"
done
rm -r "$out"
ls -l "$m" fuzz/corpus/flight_log
