"""uavsim: headless physics-based simulation of reconnaissance UAVs.

Everything that touches PyBullet or the user lives here: the world, vehicle bodies and
rotor forces, controllers, the raycast sensor, the mission loop, scenario files,
outputs, figures and the ``uavsim`` command. Pure maths lives in :mod:`models` and
:mod:`planner`.
"""

from __future__ import annotations

__version__ = "0.1.0"
