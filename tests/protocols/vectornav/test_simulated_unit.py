"""The simulated VN-100 answers between its asynchronous outputs as the manuals say: register
reads and writes (echoed), pause/resume, save, and $VNERR for what it cannot do."""

import dataclasses

import pytest

from orientbridge.imusim import SimulatedImu
from orientbridge.protocols import get_parser
from orientbridge.protocols.vectornav.sim import SimulatedVectorNav


def xor(text: str) -> str:
    value = 0
    for ch in text:
        value ^= ord(ch)
    return f"${text}*{value:02X}\r\n"


def unit(**options):
    truth = SimulatedImu("vectornav", motion="tumble", seed=2).samples_at
    return SimulatedVectorNav(truth, rate=40, options={k: str(v) for k, v in options.items()})


def run(device, until):
    out = []
    while device.next_time() is not None and device.next_time() <= until:
        out.append(device.pop())
    return out


def lines(out):
    return [d.decode().strip() for _, d in out]


def answer(device, command, now, wait=0.0011):
    """The reply lines to ``command`` written at ``now`` (async output left out)."""
    run(device, now)
    device.write(command.encode(), now)
    return [line for line in lines(run(device, now + wait)) if not line.startswith("$VN" + "QMR")]


def test_documented_examples():
    device = unit()
    # VN-200 UM004 Table 15/16: $VNRRG,5*46 -> $VNRRG,5,9600*65 on a unit at 9600
    device.registers[5] = 9600
    assert answer(device, "$VNRRG,5*46\r\n", 0.1) == ["$VNRRG,5,9600*65"]
    assert answer(device, "$VNWRG,06,0*6C\r\n", 0.2) == ["$VNWRG,06,0*6C"]
    assert answer(device, "$VNWNV*57\r\n", 0.3, wait=0.5) == ["$VNWNV*57"]  # after the save


def test_register_reads_come_between_the_async_outputs():
    device = unit()
    out = run(device, 0.1)
    device.write(b"$VNRRG,15*77\r\n", 0.1)
    out += run(device, 0.2)
    text = lines(out)
    assert sum(line.startswith("$VNQMR") for line in text) == 9  # 40 Hz, 0 .. 0.2 s
    (reply,) = [line for line in text if line.startswith("$VNRRG,15,")]
    parser = get_parser("vectornav")
    (sample,) = parser.feed(reply.encode() + b"\r\n", t_ns=0)  # our parser reads register 15
    (truth,) = SimulatedImu("vectornav", motion="tumble", seed=2).samples_at([0.1])
    assert abs(sum(a * b for a, b in zip(sample.q, truth.q, strict=True))) > 1 - 1e-9


def test_pause_write_rate_and_resume():
    device = unit()
    assert answer(device, "$VNASY,0*4F\r\n", 0.05) == ["$VNASY,0*4F"]
    assert [d for _, d in run(device, 1.0)] == []  # paused: silence
    assert answer(device, "$VNWRG,07,100*6C\r\n", 1.0) == ["$VNWRG,07,100*6C"]
    assert run(device, 2.0) == []  # still paused
    assert answer(device, "$VNASY,1*4E\r\n", 2.0) == ["$VNASY,1*4E"]
    times = [t for t, _ in run(device, 2.5)]
    assert times == pytest.approx([2.0 + (k + 1) / 100 for k in range(50)])


def test_ador_changes_the_sentence():
    device = unit()
    answer(device, "$VNWRG,06,14*59\r\n", 0.0)
    assert all(line.startswith("$VNYMR,") for line in lines(run(device, 0.5)))
    samples = get_parser("vectornav").feed(b"".join(d for _, d in run(device, 1.0)), t_ns=0)
    assert len(samples) == 20 and samples[0].euler is not None


