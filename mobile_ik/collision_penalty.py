"""The penalty of the arm's links and the platform's body near obstacles and one another, and its
gradient (docs/design.md §1.11, "Whole-body collisions"): what lets ``auto``, ``pseudoinverse`` and
``level-search`` keep the whole body clear, added to the footprint's penalty integral.

At :data:`SAMPLES` instants ``t_k`` of ``[0, T]`` (the platform and its sensitivity ``S(t_k)`` by
the solver's integrator, the joints linear in time from ``x0`` to ``x``),

    ξ_b(z) = Σ_k Δt Σ_pairs max(0, ρ − d(t_k))²,     ρ = 2 · MARGIN = 0.02 m,

``d`` coal's distance of a checked pair (:mod:`mobile_ik.collisions`): a motion with ``ξ_b = 0`` is
clear at the samples by 2 cm, and at the dense check (1,001 and 2,001 instants less the sweep
allowance) by about 1 cm where the bodies move less than 2 cm between two of these samples (a
faster motion may end ``blocked`` at the dense check: the claim is refuted, never passed).  Its
gradient is exact for the sampled sum where the nearest points are unique (two parallel faces
make ``d`` a minimum over a face: a kink): with coal's witness points ``p₁``, ``p₂`` and
normal ``n`` (from body 1 to body 2), ``∂d = n·(∂p₂ − ∂p₁)``, a point fixed on a link moving as
Pinocchio's joint Jacobian says (``v + ω × (p − o)``, the joints' share ``t_k / T``) and the
platform's mount pose as its Jacobian says (``∂(px, py, θ)/∂q · S(t_k)``).  The platform's body
is taken to move rigidly with the planar mount pose (as the shipped plugins draw it; a plugin
that moves its ``body`` part otherwise gets a gradient that is not its own).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _contacts
from .collisions import CollisionScene, joints_along
from .kinematics import IntegrationError
from .obstacles import MARGIN

__all__ = ["REACH", "SAMPLES", "BodyPenalty"]

FloatArray = NDArray[np.float64]

#: Instants at which the penalty is summed.
SAMPLES = 101
#: The distance within which a pair is penalised, metres: twice the footprint's margin, the second
#: for what the motion may do between the samples (the dense check's sweep allowance).
REACH = 2.0 * MARGIN


class BodyPenalty:
    """The whole-body penalty of a problem's collision scene (see the module).

    Args:
        scene: the problem's :class:`~mobile_ik.collisions.CollisionScene` (shared by the
            problem's :meth:`~mobile_ik.Problem.replace` copies: the start is not its own).
        x0: the problem's joints at ``t = 0``.
    """

    def __init__(self, scene: CollisionScene, x0: FloatArray) -> None:
        self.scene = scene
        self.x0 = np.asarray(x0, dtype=float)
        problem = scene.problem
        self.horizon = problem.basis.horizon
        self.times = np.linspace(0.0, self.horizon, SAMPLES)
        self.weight = self.horizon / (SAMPLES - 1)

    def __call__(self, kin: Any, z: FloatArray) -> tuple[float, FloatArray]:
        """``ξ_b(z)`` and ``∂ξ_b/∂z`` (s + p), the platform sampled by ``kin``."""
        scene, s = self.scene, kin.s
        states = kin.sample_sensitivities(z[:s], self.times)
        n = states.shape[1] // (1 + s)
        qs, sens = states[:, :n], states[:, n:].reshape(-1, n, s)
        xs = joints_along(self.x0, z[s:], self.times)
        rates = _Rates(self, qs, xs, sens, s)
        with np.errstate(over="ignore", invalid="ignore"):
            if scene.compiled is None:
                poses, centres, steps = scene.motion(qs, xs)
                value, gradient = self._sum(scene, scene.pairs_of(poses, centres, steps), poses, rates)
            else:
                value, gradient = self._compiled(scene, states, xs, rates)
        if not (np.isfinite(value) and np.isfinite(gradient).all()):  # controls that ran away
            raise IntegrationError("the whole-body penalty is not finite: the motion ran away")
        return value, gradient

    def _compiled(
        self, scene: CollisionScene, states: FloatArray, xs: FloatArray, rates: _Rates
    ) -> tuple[float, FloatArray]:
        """The penalty and its gradient by the compiled contact work (:mod:`mobile_ik._contacts`):
        its primitive pairs in one call, then by coal the samples it hands back (overlapping
        cores) and the pairs it does not take (meshes)."""
        compiled = scene.compiled
        assert compiled is not None
        poses, frames, mounts = scene.placed(states, xs)
        gradient = np.zeros(rates.s + scene.problem.arm.p)
        fallback = np.empty((len(compiled.pairs) * len(self.times), 2), dtype=np.int64)
        value, flagged = _contacts.penalty(
            poses,
            frames,
            mounts,
            states,
            self.times / self.horizon,
            compiled.chain,
            compiled.bodies[0],
            compiled.shapes,
            compiled.centres,
            compiled.radii,
            compiled.obstacles,
            compiled.obstacle_rotations,
            compiled.obstacle_translations,
            compiled.pairs,
            REACH,
            self.weight,
            gradient,
            fallback,
        )
        for m, k in fallback[:flagged]:
            value += self._contact(scene, scene.compiled_pair(int(m)), poses, int(k), rates, gradient)
        if compiled.python:
            poses_, centres, steps = scene.motion(rates.qs, xs)
            extra, rate = self._sum(
                scene, scene.pairs_of(poses_, centres, steps, uncompiled=True), poses_, rates
            )
            value, gradient = value + extra, gradient + rate
        return float(value), gradient

    def _contact(
        self, scene: CollisionScene, pair: Any, poses: FloatArray, k: int, rates: _Rates, gradient: FloatArray
    ) -> float:
        """coal's share of one pair at sample ``k``: its penalty, its gradient added to ``gradient``."""
        distance, p1, p2, normal = scene.witness(pair, poses, k)
        depth = REACH - distance
        if not depth > 0.0:
            return 0.0
        if np.isfinite(normal).all() and np.isfinite(p1).all() and np.isfinite(p2).all():
            rate = -rates.along(pair.body, p1, normal, k)  # ∂d = n·(∂p₂ − ∂p₁)
            if isinstance(pair.other_pose, int):  # another body of the robot
                rate += rates.along(pair.other_pose, p2, normal, k)
            gradient -= 2.0 * self.weight * depth * rate  # (coal gives no normal at a touch)
        return float(self.weight * depth * depth)

    def _sum(
        self, scene: CollisionScene, pairs: Any, poses: FloatArray, rates: _Rates
    ) -> tuple[float, FloatArray]:
        """The penalty and its gradient over the given pairs, by coal (see the module)."""
        value, gradient = 0.0, np.zeros(rates.s + scene.problem.arm.p)
        for pair in pairs:
            low = pair.bound.copy()
            along = np.concatenate([[0.0], np.cumsum(pair.step)])  # how far the pair has moved
            for k in np.flatnonzero(low < REACH):
                if not low[k] < REACH:  # an exact distance nearby rules it out (1-Lipschitz)
                    continue
                distance = scene.witness(pair, poses, int(k))[0]
                np.maximum(low, distance - np.abs(along - along[k]), out=low)
                value += self._contact(scene, pair, poses, int(k), rates, gradient)
        return value, gradient


