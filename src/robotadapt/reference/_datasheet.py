"""A force transducer's datasheet figures: the defaults of the sensor model and of ``[transducer]`` tables.

The ATI Mini45 (SI-290-10 calibration) stands for a typical 6-axis load cell; figures that no
datasheet gives are marked as chosen. Plain numbers, no JAX: both the sensor model
(:mod:`robotadapt.reference._transducer`) and the scenario record
(:mod:`robotadapt.reference._transducer_kind`) read them.
"""

import math

MINI45_RANGE = 290.0
"""Calibrated range of the ATI Mini45 in its SI-290-10 calibration, ``F_x, F_y`` (N)."""

MINI45_RESOLUTION = 0.125
"""ATI Mini45 SI-290-10 resolution on ``F_x, F_y``, 1/8 N (ATI's published typical figure)."""

TYPICAL_WHITE_STD = MINI45_RESOLUTION
"""Default white-noise standard deviation (N): the Mini45's resolution read as one sigma."""

TYPICAL_QUANTUM = 2.0 * MINI45_RANGE / 2**16
"""Default quantum (N): a 16-bit converter over the +-290 N range, 8.85e-3 N."""

TYPICAL_COLOURED_STD = 0.05
"""Default coloured-noise standard deviation (N); a chosen typical value (no datasheet figure)."""

TYPICAL_COLOURED_TIME_CONSTANT = 0.05
"""Default correlation time of the coloured noise (s); a chosen typical value."""

TYPICAL_DRIFT_STD = 0.01
"""Default drift intensity (N per sqrt(s)): 0.1 N of random-walk drift after 100 s; chosen."""

TYPICAL_LAG_TIME_CONSTANT = 1.0 / (2.0 * math.pi * 500.0)
"""Default lag time constant (s): a 500 Hz first-order bandwidth (a typical DAQ filter); chosen."""
