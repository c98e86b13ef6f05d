"""What a Ferraris fit reads of a session: the six faces' means, the three turns' sums, the noise.

Every residual of imucal's model is linear in sums over a section (a face's mean, a turn's
integral), so the session is reduced once to these numbers and the costs of any number of
candidates are a few small matrix products (:class:`FerrarisEvidence.residuals`).

Residuals (``docs/IMU.md`` section 15), each block divided by a scale so that its entries
are of order one and LM's tolerances mean the same in every block:

* accelerometer, 18: ``M_a^-1 (mean_k(y_a) - b_a) - s_k g e_k`` per face ``k`` (``e_k`` its
  axis, ``s_k`` its sign), first the 6 components along each face's axis, then the 12 across.
  A face placed by hand is tilted by some angle ``t``: that moves the components across by
  ``g t`` and the one along by only ``g t^2 / 2``. So the 12 across are scaled by the
  placement's sd ``sigma_p`` (the scatter of the three pairs' midpoints across their axes,
  :func:`placement_sd`) and the 6 along by the noise of the mean and ``sigma_p^2 / (sqrt(2) g)``:
  the biases and scales come from the components along, as in imucal's closed form (its
  Eq. 20-23 read each bias from its own pair), the misalignments from those across. With
  equal weights (``face_weights="equal"``) the tilts enter the biases and the static norm error
  grows (benchmarks/results/imu_ferraris.md);
* gyroscope at rest, 18: ``mean_k(y_g) - b_g - K_ga a_k`` (``a_k`` the calibrated face mean),
  over the noise of the mean ``sd / sqrt(n_k)`` (imucal's bias is the mean of all face
  samples: weighted by their number, as here);
* turns, 9: ``M_g^-1 dt sum(y_g - b_g - K_ga a) - theta e_i`` per turn about axis ``i``,
  over the noise of the sum ``sd sqrt(n) dt`` (imucal's Eq. 13-15, the same rectangle sum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from metaopt.space import FloatArray
from problems.imu.ferraris.model import calibration_matrix, g_matrix
from problems.imu.ferraris.session import FACE_AXIS_SIGN, FACES, TURNS, FerrarisSession


@dataclass(frozen=True, eq=False)
class FerrarisEvidence:
    """The numbers of a session the fit and its judge read (arrays over the six faces and three turns)."""

    session: FerrarisSession
    gravity: float
    turn_angle: float  # rad, signed
    face_acc: FloatArray  # (6, 3) mean raw accelerometer per face
    face_gyr: FloatArray  # (6, 3) mean raw gyroscope per face
    face_n: FloatArray  # (6,) samples per face
    face_target: FloatArray  # (6, 3) s_k g e_k
    turn_acc: FloatArray  # (3, 3) sum of raw accelerometer per turn
    turn_gyr: FloatArray  # (3, 3) sum of raw gyroscope per turn
    turn_n: FloatArray  # (3,) samples per turn
    acc_sd: FloatArray  # (3,) per-axis sd within the faces, raw units
    gyr_sd: FloatArray  # (3,) per-axis sd within the faces, raw units
    placement: float  # sd of a face's gravity across its axis from the tilt it was placed with, m/s^2
    along_sd: FloatArray  # (6,) sd of each face's calibrated mean along its axis, m/s^2

    @classmethod
    def of(
        cls, session: FerrarisSession, gravity: float, turn_angle_deg: float, face_weights: str = "placement"
    ) -> FerrarisEvidence:
        """The evidence of ``session``; ``face_weights="equal"``: every face component over the same noise scale
        (no placement model, kept to measure what the placement model changes)."""
        faces = [(session.part(f, session.acc), session.part(f, session.gyr)) for f in FACES]
        turns = [(session.part(t, session.acc), session.part(t, session.gyr)) for t in TURNS]
        target = np.zeros((6, 3))
        for k, f in enumerate(FACES):
            axis, sign = FACE_AXIS_SIGN[f]
            target[k, axis] = sign * gravity
        n = np.array([a.shape[0] for a, _ in faces], dtype=float)
        face_acc = np.array([a.mean(axis=0) for a, _ in faces])
        acc_sd = _pooled_sd([a for a, _ in faces])
        noise = float(np.mean(acc_sd))
        sp = placement_sd(face_acc, noise) if face_weights == "placement" else noise
        along = np.sqrt(noise**2 / n + (sp**2 / (np.sqrt(2.0) * gravity)) ** 2) if face_weights == "placement" else None
        return cls(
            session=session,
            gravity=float(gravity),
            turn_angle=float(np.radians(turn_angle_deg)),
            face_acc=face_acc,
            face_gyr=np.array([w.mean(axis=0) for _, w in faces]),
            face_n=n,
            face_target=target,
            turn_acc=np.array([a.sum(axis=0) for a, _ in turns]),
            turn_gyr=np.array([w.sum(axis=0) for _, w in turns]),
            turn_n=np.array([a.shape[0] for a, _ in turns], dtype=float),
            acc_sd=acc_sd,
            gyr_sd=_pooled_sd([w for _, w in faces]),
            placement=sp,
            along_sd=np.full(6, noise) if along is None else along,
        )

    @property
    def dt(self) -> float:
        return 1.0 / self.session.rate

    def face_acc_calibrated(self, Pa: FloatArray) -> FloatArray:
        """Calibrated face means ``a_k`` (n, 6, 3) of accelerometer parameters ``Pa`` (n, 12)."""
        Ka, ba = calibration_matrix(Pa)
        return np.einsum("nij,nkj->nki", Ka, self.face_acc[None] - ba[:, None, :])

    def acc_residuals(self, Pa: FloatArray) -> FloatArray:
        """The 18 accelerometer residuals (n, 18), scaled: 6 along the faces' axes, then 12 across."""
        r = self.face_acc_calibrated(Pa) - self.face_target[None]
        along = r[:, _FACE, _ALONG] / self.along_sd
        across = r[:, _FACE_X, _ACROSS] / self.placement
        return np.concatenate([along, across], axis=1)

    def acc_errors(self, Pa: FloatArray) -> FloatArray:
        """Unscaled face residuals (n, 6, 3), m/s^2."""
        return self.face_acc_calibrated(Pa) - self.face_target[None]

    def gyro_residuals(self, Pa: FloatArray, Pg: FloatArray) -> FloatArray:
        """The 18 residuals at rest and the 9 of the turns (n, 27), scaled, of parameters ``Pa`` and ``Pg`` (n, 21)."""
        Ka, ba = calibration_matrix(Pa)
        Kg, bg = calibration_matrix(Pg)
        G = g_matrix(Pg)
        a_face = self.face_acc_calibrated(Pa)
        rest = self.face_gyr[None] - bg[:, None, :] - np.einsum("nij,nkj->nki", G, a_face)
        rest = rest / (self.gyr_sd[None, None, :] / np.sqrt(self.face_n)[None, :, None])
        a_sum = np.einsum("nij,nkj->nki", Ka, self.turn_acc[None] - self.turn_n[None, :, None] * ba[:, None, :])
        raw = self.turn_gyr[None] - self.turn_n[None, :, None] * bg[:, None, :] - np.einsum("nij,nkj->nki", G, a_sum)
        angle = self.dt * np.einsum("nij,nkj->nki", Kg, raw) - self.turn_angle * np.eye(3)[None]
        angle = angle / (self.gyr_sd[None, None, :] * np.sqrt(self.turn_n)[None, :, None] * self.dt)
        n = rest.shape[0]
        return np.concatenate([rest.reshape(n, -1), angle.reshape(n, -1)], axis=1)


