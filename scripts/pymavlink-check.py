#!/usr/bin/env python3
"""The independent check of the bridge's bytes (issue 18; tests/tests/pymavlink.rs runs it).

Plays the autopilot with pymavlink, the MAVLink project's Python implementation: binds a
UDP port on loopback and prints it, waits for the bridge's HEARTBEAT, then for --seconds
streams pymavlink-encoded HEARTBEAT (a PX4 quadrotor), ATTITUDE, ATTITUDE_TARGET and
LOCAL_POSITION_NED at 50 Hz, one datagram of garbage and one LOCAL_POSITION_NED with a NaN,
and answers each MAV_CMD_IMAGE_START_CAPTURE with CAMERA_IMAGE_CAPTURED (image_index = the
capture's sequence number - 1). Every datagram the bridge sends is decoded with pymavlink's
strict parser: a byte that is not MAVLink v2 of the common dialect, a bad checksum or a
MAVLink v1 frame is an error. Prints a JSON summary on the last line; exits 1 on any
decoding error.
"""
import argparse
import json
import math
import socket
import sys
import time

from pymavlink.dialects.v20 import common as mav

# What the state stream says: 10 m north, 5 m east, 20 m up; 3 m/s north, climbing 1 m/s;
# facing east (NED yaw +90 degrees); level at hover thrust 0.5.
POSITION_NED = (10.0, 5.0, -20.0)
VELOCITY_NED = (3.0, 0.0, -1.0)
YAW_NED = math.pi / 2


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.005)
    print(sock.getsockname()[1], flush=True)

    link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    decoder = mav.MAVLink(None)
    decoder.robust_parsing = False
    received = {}
    errors = []
    captures = []
    setpoints = []
    commands = []
    peer = None
    deadline_heard = time.monotonic() + 30.0
    started = None
    sent_bad = False
    t_ms = 0
    next_tick = time.monotonic()

    def send(message):
        sock.sendto(message.pack(link), peer)

    while True:
        now = time.monotonic()
        if started is None and now > deadline_heard:
            errors.append("no HEARTBEAT from the bridge within 30 s")
            break
        if started is not None and now - started > args.seconds:
            break
        try:
            data, sender = sock.recvfrom(65536)
        except socket.timeout:
            data = None
        if data is not None:
            try:
                messages = decoder.parse_buffer(data) or []
                if not messages:
                    errors.append("a datagram of %d bytes without a message" % len(data))
            except Exception as e:  # pymavlink raises MAVError and others
                errors.append("%s: %r" % (type(e).__name__, data[:16]))
                messages = []
            if decoder.buf_len() != 0:
                errors.append("%d bytes left over" % decoder.buf_len())
                decoder = mav.MAVLink(None)
                decoder.robust_parsing = False
            for m in messages:
                name = m.get_type()
                if m.get_msgbuf()[0] != 0xFD:
                    errors.append("%s is not MAVLink 2" % name)
                received[name] = received.get(name, 0) + 1
                if name == "HEARTBEAT" and started is None:
                    peer = sender
                    started = now
                if name == "SET_POSITION_TARGET_LOCAL_NED" and len(setpoints) < 5:
                    setpoints.append(m.to_dict())
                if name == "COMMAND_LONG":
                    # NaN (a parameter left unset) is no JSON: null.
                    commands.append([
                        None if isinstance(v, float) and math.isnan(v) else v
                        for v in (m.command, m.param1, m.param2, m.param3, m.param4,
                                  m.confirmation)
                    ])
                    if m.command == mav.MAV_CMD_IMAGE_START_CAPTURE and m.param4 >= 1:
                        captures.append(int(m.param4))
                        send(link.camera_image_captured_encode(
                            t_ms, 0, 0, 0, 0, 0, 0, [1, 0, 0, 0], int(m.param4) - 1, 1, b""))
                    send(link.command_ack_encode(m.command, mav.MAV_RESULT_ACCEPTED))
        if peer is None or time.monotonic() < next_tick:
            continue
        next_tick += 0.02
        t_ms += 20
        send(link.heartbeat_encode(
            mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4,
            mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 3 << 16, mav.MAV_STATE_ACTIVE))
        send(link.attitude_encode(t_ms, 0.0, 0.0, YAW_NED, 0.0, 0.0, 0.0))
        send(link.attitude_target_encode(t_ms, 7, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, 0.5))
        send(link.local_position_ned_encode(t_ms, *POSITION_NED, *VELOCITY_NED))
        if not sent_bad and started is not None and time.monotonic() - started > 1.0:
            sent_bad = True
            sock.sendto(b"\xfd\x09garbage, no MAVLink here\x00\xff", peer)
            send(link.local_position_ned_encode(t_ms, float("nan"), 0, 0, 0, 0, 0))

    print(json.dumps({
        "received": received,
        "errors": errors,
        "captures": captures,
        "commands": commands,
        "setpoints": setpoints,
        "pymavlink": __import__("pymavlink").__version__,
    }))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
