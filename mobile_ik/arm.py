"""The onboard arm, loaded from URDF into Pinocchio: ``k`` and ``∂k/∂x`` of its tip frame."""

from __future__ import annotations

import faulthandler
import math
import os
import sys
import threading
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .errors import URDFError, printable, quoted
from .mesh_files import mesh_digests as digests_of
from .urdf_checks import Mimic, check_tree, read_urdf, validate_once
from .validate import number

__all__ = ["Arm"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

FloatArray = NDArray[np.float64]

#: Building an arm redirects process-wide state (a logger, file descriptors 1 and 2): one at a time.
_LOAD_LOCK = threading.Lock()


@contextmanager
def _captured_output() -> Iterator[list[str]]:
    """What C++ code prints on file descriptors 1 and 2 meanwhile (urdfdom's ``Error:`` lines).

    The descriptors point at a pipe drained by a thread; the lines are in the yielded list
    once the ``with`` block has ended. Python's own streams are flushed first.  Meanwhile
    faulthandler writes to the real standard error: a crash of the C++ code is never silent.
    """
    lines: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no such descriptors (an embedded interpreter): nothing to capture
        yield lines
        return
    read_fd, write_fd = os.pipe()
    chunks: list[bytes] = []

    def drain() -> None:
        while chunk := os.read(read_fd, 65536):
            chunks.append(chunk)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    os.dup2(write_fd, 1)
    os.dup2(write_fd, 2)
    os.close(write_fd)
    reporting = faulthandler.is_enabled()
    faulthandler.enable(saved[1])
    try:
        yield lines
    finally:
        if reporting:  # as it was, on descriptor 2 (restored below)
            faulthandler.enable(2)
        else:
            faulthandler.disable()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)  # the pipe's last write end is closed: the reader sees its end
        for fd in saved:
            os.close(fd)
        reader.join()
        os.close(read_fd)
        lines.extend(b"".join(chunks).decode("utf-8", "replace").splitlines())


def _first_reason(lines: Sequence[str], fallback: str) -> str:
    """The first non-empty line, without urdfdom's ``Error:`` prefix, else ``fallback``."""
    for line in lines:
        line = line.strip()
        if line.startswith("Error:"):
            line = line[len("Error:") :].strip()
        if line:
            return line
    return fallback


def _decode(data: bytes, path: Path) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise URDFError(
            f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})",
            key="urdf",
            value=str(path),
        ) from None


def _build_model(text: str, path: Path) -> Any:
    """Pinocchio's model of ``text``; what urdfdom prints is caught and its first line reported."""
    model = None
    failure = ""
    with _captured_output() as printed:
        try:
            model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as exc:
            failure = str(exc).strip() or type(exc).__name__
    if model is None:
        reason = _first_reason(printed, failure)
        raise URDFError(f"Pinocchio cannot read it: {reason}", key="urdf", value=str(path))
    return model


def _load(text: str, path: Path) -> tuple[Any, Mapping[str, Mimic]]:
    """Pinocchio's model of the URDF ``text`` and its mimic joints, every check done first:
    one bounded tree (:func:`~mobile_ik.urdf_checks.check_tree`, what would crash Pinocchio's
    parser), yourdfpy's validation, and after the build one degree of freedom per joint."""
    tree = check_tree(text, path)
    with _LOAD_LOCK:
        validate_once(text, path)
        if tree is None:  # yourdfpy read what Python's XML parser cannot: neither is trusted
            raise URDFError("not a valid URDF: not well-formed XML", key="urdf", value=str(path))
        model = _build_model(text, path)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nv != 1 or joint.nq not in (1, 2):  # a backstop: the URDF types were checked above
            raise URDFError(
                f"joint {quoted(model.names[j])} ({joint.shortname()}) has {joint.nq} configuration "
                "variables; only revolute, continuous and prismatic joints are supported",
                key="urdf",
                value=str(path),
            )
    return model, tree.mimics


def _tip_frame(model: Any, tip: str, path: Path) -> int:
    """The id of the frame ``tip`` in ``model``; a URDFError listing the frames if there is none."""
    if not model.existFrame(tip):
        raise URDFError(
            f"no frame {quoted(tip)} in {printable(path.name)}; frames: "
            + ", ".join(map(printable, _frame_names(model))),
            key="tip",
            value=tip,
        )
    return int(model.getFrameId(tip))


