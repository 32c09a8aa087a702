"""The virtual clock of a virtual device: virtual seconds, run at real time, faster, or on demand."""

from __future__ import annotations

import math
import threading
import time

from .._validate import real

#: Longest real wait [s] of one blocking step: a blocked call looks again at least this often.
WAIT_SLICE: float = 0.05
#: Largest ``time_scale`` [real s per virtual s] (a virtual second lasts at most this long).
MAX_TIME_SCALE: float = 1000.0


class VirtualClock:
    """Virtual time [s] of one virtual device, from 0 when it is opened.

    ``time_scale`` is the real duration of one virtual second:

    - ``1.0`` (the default): real time, a 2 s move takes 2 s;
    - ``0.01``: a hundred times faster than real time;
    - ``0.0``: on demand. Virtual time stands still except when a call waits on it: a
      blocking ``Move`` (or ``FindReferenceMarks``, ``Calibrate``) jumps it to the end at
      once, :meth:`sleep` and :meth:`advance` move it on. A move started with
      ``wait_for_completion`` false thus stays ``MOVING`` until the clock is advanced past
      its end: deterministic tests, no real waiting.

    Thread-safe: one clock may be read and changed from any thread.

    Args:
        time_scale: Real seconds per virtual second, in [0, 1000].
    """

    def __init__(self, time_scale: float = 1.0) -> None:
        self._lock = threading.Lock()
        self._scale = self._check(time_scale)
        self._virtual0 = 0.0
        self._real0 = time.monotonic()

    @staticmethod
    def _check(value: float) -> float:
        return real("time_scale", value, "real s per virtual s", lo=0.0, hi=MAX_TIME_SCALE)

    def _now(self) -> float:
        if self._scale == 0.0:
            return self._virtual0
        return self._virtual0 + (time.monotonic() - self._real0) / self._scale

    def now(self) -> float:
        """The virtual time [s]."""
        with self._lock:
            return self._now()

    @property
    def time_scale(self) -> float:
        """Real seconds per virtual second (``0``: on demand); settable, virtual time stays continuous."""
        with self._lock:
            return self._scale

    @time_scale.setter
    def time_scale(self, value: float) -> None:
        scale = self._check(value)
        with self._lock:
            self._virtual0 = self._now()
            self._real0 = time.monotonic()
            self._scale = scale

    def advance(self, seconds: float) -> float:
        """Move virtual time on by ``seconds`` [s] (>= 0) without waiting; returns the new time [s].

        Works at any ``time_scale`` (with a running clock it is a jump ahead).
        """
        dt = real("seconds", seconds, "s", lo=0.0)
        with self._lock:
            self._virtual0 += dt
            return self._now()

    def advance_to(self, t: float) -> float:
        """Move virtual time on to ``t`` [s] if it is earlier; returns the new time [s]."""
        with self._lock:
            now = self._now()
            if t > now:
                self._virtual0 += t - now
            return self._now()

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` [s] of virtual time pass: a real sleep of ``seconds * time_scale``, or
        (``time_scale`` 0) an :meth:`advance`."""
        dt = real("seconds", seconds, "s", lo=0.0)
        with self._lock:
            scale = self._scale
            if scale == 0.0:
                self._virtual0 += dt
                return
        time.sleep(dt * scale)

    def real_wait(self, virtual_seconds: float) -> float:
        """Real seconds [s] to wait for ``virtual_seconds`` to pass, at most :data:`WAIT_SLICE`
        (``0`` when the clock runs on demand)."""
        scale = self.time_scale
        if scale == 0.0 or not math.isfinite(virtual_seconds):
            return 0.0 if scale == 0.0 else WAIT_SLICE
        return min(max(virtual_seconds, 0.0) * scale, WAIT_SLICE)

    def __repr__(self) -> str:
        return f"VirtualClock(time_scale={self.time_scale:g})"