class _Rates:
    """``∂p/∂z`` of points fixed on the bodies at the samples of one evaluation, what they share
    at a sample computed once (the mount pose's rate, the base, the joints' Jacobians)."""

    def __init__(self, owner: BodyPenalty, qs: FloatArray, xs: FloatArray, sens: FloatArray, s: int) -> None:
        self.owner, self.qs, self.xs, self.sens, self.s = owner, qs, xs, sens, s
        self._samples: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}
        self._joints: dict[tuple[int, int], tuple[FloatArray, FloatArray]] = {}

    def _sample(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        if k not in self._samples:
            problem = self.owner.scene.problem
            q = self.qs[k]
            pose = problem.platform.mount_pose(q)
            self._samples[k] = (
                pose,
                problem.platform.mount_pose_jacobian(q) @ self.sens[k],
                problem.manipulator.base_transform(q),
            )
        return self._samples[k]

    def _joint(self, k: int, joint: int) -> tuple[FloatArray, FloatArray]:
        if (k, joint) not in self._joints:
            scene = self.owner.scene
            self._joints[k, joint] = (
                scene.joint_jacobian(self.xs[k], joint),
                scene.joint_origin(self.xs[k], joint),
            )
        return self._joints[k, joint]

    def along(self, body: int, point: FloatArray, normal: FloatArray, k: int) -> FloatArray:
        """``n·∂p/∂z`` (s + p) of the world point ``point`` fixed on ``body`` at sample ``k``:
        the platform's share ``n·∂p/∂(px, py, θ) · ∂pose/∂q · S(t_k)``, the joints'
        ``(t_k/T) a·(v + ω × r) = (t_k/T)(a·v + (r × a)·ω)`` with ``a = Rᵀn`` in the base's axes."""
        s, scene = self.s, self.owner.scene
        pose, moving, base = self._sample(k)
        out = np.zeros(s + scene.problem.arm.p)
        dx, dy = point[0] - pose[0], point[1] - pose[1]
        out[:s] = (
            normal[0] * moving[0] + normal[1] * moving[1] + (normal[1] * dx - normal[0] * dy) * moving[2]
        )
        joint = scene.bodies[body].joint
        if joint > 0:
            jac, origin = self._joint(k, joint)
            rotation = base[:3, :3]
            r = rotation.T @ (point - base[:3, 3]) - origin
            a = rotation.T @ normal
            turn = (r[1] * a[2] - r[2] * a[1], r[2] * a[0] - r[0] * a[2], r[0] * a[1] - r[1] * a[0])
            out[s:] = (self.owner.times[k] / self.owner.horizon) * (a @ jac[:3] + np.asarray(turn) @ jac[3:])
        return out
