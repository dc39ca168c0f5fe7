"""A Cyclone DDS participant that plays the robot's side for randpol's
transport tests (crates/randpol-dds/tests/cyclone_peer.rs).

It publishes LowState_ on rt/lowstate every --period-ms (default 10 ms;
the pure-Python CRC costs about 1.6 ms a sample) (the pattern sample of
unitree_go.py, with `tick` counting up and a valid CRC) and subscribes to
LowCmd_ on rt/lowcmd. Each LowCmd it receives is checked against its CRC,
and its first motor's `q` and `kp` are echoed back in the next LowStates
(`motor_state[0].q` and `motor_state[0].dq`), so the Rust side can see its
command went through. It prints one JSON line per event on stdout and a
summary line when it stops: after --commands commands, or after --seconds.

Usage: peer.py --domain N [--interface lo] [--commands 50] [--seconds 20]
              [--period-ms 10]
"""

import argparse
import json
import os
import sys
import time

parser = argparse.ArgumentParser()
parser.add_argument("--domain", type=int, required=True)
parser.add_argument("--interface", default="lo")
parser.add_argument("--commands", type=int, default=50)
parser.add_argument("--seconds", type=float, default=20.0)
parser.add_argument("--period-ms", type=float, default=10.0)
parser.add_argument("--publish-lowcmd", action="store_true",
                    help="also publish the SDK's stop LowCmd on rt/lowcmd every period, "
                         "as another controller would")
args = parser.parse_args()

# Cyclone reads its configuration from the environment at the first
# participant: pin it to one interface, as Unitree's SDK does with its NIC.
os.environ["CYCLONEDDS_URI"] = (
    "<CycloneDDS><Domain Id='any'><General><Interfaces>"
    f"<NetworkInterface name='{args.interface}'/>"
    "</Interfaces></General></Domain></CycloneDDS>"
)

from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

import unitree_go as u  # noqa: E402


def say(**event):
    print(json.dumps(event), flush=True)


dp = DomainParticipant(args.domain)
writer = DataWriter(dp, Topic(dp, "rt/lowstate", u.LowState_))
lowcmd_topic = Topic(dp, "rt/lowcmd", u.LowCmd_)
reader = DataReader(dp, lowcmd_topic)
other = DataWriter(dp, lowcmd_topic) if args.publish_lowcmd else None
stop_cmd = u.zero(u.LowCmd_)
stop_cmd.head = [0xFE, 0xEF]
stop_cmd.level_flag = 0xFF
for m in stop_cmd.motor_cmd:
    m.mode, m.q, m.dq = 0x01, 2.146e9, 16000.0
stop_cmd.crc = u.unitree_crc(stop_cmd)
say(event="ready", domain=args.domain, interface=args.interface)

state = u.pattern(u.LowState_)
received = crc_ok = crc_bad = 0
start = time.monotonic()
next_state = start
while received < args.commands and time.monotonic() - start < args.seconds:
    for cmd in reader.take(N=64):
        received += 1
        if u.unitree_crc(cmd) == cmd.crc:
            crc_ok += 1
            state.motor_state[0].q = cmd.motor_cmd[0].q
            state.motor_state[0].dq = cmd.motor_cmd[0].kp
        else:
            crc_bad += 1
        if received == 1:
            say(event="first_lowcmd", q0=cmd.motor_cmd[0].q, kp0=cmd.motor_cmd[0].kp,
                level_flag=cmd.level_flag, crc_ok=crc_bad == 0)
    now = time.monotonic()
    if now >= next_state:
        state.tick = (state.tick + 1) % 2**32
        state.crc = u.unitree_crc(state)
        writer.write(state)
        if other is not None:
            other.write(stop_cmd)
        next_state = now + args.period_ms / 1000
    time.sleep(0.0005)

say(event="done", received=received, crc_ok=crc_ok, crc_bad=crc_bad,
    seconds=round(time.monotonic() - start, 3))
sys.exit(0 if received >= args.commands and crc_bad == 0 else 1)
