"""Unitree's Python SDK (unitree_sdk2py 1.0.1 on Cyclone DDS 0.10.2) as
randpol's test peer. Run with third_party/unitree-sdk2-1.0.1/bin/python.

  unitree_peer.py bytes DIR
      For each message type randpol writes or reads, serializes the pattern
      sample with Unitree's class into DIR/<Type>.unitree.cdr (LowCmd_ and
      LowState_ with the CRC of Unitree's CRC helper), and checks
      DIR/<Type>.randpol.cdr (written by the Rust test before): Unitree's
      class deserializes it to the same values, re-serializes it to the same
      bytes, and for LowCmd_/LowState_ Unitree's CRC agrees with its crc
      field. One JSON line per type; exit status 1 on any mismatch.

  unitree_peer.py live --role robot|controller --domain N [--interface lo]
                  [--samples 50] [--seconds 30] [--period-ms 10]
      Through Unitree's ChannelFactoryInitialize / ChannelPublisher /
      ChannelSubscriber. robot: publishes the pattern LowState_ (tick
      counting, Unitree's CRC) on rt/lowstate and SportModeState_ on
      rt/sportmodestate, subscribes to rt/lowcmd. controller: publishes the
      pattern LowCmd_ on rt/lowcmd, subscribes to rt/lowstate and
      rt/sportmodestate. Every received sample is compared with the pattern
      (the fields the sender changes aside) and CRC-checked with Unitree's
      helper; it stops after --samples good samples of each received type
      (or --seconds), printing JSON lines and a "done" summary; exit status
      0 only if every received type reached --samples with no bad sample.
"""

import argparse
import copy
import json
import os
import sys
import threading
import time

import unitree_sdk as u

go, api = u.go, u.api


def say(**event):
    print(json.dumps(event), flush=True)


def low_cmd():
    cmd = u.pattern(go.LowCmd_)
    cmd.crc = CRC.Crc(cmd)
    return cmd


def low_state():
    state = u.crc_safe_low_state(u.pattern(go.LowState_))
    state.crc = CRC.Crc(state)
    return state


CRC = u.unitree_crc()

# (file stem, Unitree's sample) for every type of randpol-go2-sdk, nested
# ones included, so a mismatch points at the smallest struct it is in.
SAMPLES = [
    ("MotorCmd_", lambda: u.pattern(go.MotorCmd_)),
    ("BmsCmd_", lambda: u.pattern(go.BmsCmd_)),
    ("LowCmd_", low_cmd),
    ("IMUState_", lambda: u.pattern(go.IMUState_)),
    ("MotorState_", lambda: u.pattern(go.MotorState_)),
    ("BmsState_", lambda: u.pattern(go.BmsState_)),
    ("LowState_", low_state),
    ("WirelessController_", lambda: u.pattern(go.WirelessController_)),
    ("TimeSpec_", lambda: u.pattern(go.TimeSpec_)),
    ("PathPoint_", lambda: u.pattern(go.PathPoint_)),
    ("SportModeState_", lambda: u.pattern(go.SportModeState_)),
    ("Request_", u.request),
    ("Response_", u.response),
]


def bytes_mode(directory):
    ok = True
    for stem, make in SAMPLES:
        sample = make()
        ours = sample.serialize()
        with open(os.path.join(directory, f"{stem}.unitree.cdr"), "wb") as f:
            f.write(ours)
        event = {"event": "type", "type": stem, "unitree_len": len(ours)}
        path = os.path.join(directory, f"{stem}.randpol.cdr")
        with open(path, "rb") as f:
            theirs = f.read()
        event["randpol_len"] = len(theirs)
        try:
            decoded = type(sample).deserialize(theirs)
            event["same_values"] = u.plain(decoded) == u.plain(sample)
            event["same_bytes_again"] = decoded.serialize() == theirs
        except Exception as e:  # noqa: BLE001 - reported, then fails the run
            decoded = None
            event["deserialize_error"] = repr(e)
            event["same_values"] = event["same_bytes_again"] = False
        event["same_bytes"] = ours == theirs
        if stem in ("LowCmd_", "LowState_"):
            event["unitree_crc"] = CRC.Crc(sample)
            event["crc_ok"] = decoded is not None and CRC.Crc(decoded) == decoded.crc
        good = all(v for k, v in event.items() if k in ("same_values", "same_bytes_again", "same_bytes", "crc_ok"))
        event["ok"] = good
        ok &= good
        say(**event)
    say(event="done", ok=ok, types=len(SAMPLES))
    return 0 if ok else 1


