"""The command-line contract in one place (docs/cli.md): exit codes, signals, output errors.

`run_guarded` runs a whole command line. Before anything heavy is imported it makes SIGTERM and
SIGHUP raise `Terminated` (as Ctrl-C raises KeyboardInterrupt), so every ``finally`` runs (the
gimbal commands switch torque off there) at any moment, imports included. Whatever then ends the
command becomes one exit status of `EXIT_CODES` and at most one line on stderr:

- a `CliError` (a refusal that says what to type instead): its line and its status;
- Ctrl-C, SIGTERM, SIGHUP: 130, 143, 129, quietly (the command has said what it kept);
- stdout's reader going away (``| head``): quietly, 141, as ``yes | head``;
- any other error writing stdout (``> /dev/full``, ``>&-``): one line, status 1;
- anything unexpected: one line naming it, status 1 (``ORIENTBRIDGE_TRACEBACK=1`` shows where).

Data goes to stdout, messages to stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import os
import signal
import sys
from collections.abc import Callable

from orientbridge.cli.common import CliError

OK = 0
FAILURE = 1  # a runtime failure, "no sample decoded" included
USAGE = 2  # a bad argument, a file that would be overwritten: nothing was done
SERVO_BUS = 3  # the servo port will not open or is in use, a servo is missing or failing
IMU_SOURCE = 4  # the IMU port will not open, is in use or vanished; a log that cannot be read
BROKEN_PIPE = 128 + 13  # stdout's reader went away (SIGPIPE's number, as `yes | head` reports)

#: the exit status of each signal that ends a command: 128 + its number, as a shell reports it
SIGNAL_STATUS = {signal.SIGINT: 130}
for _name in ("SIGTERM", "SIGHUP"):
    if hasattr(signal, _name):
        SIGNAL_STATUS[getattr(signal, _name)] = 128 + int(getattr(signal, _name))
#: the signals that raise `Terminated` (SIGINT raises KeyboardInterrupt, as always)
EXIT_SIGNALS = tuple(sig for sig in SIGNAL_STATUS if sig != signal.SIGINT)

EXIT_CODES = (
    (OK, "done"),
    (FAILURE, "runtime failure (including: no sample decoded)"),
    (USAGE, "usage error (bad argument, unknown name, a log that would be overwritten)"),
    (SERVO_BUS, "servo bus (port will not open or is in use, servo missing or failing)"),
    (IMU_SOURCE, "IMU port or source (will not open, in use, vanished; an unreadable log)"),
    (130, "SIGINT (Ctrl-C)"),
    (143, "SIGTERM (kill, systemd stop)"),
    (129, "SIGHUP (the terminal closed)"),
    (BROKEN_PIPE, "stdout's reader went away (| head): ends quietly, as yes | head does"),
)

EPILOG = (
    "exit status:\n"
    + "".join(f"  {code:<4} {text}\n" for code, text in EXIT_CODES)
    + "stdout carries data, stderr messages; the contract: docs/cli.md"
)

#: set to show the traceback of an unexpected error (for a bug report)
TRACEBACK_ENV = "ORIENTBRIDGE_TRACEBACK"


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM or SIGHUP, so that ``finally`` blocks run (torque
    off, recording closed). ``status`` is 128 + the signal's number (143, 129)."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(signum)
        self.signum = int(signum)
        self.status = 128 + int(signum)


#: what a command catches to end on a signal with its summary said (then `interrupted_status`)
INTERRUPTS = (KeyboardInterrupt, Terminated)


def interrupted_status(exc: BaseException) -> int:
    """The exit status for one of `INTERRUPTS`: 130 for Ctrl-C, 143 / 129 for SIGTERM / SIGHUP."""
    return exc.status if isinstance(exc, Terminated) else SIGNAL_STATUS[signal.SIGINT]


def _raise_terminated(signum, frame):
    raise Terminated(signum)


@contextlib.contextmanager
def handling(signals, handler):
    """While active, ``handler`` receives ``signals``; the previous handlers come back after.
    Outside the main thread (where Python refuses signal handlers) signals are left alone."""
    previous = {}
    try:
        for sig in signals:
            previous[sig] = signal.signal(sig, handler)
    except ValueError:
        pass
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def terminating():
    """While active, SIGTERM and SIGHUP raise `Terminated`; Ctrl-C raises KeyboardInterrupt."""
    return contextlib.ExitStack() if _installed else handling(EXIT_SIGNALS, _raise_terminated)


@contextlib.contextmanager
def signals_held():
    """While active, Ctrl-C, SIGTERM and SIGHUP are noted instead of raised, so that what they
    would interrupt (the torque-off) completes. Yields the list of signals that came; the caller
    ends with the first one's status (`status_of`)."""
    caught: list[int] = []

    def note(signum, frame):
        caught.append(signum)

    with handling(SIGNAL_STATUS, note):
        yield caught


