"""`orientbridge convert`: convert one orientation between representations.

    orientbridge convert --from euler:ZYX --degrees 90 30 0 --to quat
    orientbridge convert --from quat 0.707 0 0 0.707 --to euler:xyz,matrix,rotvec

Inputs: ``quat`` (w x y z), ``xyzw`` (x y z w, ROS/scipy order), ``matrix`` (9 numbers, row
major), ``rotvec`` (3 numbers), ``axis-angle`` (x y z angle), ``euler:SEQ`` (3 angles; SEQ as
in scipy: uppercase intrinsic, lowercase extrinsic). Angles typed are radians unless
``--degrees``. Outputs print angles in degrees (and radians), vectors in radians.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys

import numpy as np

from orientbridge.cli.common import CliError
from orientbridge.rotation import (
    EULER_SEQUENCES,
    axis_angle_to_quat,
    euler_to_quat,
    from_xyzw,
    gimbal_margin,
    matrix_to_quat,
    quat_canonical,
    quat_to_axis_angle,
    quat_to_euler,
    quat_to_matrix,
    quat_to_rotvec,
    rotvec_to_quat,
    to_xyzw,
)
from orientbridge.rotation.matrix import rotation_error_scalar

INPUTS = {
    "quat": (4, "w x y z"),
    "xyzw": (4, "x y z w"),
    "matrix": (9, "m00 m01 m02 m10 m11 m12 m20 m21 m22 (row major)"),
    "rotvec": (3, "x y z (angle * unit axis)"),
    "axis-angle": (4, "axis x y z, then the angle"),
    "euler": (3, "three angles in the order of the sequence"),
}
OUTPUTS = ("quat", "xyzw", "matrix", "rotvec", "axis-angle", "euler")
DEFAULT_TO = "quat,matrix,rotvec,axis-angle,euler:ZYX"
#: Default warning band (degrees) around the Euler singularity: within it the first and third
#: angles are ill-conditioned (1e-9 of quaternion noise moves them by degrees).
DEFAULT_WARN_MARGIN_DEG = 1.0
#: A typed matrix further than this from orthonormal (max |M M^T - I|) is refused; closer ones
#: (e.g. typed with 3 decimals) are replaced by the nearest rotation, with a note.
MATRIX_REFUSE = 0.05

_NEGATIVE_NUMBER = re.compile(
    r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf|infinity|nan)$", re.IGNORECASE
)

_KINDS_HELP = "quat, xyzw, matrix, rotvec, axis-angle or euler:SEQ (e.g. euler:ZYX)"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "convert",
        help="convert one orientation between representations",
        description=(
            "Convert one orientation between quaternion (w x y z or x y z w), rotation "
            "matrix, rotation vector, axis-angle and Euler angles (all 24 sequences), with a "
            "gimbal-lock warning for Euler outputs near their singularity."
        ),
        epilog=(
            "examples:\n"
            "  orientbridge convert --from euler:ZYX --degrees 90 30 0 --to quat\n"
            "  orientbridge convert --from quat 0.707 0 0 0.707 --to euler:xyz,matrix,rotvec\n"
            "  orientbridge convert --from axis-angle 0 0 1 90 --degrees --to xyzw"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--from",
        dest="source",
        nargs="+",
        required=True,
        action=_Once,
        metavar="KIND",
        help=f"input kind ({_KINDS_HELP}), optionally followed by its numbers",
    )
    p.add_argument("values", nargs="*", metavar="NUMBER", help="the input numbers")
    p.add_argument(
        "--to",
        default=DEFAULT_TO,
        metavar="KIND[,KIND...]",
        help=f"comma-separated outputs: quat, xyzw, matrix, rotvec, axis-angle, euler:SEQ "
        f"(default {DEFAULT_TO})",
    )
    p.add_argument(
        "--degrees", action="store_true", help="input angles are in degrees (default radians)"
    )
    p.add_argument(
        "--lock-margin",
        type=float,
        default=DEFAULT_WARN_MARGIN_DEG,
        metavar="DEG",
        help="warn when an Euler output's middle angle is within DEG degrees of gimbal lock "
        f"(default {DEFAULT_WARN_MARGIN_DEG})",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    # argparse (3.11, 3.12) reads only -5 and -0.5 as negative numbers, so a typed -1e-3 or
    # -inf was "unrecognized arguments"; this subcommand has no option that looks like a
    # number, so every token that reads as a negative float is a value (as in Python 3.13).
    p._negative_number_matcher = _NEGATIVE_NUMBER
    p.set_defaults(func=run)


class _Once(argparse.Action):
    """An option given once: a second --from would silently replace the first."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(namespace, self.dest, None) is not None:
            raise argparse.ArgumentError(
                self,
                "given twice; convert takes one input: type --from KIND NUMBERS once "
                "(e.g. --from quat 1 0 0 0)",
            )
        setattr(namespace, self.dest, values)


