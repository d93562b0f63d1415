"""Suite-wide settings.

- Under CI (``CI`` set) hypothesis runs derandomized, so a run is repeatable. Locally, hypothesis
  keeps exploring new examples on every run; a failure it finds is printed with the seed to
  reproduce it (``pytest --hypothesis-seed=N``).
- Ctrl-C is Ctrl-C: a suite started in the background of a non-interactive shell (``pytest &``,
  ``nohup``) inherits SIGINT *ignored*, and so would every command it starts; the tests that
  press Ctrl-C (on this process or on a subprocess) would then wait forever. The default
  handler is put back, which also gives the subprocesses the default disposition.
"""

import os
import signal

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
