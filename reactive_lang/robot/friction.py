"""Joint friction model of the controller, tau_f(q, qd), with its variability bounds (eq. 28).

The plant (MuJoCo) has its own friction (joint ``damping`` and ``frictionloss`` in ``arm.xml``,
scaled by the scenario); the controller never reads it.  It uses this model instead: the
defaults below are a datasheet-style guess, and ``rlang identify`` replaces them with a least-squares
fit on the simulated plant (paper, Section 6.2).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reactive_lang.inputs import InputError, read_text
from reactive_lang.jit import njit


def _arr(values: list[float]) -> np.ndarray:
    return np.asarray(values, dtype=float)


@dataclass(frozen=True)
class FrictionModel:
    """Viscous + Coulomb friction per joint with a symmetric variability band.

    tau_f(qd) = viscous * qd + coulomb * tanh(qd / v_eps)
    tau_f,min/max = tau_f -/+ (band_const + band_visc * |qd|)

    Attributes:
        viscous: Viscous coefficients [N·m·s/rad], shape (n,).
        coulomb: Coulomb levels [N·m], shape (n,).
        band_const: Constant half-width of the variability band [N·m], shape (n,); it must cover
            static friction at rest, where the smooth Coulomb term is zero.
        band_visc: Velocity-proportional half-width [N·m·s/rad], shape (n,).
        v_eps: Velocity scale of the smooth sign [rad/s].
    """

    viscous: np.ndarray = field(default_factory=lambda: _arr([0.5, 0.5, 0.4, 0.4, 0.25, 0.25, 0.15]))
    coulomb: np.ndarray = field(default_factory=lambda: _arr([0.3, 0.3, 0.25, 0.25, 0.15, 0.15, 0.1]))
    band_const: np.ndarray = field(default_factory=lambda: _arr([0.5, 0.5, 0.4, 0.4, 0.25, 0.25, 0.2]))
    band_visc: np.ndarray = field(default_factory=lambda: _arr([0.3, 0.3, 0.3, 0.3, 0.15, 0.15, 0.15]))
    v_eps: float = 0.02

    def __post_init__(self) -> None:
        for key in ("viscous", "coulomb", "band_const", "band_visc"):
            object.__setattr__(self, key, np.ascontiguousarray(getattr(self, key), dtype=float))
        object.__setattr__(self, "v_eps", float(self.v_eps))

    def torque(self, qd: np.ndarray) -> np.ndarray:
        """Nominal friction torque tau_f [N·m], shape (n,), for joint velocities qd [rad/s]."""
        return self.viscous * qd + self.coulomb * np.tanh(qd / self.v_eps)

    def bounds(self, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tau_f, tau_f_min, tau_f_max) [N·m] (eq. 28), each of qd's shape ((n,) or (samples, n))."""
        qd = np.asarray(qd, dtype=float)
        rows = qd.reshape(-1, qd.shape[-1])
        out = np.empty((3, *rows.shape))
        bounds_into(rows, self.viscous, self.coulomb, self.band_const, self.band_visc, self.v_eps, out)
        return out[TAU_F].reshape(qd.shape), out[TAU_F_MIN].reshape(qd.shape), out[TAU_F_MAX].reshape(qd.shape)

    def to_toml(self) -> str:
        """Serialise as the TOML written by ``rlang identify``."""

        def fmt(a: np.ndarray) -> str:
            return "[" + ", ".join(f"{x:.6g}" for x in a) + "]"

        return (
            "# joint friction model: tau_f = viscous*qd + coulomb*tanh(qd/v_eps)\n"
            "# variability band (eq. 28): +/- (band_const + band_visc*|qd|)\n"
            f"viscous = {fmt(self.viscous)}\ncoulomb = {fmt(self.coulomb)}\n"
            f"band_const = {fmt(self.band_const)}\nband_visc = {fmt(self.band_visc)}\n"
            f"v_eps = {self.v_eps:.6g}\n"
        )

    @classmethod
    def from_toml(cls, path: str | Path, n: int = 7) -> "FrictionModel":
        """Load a friction file; raises ``ValueError`` naming the file and key on bad content."""
        path = Path(path)
        try:
            data = tomllib.loads(read_text(path, "friction model"))
        except InputError as exc:
            raise ValueError(str(exc)) from None
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{path}: cannot read friction model: {exc}") from None
        kwargs: dict = {}
        for key in ("viscous", "coulomb", "band_const", "band_visc"):
            if key in data:
                arr = np.asarray(data.pop(key), dtype=float)
                if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                    raise ValueError(f"{path}: '{key}' must be {n} finite non-negative numbers")
                kwargs[key] = arr
        if "v_eps" in data:
            v = float(data.pop("v_eps"))
            if not v > 0:
                raise ValueError(f"{path}: 'v_eps' must be > 0")
            kwargs["v_eps"] = v
        if data:
            raise ValueError(f"{path}: unknown key(s) {sorted(data)}; allowed: viscous, coulomb, band_const, band_visc, v_eps")
        return cls(**kwargs)


#: Rows of ``bounds_into``'s out array (3, samples, n): the nominal friction torque, its lower and
#: its upper bound.
TAU_F, TAU_F_MIN, TAU_F_MAX = range(3)


@njit(cache=True)
def bounds_into(qd, viscous, coulomb, band_const, band_visc, v_eps, out):
    """``FrictionModel.bounds`` in one pass over qd (samples, n) into out (3, samples, n), rows
    ``TAU_F``, ``TAU_F_MIN``, ``TAU_F_MAX``; nine small numpy operations cost ~4 µs a cycle."""
    for k in range(qd.shape[0]):
        for i in range(qd.shape[1]):
            v = qd[k, i]
            tau = viscous[i] * v + coulomb[i] * math.tanh(v / v_eps)
            half = band_const[i] + band_visc[i] * abs(v)
            out[TAU_F, k, i], out[TAU_F_MIN, k, i], out[TAU_F_MAX, k, i] = tau, tau - half, tau + half
