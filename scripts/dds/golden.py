"""Writes the golden samples that crates/randpol-go2-sdk/tests/golden.rs
compares randpol's encoder with: each unitree_go type, every field set to
the pattern of unitree_go.pattern(), serialized by Cyclone DDS's own Python
serializer (XCDR1 little-endian, as Cyclone sends these @final types).
LowCmd_ and LowState_ carry a valid Unitree CRC (computed here, over the C
layout) instead of the pattern's value in their crc field, and LowCmd_ also
comes as the SDK's "stop" command.

Run through scripts/dds/golden.sh, which finds the Cyclone DDS that
scripts/setup-cyclonedds.sh installed. The output is committed; rerun only
when a type changes.
"""

import importlib.metadata
import os
import sys

import unitree_api as api
import unitree_go as u

OUT = sys.argv[1]

TYPES = [
    u.MotorCmd_, u.BmsCmd_, u.LowCmd_, u.IMUState_, u.MotorState_,
    u.BmsState_, u.LowState_, u.WirelessController_, u.PathPoint_, u.SportModeState_,
]


def write(name, sample):
    data = sample.serialize()
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data)
    return len(data)


lines = [f"cyclonedds {importlib.metadata.version('cyclonedds')} (Python), written by scripts/dds/golden.py",
         "file bytes"]
for cls in TYPES:
    sample = u.pattern(cls)
    if cls in (u.LowCmd_, u.LowState_):
        sample.crc = u.unitree_crc(sample)
        assert sample.crc == u.unitree_crc(sample, bitwise=True)
    name = f"{cls.__name__}.pattern.cdr"
    lines.append(f"{name} {write(name, sample)}")

stop = u.zero(u.LowCmd_)
stop.head = [0xFE, 0xEF]
stop.level_flag = 0xFF
for m in stop.motor_cmd:
    m.mode = 0x01
    m.q = 2.146e9
    m.dq = 16000.0
stop.crc = u.unitree_crc(stop)
lines.append(f"LowCmd_.stop.cdr {write('LowCmd_.stop.cdr', stop)} crc 0x{stop.crc:08x}")

# The variable-length RPC types, with values of our choosing that exercise
# the 8-byte alignment, a string and a sequence (api.rs's golden test uses
# the same values).
req = api.request(id=0x0102030405060708, api_id=1003, parameter='{"k":1}', binary=[1, 2, 3],
                  lease=-7, priority=5, noreply=True)
lines.append(f"Request_.cdr {write('Request_.cdr', req)}")
resp = api.response(id=-2, api_id=1001, code=3, data='{"form":"0","name":"normal"}', binary=[-1, 2])
lines.append(f"Response_.cdr {write('Response_.cdr', resp)}")

with open(os.path.join(OUT, "MANIFEST.txt"), "w") as f:
    f.write("\n".join(lines) + "\n")
print("\n".join(lines))
