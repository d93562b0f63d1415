"""``orientbridge setup`` and ``--setup KEY=VALUE`` on the toy family: messages, stdout, exit
statuses (0 done, 1 the device said no, 2 refused before anything was done, 4 IMU port or
device failure)."""

import json

import numpy as np
import pytest

from orientbridge.cli import main
from tests.setup.toy import ToyDevice

URL = "imusim://io-setup?rate=50&speed=max"


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_setup_sets_says_the_nearest_rate_and_prints_the_query_on_stdout(toy, capsys):
    status, out, err = run(
        capsys, "setup", "--port", URL, "--protocol", "io-setup", "--rate", "140", "--query"
    )
    assert status == 0
    assert out == "protocol: io-setup\nrate: 100 Hz\noutputs: quaternion, time\nbaud: 115200\n"
    lines = err.splitlines()
    assert lines[0].startswith("io-setup cannot send at 140 Hz; set 100 Hz, the nearest")
    assert lines[1].startswith("io-setup: rate 100 Hz, not saved (lost at power-off); 4 round")


def test_refusals_before_anything_is_done_exit_2(toy, capsys):
    base = ("setup", "--port", URL + "&silent=1", "--protocol", "io-setup")
    status, _, err = run(capsys, *base, "--outputs", "quaternion,mag")
    assert status == 2 and "has no output mag; it can send: quaternion, time" in err
    status, _, err = run(capsys, *base)
    assert status == 2 and "nothing to do: give --rate HZ" in err
    status, _, err = run(capsys, *base, "--rate", "0")
    assert status == 2 and "bad --rate 0" in err
    assert ToyDevice.last is None or ToyDevice.last.host_bytes == 0


def test_a_silent_device_exits_4_after_its_tries(toy, capsys):
    status, _, err = run(
        capsys,
        "setup",
        "--port",
        URL + "&silent=1",
        "--protocol",
        "io-setup",
        "--rate",
        "100",
        "--timeout",
        "0.05",
        "--retries",
        "1",
    )
    assert status == 4
    assert "no answer to C after 2 tries (0.05 s each)" in err
    assert err.rstrip().endswith(
        "(--port-baud N names the rate it talks at; --port-baud auto finds it)"
    )
    stream = ("stream", "--port", URL + "&silent=1", "--protocol", "io-setup", "--count", "1")
    status, _, err = run(capsys, *stream, "--setup", "rate=100")
    assert status == 4 and "--setup: no answer to C" in err
    assert err.rstrip().endswith("(--baud N names the rate it talks at)")


def test_a_port_that_does_not_open_exits_4(toy, capsys):
    status, _, err = run(
        capsys, "setup", "--port", "/nonexistent/tty", "--protocol", "io-setup", "--query"
    )
    assert status == 4 and "cannot open /nonexistent/tty" in err


def test_stream_setup_streams_at_the_new_rate(toy, capsys):
    status, out, err = run(
        capsys,
        "stream",
        "--port",
        URL,
        "--protocol",
        "io-setup",
        "--setup",
        "rate=200",
        "--count",
        "40",
        "--format",
        "jsonl",
    )
    assert status == 0
    assert "set up: io-setup: rate 200 Hz, not saved" in err
    times = [json.loads(line)["t"] for line in out.splitlines()]
    assert np.allclose(np.diff(times), 1 / 200, atol=1e-6)
    assert ToyDevice.last.nvm_writes == 0


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("speed=3", "bad --setup 'speed=3'; type --setup rate=HZ or outputs=LIST"),
        ("rate=fast", "bad --setup rate=fast; type a rate in Hz"),
        ("outputs=quaternion,mag", "--setup: io-setup has no output mag"),
    ],
)
def test_bad_setup_entries_exit_2(toy, capsys, entry, message):
    status, _, err = run(
        capsys, "stream", "--port", URL, "--protocol", "io-setup", "--setup", entry, "--count", "1"
    )
    assert status == 2 and message in err


def test_record_keeps_the_conversation_and_replay_answers_it(toy, capsys, tmp_path):
    path = tmp_path / "setup.oblog"
    status, _, _ = run(
        capsys,
        "setup",
        "--port",
        URL,
        "--protocol",
        "io-setup",
        "--rate",
        "20",
        "--record",
        str(path),
    )
    assert status == 0
    status, _, err = run(
        capsys,
        "setup",
        "--port",
        f"replay://{path}?speed=max",
        "--protocol",
        "io-setup",
        "--rate",
        "20",
    )
    assert status == 0 and "io-setup: rate 20 Hz" in err


def test_record_setup_keeps_the_conversation_and_stream_setup_replays_it(capsys, tmp_path):
    path = tmp_path / "um7.oblog"
    url = "imusim://um7?rate=50&speed=max&duration=1"
    argv = ["record", "--port", url, "--protocol", "um7", "--setup", "rate=200", "-o", str(path)]
    assert main(argv) == 0
    assert "set up: um7: rate 200 Hz" in capsys.readouterr().err
    replay = f"replay://{path}?speed=max"
    argv = ["stream", "--port", replay, "--protocol", "um7", "--setup", "rate=200"]
    assert main([*argv, "--format", "jsonl"]) == 0
    out, err = capsys.readouterr()
    assert "set up: um7: rate 200 Hz" in err
    t = [json.loads(line)["t"] for line in out.splitlines()]
    assert len(t) > 150 and np.allclose(np.diff(t), 1 / 200, atol=1e-6)
