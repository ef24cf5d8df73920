"""uavsim: headless physics-based simulation of reconnaissance UAVs.

Everything that touches PyBullet or the user lives here: the world, vehicle bodies and
rotor forces, controllers, the raycast sensor, the mission loop, scenario files,
outputs, figures and the ``uavsim`` command. Pure maths lives in :mod:`models` and
:mod:`planner`.

A simulation is single-threaded by design and sweeps run one process per core, so
unless the user says otherwise, BLAS gets one thread: its threads only contend with
the other processes (a 220 000-element dot product measured 40x slower with them on a
2-core machine). This takes effect when ``uavsim`` is imported before numpy, as in the
``uavsim`` command and its sweep workers.
"""

from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

__version__ = "0.1.0"