#: input kinds that hold angles (what --degrees applies to)
ANGLE_INPUTS = ("euler", "rotvec", "axis-angle")


def _numbers(tokens: list[str]) -> list[float]:
    out = []
    for tok in tokens:
        try:
            value = float(tok)
        except ValueError:
            raise CliError(f"{tok!r} is not a number; give the input as plain numbers") from None
        if not math.isfinite(value):
            raise CliError(f"{tok!r} is not a finite number; give finite values")
        out.append(value)
    return out


def _split_kind(text: str, role: str) -> tuple[str, str | None]:
    """'euler:ZYX' -> ('euler', 'ZYX'); 'quat' -> ('quat', None); refuses unknown kinds."""
    kind, _, seq = text.partition(":")
    kind = kind.strip().lower()
    if kind in ("axis_angle", "axisangle"):
        kind = "axis-angle"
    if kind in ("wxyz",):
        kind = "quat"
    if kind == "quat" and seq.lower() in ("xyzw",):
        kind, seq = "xyzw", ""
    if kind == "quat" and seq.lower() in ("wxyz",):
        seq = ""
    known = INPUTS if role == "--from" else OUTPUTS
    if kind not in known:
        raise CliError(f"unknown {role} kind {text!r}; use {_KINDS_HELP}")
    if kind == "euler":
        if not seq:
            raise CliError(
                f"{role} euler needs a sequence, e.g. euler:ZYX (intrinsic yaw, pitch, roll) "
                "or euler:xyz (extrinsic)"
            )
        if seq not in EULER_SEQUENCES:
            raise CliError(
                f"unknown Euler sequence {seq!r} in {text!r}; use three axis letters, all "
                "uppercase for intrinsic (e.g. euler:ZYX) or all lowercase for extrinsic "
                "(e.g. euler:xyz), consecutive axes different"
            )
        return kind, seq
    if seq:
        raise CliError(f"{role} {kind} takes no ':{seq}' suffix; type just {kind}")
    return kind, None


def read_input(kind: str, seq: str | None, values: list[float], degrees: bool, notes: list[str]):
    """The canonical unit quaternion of the typed orientation."""
    count, layout = INPUTS[kind]
    if len(values) != count:
        example = {
            "quat": "1 0 0 0",
            "xyzw": "0 0 0 1",
            "matrix": "1 0 0 0 1 0 0 0 1",
            "rotvec": "0 0 1.5708",
            "axis-angle": "0 0 1 90 --degrees",
            "euler": "90 30 0 --degrees",
        }[kind]
        name = f"euler:{seq}" if kind == "euler" else kind
        raise CliError(
            f"--from {name} needs {count} numbers ({layout}), got {len(values)}; "
            f"e.g. --from {name} {example}"
        )
    scale = math.pi / 180.0 if degrees else 1.0
    try:
        if kind in ("quat", "xyzw"):
            big = max(abs(v) for v in values)
            if big == 0.0:
                raise CliError("the quaternion is zero; a rotation needs e.g. 1 0 0 0 (identity)")
            # scaled by the largest component first: 1e200 or 1e-200 entries square out of range
            q = np.array(values) / big
            q = q if kind == "quat" else from_xyzw(q)
            n = float(np.linalg.norm(q))
            if abs(n * big - 1.0) > 1e-9:
                notes.append(f"normalised the input quaternion (its norm was {n * big:.6g})")
            return quat_canonical(q / n)
        if kind == "matrix":
            m = np.array(values).reshape(3, 3)
            err, det = rotation_error_scalar(*values)
            if det <= 0.0:
                raise CliError(
                    f"the matrix has determinant {det:.4g}; a rotation matrix has determinant "
                    "+1 (rows and columns orthonormal, right-handed)"
                )
            if err > MATRIX_REFUSE:
                raise CliError(
                    f"the matrix is not a rotation (max |M M^T - I| = {err:.3g}); type the 9 "
                    "entries of an orthonormal matrix, row by row"
                )
            if err > 1e-6:
                notes.append(f"used the nearest rotation matrix (max |M M^T - I| was {err:.2g})")
            return matrix_to_quat(m, orthonormalize=True)
        if kind == "rotvec":
            return quat_canonical(rotvec_to_quat([v * scale for v in values]))
        if kind == "axis-angle":
            axis = values[:3]
            if not any(axis):
                raise CliError("the axis is (0, 0, 0); give a direction, e.g. 0 0 1")
            return quat_canonical(axis_angle_to_quat(axis, values[3] * scale))
        return quat_canonical(euler_to_quat(seq, [v * scale for v in values]))
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _fmt(values, width=10, digits=6) -> str:
    # round first so that -1e-17 prints as 0.000000, not -0.000000
    flat = np.asarray(values, dtype=float).ravel()
    return " ".join(f"{round(float(v), digits) + 0.0:{width}.{digits}f}" for v in flat)


