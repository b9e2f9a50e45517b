"""A small ArduSub stand-in written with pymavlink, the independent peer of shoal's MAVLink
backend (tests/mavlink.rs).

It speaks as system 1, component 1 (an autopilot) on a pymavlink address (e.g.
udpout:127.0.0.1:14550, toward `shoal agent --hardware-url udpin:127.0.0.1:14550`):

- HEARTBEAT at 1 Hz: MAV_TYPE_SUBMARINE and MAV_AUTOPILOT_ARDUPILOTMEGA (or --autopilot px4),
  STABILIZE (0) at boot, the armed flag;
- COMMAND_LONG: SET_MESSAGE_INTERVAL (ATTITUDE, GLOBAL_POSITION_INT), DO_SET_MODE, and
  COMPONENT_ARM_DISARM (refused with "PreArm: ..." under --deny-arm), each acknowledged;
- telemetry: ATTITUDE and GLOBAL_POSITION_INT at the requested intervals for --stream-s after
  arming (depth and heading wander slowly so a hold law has work to do), then nothing for
  --silence-s (heartbeats go on), then it waits for the disarm (at most --timeout-s).

It records what the ground station sent and prints JSON lines on stdout: {"phase": ...} as it
goes, then one {"report": {...}} (schema in tests/mavlink.rs). It never judges: the Rust
test asserts.
"""

import argparse
import json
import math
import os
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mav = mavutil.mavlink


