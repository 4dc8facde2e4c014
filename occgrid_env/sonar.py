"""The sonar ring: ray casts from the body surface plus the noise model."""

from __future__ import annotations

import math

import numpy as np

from occgrid_env import kernels
from occgrid_env.config import SonarConfig
from occgrid_env.physics import PhysicsWorld

__all__ = ["SonarRing"]


class SonarRing:
    """Sonars evenly spaced around a disc, the first facing forward.

    Ranges are measured from the body surface along each beam. A reading at ``max_range``
    means no echo: nothing within range, or a dropout.

    Args:
        config: Beam count, range, noise and cone.
        body_radius: Radius at which the sensors sit (m).
    """

    def __init__(self, config: SonarConfig, body_radius: float) -> None:
        self.config = config
        self.body_radius = body_radius
        self.angles = np.arange(config.n_beams) * (2.0 * math.pi / config.n_beams)
        if config.cone_angle > 0 and config.rays_per_beam > 1:
            spread = np.linspace(-0.5, 0.5, config.rays_per_beam) * config.cone_angle
        else:
            spread = np.zeros(1)
        # Every ray as (beam index, angle offset from the robot heading).
        self._ray_beam = np.repeat(np.arange(config.n_beams), spread.size)
        self._ray_angle = (self.angles[:, None] + spread[None, :]).ravel()
        self._ray_directions = np.ascontiguousarray(
            np.stack([np.cos(self._ray_angle), np.sin(self._ray_angle)], axis=1)
        )
        self._rays_per_beam = int(spread.size)
        self._no_draws = np.zeros(0)

    def true_ranges(self, physics: PhysicsWorld) -> np.ndarray:
        """Noise-free range per beam (m), ``max_range`` where nothing is within range."""
        r0, r1 = self.body_radius, self.body_radius + self.config.max_range
        alphas = physics.cast_fractions(self._ray_directions, r0, r1)
        ranges = alphas * self.config.max_range
        if self._ray_beam.size != self.config.n_beams:  # a cone: the nearest ray per beam
            ranges = ranges.reshape(self.config.n_beams, -1).min(axis=1)
        return ranges

    def read(self, physics: PhysicsWorld, rng: np.random.Generator) -> np.ndarray:
        """One scan with noise and dropouts, as float32 metres in [0, max_range].

        Every echo gets Gaussian noise (``noise_std``) and is dropped with probability
        ``dropout_prob``; the noise is drawn for every beam, then the dropouts, so the
        random stream does not depend on what the rays hit.
        """
        cfg = self.config
        r0, r1 = self.body_radius, self.body_radius + cfg.max_range
        return self.read_fractions(physics.cast_fractions(self._ray_directions, r0, r1), rng)

    @property
    def ray_directions(self) -> np.ndarray:
        """``(n_rays, 2)``: ``(cos, sin)`` of every ray relative to the heading (read-only)."""
        view = self._ray_directions.view()
        view.flags.writeable = False
        return view

    def read_fractions(self, alphas: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """:meth:`read` from rays already cast: each ray's hit fraction (1.0: no echo).

        The vector env casts every robot's rays in one call and finishes each robot's scan
        here, so both envs share this one path.
        """
        cfg = self.config
        shape = (cfg.n_beams,)
        noise = rng.normal(0.0, cfg.noise_std, size=shape) if cfg.noise_std > 0 else self._no_draws
        uniform = rng.random(shape) if cfg.dropout_prob > 0 else self._no_draws
        ranges = np.empty(shape, dtype=np.float32)
        kernels.finish_ranges(
            alphas, self._rays_per_beam, cfg.max_range, noise, uniform, cfg.dropout_prob, ranges
        )
        return ranges
