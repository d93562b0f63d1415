"""Protocol auto-detection: which registered protocol explains a stream of bytes best.

Every registered parser is fed the same sniffed bytes. A protocol scores by the frames that passed
its checksum (``stats.frames``), how many of its candidate frames failed (``checksum_errors``) and
how much of the stream it had to skip as garbage (``skipped_bytes``):

    validity   = valid / (valid + failed)
    strength   = validity * (1 - skipped / bytes)                         in [0, 1]
    confidence = validity * (1 - 2 ** -valid) * (0.5 + 0.5 * (1 - skipped / bytes))

Skipped bytes weigh only half in the confidence, because boards often print text before their
binary stream (a boot banner, the MPU6050 sketch's prompts). The best protocol wins when its
confidence reaches ``min_confidence`` and no other protocol that reaches it too comes within
``tie_margin`` of its strength; otherwise detection refuses and says why: "no protocol fits"
below the threshold (random bytes), "ambiguous" only when two protocols both fit.
Polled devices (a BNO055 answers only when asked; its parser reads ``feed_tx`` requests too)
send nothing to sniff and are never candidates unless named: their short unchecked replies
would otherwise "fit" random bytes now and then.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable
from dataclasses import dataclass

from orientbridge.protocols import ResolvedProtocol, names, resolve

#: candidates: protocol names or resolved protocols (`orientbridge.protocols.resolve`)
Protocols = Iterable[str | ResolvedProtocol]

#: Baud rates tried by ``--baud auto``, fastest last (most hobby boards default to 115200).
COMMON_BAUD_RATES = (115200, 9600, 38400, 57600, 230400, 460800, 921600)

#: A rate whose bytes hold this many valid frames, and at most a quarter as many failed ones,
#: is the right rate: the baud sweep stops there instead of sniffing every other rate for a
#: second each (boot text or line noise keep the confidence below 0.99, while bytes read at a
#: wrong rate do not pass 16 checksums).
SURE_FRAMES = 16


class DetectionError(ValueError):
    """No protocol matched, or two matched equally well; the message says which and what to do."""


@dataclass(frozen=True, slots=True)
class Candidate:
    """How well one protocol explains the sniffed bytes."""

    protocol: str
    valid_frames: int
    failed_frames: int
    samples: int
    skipped_fraction: float

    @property
    def validity(self) -> float:
        """The fraction of candidate frames that passed their checksum."""
        if not self.valid_frames:
            return 0.0
        return self.valid_frames / (self.valid_frames + self.failed_frames)

    @property
    def strength(self) -> float:
        return self.validity * (1.0 - self.skipped_fraction)

    @property
    def confidence(self) -> float:
        coverage = 0.5 + 0.5 * (1.0 - self.skipped_fraction)
        return self.validity * (1.0 - 2.0**-self.valid_frames) * coverage

    def describe(self) -> str:
        return (
            f"{self.protocol}: {self.valid_frames} valid frames, {self.failed_frames} failed "
            f"checksums, {self.samples} samples, {100 * (1 - self.skipped_fraction):.0f}% of "
            f"bytes in frames (confidence {self.confidence:.2f})"
        )


@dataclass(frozen=True, slots=True)
class Detection:
    """The chosen protocol (its name; ``resolved``: the candidate's resolved protocol, to hand
    down as it is), its confidence, every candidate (best first) and a reason to print."""

    protocol: str
    confidence: float
    candidates: tuple[Candidate, ...]
    baudrate: int | None = None
    resolved: ResolvedProtocol | None = None

    @property
    def reason(self) -> str:
        best = self.candidates[0]
        text = f"detected {best.describe()}"
        if self.baudrate:
            text += f" at {self.baudrate} baud"
        others = [c for c in self.candidates[1:] if c.valid_frames]
        if others:
            text += "; next best " + others[0].describe()
        return text


def score(data: bytes, protocol: str | ResolvedProtocol) -> Candidate:
    """Feed ``data`` to a fresh parser of ``protocol`` and measure how well it fits."""
    resolved = resolve(protocol)
    parser = resolved.parser()
    samples = parser.feed(bytes(data), t_ns=0)
    stats = parser.stats
    skipped = min(stats.skipped_bytes, len(data)) / len(data) if data else 1.0
    return Candidate(resolved.name, stats.frames, stats.checksum_errors, len(samples), skipped)


def sniffable() -> list[str]:
    """The registered protocols whose devices send unasked: the default candidates."""
    return [r.name for r in _sniffable()]


def _sniffable() -> list[ResolvedProtocol]:
    return [r for r in map(resolve, names()) if not r.polled]


def _chosen(protocols: Protocols | None) -> list[ResolvedProtocol]:
    """The candidates, each resolved once (all that send unasked when None)."""
    return [resolve(p) for p in protocols] if protocols is not None else _sniffable()


def rank(data: bytes, protocols: Protocols | None = None) -> list[Candidate]:
    """Every candidate protocol scored on ``data``, best first (ties broken by name)."""
    scored = [score(data, resolved) for resolved in _chosen(protocols)]
    return sorted(scored, key=lambda c: (-c.confidence, -c.valid_frames, c.protocol))


def detect(
    data: bytes,
    protocols: Protocols | None = None,
    *,
    min_confidence: float = 0.4,
    tie_margin: float = 0.05,
) -> Detection:
    """The protocol of ``data``; DetectionError when nothing fits or two fit equally well."""
    chosen = _chosen(protocols)
    candidates = rank(data, chosen)
    if not candidates or candidates[0].valid_frames == 0:
        raise DetectionError(
            f"no protocol fits the {len(data)} bytes (no known protocol found a valid frame; "
            f"tried {len(candidates)}: {', '.join(c.protocol for c in candidates)}); check the "
            "baud rate and wiring, "
            "or name the protocol with --protocol NAME (see `orientbridge ports`)"
        )
    best = candidates[0]
    if best.confidence < min_confidence:  # below the threshold nothing fits, however close
        raise DetectionError(
            f"no protocol fits with confidence (best was {best.describe()}); capture more data "
            "or name the protocol with --protocol NAME"
        )
    rivals = [
        c
        for c in candidates[1:]
        if c.confidence >= min_confidence and c.strength >= best.strength - tie_margin
    ]
    if rivals:
        listed = "; ".join(c.describe() for c in [best, *rivals])
        raise DetectionError(
            f"ambiguous stream, several protocols fit equally well ({listed}); "
            f"choose one with --protocol {best.protocol} or --protocol {rivals[0].protocol}"
        )
    resolved = next(r for r in chosen if r.name == best.protocol)
    return Detection(best.protocol, best.confidence, tuple(candidates), resolved=resolved)


def sniff(port, seconds: float, max_bytes: int = 1 << 16) -> bytes:
    """Read from an open pyserial ``port`` for up to ``seconds`` (or ``max_bytes``)."""
    return b"".join(data for _, data in sniff_chunks(port, seconds, max_bytes))


#: How often a sniff asks whether the bytes so far already leave no doubt (then it stops).
CHECK_EVERY_S = 0.1


def sniff_chunks(
    port, seconds: float, max_bytes: int = 1 << 16, enough=None
) -> list[tuple[int, bytes]]:
    """What an open pyserial ``port`` sends within ``seconds`` (or ``max_bytes``), as
    (t_ns, bytes) chunks: the source's own time on a timed port (``read_chunk``: replay://,
    imusim://), the host's monotonic clock at arrival otherwise, so a reader can keep them.
    ``enough(data)``, asked every `CHECK_EVERY_S`, ends the sniff early when it says so."""
    deadline = time.monotonic() + seconds
    next_check = time.monotonic() + CHECK_EVERY_S
    chunks: list[tuple[int, bytes]] = []
    total = 0
    timed = hasattr(port, "read_chunk")
    while time.monotonic() < deadline and total < max_bytes:
        if enough is not None and chunks and time.monotonic() >= next_check:
            next_check = time.monotonic() + CHECK_EVERY_S
            if enough(b"".join(c for _, c in chunks)):
                break
        if timed:
            got = port.read_chunk(min(0.05, max(0.0, deadline - time.monotonic())))
            t_ns, chunk = got if got else (0, b"")
        else:
            chunk = port.read(max(1, min(4096, port.in_waiting or 1)))
            t_ns = time.monotonic_ns()
        if chunk:
            chunks.append((t_ns, bytes(chunk)))
            total += len(chunk)
        elif getattr(port, "exhausted", False):  # a finite replay or simulation has ended
            break
    return chunks


@dataclass
class Sniffed:
    """A port left open after detection, with what it sent meanwhile, so that nothing is lost:
    `orientbridge.streaming.SampleReader` feeds ``chunks`` (t_ns, bytes) to its parser and its
    recording before it reads the port again. ``t0_ns`` is when sniffing began (host clock)."""

    port: object
    baudrate: int
    chunks: list[tuple[int, bytes]]
    t0_ns: int

    @property
    def data(self) -> bytes:
        return b"".join(data for _, data in self.chunks)

    def close(self) -> None:
        port, self.port = self.port, None
        if port is not None:
            port.close()


def _leaves_no_doubt(found: Detection) -> bool:
    top = found.candidates[0]
    return found.confidence > 0.99 or (
        top.valid_frames >= SURE_FRAMES and 4 * top.failed_frames <= top.valid_frames
    )


def _sure(data: bytes, protocols) -> bool:
    """Whether ``data`` already leaves no doubt (the sniff can stop: the board shows at once)."""
    try:
        return _leaves_no_doubt(detect(data, protocols))
    except DetectionError:
        return False


def _sweep_rates(chosen: list[ResolvedProtocol], baudrate: int | None) -> tuple[int, ...]:
    if baudrate is not None:
        return (baudrate,)
    device_rates = {rate for resolved in chosen for rate in resolved.baud_rates}
    return tuple(r for r in COMMON_BAUD_RATES if r in device_rates) + tuple(
        sorted(device_rates - set(COMMON_BAUD_RATES))
    )


def detect_port(
    url: str,
    baudrate: int | None = None,
    *,
    seconds: float = 1.0,
    protocols: Protocols | None = None,
) -> tuple[Detection, bytes]:
    """Sniff ``url`` (at ``baudrate``, or each common rate when None) and detect its protocol.

    Returns the detection and the bytes read at the chosen rate (the port is closed again);
    `detect_open` keeps the port open instead, so that no byte is lost.
    """
    found, sniffed = detect_open(url, baudrate, seconds=seconds, protocols=protocols)
    sniffed.close()
    return found, sniffed.data


def detect_open(
    url: str,
    baudrate: int | None = None,
    *,
    seconds: float = 1.0,
    protocols: Protocols | None = None,
    open_port=None,
) -> tuple[Detection, Sniffed]:
    """Detect the protocol of ``url`` as `detect_port` does, leaving the port open at the
    chosen rate with the bytes it sent (`Sniffed`). A refusal (`DetectionError`) carries
    ``sniffed``: {rate: chunks} of every rate tried, so a raw recording can keep them too.
    ``open_port(url, baudrate)`` opens the port (default: `orientbridge.ports.open_port`).
    """
    if open_port is None:
        from orientbridge.ports import open_port as _open

        def open_port(u, rate):
            return _open(u, baudrate=rate, timeout=0.05)

    chosen = _chosen(protocols)
    rates = _sweep_rates(chosen, baudrate)
    best: tuple[Detection, Sniffed] | None = None
    errors = []
    by_rate: dict[int, list[tuple[int, bytes]]] = {}
    closest: tuple[Candidate, int] | None = None  # the best failed attempt, for the refusal
    try:
        for rate in rates:
            t0_ns = time.monotonic_ns()
            port = open_port(url, rate)
            try:
                chunks = sniff_chunks(port, seconds, enough=lambda d: _sure(d, chosen))
            except BaseException:
                port.close()
                raise
            by_rate[rate] = chunks
            data = b"".join(c for _, c in chunks)
            if not data:
                port.close()
                break  # a silent line is silent at every rate: no need to wait at the others
            try:
                found = detect(data, chosen)
            except DetectionError as exc:
                port.close()
                errors.append(f"{rate} baud: {exc}")
                top = rank(data, chosen)[0]
                if closest is None or top.confidence > closest[0].confidence:
                    closest = (top, rate)
                continue
            found = dataclasses.replace(found, baudrate=rate)
            if best is None or found.confidence > best[0].confidence:
                if best is not None:
                    best[1].close()
                best = (found, Sniffed(port, rate, chunks, t0_ns))
            else:
                port.close()
            if _leaves_no_doubt(found):
                break
    except BaseException:
        if best is not None:
            best[1].close()
        raise
    if best is not None:
        return best
    error = _refusal(url, rates, errors, by_rate, closest)
    error.sniffed = by_rate
    raise error


def _refusal(url, rates, errors, by_rate, closest) -> DetectionError:
    if not any(chunks for chunks in by_rate.values()):
        return DetectionError(
            f"nothing received from {url} at {rates[0]} baud; check the "
            "wiring and power, and name a polled device (it sends nothing unasked) with "
            "--protocol NAME, e.g. --protocol bno055"
        )
    if len(errors) == 1:
        return DetectionError(errors[0])
    near = ""
    if closest is not None and closest[0].valid_frames:
        near = f"; closest: {closest[0].describe()} at {closest[1]} baud"
    return DetectionError(
        f"no protocol recognised in what {url} sent at any of {len(rates)} baud rates "
        f"({', '.join(map(str, rates))}){near}; check the wiring and power, or name the "
        "protocol and rate, e.g. --protocol witmotion --baud 9600"
    )