def _frame_names(model: Any) -> list[str]:
    return [f.name for f in model.frames if f.name != "universe"]


def _locked(model: Any, lock: Mapping[str, float]) -> dict[str, float]:
    """``lock`` checked against the model: known joints, finite numbers within their limits."""
    if not isinstance(lock, Mapping):
        raise URDFError("must be a table of joint = value", key="lock", value=lock)
    names = list(model.names[1:])
    out: dict[str, float] = {}
    for name, value in lock.items():
        if name not in names:
            raise URDFError(
                f"no joint {quoted(name)} to lock; joints: {', '.join(map(printable, names))}",
                key=f"lock.{name}",
                value=value,
            )
        v = number(value, f"lock.{name}")
        joint = model.joints[model.getJointId(name)]
        index = joint.idx_q
        low, high = float(model.lowerPositionLimit[index]), float(model.upperPositionLimit[index])
        if joint.nq == 1 and not low <= v <= high:  # a continuous joint takes any angle
            raise URDFError(
                f"outside the joint's limits [{low:g}, {high:g}]", key=f"lock.{name}", value=value
            )
        out[name] = v
    if len(out) >= len(names):
        raise URDFError("locks every joint; at least one must move", key="lock", value=dict(lock))
    return out


def _frozen(
    model: Any, lock: Mapping[str, float], mimics: Mapping[str, Mimic], path: Path
) -> dict[str, float]:
    """The joints the reduced model freezes: those of ``lock``, and each mimic joint whose
    leader is locked, at ``multiplier × leader + offset``.  A locked mimic joint is a fixed joint.

    Raises:
        URDFError: a mimic joint that would move (neither it nor its leader locked).
    """
    frozen = dict(lock)
    for name, mimic in mimics.items():
        if name in lock or not model.existJointName(name):  # locked, or of a fixed type
            continue
        if mimic.leader not in lock:
            raise URDFError(
                # the leader, not the mimic: locked alone, the mimic would leave its leader moving
                # on its own, which the URDF says it never does
                f"joint {quoted(name)} mimics {quoted(mimic.leader)}; a moving mimic joint is not "
                f"supported (lock {quoted(mimic.leader)} in [arm] lock, and {quoted(name)} follows it; "
                "or remove the mimic tag)",
                key="urdf",
                value=str(path),
            )
        frozen[name] = mimic.multiplier * lock[mimic.leader] + mimic.offset
    if len(frozen) >= model.njoints - 1:
        raise URDFError(
            "locks every joint (with the mimic joints that follow); at least one must move",
            key="lock",
            value=dict(lock),
        )
    return frozen


def _reduced_model(model: Any, lock: Mapping[str, float]) -> Any:
    """Pinocchio's model with the locked joints frozen at their values (``buildReducedModel``)."""
    q = pin.neutral(model)
    for name, value in lock.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            q[joint.idx_q] = value
    return pin.buildReducedModel(model, [model.getJointId(name) for name in lock], q)


