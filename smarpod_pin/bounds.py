"""The largest magnitudes the model accepts: one bound per kind of quantity, checked where values enter.

Every length and angle a public function takes is checked against these before any arithmetic
(by the helpers of ``smarpod_pin._validate``: ``length``, ``length_array``, ``angle_array``,
``direction``): a value beyond them is refused with
:class:`~smarpod_pin.exceptions.OutOfRangeError` naming the argument, the value, the bound
and the unit. Beyond them nothing is physically meaningful for a SmarPod in an SEM chamber,
and the arithmetic would overflow (a squared 1e155 m is infinite) or lose every digit to
cancellation (a pivot 1e300 m away turns the platform by 1e284 m) into a wrong answer that
looks valid.

Some arguments have a narrower range, documented with them (a pose translation is within
:data:`smarpod_pin.pose.MAX_TRANSLATION`, a solver tolerance within ``1e-6`` m, a clearance
margin within 1 m...); none has a wider one.
"""

from __future__ import annotations

import math

#: Largest length [m] the model accepts, in magnitude: any coordinate, size, distance, actuator or
#: joint value, pivot, margin. The SmarPod's chamber is well under a metre across: a larger value
#: is a unit slip (millimetres given as metres).
MAX_LENGTH: float = 2.0
#: Largest angle [rad] the model accepts, in magnitude: two turns.
MAX_ANGLE: float = 4.0 * math.pi

__all__ = ["MAX_ANGLE", "MAX_LENGTH"]
