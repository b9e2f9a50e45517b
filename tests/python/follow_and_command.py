#!/usr/bin/env python3
"""Follows a shoal fleet and commands it using only `eclipse-zenoh` and Python's `json`,
written from docs/protocol.md alone (no Rust, no generated code).

    follow_and_command.py ENDPOINT FLEET VEHICLE[,VEHICLE...]

1. follows every vehicle's `state` and `telemetry` and the fleet `clock`, checking envelope
   and units;
2. sends `hold` to the first vehicle as a query on its `cmd` key and reads the `ack`;
3. sees the failsafe transition nominal -> hold (operator_hold) on its `failsafe` key;
4. sends `resume` as a put and sees hold -> nominal (operator_resume).

Every sample it receives (state, telemetry, clock, failsafe, the ack) must carry the Zenoh
encoding `application/json` (docs/protocol.md §3), and what it sends carries it too.

Prints one JSON object with what it saw on stdout and exits 0, or explains on stderr and
exits 1. Every wait is bounded.
"""

import json
import random
import sys
import threading
import time

import zenoh

TIMEOUT_S = 60.0
JSON = "application/json"
MODES = {"idle", "waiting", "tracking", "done", "failsafe"}


def fail(why):
    print(f"follow_and_command: {why}", file=sys.stderr, flush=True)
    sys.exit(1)


