"""Helpers of the live-view tests (HTTP over urllib, polling, simulated servo pointing)."""

from __future__ import annotations

import json
import math
import time
import urllib.error
import urllib.request

import pytest

#: the IMU the tests watch: Xsens floats (no quantisation), yaw at 36 deg/s
MOTION = {"motion": "spin_z", "period": 10.0}
IMU_URL = "imusim://xsens?motion=spin_z&period=10&rate=100"


def request(url, data=None, content_type="application/json", method=None, headers=None):
    """(status, headers, body bytes) of one HTTP request; 4xx/5xx are returned, not raised."""
    hdrs = dict(headers or {})
    if data is not None and content_type is not None:
        hdrs["Content-Type"] = content_type
    req = urllib.request.Request(url, data=data, headers=hdrs, method=method)
    try:
        with urllib.request.urlopen(req, timeout=5) as resp:
            return resp.status, resp.headers, resp.read()
    except urllib.error.HTTPError as err:
        return err.code, err.headers, err.read()


def post_target(view, q, **kwargs):
    body = q if isinstance(q, bytes) else json.dumps({"q": list(q)}).encode()
    status, _, data = request(view.url + "target", body, **kwargs)
    return status, json.loads(data)


#: generous: a headless browser on a loaded 2-core machine can take seconds per step; a
#: passing wait returns as soon as its condition holds, so only a failure waits this long
WAIT_S = 30.0


def wait_for(predicate, timeout=WAIT_S, what="condition"):
    """Poll ``predicate`` until it returns a truthy value; fail after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > end:
            pytest.fail(
                f"timed out after {timeout} s waiting for {what() if callable(what) else what}"
            )
        time.sleep(0.02)


def sim_pointing(bus):
    """(pan, tilt) radians of the simulated servos (default gimbal file: joint = shaft angle)."""
    return bus.servo(1).position_rad, bus.servo(2).position_rad


def angle_between_pointing(pan0, tilt0, pan1, tilt1):
    def f(pan, tilt):
        return (math.cos(tilt) * math.cos(pan), math.cos(tilt) * math.sin(pan), math.sin(tilt))

    a, b = f(pan0, tilt0), f(pan1, tilt1)
    dot = sum(x * y for x, y in zip(a, b, strict=True))
    return math.acos(max(-1.0, min(1.0, dot)))
