"""A clean stop on Ctrl-C or SIGTERM: the training loops finish the iteration in flight, then write
their atomic checkpoint and export as at the end of a run, instead of losing up to ``save_interval``
iterations.

The handler only sets a flag (the loops check it between iterations): writing a checkpoint from
inside a signal handler could interrupt a half-written one or a CUDA call. A second signal while
the first is pending raises KeyboardInterrupt at once, for a user who does not want to wait.
"""

from __future__ import annotations

import os
import signal
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


_ACTIVE: list["StopOnSignal"] = []  # the handlers installed now, innermost last


def signal_pending() -> str | None:
  """The name of the signal the innermost active StopOnSignal caught (None: none, or none active): for
  loops deep inside a caller that holds the handler (the selector's cell training)."""
  return _ACTIVE[-1].name if _ACTIVE else None


class StopOnSignal:
  """``with StopOnSignal() as stop: ... if stop.requested: ...`` -- ``requested`` is the number of the
  first signal received (None: none). Outside the main thread (where Python cannot install handlers)
  it never triggers."""

  def __init__(self) -> None:
    self.requested: int | None = None
    self._previous: dict[int, object] = {}

  def _handle(self, signum, frame) -> None:
    if self.requested is not None:
      raise KeyboardInterrupt(f"second signal {signal.Signals(signum).name}: stopping without a checkpoint")
    self.requested = signum
    note = (f"\n{signal.Signals(signum).name} received: stopping after this iteration (checkpoint and export "
            "follow; send it again to stop at once)\n")
    try:  # os.write, not print: a print here may interrupt a print of the loop (a reentrant-call error)
      os.write(2, note.encode())
    except OSError:
      pass

  def __enter__(self) -> "StopOnSignal":
    if threading.current_thread() is threading.main_thread():
      for s in STOP_SIGNALS:
        self._previous[s] = signal.signal(s, self._handle)
    _ACTIVE.append(self)
    return self

  def __exit__(self, *exc) -> None:
    for s, handler in self._previous.items():
      signal.signal(s, handler)
    self._previous.clear()
    if self in _ACTIVE:
      _ACTIVE.remove(self)

  @property
  def name(self) -> str | None:
    return None if self.requested is None else signal.Signals(self.requested).name


def exit_status(signum: int | None) -> int:
  """The shell's status of a process a signal stopped (128 + the signal), 0 when none did."""
  return 0 if signum is None else 128 + int(signum)
