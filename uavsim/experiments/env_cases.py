"""The cases of ``uavsim bench env`` (names only: the CLI lists them without numpy).

Each case: the environment class, its scenario and its dynamics. The training cases
(class ``TrainingLanes``, :mod:`uavsim.envs.training`) fly a family's mission drawn with
a tuning seed (``FAMILY@SEED``) in lanes, see :data:`TRAINING`; the reference cases
(class ``IndependentLanes``) fly the same lanes in independent processes, see
:data:`INDEPENDENT`.
"""

from __future__ import annotations

__all__ = ["CASES", "INDEPENDENT", "SPEEDUPS", "TRAINING"]

#: case name -> (environment class, scenario, dynamics)
CASES: dict[str, tuple[str, str, str]] = {
    "recon-pybullet": ("ReconEnv", "paper", "pybullet"),
    "recon-kinematic": ("ReconEnv", "paper", "kinematic"),
    "swarm-pybullet": ("ReconParallelEnv", "paper-swarm", "pybullet"),
    "train-kinematic": ("TrainingLanes", "paper-random@1001", "kinematic"),
    "train-kinematic-team": ("TrainingLanes", "patrol-wide@1001", "kinematic"),
    "train-kinematic-1worker": ("TrainingLanes", "paper-random@1001", "kinematic"),
    "train-kinematic-2workers": ("TrainingLanes", "paper-random@1001", "kinematic"),
    "train-kinematic-1independent": ("IndependentLanes", "paper-random@1001", "kinematic"),
    "train-kinematic-2independent": ("IndependentLanes", "paper-random@1001", "kinematic"),
}

#: training case -> (lanes, workers: processes stepping them as ``uavsim train --workers``
#: does, the benchmark's own included; 0: the lanes in the benchmark's process as such)
TRAINING: dict[str, tuple[int, int]] = {
    "train-kinematic": (1, 0),
    "train-kinematic-team": (1, 0),
    "train-kinematic-1worker": (64, 1),
    "train-kinematic-2workers": (64, 2),
}

#: reference case -> (lanes in each process, processes), see
#: :mod:`uavsim.experiments.lanes_reference`: one share of the lanes of
#: ``train-kinematic-2workers``, in one process alone and in two at once
INDEPENDENT: dict[str, tuple[int, int]] = {
    "train-kinematic-1independent": (32, 1),
    "train-kinematic-2independent": (32, 2),
}

#: speed-up reported by ``uavsim bench env`` -> (faster case, slower case)
SPEEDUPS: dict[str, tuple[str, str]] = {
    "2 workers over 1": ("train-kinematic-2workers", "train-kinematic-1worker"),
    "the machine's 2 processes over 1 (the ceiling)": (
        "train-kinematic-2independent",
        "train-kinematic-1independent",
    ),
}
