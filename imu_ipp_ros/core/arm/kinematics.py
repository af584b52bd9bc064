"""Forward kinematics, Jacobian and ``J̇ q̇`` of a serial revolute arm, vectorized over configurations.

Pinocchio evaluates one configuration per call; a batch of edges has hundreds of samples, and the
per-call overhead then dominates. :class:`SerialKinematics` reads the joint placements and axes of
a Pinocchio model whose joints form one chain of revolute joints about a local x, y or z axis (the
UR5 of ``example-robot-data``) and evaluates the whole batch in compiled loops (numba, cached on
disk after the first call; plain IEEE arithmetic, no fast-math).
It is checked against Pinocchio's ``forwardKinematics``, ``computeFrameJacobian`` and
``getFrameClassicalAcceleration`` in the tests.

With ``R_j, p_j`` the world pose of joint ``j``'s frame, ``z_j = R_j e_axis`` its axis in the world,
``Ω_j = Σ_{k≤j} z_k q̇_k`` the angular velocity of link ``j`` and ``v_j`` the velocity of joint
``j``'s origin, the frame point ``e`` on the last link has (LOCAL_WORLD_ALIGNED, classical):

    J = [z_j × (p_e - p_j); z_j]_j,
    J̇ q̇ = [Σ_j q̇_j (ż_j × (p_e - p_j) + z_j × (v_e - v_j));  Σ_j q̇_j ż_j],  ż_j = Ω_{j-1} × z_j.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray

from ..checks import Array
from ..errors import ConfigError

__all__ = ["SerialKinematics", "drift_at", "jacobian_at"]


@njit(cache=True, nogil=True)
def _frames(
    Q: Array, R_joint: Array, p_joint: Array, axis: NDArray[np.int64]
) -> tuple[Array, Array]:
    """Joint frames (N, n + 1, 3, 3), (N, n + 1, 3): ``R_j = R_{j-1} M_j Rot(axis_j, q_j)``."""
    N, n = Q.shape
    R = np.empty((N, n + 1, 3, 3))
    p = np.empty((N, n + 1, 3))
    A = np.empty((3, 3))
    for i in range(N):
        R[i, 0] = np.eye(3)
        p[i, 0] = 0.0
        for j in range(n):
            for r in range(3):
                p[i, j + 1, r] = p[i, j, r]
                for c in range(3):
                    A[r, c] = 0.0
                for k in range(3):
                    for c in range(3):
                        A[r, c] += R[i, j, r, k] * R_joint[j, k, c]
                    p[i, j + 1, r] += R[i, j, r, k] * p_joint[j, k]
            # Right-multiplying by a rotation about local axis k mixes the other two columns.
            k = axis[j]
            u, w = (k + 1) % 3, (k + 2) % 3
            cq, sq = np.cos(Q[i, j]), np.sin(Q[i, j])
            for r in range(3):
                R[i, j + 1, r, k] = A[r, k]
                R[i, j + 1, r, u] = cq * A[r, u] + sq * A[r, w]
                R[i, j + 1, r, w] = cq * A[r, w] - sq * A[r, u]
    return R, p


@njit(cache=True, nogil=True)
def _cross(a: Array, b: Array, out: Array) -> None:
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True, nogil=True)
def jacobian_at(
    R: Array, p: Array, i: int, axis: NDArray[np.int64], p_frame: Array,
    J: Array, z: Array, e: Array,
) -> None:  # fmt: skip
    """Configuration ``i``'s frame Jacobian into ``J`` (6, n), its joint axes into ``z`` (n, 3) and
    the frame origin into ``e`` (3,), from the joint frames ``R, p`` of :func:`_frames`."""
    n = R.shape[1] - 1
    for r in range(3):
        e[r] = p[i, n, r]
        for c in range(3):
            e[r] += R[i, n, r, c] * p_frame[c]
    for j in range(n):
        for r in range(3):
            z[j, r] = R[i, j + 1, r, axis[j]]
        t0, t1, t2 = e[0] - p[i, j + 1, 0], e[1] - p[i, j + 1, 1], e[2] - p[i, j + 1, 2]
        J[0, j] = z[j, 1] * t2 - z[j, 2] * t1
        J[1, j] = z[j, 2] * t0 - z[j, 0] * t2
        J[2, j] = z[j, 0] * t1 - z[j, 1] * t0
        for r in range(3):
            J[3 + r, j] = z[j, r]


@njit(cache=True, nogil=True)
def drift_at(
    p: Array, i: int, z: Array, e: Array, qd: Array, out: Array, work: Array
) -> None:  # fmt: skip
    """``J̇ q̇`` (6,) of configuration ``i`` at joint rates ``qd`` into ``out``, from its joint
    origins ``p[i]`` and the axes ``z`` and frame origin ``e`` of :func:`jacobian_at`; ``work``
    is scratch space of shape (2 n + 5, 3)."""
    n = z.shape[0]
    omega, v = work[:n], work[n : 2 * n]  # Ω_j; the velocity of joint j's origin
    t, u, ve, zdot, lever = (
        work[2 * n],
        work[2 * n + 1],
        work[2 * n + 2],
        work[2 * n + 3],
        work[2 * n + 4],
    )
    v[0] = 0.0  # joint 1's origin is fixed
    zdot[:] = 0.0
    for j in range(n):
        for r in range(3):
            omega[j, r] = (omega[j - 1, r] if j > 0 else 0.0) + z[j, r] * qd[j]
    for j in range(1, n):
        for r in range(3):
            t[r] = p[i, j + 1, r] - p[i, j, r]
        _cross(omega[j - 1], t, u)
        for r in range(3):
            v[j, r] = v[j - 1, r] + u[r]
    for r in range(3):
        t[r] = e[r] - p[i, n, r]
    _cross(omega[n - 1], t, ve)
    for r in range(3):
        ve[r] += v[n - 1, r]
        out[r] = out[3 + r] = 0.0
    for j in range(n):
        if j > 0:
            _cross(omega[j - 1], z[j], zdot)
        for r in range(3):
            t[r] = e[r] - p[i, j + 1, r]
        _cross(zdot, t, lever)
        for r in range(3):
            t[r] = ve[r] - v[j, r]
        _cross(z[j], t, u)
        for r in range(3):
            out[r] += qd[j] * (lever[r] + u[r])
            out[3 + r] += qd[j] * zdot[r]


@njit(cache=True, nogil=True)
def _rates(
    R: Array, p: Array, axis: NDArray[np.int64], p_frame: Array, Qd: Array, drift: bool
) -> tuple[Array, Array]:
    """Jacobians (N, 6, n) and, when ``drift``, ``J̇ q̇`` (N, 6) of the frame (module docstring)."""
    N, n = R.shape[0], R.shape[1] - 1
    J = np.empty((N, 6, n))
    out = np.zeros((N, 6))
    z, e, work = np.empty((n, 3)), np.empty(3), np.empty((2 * n + 5, 3))
    for i in range(N):
        jacobian_at(R, p, i, axis, p_frame, J[i], z, e)
        if drift:
            drift_at(p, i, z, e, Qd[i], out[i], work)
    return J, out


class SerialKinematics:
    """Batched kinematics of a serial revolute chain and one frame on its last link.

    Args:
        model: A Pinocchio model whose joint ``j`` (1..n) is revolute about a local axis with
            parent ``j - 1``.
        frame: Id of the operational frame (e.g. the IMU) on the last joint.

    Raises:
        ConfigError: the model is not such a chain, or the frame is not on its last joint.
    """

    def __init__(self, model: pin.Model, frame: int) -> None:
        self.n = model.njoints - 1
        axes = []
        for j in range(1, model.njoints):
            kind = model.joints[j].shortname()
            if (
                kind not in ("JointModelRX", "JointModelRY", "JointModelRZ")
                or model.parents[j] != j - 1
            ):
                raise ConfigError(
                    f"joint {model.names[j]} ({kind}, parent {model.parents[j]}) is not a revolute "
                    "joint about a local axis in a serial chain"
                )
            axes.append("XYZ".index(kind[-1]))
        self._axis = np.array(axes, dtype=np.int64)
        self._R = np.array([model.jointPlacements[j].rotation for j in range(1, model.njoints)])
        self._p = np.array([model.jointPlacements[j].translation for j in range(1, model.njoints)])
        f = model.frames[frame]
        if f.parentJoint != self.n:
            raise ConfigError(f"frame {f.name} is on joint {f.parentJoint}, not the last one")
        self._R_frame = np.array(f.placement.rotation)
        self._p_frame = np.array(f.placement.translation)

    @property
    def axis(self) -> NDArray[np.int64]:
        """Each joint's local axis (0, 1, 2 for x, y, z), (n,)."""
        return self._axis

    @property
    def R_frame(self) -> Array:
        """The frame's orientation in the last joint's frame (3, 3)."""
        return self._R_frame

    @property
    def p_frame(self) -> Array:
        """The frame's origin in the last joint's frame (3,) [m]."""
        return self._p_frame

    def joint_frames(self, Q: Array) -> tuple[Array, Array]:
        """World rotations (N, n + 1, 3, 3) and origins (N, n + 1, 3) of the joint frames.

        Index 0 is the universe (identity); index ``j`` the frame of joint ``j`` at ``Q[:, j-1]``.
        """
        return _frames(np.ascontiguousarray(Q, dtype=np.float64), self._R, self._p, self._axis)

    def frame_poses(self, Q: Array) -> Array:
        """World poses of the frame, (N, 4, 4)."""
        R, p = self.joint_frames(Q)
        T = np.zeros((len(Q), 4, 4))
        T[:, :3, :3] = R[:, -1] @ self._R_frame
        T[:, :3, 3] = p[:, -1] + R[:, -1] @ self._p_frame
        T[:, 3, 3] = 1.0
        return T

    def jacobians(self, Q: Array) -> Array:
        """Frame Jacobians ``[v_W; ω_W] = J q̇`` (LOCAL_WORLD_ALIGNED), (N, 6, n)."""
        R, p = self.joint_frames(Q)
        return _rates(R, p, self._axis, self._p_frame, np.zeros_like(Q), False)[0]

    def acceleration_drifts(self, Q: Array, Qd: Array) -> Array:
        """``J̇(q, q̇) q̇`` of the frame: classical linear and angular acceleration at ``q̈ = 0``,
        (N, 6)."""
        R, p = self.joint_frames(Q)
        Qd = np.ascontiguousarray(Qd, dtype=np.float64)
        return _rates(R, p, self._axis, self._p_frame, Qd, True)[1]