class Counter:
    """Good and bad samples of one received type."""

    def __init__(self, name, check):
        self.name, self.check = name, check
        self.good = self.bad = 0
        self.first_bad = None
        self.lock = threading.Lock()

    def __call__(self, sample):
        problem = self.check(sample)
        with self.lock:
            if problem is None:
                self.good += 1
                if self.good == 1:
                    say(event="first", type=self.name)
            else:
                self.bad += 1
                if self.first_bad is None:
                    self.first_bad = problem
                    say(event="bad", type=self.name, problem=problem)


def same_except(sample, want, **changed):
    """None if `sample` equals `want` once the fields the sender varies are
    copied over, else a description."""
    for name in changed:
        setattr(want, name, getattr(sample, name))
    if u.plain(sample) != u.plain(want):
        return "values differ from the pattern"
    return None


def live_mode(args):
    from unitree_sdk2py.core.channel import (ChannelFactoryInitialize, ChannelPublisher,
                                             ChannelSubscriber)

    ChannelFactoryInitialize(args.domain, args.interface)
    counters = []
    # The expected samples are built once: Unitree's pure-Python CRC takes
    # milliseconds a sample.
    if args.role == "robot":
        want_cmd = low_cmd()

        def check_cmd(cmd):
            if CRC.Crc(cmd) != cmd.crc:
                return "bad CRC"
            return same_except(cmd, copy.deepcopy(want_cmd))

        counters.append(Counter("LowCmd_", check_cmd))
        subscribers = [ChannelSubscriber("rt/lowcmd", go.LowCmd_)]
        state_pub = ChannelPublisher("rt/lowstate", go.LowState_)
        sport_pub = ChannelPublisher("rt/sportmodestate", go.SportModeState_)
        state_pub.Init()
        sport_pub.Init()
        state, sport = low_state(), u.pattern(go.SportModeState_)

        def publish():
            state.tick = (state.tick + 1) % 2**32
            state.crc = CRC.Crc(state)
            state_pub.Write(state)
            # stamp.sec counts, so each sample differs from the last.
            sport.stamp.sec += 1
            sport_pub.Write(sport)
    else:
        want_state, want_sport = low_state(), u.pattern(go.SportModeState_)

        def check_state(s):
            if CRC.Crc(s) != s.crc:
                return "bad CRC"
            return same_except(s, copy.deepcopy(want_state), tick=True, crc=True)

        def check_sport(s):
            want = copy.deepcopy(want_sport)
            want.stamp.sec = s.stamp.sec
            return None if u.plain(s) == u.plain(want) else "values differ from the pattern"

        counters += [Counter("LowState_", check_state), Counter("SportModeState_", check_sport)]
        subscribers = [ChannelSubscriber("rt/lowstate", go.LowState_),
                       ChannelSubscriber("rt/sportmodestate", go.SportModeState_)]
        cmd_pub = ChannelPublisher("rt/lowcmd", go.LowCmd_)
        cmd_pub.Init()
        cmd = low_cmd()

        def publish():
            cmd_pub.Write(cmd)

    for sub, counter in zip(subscribers, counters):
        sub.Init(counter, 10)
    say(event="ready", role=args.role, domain=args.domain, interface=args.interface,
        cyclonedds=__import__("importlib.metadata").metadata.version("cyclonedds"))

    start = time.monotonic()
    while time.monotonic() - start < args.seconds:
        publish()
        if all(c.good >= args.samples for c in counters):
            break
        time.sleep(args.period_ms / 1000)
    # Keep publishing a little: the other side may still be counting.
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        publish()
        time.sleep(args.period_ms / 1000)
    summary = {c.name: {"good": c.good, "bad": c.bad} for c in counters}
    ok = all(c.good >= args.samples and c.bad == 0 for c in counters)
    say(event="done", ok=ok, received=summary, seconds=round(time.monotonic() - start, 3))
    # Unitree's reader threads are daemons; leave without joining them.
    sys.stdout.flush()
    os._exit(0 if ok else 1)


parser = argparse.ArgumentParser()
sub = parser.add_subparsers(dest="mode", required=True)
b = sub.add_parser("bytes")
b.add_argument("dir")
live = sub.add_parser("live")
live.add_argument("--role", choices=["robot", "controller"], required=True)
live.add_argument("--domain", type=int, required=True)
live.add_argument("--interface", default="lo")
live.add_argument("--samples", type=int, default=50)
live.add_argument("--seconds", type=float, default=30.0)
live.add_argument("--period-ms", type=float, default=10.0)
args = parser.parse_args()
if args.mode == "bytes":
    sys.exit(bytes_mode(args.dir))
live_mode(args)
