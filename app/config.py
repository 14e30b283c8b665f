"""What `grasplab serve` was started with, and the bounds every client value is checked against."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from app.scene_view import ViewStyle

LOCALHOST = "127.0.0.1"
DEFAULT_PORT = 8080
DEFAULT_SAMPLE_SIZE = 10_000  # seed 001 §3.3.2: a 10,000-pair sample per scene
MIN_SAMPLE_SIZE = 10
MAX_SAMPLE_SIZE = 200_000  # pairs; a plan of 200k pairs holds ~70 MB (1.6 M pairs: 0.9 GB)
MAX_SEED = 2**31 - 1
PLAN_CACHE_BYTES = 512 * 2**20  # planner runs kept in memory, by the bytes of their arrays


@dataclass(frozen=True)
class PlannerDefaults:
    """The planner settings a new client starts with (and a read-only client keeps)."""

    sample_size: int = DEFAULT_SAMPLE_SIZE
    seed: int = 0


@dataclass(frozen=True)
class PlannerBounds:
    """What the planner boxes offer: a client value outside is refused on the server."""

    min_sample_size: int = MIN_SAMPLE_SIZE
    max_sample_size: int = MAX_SAMPLE_SIZE
    max_seed: int = MAX_SEED

    def __post_init__(self) -> None:
        if not 1 <= self.min_sample_size <= self.max_sample_size:
            raise ValueError(
                f"PlannerBounds: expected 1 <= min_sample_size <= max_sample_size, "
                f"got {self.min_sample_size}, {self.max_sample_size}"
            )
        if self.max_seed < 0:
            raise ValueError(f"PlannerBounds.max_seed: expected >= 0, got {self.max_seed}")


@dataclass(frozen=True)
class ServeConfig:
    """What `grasplab serve` was started with."""

    scene: str | None = None
    host: str = LOCALHOST
    port: int = DEFAULT_PORT
    scenes_dir: Path | None = None
    style: ViewStyle = field(default_factory=ViewStyle)
    planner: PlannerDefaults = field(default_factory=PlannerDefaults)
    bounds: PlannerBounds = field(default_factory=PlannerBounds)
    models: tuple[Path, ...] = ()
    db: Path = Path("labels.sqlite")
    labeling_token: str | None = None
    labelers: dict[str, str] | None = None  # name -> token (--labelers FILE)
    select: str | None = None  # open with this candidate selected (--select KEY)
    plan_cache_bytes: int = PLAN_CACHE_BYTES

    def __post_init__(self) -> None:
        bounds = self.bounds
        if not bounds.min_sample_size <= self.planner.sample_size <= bounds.max_sample_size:
            raise ValueError(
                f"--sample: expected {bounds.min_sample_size}..{bounds.max_sample_size}, got {self.planner.sample_size}"
            )
        if not 0 <= self.planner.seed <= bounds.max_seed:
            raise ValueError(f"--seed: expected 0..{bounds.max_seed}, got {self.planner.seed}")