@pytest.mark.parametrize(
    ("command", "error"),
    [
        ("$VNRRG,5*00\r\n", "$VNERR,03*72"),  # bad checksum
        ("$VNXYZ*XX\r\n", "$VNERR,04*75"),  # unknown command
        ("$VNRRG*XX\r\n", "$VNERR,05*74"),  # no register
        ("$VNRRG,5,1,2*XX\r\n", "$VNERR,06*77"),  # too many
        ("$VNWRG,07,33*XX\r\n", "$VNERR,07*76"),  # 33 Hz is not an output rate
        ("$VNRRG,99*XX\r\n", "$VNERR,08*79"),  # no such register
        ("$VNWRG,08,1,2,3*XX\r\n", "$VNERR,09*78"),  # attitude is read-only
    ],
)
def test_malformed_commands_get_vnerr(command, error):
    assert answer(unit(), command, 0.1) == [error]


def test_garbage_and_an_overlong_line_never_raise():
    device = unit()
    device.write(bytes(range(256)), 0.1)
    device.write(b"$" + b"A" * 300 + b"\r\n", 0.1)
    assert "$VNERR,02*" in "".join(lines(run(device, 0.102)))


def test_a_save_delays_the_answers_by_half_a_second():
    device = unit()
    run(device, 1.0)
    device.write(b"$VNWNV*57\r\n$VNRRG,7*XX\r\n", 1.0)
    replies = [(t, d) for t, d in run(device, 2.0) if not d.startswith(b"$VNQMR")]
    assert [t for t, _ in replies] == [1.5, 1.5] and device.saved[7] == 40  # after the save


def test_a_baud_change_is_echoed_at_the_old_rate_then_applies():
    device = unit()
    answer(device, "$VNWRG,05,921600*53\r\n", 0.1)
    assert device.baud_at(0.1011) is None and device.baud_at(0.2) == 921600


def _values(device, register, now):
    (reply,) = answer(device, xor(f"VNRRG,{register}"), now)
    assert reply.startswith(f"$VNRRG,{register},")
    return [float(v) for v in reply[: reply.index("*")].split(",")[2:]]


def test_the_other_measurement_registers_hold_what_vnymr_holds():
    device = unit()
    ymr = _values(device, 27, 0.5)  # yaw, pitch, roll, mag, accel, gyro
    assert _values(device, 17, 0.5) == ymr[3:6]
    assert _values(device, 18, 0.5) == ymr[6:9]
    assert _values(device, 19, 0.5) == ymr[9:12]
    assert _values(device, 20, 0.5) == ymr[3:12]
    imu = _values(device, 54, 0.5)
    assert imu[:9] == ymr[3:12] and imu[9] == 25.0 and imu[10] == pytest.approx(101.325)
    ypr_body = _values(device, 239, 0.5)
    assert ypr_body[:3] == ymr[:3] and ypr_body[6:] == ymr[9:12]
    assert ypr_body[3:6] == pytest.approx([0.0, 0.0, 0.0], abs=1e-3)  # a pure rotation
    assert answer(device, xor("VNRRG,2"), 0.6) == [xor("VNRRG,2,1").strip()]
    assert answer(device, xor("VNWRG,18,1,2,3"), 0.7) == [xor("VNERR,09").strip()]


def test_true_body_acceleration_is_the_reading_less_gravity():
    from scipy.spatial.transform import Rotation

    from orientbridge.protocols.frames import to_device_frame
    from orientbridge.protocols.vectornav.sim import sensor_register

    (sample,) = SimulatedImu("vectornav", motion="tumble", seed=2).samples_at([0.7])
    ned = to_device_frame(sample, "NED", "FRD")
    w, x, y, z = ned.q
    at_rest = Rotation.from_quat([x, y, z, w]).inv().apply([0.0, 0.0, -9.80665])
    push = (1.5, -0.5, 0.25)  # m/s^2 of true acceleration, body axes
    reading = tuple(a + p for a, p in zip(at_rest, push, strict=True))
    pushed = dataclasses.replace(ned, accel=reading)
    body = [float(v) for v in sensor_register(239, pushed)[3:6]]
    assert body == pytest.approx(push, abs=1e-3)