def ignore_exit_signals() -> None:
    """Ignore Ctrl-C, SIGTERM and SIGHUP from now on: the command has ended and its status is
    set; a signal during the interpreter's own exit would otherwise print a traceback there."""
    for sig in SIGNAL_STATUS:
        with contextlib.suppress(ValueError, OSError):
            signal.signal(sig, signal.SIG_IGN)


def status_of(signum: int) -> int:
    return SIGNAL_STATUS.get(signum, 128 + int(signum))


# --------------------------------------------------------------------------- --help


class HelpFormatter(argparse.HelpFormatter):
    """Wraps descriptions and epilogs to the terminal, but keeps a paragraph whose lines are
    indented (examples, the exit-status table) as it is written."""

    def _fill_text(self, text, width, indent):
        paragraphs = text.split("\n\n")
        out = []
        for para in paragraphs:
            lines = para.splitlines()
            if any(line.startswith(" ") for line in lines):
                out.append("\n".join(indent + line for line in lines))
            else:
                out.append(super()._fill_text(para, width, indent))
        return "\n\n".join(out)


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser whose ``lazy_epilog()`` (if set) is added to its --help when asked
    for: a list that is costly to build (every protocol's devices) is built only then."""

    lazy_epilog: Callable[[], str] | None = None

    def format_help(self):
        if self.lazy_epilog is not None:
            extra, self.lazy_epilog = self.lazy_epilog(), None
            self.epilog = f"{extra}\n\n{self.epilog}" if self.epilog else extra
        return super().format_help()


def apply_help(parser: argparse.ArgumentParser) -> None:
    """Give ``parser`` and every subcommand parser below it the exit-status epilog."""
    parser.formatter_class = HelpFormatter
    parser.epilog = f"{parser.epilog}\n\n{EPILOG}" if parser.epilog else EPILOG
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):
                apply_help(sub)


# --------------------------------------------------------------------------- stdout


class OutputError(OSError):
    """Writing stdout failed for another reason than its reader going away (a full disk,
    a closed descriptor): the command ends with one line and status 1."""


class StdoutGone(BrokenPipeError):
    """Stdout's reader went away (``| head``): the command ends quietly."""


class _GuardedStdout:
    """sys.stdout as the commands see it: failures of the real one become `StdoutGone`
    (EPIPE) or `OutputError` (anything else), so they are told apart from other OSErrors.
    ``None`` stands for a closed descriptor (``>&-``): writing to it is an EBADF."""

    def __init__(self, inner):
        self._inner = inner
        #: the reader went away: every later write raises `StdoutGone` again, and the command
        #: ends with BROKEN_PIPE even if it caught the first one to finish its own clean-up
        self.gone = False
        #: the first other failure (a full disk): reported once, even if a clean-up caught it
        self.failed: OutputError | None = None

    def _call(self, name, *args):
        return self._call_on(self._inner, name, *args)

    def _call_on(self, stream, name, *args):
        if stream is None:
            self.failed = self.failed or OutputError(errno.EBADF, "stdout is closed")
            raise self.failed
        if self.gone:
            raise StdoutGone(errno.EPIPE, "stdout's reader went away")
        try:
            return getattr(stream, name)(*args)
        except OSError as exc:
            if isinstance(exc, BrokenPipeError) or exc.errno == errno.EPIPE:
                stdout_gone()
                raise StdoutGone(errno.EPIPE, "stdout's reader went away") from None
            failure = OutputError(exc.errno, exc.strerror or str(exc))
            self.failed = self.failed or failure
            raise failure from None

    def write(self, text):
        return self._call("write", text)

    def flush(self):
        if self._inner is None:
            return None  # nothing was written, so nothing failed (`record ... >&-` is fine)
        return self._call("flush")

    def isatty(self):
        return self._inner is not None and self._inner.isatty()

    def fileno(self):
        if self._inner is None:
            raise OutputError(errno.EBADF, "stdout is closed")
        return self._inner.fileno()

    def writable(self):
        return True

    @property
    def encoding(self):
        return getattr(self._inner, "encoding", "utf-8")

    @property
    def buffer(self):
        """The binary stream under stdout, its failures told apart the same way."""
        inner = getattr(self._inner, "buffer", None)
        return None if inner is None else _GuardedBuffer(self, inner)

    def __getattr__(self, name):
        return getattr(self._inner, name)


