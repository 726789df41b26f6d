"""Signals during a replay, and worker processes that never outlive their parent.

**Stop signals.** SIGINT (Ctrl-C), SIGTERM (``timeout``, ``kill``, systemd) and SIGHUP (a closed
terminal) all end a replay the same way: :class:`StopSignals` notes the first one, the replay
stops reading at the next ping, finishes the chunks in flight, and closes every output (a
valid bag with its ``metadata.yaml``, NPZ rows = bag messages, the PNGs), then raises
:class:`~sss_canonical_ros.replay.summary.ReplayInterrupted` carrying the signal; the command
exits ``128 + signal number`` (130, 143, 129). Signals that come while the outputs are being
closed are noted and ignored: closing is what keeps them valid. SIGKILL cannot be caught: the
bag folder then keeps its ``INCOMPLETE`` marker (io/bags.py) and ``--overwrite`` may replace it.

**Workers.** ``--jobs`` worker processes ignore the stop signals (the parent drains them) and end
with their parent whatever kills it: each asks the kernel for SIGKILL when its parent dies
(``prctl(PR_SET_PDEATHSIG)``, Linux) and, where that is not available or the parent had already
gone, a watcher thread exits the worker once its parent process id changes (re-parenting).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from types import FrameType, TracebackType

__all__ = ["STOP_SIGNALS", "StopSignals", "exit_code_for", "worker_init"]

#: The signals that end a replay cleanly.
STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_WATCH_PERIOD = 0.2  # s between two looks at the parent's pid in a worker


def exit_code_for(signum: int) -> int:
    """The shell's convention, ``128 + signum``: 130 for SIGINT, 143 SIGTERM, 129 SIGHUP.

    >>> exit_code_for(signal.SIGTERM)
    143
    """
    return 128 + int(signum)


class StopSignals:
    """``with StopSignals() as stop:`` notes the first stop signal in :attr:`signum`.

    Handlers are installed only in the main thread (elsewhere Python cannot; the replay then
    stops on KeyboardInterrupt as before) and the previous ones are restored on exit.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, object] = {}

    def _note(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for s in STOP_SIGNALS:
                self._previous[s] = signal.signal(s, self._note)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)  # type: ignore[arg-type]
        self._previous.clear()


def worker_init(parent_pid: int) -> None:
    """Initializer of a worker process: ignore the stop signals, die with ``parent_pid``."""
    for s in STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    _ask_for_parent_death_signal()
    if os.getppid() != parent_pid:  # the parent died before we could ask
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="parent-watch",
                     daemon=True).start()


def _ask_for_parent_death_signal() -> None:
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the watcher thread alone does it
        pass


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(_WATCH_PERIOD)
    os._exit(1)