def say(obj):
    print(json.dumps(obj), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--url", required=True)
    ap.add_argument("--autopilot", choices=["ardupilotmega", "px4"], default="ardupilotmega")
    ap.add_argument("--deny-arm", action="store_true")
    ap.add_argument("--stream-s", type=float, default=4.0)
    ap.add_argument("--silence-s", type=float, default=3.0)
    ap.add_argument("--timeout-s", type=float, default=60.0)
    args = ap.parse_args()

    conn = mavutil.mavlink_connection(
        args.url,
        source_system=1,
        source_component=1,
        dialect="ardupilotmega",
        robust_parsing=True,
    )
    autopilot = (
        mav.MAV_AUTOPILOT_ARDUPILOTMEGA if args.autopilot == "ardupilotmega" else mav.MAV_AUTOPILOT_PX4
    )
    t0 = time.monotonic()
    now = lambda: time.monotonic() - t0  # noqa: E731

    mode = 0  # STABILIZE
    armed = False
    intervals = {}  # message id -> seconds
    next_due = {}
    armed_at = None
    disarmed_at = None
    phase = "handshake"

    events = []
    bad_data = 0
    non_v2 = 0
    gcs_ids = set()
    hb = {"count": 0, "first_s": None, "last_s": None, "max_gap_s": 0.0, "types": set(), "autopilots": set()}
    mc = {"count": 0, "min": [None] * 4, "max": [None] * 4, "targets": set(), "nonneutral": 0, "before_arm": 0}
    silence_mc = []  # MANUAL_CONTROL during the last part of the silence (after the failsafe)
    last_mc = None
    last_mc_before_disarm = None
    next_hb = 0.0
    deadline = args.timeout_s

    while now() < deadline:
        t = now()
        if t >= next_hb:
            base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            if armed:
                base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
            state = mav.MAV_STATE_ACTIVE if armed else mav.MAV_STATE_STANDBY
            conn.mav.heartbeat_send(mav.MAV_TYPE_SUBMARINE, autopilot, base, mode, state)
            next_hb += 1.0

        streaming = armed_at is not None and t - armed_at < args.stream_s
        if phase == "streaming" and not streaming:
            phase = "silence"
            say({"phase": "silence", "t_s": t})
        if phase == "silence" and t - armed_at >= args.stream_s + args.silence_s:
            phase = "silence_over"
            say({"phase": "silence_over", "t_s": t})
        if streaming:
            for mid, every in intervals.items():
                if t < next_due.get(mid, 0.0):
                    continue
                next_due[mid] = max(next_due.get(mid, 0.0) + every, t)
                boot_ms = int(t * 1000)
                yaw = 0.3 * math.sin(0.8 * t)
                depth = 1.5 + 0.2 * math.sin(0.6 * t)
                if mid == mav.MAVLINK_MSG_ID_ATTITUDE:
                    conn.mav.attitude_send(boot_ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.24 * math.cos(0.8 * t))
                elif mid == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
                    conn.mav.global_position_int_send(
                        boot_ms, 0, 0, int(-depth * 1000), int(-depth * 1000), 0, 0, 0,
                        int(math.degrees(yaw) % 360 * 100))

        msg = conn.recv_match(blocking=True, timeout=0.005)
        if msg is None:
            continue
        kind = msg.get_type()
        if kind == "BAD_DATA":
            bad_data += 1
            continue
        buf = msg.get_msgbuf()
        if not buf or buf[0] != 0xFD:
            non_v2 += 1
        gcs_ids.add((msg.get_srcSystem(), msg.get_srcComponent()))
        t = now()
        if kind == "HEARTBEAT":
            if hb["last_s"] is not None:
                hb["max_gap_s"] = max(hb["max_gap_s"], t - hb["last_s"])
            else:
                hb["first_s"] = t
            hb["last_s"] = t
            hb["count"] += 1
            hb["types"].add(msg.type)
            hb["autopilots"].add(msg.autopilot)
        elif kind == "MANUAL_CONTROL":
            v = [msg.x, msg.y, msg.z, msg.r]
            mc["count"] += 1
            mc["targets"].add(msg.target)
            for i in range(4):
                mc["min"][i] = v[i] if mc["min"][i] is None else min(mc["min"][i], v[i])
                mc["max"][i] = v[i] if mc["max"][i] is None else max(mc["max"][i], v[i])
            if v != [0, 0, 500, 0]:
                mc["nonneutral"] += 1
            if not armed and disarmed_at is None:
                mc["before_arm"] += 1
            last_mc = v
            if phase == "silence" and t - armed_at >= args.stream_s + 2.0:
                silence_mc.append(v)
        elif kind == "COMMAND_LONG":
            cmd = msg.command
            if cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
                mid, us = int(msg.param1), msg.param2
                intervals[mid] = us / 1e6
                events.append({"t_s": t, "event": "set_message_interval", "id": mid, "interval_us": us})
                conn.mav.command_ack_send(cmd, mav.MAV_RESULT_ACCEPTED)
            elif cmd == mav.MAV_CMD_DO_SET_MODE:
                mode = int(msg.param2)
                events.append({"t_s": t, "event": "set_mode", "flags": int(msg.param1), "mode": mode})
                conn.mav.command_ack_send(cmd, mav.MAV_RESULT_ACCEPTED)
            elif cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
                if msg.param1 == 1.0:
                    events.append({"t_s": t, "event": "arm", "mode": mode})
                    if args.deny_arm:
                        conn.mav.statustext_send(mav.MAV_SEVERITY_CRITICAL, b"PreArm: Leak Detected")
                        conn.mav.command_ack_send(cmd, mav.MAV_RESULT_FAILED)
                    else:
                        armed = True
                        armed_at = t
                        phase = "streaming"
                        say({"phase": "armed", "t_s": t})
                        conn.mav.command_ack_send(cmd, mav.MAV_RESULT_ACCEPTED)
                else:
                    events.append({"t_s": t, "event": "disarm"})
                    last_mc_before_disarm = last_mc
                    armed = False
                    disarmed_at = t
                    conn.mav.command_ack_send(cmd, mav.MAV_RESULT_ACCEPTED)
                    # Let the ack out and see whether anything follows.
                    deadline = min(deadline, t + 1.0)
            else:
                conn.mav.command_ack_send(cmd, mav.MAV_RESULT_UNSUPPORTED)
        elif disarmed_at is not None and kind != "HEARTBEAT":
            events.append({"t_s": t, "event": "after_disarm", "type": kind})

    say({
        "report": {
            "duration_s": now(),
            "bad_data": bad_data,
            "non_v2": non_v2,
            "senders": sorted([list(x) for x in gcs_ids]),
            "heartbeats": {**hb, "types": sorted(hb["types"]), "autopilots": sorted(hb["autopilots"])},
            "manual_control": {**mc, "targets": sorted(mc["targets"])},
            "silence_manual_control": silence_mc,
            "last_before_disarm": last_mc_before_disarm,
            "armed_at_s": armed_at,
            "disarmed_at_s": disarmed_at,
            "events": events,
        }
    })


if __name__ == "__main__":
    sys.exit(main())