def main():
    endpoint, fleet, vehicles = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)

    cond = threading.Condition()
    states = {v: [] for v in vehicles}
    clock = {"t_s": None, "ticks": 0}
    transitions = []
    telemetry = {v: 0 for v in vehicles}
    problems = []
    # Samples whose encoding was checked, per stream, and the first wrong one seen.
    encodings = {"state": 0, "telemetry": 0, "clock": 0, "failsafe": 0, "ack": 0}
    bad_encoding = []

    def check_encoding(stream, key, encoding):
        seen = str(encoding)
        with cond:
            if seen == JSON:
                encodings[stream] += 1
            else:
                bad_encoding.append(f"{key}: encoding {seen!r}, expected {JSON!r}")
            cond.notify_all()

    def fail_on_bad_encoding():
        if bad_encoding:
            fail(f"wrong Zenoh encoding ({len(bad_encoding)} samples), first: {bad_encoding[0]}")

    def decode(sample, stream):
        check_encoding(stream, str(sample.key_expr), sample.encoding)
        return json.loads(sample.payload.to_bytes())

    def on_state(sample):
        key = str(sample.key_expr)
        vehicle = key.split("/")[2]
        msg = decode(sample, "state")
        try:
            assert msg["v"] == 1 and msg["kind"] == "vehicle_state", msg
            assert msg["sender"] == vehicle, (msg["sender"], vehicle)
            body = msg["body"]
            assert body["mode"] in MODES, body["mode"]
            assert isinstance(body["pose"]["depth_m"], float), body["pose"]
            assert isinstance(body["pose"]["yaw_rad"], float), body["pose"]
            assert body["pose"]["north_m"] is None, "LIRMIA III has no x-y fix"
        except (AssertionError, KeyError) as e:
            problems.append(f"{key}: {e!r}")
        with cond:
            if vehicle in states:
                seqs = [m["seq"] for m in states[vehicle]]
                if seqs and msg["seq"] <= seqs[-1]:
                    problems.append(f"{key}: seq {msg['seq']} after {seqs[-1]}")
                states[vehicle].append(msg)
            cond.notify_all()

    def on_telemetry(sample):
        key = str(sample.key_expr)
        vehicle = key.split("/")[2]
        msg = decode(sample, "telemetry")
        try:
            assert msg["v"] == 1 and msg["kind"] == "telemetry", msg
            assert msg["sender"] == vehicle, (msg["sender"], vehicle)
        except (AssertionError, KeyError) as e:
            problems.append(f"{key}: {e!r}")
        with cond:
            if vehicle in telemetry:
                telemetry[vehicle] += 1
            cond.notify_all()

    def on_clock(sample):
        msg = decode(sample, "clock")
        with cond:
            clock["t_s"] = msg["body"]["t_s"]
            clock["ticks"] += 1
            cond.notify_all()

    def on_failsafe(sample):
        msg = decode(sample, "failsafe")
        with cond:
            transitions.append({"vehicle": msg["sender"], **msg["body"]})
            cond.notify_all()

    subs = [
        session.declare_subscriber(f"shoal/{fleet}/*/state", on_state),
        session.declare_subscriber(f"shoal/{fleet}/*/telemetry", on_telemetry),
        session.declare_subscriber(f"shoal/{fleet}/clock", on_clock),
        session.declare_subscriber(f"shoal/{fleet}/*/failsafe", on_failsafe),
    ]

    def wait(what, pred):
        end = time.monotonic() + TIMEOUT_S
        with cond:
            while True:
                fail_on_bad_encoding()
                if pred():
                    break
                left = end - time.monotonic()
                if left <= 0:
                    fail(f"timed out waiting for {what}; states {[(v, len(s)) for v, s in states.items()]}, "
                         f"telemetry {telemetry}, clock {clock}, transitions {transitions}, "
                         f"problems {problems}")
                cond.wait(left)

    wait("10 states and a telemetry of every vehicle and the clock",
         lambda: all(len(s) >= 10 for s in states.values())
         and all(n >= 1 for n in telemetry.values()) and clock["t_s"] is not None)

    target = vehicles[0]
    seq = 0
    # This client's session (docs/protocol.md §4): sequence numbers are guarded per session.
    boot = random.getrandbits(52) | 1

    def command(what):
        nonlocal seq
        seq += 1
        with cond:
            t_s = clock["t_s"]
        return {"v": 1, "kind": "command", "sender": "shore", "boot": boot, "seq": seq, "t_s": t_s,
                "body": {"command": what}}

    # hold, as a query: the reply is an ack.
    hold = command("hold")
    acks = []
    for reply in session.get(f"shoal/{fleet}/{target}/cmd", payload=json.dumps(hold, allow_nan=False),
                             encoding=JSON, timeout=10.0):
        if reply.ok is None:
            fail(f"error reply to hold: {reply.err.payload.to_bytes()!r}")
        acks.append(decode(reply.ok, "ack"))
    fail_on_bad_encoding()
    if len(acks) != 1:
        fail(f"expected one ack to hold, got {acks}")
    ack = acks[0]
    if ack["kind"] != "ack" or ack["sender"] != target:
        fail(f"not an ack from {target}: {ack}")
    b = ack["body"]
    if not (b["accepted"] and b["reason"] is None and b["request_kind"] == "command" and b["request_seq"] == hold["seq"]):
        fail(f"hold refused or misattributed: {ack}")

    wait("the hold transition", lambda: any(
        t["vehicle"] == target and t["to"] == "hold" and t["cause"] == "operator_hold" for t in transitions))
    wait(f"{target} reporting failsafe mode", lambda: states[target][-1]["body"]["mode"] == "failsafe")

    # resume, as a fire-and-forget put (reliable, blocking congestion control: a command).
    resume = command("resume")
    session.put(f"shoal/{fleet}/{target}/cmd", json.dumps(resume, allow_nan=False), encoding=JSON,
                congestion_control=zenoh.CongestionControl.BLOCK,
                priority=zenoh.Priority.REAL_TIME, express=True)
    wait("the resume transition", lambda: any(
        t["vehicle"] == target and t["to"] == "nominal" and t["cause"] == "operator_resume" for t in transitions))

    fail_on_bad_encoding()
    if problems:
        fail(f"bad messages: {problems[:5]}")
    with cond:
        out = {
            "zenoh": zenoh.__version__ if hasattr(zenoh, "__version__") else "?",
            "states": {v: len(s) for v, s in states.items()},
            "telemetry": dict(telemetry),
            "encodings": dict(encodings),
            "clock_ticks": clock["ticks"],
            "last_t_s": clock["t_s"],
            "ack": ack,
            "transitions": [t for t in transitions if t["vehicle"] == target],
        }
    print(json.dumps(out), flush=True)
    for s in subs:
        s.undeclare()
    session.close()


if __name__ == "__main__":
    main()