def _euler_words(seq: str) -> str:
    kind = "intrinsic (body axes)" if seq.isupper() else "extrinsic (fixed axes)"
    if seq == "ZYX":
        return f"{kind}: yaw, pitch, roll"
    return kind


def run(args) -> int:
    source = args.source
    kind, seq = _split_kind(source[0], "--from")
    if args.degrees and kind not in ANGLE_INPUTS:
        raise CliError(
            f"--degrees applies to angles (--from {', '.join(ANGLE_INPUTS)}); --from {kind} "
            "holds none: leave --degrees out"
        )
    values = _numbers(source[1:] + args.values)
    notes: list[str] = []
    q = read_input(kind, seq, values, args.degrees, notes)
    if not args.lock_margin >= 0.0:
        raise CliError("--lock-margin is a band in degrees and must be >= 0, e.g. 1")
    outputs = [t.strip() for t in args.to.split(",") if t.strip()]
    if not outputs:
        raise CliError(f"--to needs at least one output kind, e.g. --to {DEFAULT_TO}")
    parsed = [(text, *_split_kind(text, "--to")) for text in outputs]
    results: dict[str, object] = {}
    lines: list[str] = []
    warnings: list[str] = []
    for _text, out_kind, out_seq in parsed:
        if out_kind == "quat":
            results["quat_wxyz"] = q.tolist()
            lines.append(f"quat (w, x, y, z):  {_fmt(q)}")
        elif out_kind == "xyzw":
            xyzw = to_xyzw(q)
            results["quat_xyzw"] = xyzw.tolist()
            lines.append(f"quat (x, y, z, w):  {_fmt(xyzw)}")
        elif out_kind == "matrix":
            m = quat_to_matrix(q)
            results["matrix"] = m.tolist()
            lines.append("matrix (rows):")
            lines.extend(f"  [{_fmt(row)} ]" for row in m)
        elif out_kind == "rotvec":
            rv = quat_to_rotvec(q)
            results["rotvec_rad"] = rv.tolist()
            lines.append(
                f"rotvec (rad):       {_fmt(rv)}   "
                f"(|rotvec| = {math.degrees(float(np.linalg.norm(rv))):.4f} deg)"
            )
        elif out_kind == "axis-angle":
            axis, angle = quat_to_axis_angle(q)
            results["axis_angle"] = {"axis": axis.tolist(), "angle_deg": math.degrees(angle)}
            lines.append(
                f"axis-angle:         axis {_fmt(axis)}   angle {math.degrees(angle):.4f} deg"
            )
        else:
            angles, locked = quat_to_euler(q, out_seq)
            margin = math.degrees(float(gimbal_margin(q, out_seq)))
            deg = np.degrees(angles)
            results[f"euler_{out_seq}_deg"] = deg.tolist()
            lines.append(
                f"euler {out_seq} (deg):    {_fmt(deg, 11, 4)}   "
                f"[{_euler_words(out_seq)}; rad {_fmt(angles, 9, 6).strip()}]"
            )
            if bool(locked) or margin <= args.lock_margin:
                middle = "+-90" if out_seq[0].lower() != out_seq[2].lower() else "0 or 180"
                msg = (
                    f"euler {out_seq} is {margin:.4g} deg from gimbal lock (middle angle at "
                    f"{middle} deg): the first and third angles turn about nearly the same "
                    "axis, so only their sum or difference is well defined"
                )
                if locked:
                    msg += "; the third angle was set to 0 and the first carries the rotation"
                warnings.append(msg)
    if args.json:
        payload = {"input": {"kind": source[0], "values": values, "degrees": args.degrees}}
        payload.update(results)
        payload["notes"] = notes
        payload["warnings"] = warnings
        print(json.dumps(payload))
    else:
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
        for line in lines:
            print(line)
    for msg in warnings:
        print(f"warning: {msg}", file=sys.stderr)
    return 0