class Arm:
    """A serial arm from URDF, evaluated by Pinocchio in its own base frame.

    Every moving joint must be revolute, continuous or prismatic (one degree of freedom: a
    continuous joint is one angle in ``x``, ``(cos, sin)`` in Pinocchio's configuration,
    :meth:`configuration`); a ``<mimic>`` joint must be locked, or its leader (it is then fixed
    where it follows the leader). The joint positions ``x`` follow Pinocchio's configuration order. The
    URDF text is validated by yourdfpy and built by Pinocchio: the same text, read once.

    Thread safety: :meth:`forward` and :meth:`position` may be called from several
    threads at once; each thread computes in its own Pinocchio ``Data`` (a
    ``threading.local`` holding ``model.createData()``), the model being read only.

    Args:
        urdf: path of the URDF file.
        tip: frame whose position is the task (a link or a fixed joint of the URDF).
        text: the URDF contents, when already read (a saved result carries them).
        lock: joints frozen at a value (Pinocchio's reduced model).
        package_dirs: folders holding the packages of ``package://NAME/…`` meshes, for
            drawing (besides ``ROS_PACKAGE_PATH``; :mod:`mobile_ik.viz.meshes`).
        mesh_dirs: those of ``package_dirs`` meshes may be read from (default: all).  A
            result file's loader grants only the folders below the result file's own: a
            result names folders, and must not make a page read a file from elsewhere.
        mesh_digests: the SHA-256 digests of its meshes a result recorded (by mesh file name;
            :func:`mobile_ik.mesh_files.mesh_digests`): its meshes are then read from the
            folders it names only where their bytes match.  None (an arm of the user's own):
            :attr:`mesh_digests` are those of its files, taken when first asked.

    Raises:
        URDFError: with ``key`` ``"urdf"`` or ``"tip"`` (relative to a problem's ``[arm]``
            table): the file is missing, not a regular file, too large, not UTF-8, not one
            bounded tree of links (:func:`~mobile_ik.urdf_checks.check_tree`, before Pinocchio
            reads it), not a valid URDF, has an unsupported joint, or lacks the frame ``tip``.
    """

    def __init__(
        self,
        urdf: str | Path,
        tip: str,
        *,
        text: str | None = None,
        lock: Mapping[str, float] | None = None,
        package_dirs: Sequence[str | Path] = (),
        mesh_dirs: Sequence[str | Path] | None = None,
        mesh_digests: Mapping[str, str] | None = None,
    ) -> None:
        self.path = Path(urdf)
        self._mesh_digests = None if mesh_digests is None else dict(mesh_digests)
        #: whether :attr:`mesh_digests` are a result's record (not this arm's own files)
        self.recorded_digests = mesh_digests is not None
        self.package_dirs = tuple(Path(folder) for folder in package_dirs)
        #: the package folders meshes may be read from (:mod:`mobile_ik.viz.meshes`)
        self.mesh_dirs = self.package_dirs if mesh_dirs is None else tuple(Path(d) for d in mesh_dirs)
        self.text = _decode(read_urdf(self.path), self.path) if text is None else text
        self.model, mimics = _load(self.text, self.path)
        self._local = threading.local()
        #: joints frozen at a value (``[arm] lock``): removed from ``x`` by Pinocchio's reduced model
        self.lock: dict[str, float] = _locked(self.model, lock or {})
        frozen = _frozen(self.model, self.lock, mimics, self.path)
        if frozen:
            self.model = _reduced_model(self.model, frozen)
        self.tip = tip
        self.frame_id = _tip_frame(self.model, tip, self.path)
        self._index_joints()

    def _index_joints(self) -> None:
        """Where each joint of ``x`` sits in Pinocchio's vectors, its limits, and which joints are
        continuous."""
        # x has one entry per joint (Pinocchio's velocity order); a continuous joint's angle
        # becomes (cos, sin) in Pinocchio's configuration
        joints = [self.model.joints[j] for j in range(1, self.model.njoints)]
        self._one_q = np.array([jt.idx_q for jt in joints if jt.nq == 1], dtype=np.intp)
        self._one_v = np.array([jt.idx_v for jt in joints if jt.nq == 1], dtype=np.intp)
        self._circle_q = np.array([jt.idx_q for jt in joints if jt.nq == 2], dtype=np.intp)
        self._circle_v = np.array([jt.idx_v for jt in joints if jt.nq == 2], dtype=np.intp)
        #: the joints' position limits in the order of ``x`` (a continuous joint has none: ±∞)
        self.lower = np.full(self.p, -np.inf)
        self.upper = np.full(self.p, np.inf)
        self.lower[self._one_v] = self.model.lowerPositionLimit[self._one_q]
        self.upper[self._one_v] = self.model.upperPositionLimit[self._one_q]
        for array in (self.lower, self.upper):
            array.setflags(write=False)
        #: the joints' velocity limits from the URDF in the order of ``x`` (rad/s or m/s); ∞ where
        #: the URDF gives none or gives 0 (which many URDFs write for "not stated")
        velocity = np.asarray(self.model.velocityLimit, dtype=float)[: self.p].copy()
        velocity[~(velocity > 0)] = np.inf
        self.velocity_limits = velocity
        self.velocity_limits.setflags(write=False)
        #: which joints are continuous (their angles are reported wrapped to (−π, π])
        self.continuous = np.zeros(self.p, dtype=bool)
        self.continuous[self._circle_v] = True
        self.continuous.setflags(write=False)
        crossed = np.flatnonzero(self.lower > self.upper)
        if crossed.size:
            j = int(crossed[0])
            raise URDFError(
                f"joint {quoted(self.joint_names[j])} has lower limit {self.lower[j]:g} > upper limit "
                f"{self.upper[j]:g}",
                key="urdf",
                value=str(self.path),
            )

    @property
    def mesh_digests(self) -> dict[str, str]:
        """The SHA-256 digests of the meshes the URDF names, by mesh file name: as a result
        recorded them, or those of this arm's own files (taken once, when first asked)."""
        if self._mesh_digests is None:
            self._mesh_digests = digests_of(self.path, self.text, self.package_dirs)
        return dict(self._mesh_digests)

    def __getstate__(self) -> dict[str, Any]:
        """What a pickle holds: everything but the per-thread Pinocchio ``Data`` (made anew)."""
        return {k: v for k, v in self.__dict__.items() if k != "_local"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

    @property
    def data(self) -> Any:
        """The calling thread's Pinocchio ``Data`` (created on its first use)."""
        try:
            return self._local.data
        except AttributeError:
            data = self._local.data = self.model.createData()
            return data

    def _tip(self) -> tuple[Any, FloatArray, FloatArray]:
        """The calling thread's ``Data`` and views of its tip placement's rotation and translation,
        which Pinocchio updates in place (kept with the ``Data`` they view, so they live as long;
        reading ``data.oMf[frame_id]`` anew costs about 2 µs an evaluation)."""
        try:
            return self._local.tip  # type: ignore[no-any-return]
        except AttributeError:
            data = self.data
            placement = data.oMf[self.frame_id]
            tip = self._local.tip = (data, placement.rotation, placement.translation)
            return tip

    @cached_property
    def frame_names(self) -> list[str]:
        """Frames of the model other than ``universe``."""
        return _frame_names(self.model)

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in the order of ``x``."""
        return list(self._joint_names)

    @cached_property
    def _joint_names(self) -> tuple[str, ...]:
        # read from the model once: slicing Pinocchio's name vector costs about 20 µs
        return tuple(self.model.names[1:])

    @property
    def p(self) -> int:
        """Number of joints (a continuous joint counts once: its angle)."""
        return int(self.model.nv)

    def configuration(self, x: Sequence[float] | FloatArray) -> FloatArray:
        """Pinocchio's configuration of joint positions ``x``: a continuous joint's angle θ
        becomes ``(cos θ, sin θ)``; the others are copied."""
        x = np.asarray(x, dtype=float)
        if not self._circle_q.size:
            return x
        q = np.empty(self.model.nq)
        q[self._one_q] = x[self._one_v]
        angles = x[self._circle_v]
        q[self._circle_q] = np.cos(angles)
        q[self._circle_q + 1] = np.sin(angles)
        return q

    def forward(self, x: Sequence[float] | FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tip position and its Jacobian ``∂p/∂x`` (3 × p), both in the arm's base frame."""
        _, position, jac = self.frame(x)
        return position, jac[:3]

    def frame(self, x: Sequence[float] | FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Tip orientation, position and Jacobian (6 × p: tip point velocity, then angular
        velocity), all in the arm's base axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``)."""
        data, rotation, translation = self._tip()
        jac = pin.computeFrameJacobian(self.model, data, self.configuration(x), self.frame_id, _LWA)
        # computeFrameJacobian has placed the frame too (data.oMf[frame_id])
        return rotation.copy(), translation.copy(), jac

    def placement(self, x: Sequence[float] | FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tip orientation and position in the arm's base frame."""
        data, rotation, translation = self._tip()
        pin.framesForwardKinematics(self.model, data, self.configuration(x))
        return rotation.copy(), translation.copy()

    def position(self, x: Sequence[float] | FloatArray) -> FloatArray:
        """Tip position in the arm's base frame."""
        return self.placement(x)[1]

    def __repr__(self) -> str:
        locked = f", lock={self.lock!r}" if self.lock else ""
        return f"Arm({str(self.path)!r}, tip={self.tip!r}, p={self.p}{locked})"
