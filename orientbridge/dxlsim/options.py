"""Options of a simulated bus, shared by the ``dxlsim://`` URL and ``orientbridge simulate``.

`SimOptions.from_query` parses the URL query (grammar in
`orientbridge.ports.urlhandlers.protocol_dxlsim`); `SimOptions.build` makes the `SimBus`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from urllib.parse import parse_qs

from orientbridge.dxlsim.bus import BAUD_TOLERANCE, SimBus
from orientbridge.dxlsim.clock import ManualClock, MonotonicClock
from orientbridge.dxlsim.faults import FaultConfig
from orientbridge.dxlsim.servo import SimServo, protocol_refusal, protocols_spoken
from orientbridge.dynamixel.ids import parse_ids
from orientbridge.dynamixel.models import ServoModel, get_model

DEFAULT_MODEL = "XM430-W350"
KEYS = (
    "ids",
    "model",
    "baud",
    "protocol",
    "drop",
    "corrupt",
    "late",
    "late_ms",
    "overload",
    "overload_after",
    "seed",
    "clock",
    "boot_ms",
    "firmware",
    "pos",
    "name",
)


def parse_models(text: str, ids: list[int]) -> dict[int, ServoModel]:
    """``"XM430-W350"`` for all, or per ID ``"1:XM430-W350,2:XL330-M288"`` (others: default)."""
    if ":" not in text:
        model = _model(text)
        return {dxl_id: model for dxl_id in ids}
    out = {dxl_id: _model(DEFAULT_MODEL) for dxl_id in ids}
    for part in text.split(","):
        key, _, name = part.partition(":")
        try:
            dxl_id = int(key)
        except ValueError:
            raise ValueError(
                f"bad model entry {part!r}; type ID:MODEL, e.g. 1:XM430-W350"
            ) from None
        if dxl_id not in out:
            raise ValueError(f"model given for ID {dxl_id}, which is not in ids={ids}")
        out[dxl_id] = _model(name)
    return out


def parse_positions(text: str, ids: list[int]) -> dict[int, int]:
    """``"1:1024,2:3072"`` -> start positions in raw counts (others start at the centre)."""
    out: dict[int, int] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, _, value = part.partition(":")
        try:
            dxl_id, raw = int(key), int(value)
        except ValueError:
            raise ValueError(f"bad start position {part!r}; type ID:RAW, e.g. 1:1024") from None
        if dxl_id not in ids:
            raise ValueError(f"start position given for ID {dxl_id}, which is not in ids={ids}")
        out[dxl_id] = raw
    return out


def parse_protocols(text: str, ids: list[int], flag: str = "protocol=") -> int | dict | None:
    """``"2"`` for all, or per ID ``"1:1,2:2"`` (others: their model's own); ``""``: None.
    ``flag`` spells the option in messages (``protocol=`` in a URL, ``--protocol `` on the
    command line)."""
    text = text.strip()
    if not text:
        return None
    hint = f"type {flag}1, {flag}2 or per ID {flag}1:1,2:2"
    if ":" not in text:
        return _protocol_number(text, hint)
    out: dict[int, int] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, _, value = part.partition(":")
        try:
            dxl_id = int(key)
        except ValueError:
            raise ValueError(f"bad protocol entry {part!r}; {hint}") from None
        if dxl_id not in ids:
            raise ValueError(f"protocol given for ID {dxl_id}, which is not in ids={ids}")
        out[dxl_id] = _protocol_number(value, hint)
    return out


def _protocol_number(text: str, hint: str) -> int:
    value = text.strip()
    if value not in ("1", "2", "1.0", "2.0"):
        raise ValueError(f"protocol {value!r} is neither 1 nor 2; {hint}")
    return int(float(value))


def baud_value_near(model: ServoModel, baudrate: int) -> int:
    """The Baud Rate item value for ``baudrate``: exact, else the nearest within the UART
    tolerance (a P1 servo's 57,142 bps for a 57,600 host); ValueError lists the valid rates."""
    near = [
        (abs(rate - baudrate), value)
        for value, rate in model.baud_rates.items()
        if abs(rate - baudrate) < BAUD_TOLERANCE * baudrate
    ]
    if near:
        return min(near)[1]
    return model.baud_value(baudrate)


def _model(name: str) -> ServoModel:
    try:
        return get_model(name.strip())
    except KeyError as exc:
        raise ValueError(str(exc.args[0])) from None


@dataclass
class SimOptions:
    """Everything that defines a simulated bus. ``baud`` None: the servos are set to the host
    port's baud rate at open (or keep their factory default if they cannot run at it).
    ``protocol``: 1 or 2 for every servo, or per ID ``{1: 1, 2: 2}`` (absent IDs: the model's
    own); after init ``protocols`` holds each servo's and ``protocol`` the one they all speak
    (None on a mixed bus). ``clock``: ``"real"`` or ``"virtual"`` (a `ManualClock` with
    auto-advance)."""

    ids: list[int] = field(default_factory=lambda: [1])
    models: dict[int, ServoModel] = field(default_factory=dict)
    baud: int | None = None
    protocol: int | dict[int, int] | None = None
    faults: FaultConfig = field(default_factory=FaultConfig)
    clock: str = "real"
    boot_s: float = 0.1
    firmware: int | None = None
    positions: dict[int, int] = field(default_factory=dict)
    name: str | None = None
    #: How messages spell the protocol option (the CLI passes ``"--protocol "``).
    protocol_flag: str = field(default="protocol=", compare=False, repr=False)

    def __post_init__(self):
        if not self.models:
            model = get_model(DEFAULT_MODEL)
            self.models = {dxl_id: model for dxl_id in self.ids}
        for dxl_id, start in self.positions.items():  # a shaft at rest is within one turn
            model = self.models.get(dxl_id) or get_model(DEFAULT_MODEL)
            top = int(model.resolution) - 1
            if not 0 <= start <= top:
                raise ValueError(
                    f"start position {start} of ID {dxl_id} is outside one turn of a "
                    f"{model.name} (0..{top} counts); e.g. {dxl_id}:{int(model.centre)}"
                )
        asked = self.protocol if isinstance(self.protocol, dict) else {}
        unknown = sorted(set(asked) - set(self.ids))
        if unknown:
            raise ValueError(f"protocol given for ID {unknown[0]}, which is not in ids={self.ids}")
        self.protocols: dict[int, int] = {}
        for dxl_id in self.ids:
            model = self.models[dxl_id]
            wanted = asked.get(dxl_id) if isinstance(self.protocol, dict) else self.protocol
            spoken = protocols_spoken(model)
            if wanted is None:
                wanted = spoken[0]
            elif wanted not in spoken:
                flag = self.protocol_flag
                raise ValueError(
                    f"ID {dxl_id}: {protocol_refusal(model, wanted)}; use {flag}{spoken[0]}, "
                    f"per ID {flag}{dxl_id}:{spoken[0]}, or leave it out for the model's own"
                )
            self.protocols[dxl_id] = wanted
        distinct = set(self.protocols.values())
        self.protocol = distinct.pop() if len(distinct) == 1 else None
        if self.clock not in ("real", "virtual"):
            raise ValueError(f"clock={self.clock!r}; use clock=real or clock=virtual")

    @classmethod
    def from_query(cls, query: str, name: str | None = None) -> SimOptions:
        """Parse a URL query string; ValueError says which key is wrong and what to type."""
        params = {k: v[-1] for k, v in parse_qs(query, keep_blank_values=True).items()}
        unknown = sorted(set(params) - set(KEYS))
        if unknown:
            raise ValueError(
                f"unknown dxlsim option(s) {', '.join(unknown)}; known: {', '.join(KEYS)}"
            )
        ids = parse_ids(params.get("ids", "1"))
        if not ids:
            raise ValueError("no servo IDs; type e.g. ids=1,2")
        models = parse_models(params.get("model", DEFAULT_MODEL), ids)
        faults = FaultConfig(
            drop=_float(params, "drop", 0.0),
            corrupt=_float(params, "corrupt", 0.0),
            late=_float(params, "late", 0.0),
            late_s=_float(params, "late_ms", 50.0) / 1000.0,
            overload=frozenset(parse_ids(params.get("overload", ""))),
            overload_after_s=_float(params, "overload_after", 0.0),
            seed=_int(params, "seed", None),
        )
        protocol = parse_protocols(params.get("protocol", ""), ids)
        return cls(
            ids=ids,
            models=models,
            baud=_int(params, "baud", None),
            protocol=protocol,
            faults=faults,
            clock=params.get("clock", "real"),
            boot_s=_float(params, "boot_ms", 100.0) / 1000.0,
            firmware=_int(params, "firmware", None),
            positions=parse_positions(params.get("pos", ""), ids),
            name=params.get("name") or name or None,
        )

    def build(self, host_baudrate: int, match_baud: bool = True) -> SimBus:
        """Make the bus: servos at ``baud`` (or ``host_baudrate``; a model that cannot run at
        that rate keeps its factory default, so that a scan finds it there), wire time at
        ``host_baudrate``."""
        servos = []
        for dxl_id in self.ids:
            model = self.models[dxl_id]
            if self.baud is None and host_baudrate not in model.baud_rates.values():
                baud_value = None  # cannot run at the host's rate: the factory default
            else:
                baud = self.baud or host_baudrate
                try:
                    baud_value = baud_value_near(model, baud)
                except ValueError as exc:
                    raise ValueError(f"baud={baud}: {exc}") from None
            servos.append(
                SimServo(
                    model,
                    dxl_id,
                    firmware=self.firmware,
                    position_raw=self.positions.get(dxl_id),
                    baud_value=baud_value,
                    boot_time_s=self.boot_s,
                    protocol=self.protocols[dxl_id],
                )
            )
        clock = ManualClock(auto_advance=True) if self.clock == "virtual" else MonotonicClock()
        return SimBus(
            servos,
            protocol=self.protocols[self.ids[0]],
            baudrate=host_baudrate,
            clock=clock,
            faults=self.faults,
            match_baud=match_baud,
        )


def _float(params: dict[str, str], key: str, default: float) -> float:
    if key not in params:
        return default
    try:
        return float(params[key])
    except ValueError:
        raise ValueError(f"{key}={params[key]!r} is not a number; type e.g. {key}=0.1") from None


def _int(params: dict[str, str], key: str, default: int | None) -> int | None:
    if key not in params or params[key] == "":
        return default
    try:
        return int(params[key])
    except ValueError:
        raise ValueError(f"{key}={params[key]!r} is not an integer; type e.g. {key}=1") from None
