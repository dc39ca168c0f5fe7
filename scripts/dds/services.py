"""A stand-in for the Go2's built-in services on Cyclone DDS, for the test
of randpol's sport-mode release (crates/randpol-dds/tests/cyclone_peer.rs).

It serves `motion_switcher` (CheckMode 1001 answers {"form":"0","name":
"normal"} until a ReleaseMode 1003 arrives, then an empty name) and `sport`
(StandDown 1005, answered with code 0), on rt/api/<service>/request and
/response, and prints one JSON line per request. It stops when it has
answered a CheckMode with the empty name, or after --seconds.

Usage: services.py --domain N [--interface lo] [--seconds 20]
"""

import argparse
import json
import os
import sys
import time

parser = argparse.ArgumentParser()
parser.add_argument("--domain", type=int, required=True)
parser.add_argument("--interface", default="lo")
parser.add_argument("--seconds", type=float, default=20.0)
args = parser.parse_args()

os.environ["CYCLONEDDS_URI"] = (
    "<CycloneDDS><Domain Id='any'><General><Interfaces>"
    f"<NetworkInterface name='{args.interface}'/>"
    "</Interfaces></General></Domain></CycloneDDS>"
)

from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

import unitree_api as api  # noqa: E402


def say(**event):
    print(json.dumps(event), flush=True)


dp = DomainParticipant(args.domain)
services = {}
for name in ("motion_switcher", "sport"):
    services[name] = (
        DataReader(dp, Topic(dp, f"rt/api/{name}/request", api.Request_)),
        DataWriter(dp, Topic(dp, f"rt/api/{name}/response", api.Response_)),
    )
say(event="ready", domain=args.domain)

mode = "normal"
answered = set()  # a client repeats a request until answered: answer once
start = time.monotonic()
done = False
while not done and time.monotonic() - start < args.seconds:
    for name, (reader, writer) in services.items():
        for req in reader.take(N=16):
            ident = req.header.identity
            if (name, ident.id) in answered:
                continue
            answered.add((name, ident.id))
            data, code = "", 0
            if name == "motion_switcher" and ident.api_id == 1001:
                data = json.dumps({"form": "0", "name": mode})
                done = mode == ""
            elif name == "motion_switcher" and ident.api_id == 1003:
                mode = ""
            elif name == "sport" and ident.api_id == 1005:
                pass
            else:
                code = 3104  # not served here
            say(event="request", service=name, api_id=ident.api_id, mode=mode)
            writer.write(api.response(ident.id, ident.api_id, code=code, data=data))
    time.sleep(0.002)

# Give the last answer time to leave before the participant goes away.
time.sleep(0.5)
say(event="done", released=mode == "")
sys.exit(0 if mode == "" else 1)
