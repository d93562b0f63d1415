"""The live view in a real browser (headless Debian chromium driven by selenium): the page
follows the imusim:// stream, and an ArcBall drag moves the dxlsim:// gimbal to the drag's
target. Skips only when chromium or its driver is not installed."""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time

import numpy as np
import pytest

from orientbridge.dxlsim import registry
from orientbridge.gimbal.kinematics import joints_from_quat, orientation_error, pan_tilt
from orientbridge.imusim.motions import get_motion
from orientbridge.rotation import arcball, quat_conj, quat_mul
from tests.view.helpers import MOTION, angle_between_pointing, sim_pointing, wait_for

CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None or CHROMEDRIVER is None,
    reason="chromium is not installed (apt-get install chromium chromium-driver)",
)
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1280,860",
]


@pytest.fixture(scope="module")
def browser():
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.fail("selenium is missing: pip install -e '.[test]'")
    os.environ.setdefault("SE_AVOID_STATS", "true")  # no usage statistics from selenium
    profile = tempfile.mkdtemp(prefix="orientbridge-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in [*FLAGS, f"--user-data-dir={profile}"]:
        options.add_argument(flag)
    driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
    driver.set_page_load_timeout(15)
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


def shown_sample(driver):
    """(t seconds, q) the page shows, from the quaternion readout's data attributes."""
    data = driver.execute_script(
        "const o = document.getElementById('q'); return [o.dataset.t, o.dataset.q];"
    )
    if not data[0]:
        return None
    return float(data[0]), np.array([float(c) for c in data[1].split(",")])


def test_the_page_follows_the_stream(browser, make_view):
    view = make_view()
    motion = get_motion(MOTION["motion"], MOTION["period"])
    browser.get(view.url)
    first = wait_for(lambda: shown_sample(browser), what="the first sample on the page")
    time.sleep(0.4)
    second = wait_for(
        lambda: (s := shown_sample(browser)) and s[0] > first[0] + 0.2 and s,
        what="the page to show later samples",
    )
    for t, q in (first, second):
        assert abs(float(np.dot(q, motion.q(np.array(t))))) == pytest.approx(1.0, abs=1e-9)
    assert abs(float(np.dot(first[1], second[1]))) < 0.9999  # it turned (36 deg/s)
    text = browser.execute_script(
        "return ['euler', 'margin', 'rate', 'imu-status'].map("
        "id => document.getElementById(id).textContent)"
    )
    assert text[0].startswith("Z") and "°" in text[0]
    assert "red inside 5" in text[1]
    assert 60.0 < float(text[2].split()[0]) < 140.0
    assert text[3] == "streaming"
    margin_red = browser.execute_script(
        "return document.getElementById('margin').classList.contains('bad')"
    )
    assert margin_red is False  # a level spin is 90 deg from the lock
    # without a servo port: the hint instead of the gimbal canvas and its readouts
    assert browser.find_element("id", "no-gimbal").is_displayed()
    assert not browser.find_element("id", "gimbal-canvas").is_displayed()
    assert not browser.find_element("id", "gimbal-readouts").is_displayed()


def last_accepted_target(browser):
    """The last target the page posted, once every post has its reply and the last was 200."""
    return wait_for(
        lambda: browser.execute_script(
            "const v = window.orientbridgeView; const n = v.replies.length;"
            "return n > 0 && n === v.sent.length && v.replies[n - 1].status === 200"
            " && v.sent[n - 1]"
        ),
        what="the page to post the drag's target",
    )


def wait_for_gimbal(browser):
    """Until the page has heard the gimbal's achieved pointing."""
    wait_for(
        lambda: browser.execute_script(
            "const s = window.orientbridgeView.state;return !!(s && s.gimbal && s.gimbal.present_q)"
        ),
        what="the gimbal on the page",
    )


def test_an_arcball_drag_moves_the_simulated_gimbal_to_the_drags_target(
    browser, make_view, servo_url
):
    from selenium.webdriver.common.action_chains import ActionChains

    view = make_view(servo_url)
    bus = registry.get_bus(servo_url.split("//")[1].split("?")[0])
    browser.get(view.url)
    wait_for_gimbal(browser)
    view_q = np.array(browser.execute_script("return window.orientbridgeView.view"))
    ball = browser.execute_script("return window.orientbridgeView.ball()")
    at_press = np.array(
        browser.execute_script("return window.orientbridgeView.state.gimbal.present_q")
    )
    np.testing.assert_allclose(at_press, [1, 0, 0, 0], atol=1e-3)  # holds at pan 0, tilt 0
    canvas = browser.find_element("id", "gimbal-canvas")
    start, moves = (-20, 10), [(40, -30), (45, -35)]  # pixels from the centre, y down
    ActionChains(browser).move_to_element_with_offset(canvas, *start).click_and_hold().perform()
    for dx, dy in moves:
        ActionChains(browser).move_by_offset(dx, dy).perform()
    ActionChains(browser).release().perform()

    end = (start[0] + sum(m[0] for m in moves), start[1] + sum(m[1] for m in moves))
    r = ball["radius"]
    p0, p1 = (start[0] / r, -start[1] / r), (end[0] / r, -end[1] / r)
    in_world = quat_mul(quat_conj(view_q), quat_mul(arcball(p0, p1), view_q))
    expected = quat_mul(in_world, at_press)
    expected = tuple(float(c) for c in expected / np.linalg.norm(expected))
    pan, tilt = pan_tilt(expected)
    assert math.degrees(abs(pan)) > 20 and math.degrees(abs(tilt)) > 20  # a real move

    sent = last_accepted_target(browser)
    # half a pixel of pointer rounding moves the target by a fraction of a degree
    assert abs(float(np.dot(sent, expected))) > math.cos(math.radians(0.5))
    wait_for(
        lambda: angle_between_pointing(*sim_pointing(bus), pan, tilt) < math.radians(1.0),
        what=lambda: (
            f"the simulated servos to point at pan {math.degrees(pan):.1f}, tilt "
            f"{math.degrees(tilt):.1f} (they point at {np.degrees(sim_pointing(bus))}, watchdog "
            f"tripped {bus.servo(1).watchdog_tripped}, page state "
            f"{browser.execute_script('return window.orientbridgeView.state.gimbal')})"
        ),
    )
    assert bus.servo(1).torque_enabled
    shown = wait_for(
        lambda: (
            browser.execute_script("return document.getElementById('g-present').textContent")
            .split("°")[0]
            .strip()
            not in ("", "0.0")
            and browser.execute_script("return window.orientbridgeView.state.gimbal")
        ),
        what="the achieved pointing on the page",
    )
    assert shown["torque"] is True


def test_an_arcball_drag_sets_the_whole_orientation_of_a_three_axis_rig(
    browser, make_view, servo_url_3axis
):
    """On a pan-tilt-roll the drag's target is reached whole: the three simulated servos end
    at the orientation the ArcBall drag made (roll about the camera's axis included), and the
    page says pan, tilt, roll."""
    from selenium.webdriver.common.action_chains import ActionChains

    view = make_view(servo_url_3axis, roll=True)
    bus = registry.get_bus(servo_url_3axis.split("//")[1].split("?")[0])
    browser.get(view.url)
    wait_for_gimbal(browser)
    view_q = np.array(browser.execute_script("return window.orientbridgeView.view"))
    r = browser.execute_script("return window.orientbridgeView.ball()")["radius"]
    at_press = np.array(
        browser.execute_script("return window.orientbridgeView.state.gimbal.present_q")
    )
    canvas = browser.find_element("id", "gimbal-canvas")
    # a drag across the ball's rim side: it turns the camera about an axis off its own
    start, moves = (60, -70), [(-50, 40), (-60, 50)]
    ActionChains(browser).move_to_element_with_offset(canvas, *start).click_and_hold().perform()
    for dx, dy in moves:
        ActionChains(browser).move_by_offset(dx, dy).perform()
    ActionChains(browser).release().perform()

    end = (start[0] + sum(m[0] for m in moves), start[1] + sum(m[1] for m in moves))
    p0, p1 = (start[0] / r, -start[1] / r), (end[0] / r, -end[1] / r)
    expected = quat_mul(quat_mul(quat_conj(view_q), quat_mul(arcball(p0, p1), view_q)), at_press)
    expected = tuple(float(c) for c in expected / np.linalg.norm(expected))
    pan, tilt, roll = joints_from_quat(expected)
    assert abs(math.degrees(roll)) > 10, "the drag must ask for roll, or roll is not tested"
    assert abs(math.degrees(tilt)) < 80

    def present():
        return tuple(bus.servo(i).position_rad for i in (1, 2, 3))

    sent = last_accepted_target(browser)
    assert abs(float(np.dot(sent, expected))) > math.cos(math.radians(0.5))
    wait_for(
        lambda: orientation_error(expected, *present()) < math.radians(1.0),
        what=lambda: (
            f"the three servos to reach pan {math.degrees(pan):.1f}, tilt "
            f"{math.degrees(tilt):.1f}, roll {math.degrees(roll):.1f} (they are at "
            f"{np.degrees(present())})"
        ),
    )
    texts = wait_for(
        lambda: (
            (
                t := browser.execute_script(
                    "return ['g-target', 'g-present', 'g-error-name'].map("
                    "id => document.getElementById(id).textContent)"
                )
            )[1].count("°")
            == 3
            and t
        ),
        what="the page to show three joints",
    )
    assert texts[0].count("°") == 3 and texts[2] == "orientation error"
    reply = browser.execute_script("return window.orientbridgeView.replies.at(-1)")
    assert reply["roll_deg"] == pytest.approx(math.degrees(roll), abs=0.5)


def test_the_margin_turns_red_inside_the_lock_margin(browser, make_view):
    # pitch +-87 deg: 2 deg from the ZYX singularity at each peak, 87 deg from it in between
    view = make_view(imu_url="imusim://xsens?motion=nod&amplitude=87&period=2&rate=100")
    browser.get(view.url)

    def margin_is(red):
        return browser.execute_script(
            "const m = document.getElementById('margin'), red = arguments[0];"
            "return m.dataset.nearLock !== undefined && m.classList.contains('bad') === red"
            " && document.getElementById('margin-bar').classList.contains('bad') === red",
            red,
        )

    wait_for(lambda: margin_is(True), what="the margin to turn red near pitch 87")
    wait_for(lambda: margin_is(False), what="the margin to turn back when pitch falls")


def test_the_follow_button_switches_the_gimbal_to_the_imu_and_back(browser, make_view, servo_url):
    view = make_view(servo_url)
    browser.get(view.url)
    button = wait_for(
        lambda: (b := browser.find_element("id", "btn-follow")).is_displayed() and b,
        what="the follow button",
    )
    button.click()
    wait_for(lambda: view.gimbal.source.mode == "imu", what="the gimbal to follow the IMU")
    wait_for(
        lambda: "on" in button.get_attribute("class") and "stop" in button.text,
        what="the button to show that it follows",
    )
    button.click()
    wait_for(lambda: view.gimbal.source.mode == "page", what="the gimbal to hold again")


def test_a_cancelled_drag_keeps_the_last_moves_target(browser, make_view, servo_url):
    """The browser cancels a drag (a touch taken over, a context menu): Chrome leaves a
    pointercancel's coordinates at zero (w3c/pointerevents#463), so the target must stay the
    last move's instead of jumping to the page's top-left corner."""
    from selenium.webdriver.common.action_chains import ActionChains

    view = make_view(servo_url)
    browser.get(view.url)
    wait_for_gimbal(browser)
    view_q = np.array(browser.execute_script("return window.orientbridgeView.view"))
    r = browser.execute_script("return window.orientbridgeView.ball()")["radius"]
    at_press = np.array(
        browser.execute_script("return window.orientbridgeView.state.gimbal.present_q")
    )
    canvas = browser.find_element("id", "gimbal-canvas")
    start, move = (-20, 10), (30, -25)
    ActionChains(browser).move_to_element_with_offset(canvas, *start).click_and_hold().perform()
    ActionChains(browser).move_by_offset(*move).perform()
    browser.execute_script(
        "arguments[0].dispatchEvent(new PointerEvent('pointercancel',"
        " {pointerId: 1, bubbles: true, clientX: 0, clientY: 0}))",
        canvas,
    )
    ActionChains(browser).release().perform()

    end = (start[0] + move[0], start[1] + move[1])
    p0, p1 = (start[0] / r, -start[1] / r), (end[0] / r, -end[1] / r)
    expected = quat_mul(quat_mul(quat_conj(view_q), quat_mul(arcball(p0, p1), view_q)), at_press)
    expected = expected / np.linalg.norm(expected)
    sent = wait_for(
        lambda: browser.execute_script(
            "const v = window.orientbridgeView; const n = v.replies.length;"
            "return n > 0 && n === v.sent.length && v.sent[n - 1]"
        ),
        what="the page to post the drag's target",
    )
    assert abs(float(np.dot(sent, expected))) > math.cos(math.radians(0.5))
