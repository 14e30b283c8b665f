"""Seeded perturbations of a grasp trial: pose noise in the grasp frame and friction variation.

Sim labels should reward grasps that survive the errors a real robot makes, so
every trial of ``simlabel`` runs the candidate slightly off its nominal pose and
with a different friction. The figures are those of issue 8 (pose noise of about
5 mm and 5°, friction variation): the translation is an isotropic Gaussian whose
RMS length is ``position_rms``, the rotation a rotation vector with RMS angle
``angle_rms``, both in the grasp frame; friction is scaled uniformly in
``friction_range``.

The evaluation's optional execution noise (``grasplab eval --pose-noise M,DEG``) is
the same pose noise without the friction variation (:meth:`PerturbationConfig.pose_only`),
drawn once per attempt from :func:`attempt_seed`.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from core.transforms import make_transform

MAX_POSE_NOISE_M = 0.05  # m RMS; more is a unit mistake (mm typed as m) rather than noise
MAX_POSE_NOISE_DEG = 45.0  # degrees RMS


@dataclass(frozen=True)
class PerturbationConfig:
    """Noise of a perturbed trial.

    Attributes:
        position_rms: RMS translation of the grasp, m (issue 8: ~5 mm).
        angle_rms: RMS rotation angle of the grasp, rad (issue 8: ~5°).
        friction_range: (low, high) uniform range of the friction scale factor.
    """

    position_rms: float = 0.005
    angle_rms: float = float(np.deg2rad(5.0))
    friction_range: tuple[float, float] = (0.7, 1.3)

    def __post_init__(self) -> None:
        for name in ("position_rms", "angle_rms"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"PerturbationConfig.{name}: expected a non-negative number, got {value}")
        low, high = self.friction_range
        if not 0 < low <= high:
            raise ValueError(f"PerturbationConfig.friction_range: expected 0 < low <= high, got {self.friction_range}")

    @classmethod
    def pose_only(cls, position_rms: float, angle_rms_deg: float) -> PerturbationConfig:
        """Pose noise of ``position_rms`` m and ``angle_rms_deg`` degrees RMS, friction unchanged."""
        return cls(position_rms=position_rms, angle_rms=float(np.deg2rad(angle_rms_deg)), friction_range=(1.0, 1.0))


@dataclass(frozen=True)
class Perturbation:
    """One trial's perturbation.

    Attributes:
        T_grasp_perturbed: (4, 4) the perturbed grasp frame in the nominal grasp frame.
        friction_scale: factor on every lateral friction coefficient.
    """

    T_grasp_perturbed: npt.NDArray[np.float64]
    friction_scale: float

    def apply(self, T_world_grasp: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """(4, 4) the perturbed grasp pose."""
        return np.asarray(T_world_grasp, dtype=np.float64) @ self.T_grasp_perturbed


def sample_perturbation(rng: np.random.Generator, config: PerturbationConfig | None = None) -> Perturbation:
    """Draw one perturbation from ``rng``."""
    config = config or PerturbationConfig()
    translation = rng.normal(size=3) * config.position_rms / np.sqrt(3.0)
    rotvec = rng.normal(size=3) * config.angle_rms / np.sqrt(3.0)
    friction = float(rng.uniform(*config.friction_range))
    T = make_transform(Rotation.from_rotvec(rotvec).as_matrix(), translation)
    return Perturbation(T, friction)


def trial_seed(seed: int, scene: str, key: str, trial: int) -> list[int]:
    """Seed sequence of one trial: independent of the worker and the order trials run in."""
    return [int(seed), zlib.crc32(scene.encode()), zlib.crc32(key.encode()), int(trial)]


EVAL_NOISE_STREAM = 0x5EED  # keeps the eval's noise stream apart from its other per-round draws


def attempt_seed(seed: int, round_index: int, attempt: int) -> list[int]:
    """Seed sequence of one evaluation attempt's execution noise (any backend, any order)."""
    return [int(seed), int(round_index), int(attempt), EVAL_NOISE_STREAM]


def parse_pose_noise(text: str) -> tuple[float, float]:
    """``"M,DEG"`` -> (position RMS in m, angle RMS in degrees), e.g. ``"0.003,3"``.

    Raises:
        ValueError: not two comma-separated numbers, negative or not finite, or out of
            range (M over ``MAX_POSE_NOISE_M`` is almost surely millimetres typed as metres).
    """
    expected = "expected M,DEG (RMS metres and degrees, e.g. 0.003,3)"
    try:
        position, angle = (float(part) for part in str(text).split(","))
    except ValueError:  # not numbers, or not exactly two of them
        raise ValueError(f"{expected}, got {text!r}") from None
    if not (np.isfinite(position) and np.isfinite(angle)):
        raise ValueError(f"{expected}, got {text!r}")
    return check_pose_noise(position, angle)


def check_pose_noise(position_rms: float, angle_rms_deg: float) -> tuple[float, float]:
    """(m, deg) as floats; ValueError unless 0 <= m <= ``MAX_POSE_NOISE_M`` and 0 <= deg <= ``MAX_POSE_NOISE_DEG``."""
    position, angle = float(position_rms), float(angle_rms_deg)
    if not 0.0 <= position <= MAX_POSE_NOISE_M:
        raise ValueError(f"M (RMS metres) must be 0-{MAX_POSE_NOISE_M:g}, got {position:g}")
    if not 0.0 <= angle <= MAX_POSE_NOISE_DEG:
        raise ValueError(f"DEG (RMS degrees) must be 0-{MAX_POSE_NOISE_DEG:g}, got {angle:g}")
    return position, angle


def trial_perturbation(
    seed: int, scene: str, key: str, trial: int, config: PerturbationConfig | None = None
) -> Perturbation:
    """The perturbation of trial ``trial`` of candidate ``key`` in ``scene``."""
    return sample_perturbation(np.random.default_rng(trial_seed(seed, scene, key, trial)), config)