_FACE = np.arange(6)
_ALONG = np.array([FACE_AXIS_SIGN[f][0] for f in FACES])
_FACE_X = np.repeat(_FACE, 2)
_ACROSS = np.array([j for f in FACES for j in range(3) if j != FACE_AXIS_SIGN[f][0]])


def placement_sd(face_acc: FloatArray, floor: float) -> float:
    """sd across its axis of a face's gravity (m/s^2) from its placement: the scatter of the raw midpoints of
    the three pairs (``x_p`` with ``x_a``, ...) across their axes about the one along (each midpoint averages
    two faces: times sqrt 2); at least ``floor`` (the noise)."""
    mid = 0.5 * (face_acc[0::2] + face_acc[1::2])  # (pair, axis)
    dev = [mid[p, j] - mid[j, j] for p in range(3) for j in range(3) if j != p]
    return max(float(np.sqrt(2.0 * np.mean(np.square(dev)))), floor)


def _pooled_sd(parts: list[FloatArray]) -> FloatArray:
    """Per-axis sd of the samples about their own section's mean, pooled over the sections."""
    ss = sum(((p - p.mean(axis=0)) ** 2).sum(axis=0) for p in parts)
    dof = sum(p.shape[0] - 1 for p in parts)
    return np.asarray(np.sqrt(np.asarray(ss) / dof), dtype=float)


__all__ = ["FerrarisEvidence", "placement_sd"]