class _GuardedBuffer:
    """``sys.stdout.buffer`` as the commands see it (bulk writers write bytes there)."""

    def __init__(self, text: _GuardedStdout, inner):
        self._text = text
        self._raw = inner

    def write(self, data):
        """Write all of ``data``: a raw stream may take part of it (a pipe whose reader is
        slow), and the rest is written after, never dropped; a reader gone meanwhile is
        `StdoutGone` at the next part."""
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            wrote = self._text._call_on(self._raw, "write", view[done:])
            if wrote is None:  # a non-blocking stream that took nothing now
                continue
            done += wrote
        return done

    def flush(self):
        return self._text._call_on(self._raw, "flush")

    def __getattr__(self, name):
        return getattr(self._raw, name)


def stdout_gone() -> None:
    """For a command that caught stdout's reader going away to finish its own clean-up: the
    command still ends with BROKEN_PIPE, and nothing more is written there."""
    if isinstance(sys.stdout, _GuardedStdout):
        sys.stdout.gone = True
    quiet_stdout()


def quiet_stdout() -> None:
    """Stop writing to stdout's descriptor (its reader went away, or it failed): what is still
    buffered goes to /dev/null, so that Python's own flush at exit has nothing to complain of.
    Only when stdout is descriptor 1 (a caller that replaced sys.stdout keeps its own)."""
    stream = sys.stdout._inner if isinstance(sys.stdout, _GuardedStdout) else sys.stdout
    try:
        if stream is None or stream.fileno() != 1:
            return
    except (AttributeError, OSError, ValueError):
        return
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)


def _occupy_closed_descriptors() -> dict[int, bool]:
    """Descriptors 0-2 that were closed (``>&-``) get /dev/null, so that no file or port this
    command opens lands on them (and is then written by a stray print). Returns which were."""
    closed = {}
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
            closed[fd] = False
        except OSError:
            closed[fd] = True
    for fd in (0, 1, 2):
        if closed[fd]:
            with contextlib.suppress(OSError):
                got = os.open(os.devnull, os.O_RDWR)
                if got != fd:
                    os.dup2(got, fd)
                    os.close(got)
    return closed


# --------------------------------------------------------------------------- the guard

_installed = False


def run_guarded(command_of: Callable[[], str], body: Callable[[], int]) -> int:
    """Run ``body`` (parse the arguments, run the subcommand) under the contract; the exit status.

    ``command_of()`` names the subcommand for the one-line messages (it may not be known until
    the arguments are parsed).
    """
    global _installed
    outer = _installed
    saved = sys.stdout, sys.stderr
    try:  # the handlers go in inside the try: a Ctrl-C at any moment from here is handled
        with contextlib.ExitStack() as stack:
            if not outer:
                stack.enter_context(handling(EXIT_SIGNALS, _raise_terminated))
                _installed = True
            closed = _occupy_closed_descriptors()
            if closed[2] or sys.stderr is None:
                sys.stderr = open(os.devnull, "w")  # noqa: SIM115 (lives as long as the process)
            sys.stdout = _GuardedStdout(None if closed[1] or sys.stdout is None else sys.stdout)
            status = body()
            sys.stdout.flush()
            if sys.stdout.failed is not None:  # caught by a clean-up that had more to do
                raise sys.stdout.failed
            return BROKEN_PIPE if sys.stdout.gone else int(status or 0)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2, said)
        with contextlib.suppress(OSError):
            sys.stdout.flush()
        return exc.code if isinstance(exc.code, int) else USAGE
    except CliError as exc:
        _say(f"{_prefix(command_of())}: error: {exc}")
        return exc.status
    except KeyboardInterrupt:
        return SIGNAL_STATUS[signal.SIGINT]
    except Terminated as exc:
        return exc.status
    except BrokenPipeError:  # StdoutGone, or an output's own write to stdout's pipe
        stdout_gone()
        return BROKEN_PIPE
    except OutputError as exc:
        quiet_stdout()
        _say(f"{_prefix(command_of())}: error: cannot write the output: {exc.strerror}")
        return FAILURE
    except Exception as exc:
        if os.environ.get(TRACEBACK_ENV):
            import traceback

            traceback.print_exc()
        _say(
            f"{_prefix(command_of())}: error: unexpected {type(exc).__name__}: {exc}"
            f" (a bug: please report it; {TRACEBACK_ENV}=1 shows where)"
        )
        return FAILURE
    finally:
        _installed = outer
        sys.stdout, sys.stderr = saved
        if saved[0] is not None:
            try:  # now, not in Python's own flush at exit, which would print a traceback
                saved[0].flush()
            except (OSError, ValueError):
                quiet_stdout()


def _prefix(command: str | None) -> str:
    return f"orientbridge {command}" if command else "orientbridge"


def _say(line: str) -> None:
    with contextlib.suppress(OSError, ValueError):
        print(line, file=sys.stderr, flush=True)
