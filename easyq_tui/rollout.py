"""Per-frame body poses of one trajectory, the plain arrays the 3D viewer plays back."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Rollout:
    """Body poses of one trajectory at a display rate.

    Attributes:
        fps: Display rate of the frames, frames per second.
        xpos: (T, nbody, 3) world positions of every body of `scene.model` (body 0 = world).
        xquat: (T, nbody, 4) world orientations, wxyz (MuJoCo's convention, also viser's).
    """

    fps: float
    xpos: np.ndarray
    xquat: np.ndarray

    def __post_init__(self) -> None:
        if self.xpos.ndim != 3 or self.xpos.shape[2] != 3:
            raise ValueError(f"xpos must be (T, nbody, 3), got {self.xpos.shape}")
        if self.xquat.shape != self.xpos.shape[:2] + (4,):
            raise ValueError(f"xquat must be (T, nbody, 4), got {self.xquat.shape}")
        if not self.fps > 0:
            raise ValueError(f"fps must be positive, got {self.fps}")

    @property
    def T(self) -> int:  # noqa: N802 - the paper's and the contract's name for the horizon
        """Number of frames."""
        return int(self.xpos.shape[0])

    @property
    def duration(self) -> float:
        """Playback length in seconds."""
        return self.T / self.fps
