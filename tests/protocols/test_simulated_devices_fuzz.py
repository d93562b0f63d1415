"""Whatever a host writes, a simulated device answers what its chip would, or nothing: never an
exception, never an output in the past, never a malformed frame. Random bytes, split anywhere,
with the starts of each family's own commands mixed in (so that the answering code, not only
the resync, is reached), go to every family's simulated device between its outputs."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orientbridge import protocols
from orientbridge.imusim import SimulatedImu

#: the first bytes of commands each family's device takes (the vendor's frame starts)
COMMAND_STARTS = [
    b"$VNRRG,",
    b"$VNWRG,07,",
    b"$VNWRG,06,",
    b"$VNASY,",
    b"$VNWNV",
    b"*XX\r\n",
    b"\x75\x65\x0c",
    b"\x75\x65\x01",
    b"\xaa\x00\x3d\x01",
    b"\xaa\x00\x07\x01\x01",
    b"\xaa\x01",
    b"\x7e\x01",
    b"\x7e\x01\x15\x00\x02",
    b"\xff\xaa\x69\x88\xb5",
    b"\xff\xaa",
    b"snp",
    b"\xfa\xff\x30",
    b"\xfd",
    b"\xfe",
    b"rate ",
    b"\r\n",
]

NAMES = sorted(
    name for name in protocols.names() if getattr(protocols.get_protocol(name), "simulator", None)
)

host_writes = st.lists(
    st.tuples(
        st.one_of(st.binary(max_size=24), st.sampled_from(COMMAND_STARTS)),
        st.binary(max_size=12),
        st.floats(0.0, 0.05),
    ),
    max_size=12,
)


def _device(name: str):
    imu = SimulatedImu(name, rate=50, motion="tumble", seed=1)
    return protocols.get_protocol(name).simulator(imu.samples_at, rate=50)


def _run(device, until: float) -> list[tuple[float, bytes]]:
    out = []
    while (t := device.next_time()) is not None and t <= until:
        out.append(device.pop())
    return out


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(writes=host_writes)
def test_random_host_bytes_never_raise(name, writes):
    device = _device(name)
    now, out = 0.0, []
    for head, tail, pause in writes:
        out += _run(device, now)
        device.write(head + tail, now)  # answered at `now` or later, or not at all
        now += pause
    out += _run(device, now + 0.5)
    times = [t for t, _ in out]
    assert times == sorted(times)
    parser = protocols.get_parser(name)
    parser.feed(b"".join(data for _, data in out), t_ns=0)
    assert parser.stats.checksum_errors == 0  # what it sends is well-formed
