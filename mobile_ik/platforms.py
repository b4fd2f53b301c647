"""Platform kinematics ``q̇ = G(q) u`` (eq. 1) and the planar pose of the arm mount.

A platform plugin is a short subclass of :class:`Platform` that states its vector
fields and mount pose symbolically (with SymPy functions)::

    @register_platform("unicycle")
    class Unicycle(Platform):
        state = ("x", "y", "theta")
        controls = ("v", "omega")

        def fields(self, q, p):
            return [[sp.cos(q[2]), 0], [sp.sin(q[2]), 0], [0, 1]]

        def pose(self, q, p):
            return q[0], q[1], q[2]

From that, mobile_ik derives ``A = ∂(G(q)u)/∂q`` and the pose Jacobian exactly, prints
plain-Python functions for both and a numba-compiled right-hand side of the platform and
its variational system (docs/design.md §1.1, §3), and caches the generated module on disk.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import math
import os
import sys
import threading
import types
from collections.abc import Callable, Mapping, Sequence
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ._io import atomic_writer
from .errors import ProblemError
from .registry import Registry

__all__ = ["PLATFORMS", "Platform", "cache_dir", "make_platform", "register_platform"]

FloatArray = NDArray[np.float64]


def _adopt(name: str, cls: type[Platform]) -> type[Platform]:
    """A platform class loaded from an entry point learns its name (for its messages)."""
    if not (isinstance(cls, type) and issubclass(cls, Platform)):
        raise TypeError(f"{cls!r} is not a subclass of mobile_ik.Platform")
    if not cls.__dict__.get("name"):
        cls.name = name
    return cls


#: Registry of platform classes (entry-point group ``mobile_ik.platforms``).
PLATFORMS: Registry[type[Platform]] = Registry("platform", "mobile_ik.platforms", adopt=_adopt)

_GENERATOR_VERSION = "5"

#: Coefficients ``s`` up to which :meth:`Platform.rhs_for` unrolls the right-hand side (its
#: code grows as ``n s``; beyond this the generic kernel's loops are as fast).
MAX_UNROLLED = 64


def register_platform(name: str, *, replace: bool = False) -> Callable[[type[Platform]], type[Platform]]:
    """Class decorator: register a :class:`Platform` subclass under ``name``.

    Raises:
        RegistryError: ``name`` is taken by another class and ``replace`` is false.
    """

    def decorate(cls: type[Platform]) -> type[Platform]:
        PLATFORMS.add(name, cls, replace=replace)
        cls.name = name
        return cls

    return decorate


def make_platform(name: str, **parameters: float) -> Platform:
    """Instantiate the platform registered as ``name`` with the given parameters."""
    platform = PLATFORMS.get(name)(**parameters)
    platform.name = name  # the name asked for, also when a class is registered under two
    return platform


def cache_dir() -> Path:
    """Folder of generated kernels: ``$MOBILE_IK_CACHE_DIR`` or the user cache folder."""
    env = os.environ.get("MOBILE_IK_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mobile_ik"


class Platform:
    """A wheeled platform: vector fields ``G(q)`` and the planar pose of the arm mount.

    Subclasses set :attr:`state`, :attr:`controls`, optionally :attr:`parameters`
    (name → default), and implement :meth:`fields` and :meth:`pose` with SymPy
    expressions.  Instances hold parameter values and evaluate numerically.
    """

    name: str = ""
    state: ClassVar[tuple[str, ...]] = ()
    controls: ClassVar[tuple[str, ...]] = ()
    parameters: ClassVar[Mapping[str, float]] = {}

    def __init__(self, **parameters: float) -> None:
        values = dict(self.parameters)
        label = self.name or type(self).__qualname__
        for key, value in parameters.items():
            if key not in self.parameters:
                known = ", ".join(self.parameters) or "none"
                raise ProblemError(
                    f"unknown parameter of platform '{label}' (parameters: {known})",
                    key=key,
                    value=value,
                )
            # a bool is an int to Python and "1" converts with float(): neither is a number here
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ProblemError(
                    f"a parameter of platform '{label}' must be a number", key=key, value=value
                )
            try:
                number = float(value)
            except OverflowError:  # an int beyond the float range
                number = math.inf
            if not math.isfinite(number):
                raise ProblemError("must be finite", key=key, value=value)
            values[key] = number
        self.values: dict[str, float] = values
        self._prm = np.array([values[k] for k in self.parameters], dtype=float)
        self.check()

    # -- what a plugin writes -------------------------------------------------------------
    def check(self) -> None:
        """Reject parameter values outside the model (raise :class:`ProblemError`); optional."""

    def fields(self, q: Sequence[Any], p: Any) -> Sequence[Sequence[Any]]:
        """The n × m matrix ``G(q)`` as SymPy expressions of ``q`` and ``p.<parameter>``."""
        raise NotImplementedError

    def pose(self, q: Sequence[Any], p: Any) -> tuple[Any, Any, Any]:
        """Planar pose ``(x, y, heading)`` of the arm mount, as SymPy expressions."""
        raise NotImplementedError

    def state_bounds(self) -> Mapping[str, tuple[float, float]]:
        """Bounds ``(lower, upper)`` on states, by state name, that the trajectory ``q(t)``
        should respect (checked and reported, :mod:`mobile_ik.limits`); optional, default none."""
        return {}

    # -- sizes ----------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Dimension of the platform state ``q``."""
        return len(self.state)

    @property
    def m(self) -> int:
        """Number of controls ``u``."""
        return len(self.controls)

    # -- numerics -------------------------------------------------------------------------
    @cached_property
    def _generated(self) -> types.ModuleType:
        return _generated_module(type(self))

    @property
    def rhs(self) -> Any:
        """The compiled right-hand side of the platform and its variational system."""
        return self._generated.rhs

    @property
    def mount(self) -> Any:
        """The compiled mount pose and its Jacobian (``cfunc`` with :data:`_kernel.MOUNT_SIGNATURE`:
        ``mount(q, prm, out)`` writes :meth:`mount_pose` and :meth:`mount_pose_jacobian`)."""
        return self._generated.mount

    def kernels_for(self, harmonics: Sequence[int]) -> tuple[Any, Any]:
        """``(rhs_for(harmonics), mount)`` from one generated module: an evaluation then loads
        that module alone (each compiled function of a module costs its load at start-up)."""
        key = self._harmonics_key(harmonics)
        if sum(1 + 2 * h for h in key) > MAX_UNROLLED:
            return self.rhs, self.mount
        module = _unrolled_module(type(self), key)
        return module.rhs, module.mount

    def rhs_for(self, harmonics: Sequence[int]) -> Any:
        """:attr:`rhs` for a control basis of ``harmonics`` per control, its loops unrolled.

        The same parameters (``prm_all``) and the same values, in fewer instructions (the
        integration is about 10 % faster); generated and cached per harmonics, like
        :attr:`rhs`.  Parameters of other harmonics give NaN.  A basis of more than
        :data:`MAX_UNROLLED` coefficients gets :attr:`rhs` itself.

        Raises:
            ValueError: ``harmonics`` does not have one entry per control.
        """
        return self.kernels_for(harmonics)[0]

    def _harmonics_key(self, harmonics: Sequence[int]) -> tuple[int, ...]:
        key = tuple(int(h) for h in harmonics)
        if len(key) != self.m or min(key) < 0:
            raise ValueError(f"harmonics {harmonics!r}: one count >= 0 per control ({self.m}) expected")
        return key

    @property
    def parameter_vector(self) -> FloatArray:
        """Parameter values in declaration order (as the generated code reads them)."""
        return self._prm

    def G(self, q: FloatArray) -> FloatArray:
        """Vector fields ``G(q)``, shape (n, m)."""
        return np.asarray(self._generated.fields(q, self._prm), dtype=float)

    def A(self, q: FloatArray, u: FloatArray) -> FloatArray:
        """``A = ∂(G(q) u)/∂q``, shape (n, n) (eq. 4)."""
        return np.asarray(self._generated.drift_jacobian(q, u, self._prm), dtype=float)

    def mount_pose(self, q: FloatArray) -> FloatArray:
        """Planar pose ``(x, y, heading)`` of the arm mount."""
        return np.asarray(self._generated.pose(q, self._prm), dtype=float)

    def mount_pose_jacobian(self, q: FloatArray) -> FloatArray:
        """``∂ pose / ∂q``, shape (3, n)."""
        return np.asarray(self._generated.pose_jacobian(q, self._prm), dtype=float)

    def __getstate__(self) -> dict[str, Any]:
        """What a pickle holds: the parameters, not the generated modules (loaded again on use)."""
        return {k: v for k, v in self.__dict__.items() if not isinstance(v, types.ModuleType)}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.values.items())
        return f"{type(self).__name__}({args})"


# -- code generation ----------------------------------------------------------------------

_TEMPLATE = """\
# Generated by mobile_ik from {qualname}; do not edit (regenerated when the class changes).
import math

import numba
import numpy as np

from mobile_ik._kernel import MOUNT_SIGNATURE, RHS_SIGNATURE

N = {n}
M = {m}
NP = {np_}
{constants}

def fields(q, prm):
{fields_body}


def drift_jacobian(q, u, prm):
{drift_body}


def pose(q, prm):
{pose_body}


def pose_jacobian(q, prm):
{pose_jac_body}


@numba.cfunc(MOUNT_SIGNATURE, cache=True, error_model="numpy")
def mount(q, prm, out):
    \"\"\"pose(q) in out[0:3], then pose_jacobian(q) row by row in out[3:3 + 3 N].\"\"\"
{mount_body}


@numba.cfunc(RHS_SIGNATURE, cache=True, error_model="numpy")
def rhs(t, y, prm_all, dy, work):
    \"\"\"q' = G(q) u and S' = A S + G P (eq. 4) at time t; y = (q, S row-major).

    prm_all = (omega, s, harmonics[M], parameters[NP], lambda[s]); work[0:s] gets P(t).
    Only the non-zero entries of G and A are generated.
    \"\"\"
    s = int(prm_all[1])
    omega_t = prm_all[0] * t
    sin_1 = math.sin(omega_t)
    cos_1 = math.cos(omega_t)
{controls_body}
{q_body}
{rhs_body}
    for c in range(s):
{sensitivity_body}
{input_body}
"""


_UNROLLED_TEMPLATE = """\
# Generated by mobile_ik from {qualname} for harmonics {harmonics}; do not edit.
import math

import numba

from mobile_ik._kernel import MOUNT_SIGNATURE, RHS_SIGNATURE

HARMONICS = {harmonics}


@numba.cfunc(MOUNT_SIGNATURE, cache=True, error_model="numpy")
def mount(q, prm, out):
    \"\"\"The generic module's mount: pose(q) in out[0:3], then its Jacobian row by row.\"\"\"
{mount_body}


@numba.cfunc(RHS_SIGNATURE, cache=True, error_model="numpy")
def rhs(t, y, prm_all, dy, work):
    \"\"\"The generic kernel's rhs for harmonics {harmonics} (s = {s}), its loops unrolled.

    The same operations in the same order, so the same values (up to the sign of a zero);
    work is not used.  Parameters of other harmonics give q' = NaN.
    \"\"\"
    if {guard}:  # the caller's state may be shorter: only q' is certainly there
        for i in range({n}):
            dy[i] = math.nan
        return
    omega_t = prm_all[0] * t
    sin_1 = math.sin(omega_t)
    cos_1 = math.cos(omega_t)
{body}
"""


def _module_source(module_name: str) -> str | None:
    """The full source of a loaded module (its file, read directly), or None."""
    module = sys.modules.get(module_name)
    if module is None:
        return None
    file = getattr(module, "__file__", None)
    if file and file.endswith(".py"):
        try:
            return Path(file).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            pass
    try:
        return inspect.getsource(module)
    except (OSError, TypeError):
        return None


def _class_fingerprint(cls: type[Platform]) -> str | None:
    """Cache key of a plugin's kernel, or None when its source cannot be read.

    It covers the generator version, the class's source and the full source of every
    module in the class's MRO whose class defines ``fields`` or ``pose`` (the plugin's own
    module, so a module-level helper those methods call is covered too). Computing it reads
    files only: SymPy is imported when a kernel is generated, never on a cache hit.
    """
    try:
        parts = [_GENERATOR_VERSION, cls.__module__, cls.__qualname__, inspect.getsource(cls)]
    except (OSError, TypeError):
        return None
    modules = dict.fromkeys(
        klass.__module__ for klass in cls.__mro__ if "fields" in vars(klass) or "pose" in vars(klass)
    )
    for name in modules:
        source = _module_source(name)
        if source is None:
            return None
        parts += [name, source]
    return _digest("\n".join(parts))


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


_DIGEST_LINE = "# mobile_ik kernel; sha256 of the lines below: {digest}\n"


def _with_digest(source: str) -> str:
    """The generated module as written: a first line holding the digest of the rest."""
    return _DIGEST_LINE.format(digest=hashlib.sha256(source.encode()).hexdigest()) + source


def _is_intact(path: Path) -> bool:
    """Whether ``path`` is a generated kernel whose first line matches the rest."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    first, _, rest = text.partition("\n")
    return _with_digest(rest) == text and first.startswith("# mobile_ik kernel;")


def _generate_source(cls: type[Platform], harmonics: tuple[int, ...] | None = None) -> str:
    """The kernel module of ``cls``: the generic one, or only its rhs unrolled for ``harmonics``."""
    import sympy as sp

    n, m = len(cls.state), len(cls.controls)
    if n == 0 or m == 0:
        raise ProblemError(f"platform '{cls.name or cls.__qualname__}' declares no state or no controls")
    q = sp.symbols(f"q_0:{n}", real=True)
    u = sp.symbols(f"u_0:{m}", real=True)
    psyms = {name: sp.Symbol(f"p_{i}", real=True) for i, name in enumerate(cls.parameters)}
    ns = types.SimpleNamespace(**psyms)
    probe = cls.__new__(cls)
    label = f"platform '{cls.name or cls.__qualname__}' ({cls.__module__}.{cls.__qualname__})"
    fields = cls.fields(probe, q, ns)
    try:
        G = sp.Matrix(fields)
    except (TypeError, ValueError) as exc:  # ragged rows, or not a matrix at all
        raise ProblemError(f"{label}: fields() must return {n} rows of {m} entries ({exc})") from None
    if G.shape != (n, m):
        raise ProblemError(f"{label}: fields() returned shape {G.shape}, expected ({n}, {m})")
    A = (G * sp.Matrix(u)).jacobian(q)
    pose = cls.pose(probe, q, ns)
    try:
        P = sp.Matrix(list(pose))
    except (TypeError, ValueError):
        P = None
    if P is None or P.shape != (3, 1):
        got = f"{len(pose)} entries" if isinstance(pose, (list, tuple)) else repr(type(pose).__name__)
        raise ProblemError(f"{label}: pose() must return (x, y, heading), got {got}")
    PJ = P.jacobian(q)
    constants: list[str] = []

    def rename(expr: Any, q_name: str, u_name: str) -> str:
        mapping = {s_: sp.Symbol(q_name.format(i)) for i, s_ in enumerate(q)}
        mapping.update({s_: sp.Symbol(u_name.format(i)) for i, s_ in enumerate(u)})
        mapping.update({s_: sp.Symbol(f"prm[{i}]") for i, s_ in enumerate(psyms.values())})
        return sp.pycode(expr.xreplace(mapping), fully_qualified_modules=True)

    def body(exprs: list[Any], assign: list[str], q_name: str = "q[{}]", u_name: str = "u[{}]") -> str:
        temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("c_"))
        lines = [f"    {name} = {rename(e, q_name, u_name)}" for name, e in temps]
        lines += [f"    {t} = {rename(e, q_name, u_name)}" for t, e in zip(assign, reduced)]
        return "\n".join(lines)

    def matrix_function(M_: Any, name: str) -> str:
        rows, cols = M_.shape
        if not M_.free_symbols:  # a constant matrix: built once, copied per call
            values = [[float(M_[i, j]) for j in range(cols)] for i in range(rows)]
            constants.append(f"_{name.upper()} = np.array({values!r})")
            return f"    return _{name.upper()}.copy()"
        code = body(list(M_), [f"out_{i}_{j}" for i in range(rows) for j in range(cols)])
        rows_txt = ", ".join("[" + ", ".join(f"out_{i}_{j}" for j in range(cols)) + "]" for i in range(rows))
        return code + f"\n    return [{rows_txt}]"

    pose_code = body(list(P), ["out_0", "out_1", "out_2"]) + "\n    return [out_0, out_1, out_2]"
    mount_code = body([*P, *PJ], [f"out[{k}]" for k in range(3 + 3 * n)])

    # -- the compiled right-hand side: controls, then q' = G u, then S' = A S + G P ----
    lam_at = 2 + m + len(psyms)
    ctl: list[str] = []
    offsets = ["0"]
    for i in range(m):
        o = offsets[i]
        ctl += [
            f"    # control {i}: basis [1, sin ωt, cos ωt, ...] in work[o_{i}:], u_{i} = P_{i}(t) λ^{i}",
            f"    h_{i} = int(prm_all[{2 + i}])",
            f"    o_{i} = {o}",
            f"    work[o_{i}] = 1.0",
            f"    u_{i} = prm_all[{lam_at} + o_{i}]",
            "    sin_j = sin_1",
            "    cos_j = cos_1",
            f"    for j in range(h_{i}):",
            f"        k = o_{i} + 1 + 2 * j",
            "        work[k] = sin_j",
            "        work[k + 1] = cos_j",
            f"        u_{i} += prm_all[{lam_at} + k] * sin_j + prm_all[{lam_at} + k + 1] * cos_j",
            "        sin_j, cos_j = sin_j * cos_1 + cos_j * sin_1, cos_j * cos_1 - sin_j * sin_1",
        ]
        offsets.append(f"o_{i} + 1 + 2 * h_{i}")
    q_lines = [f"    q_{i} = y[{i}]" for i in range(n)]
    q_lines += [f"    prm_{i} = prm_all[{2 + m + i}]" for i in range(len(psyms))]

    def rhs_rename(expr: Any) -> Any:
        return expr.xreplace({s_: sp.Symbol(f"prm_{i}") for i, s_ in enumerate(psyms.values())})

    qdot = G * sp.Matrix(u)
    g_nonzero = [(i, j) for i in range(n) for j in range(m) if G[i, j] != 0]
    a_nonzero = [(i, j) for i in range(n) for j in range(n) if A[i, j] != 0]
    exprs = [rhs_rename(qdot[i]) for i in range(n)]
    exprs += [rhs_rename(G[i, j]) for i, j in g_nonzero]
    exprs += [rhs_rename(A[i, j]) for i, j in a_nonzero]
    assign = [f"dy[{i}]" for i in range(n)]
    assign += [f"g_{i}_{j}" for i, j in g_nonzero]
    assign += [f"a_{i}_{j}" for i, j in a_nonzero]
    rhs_code = body(exprs, assign, q_name="q_{}", u_name="u_{}")
    if harmonics is not None:
        qualname = f"{cls.__module__}.{cls.__qualname__}"
        return _unrolled_source(
            qualname, harmonics, n, lam_at, q_lines, rhs_code, g_nonzero, a_nonzero, mount_code
        )

    used_rows = sorted({j for _, j in a_nonzero})
    sens = [f"        s_{k} = y[{n} + {k} * s + c]" for k in used_rows]
    for i in range(n):
        terms = [f"a_{i}_{k} * s_{k}" for ii, k in a_nonzero if ii == i]
        sens.append(f"        dy[{n} + {i} * s + c] = {' + '.join(terms) if terms else '0.0'}")
    inputs = []
    for j in range(m):
        rows = [i for i, jj in g_nonzero if jj == j]
        if not rows:
            continue
        inputs.append(f"    for c in range(o_{j}, {offsets[j + 1]}):")
        inputs.append("        b = work[c]")
        for i in rows:
            inputs.append(f"        dy[{n} + {i} * s + c] += g_{i}_{j} * b")
    return _TEMPLATE.format(
        qualname=f"{cls.__module__}.{cls.__qualname__}",
        n=n,
        m=m,
        np_=len(psyms),
        fields_body=matrix_function(G, "fields"),
        drift_body=matrix_function(A, "drift_jacobian"),
        pose_body=pose_code,
        pose_jac_body=matrix_function(PJ, "pose_jacobian"),
        mount_body=mount_code,
        constants="".join(f"{line}\n" for line in constants),
        controls_body="\n".join(ctl),
        q_body="\n".join(q_lines),
        rhs_body=rhs_code,
        sensitivity_body="\n".join(sens),
        input_body="\n".join(inputs),
    )


def _unrolled_source(
    qualname: str,
    harmonics: tuple[int, ...],
    n: int,
    lam_at: int,
    q_lines: list[str],
    rhs_code: str,
    g_nonzero: list[tuple[int, int]],
    a_nonzero: list[tuple[int, int]],
    mount_code: str,
) -> str:
    """The generic rhs of ``_TEMPLATE`` written out for ``harmonics``: the basis values, the
    controls, then every entry of ``S' = A S + G P``, in the generic loops' order of operations;
    and the generic module's ``mount`` (so that an evaluation needs this module alone)."""
    s = sum(1 + 2 * h for h in harmonics)
    basis: list[str] = []  # sin kωt, cos kωt by the generic kernel's recurrence
    for k in range(1, max(harmonics)):
        basis += [
            f"    sin_{k + 1} = sin_{k} * cos_1 + cos_{k} * sin_1",
            f"    cos_{k + 1} = cos_{k} * cos_1 - sin_{k} * sin_1",
        ]
    controls: list[str] = []
    columns: list[tuple[int, str]] = []  # per coefficient: its control and basis value
    for i, h in enumerate(harmonics):
        o = len(columns)
        controls.append(f"    u_{i} = prm_all[{lam_at + o}]")
        columns.append((i, "1.0"))
        for j in range(1, h + 1):
            k = lam_at + o + 2 * j - 1
            controls.append(f"    u_{i} += prm_all[{k}] * sin_{j} + prm_all[{k + 1}] * cos_{j}")
            columns += [(i, f"sin_{j}"), (i, f"cos_{j}")]
    sensitivity = []
    for i in range(n):
        for c, (j, b) in enumerate(columns):
            terms = [f"a_{i}_{k} * y[{n + k * s + c}]" for ii, k in a_nonzero if ii == i]
            if (i, j) in g_nonzero:
                terms.append(f"g_{i}_{j}" if b == "1.0" else f"g_{i}_{j} * {b}")
            sensitivity.append(f"    dy[{n + i * s + c}] = {' + '.join(terms) or '0.0'}")
    guard = " or ".join(
        [f"prm_all[1] != {s}", *(f"prm_all[{2 + i}] != {h}" for i, h in enumerate(harmonics))]
    )
    return _UNROLLED_TEMPLATE.format(
        qualname=qualname,
        harmonics=harmonics,
        s=s,
        n=n,
        guard=guard,
        body="\n".join([*basis, *controls, *q_lines, rhs_code, *sensitivity]),
        mount_body=mount_code,
    )


_MODULES: dict[type, types.ModuleType] = {}
_UNROLLED: dict[tuple[type, tuple[int, ...]], types.ModuleType] = {}
_MODULES_LOCK = threading.RLock()  # one thread generates and loads a kernel; the others wait for it


def _generated_module(cls: type[Platform]) -> types.ModuleType:
    """The kernel module of a plugin class: from the cache folder when intact, else generated."""
    with _MODULES_LOCK:
        if cls not in _MODULES:
            _MODULES[cls] = _load_module(cls)
        return _MODULES[cls]


def _unrolled_module(cls: type[Platform], harmonics: tuple[int, ...]) -> types.ModuleType:
    """The module of ``cls``'s rhs unrolled for ``harmonics`` (cached like the generic one)."""
    with _MODULES_LOCK:
        key = (cls, harmonics)
        if key not in _UNROLLED:
            _UNROLLED[key] = _load_module(cls, harmonics)
        return _UNROLLED[key]


def _load_module(cls: type[Platform], harmonics: tuple[int, ...] | None = None) -> types.ModuleType:
    folder = cache_dir()
    source = None
    fingerprint = _class_fingerprint(cls)
    if fingerprint is None:  # no source to key on: the generated text is the key
        source = _generate_source(cls, harmonics)
        fingerprint = _digest(source)
    suffix = "" if harmonics is None else "_h" + "-".join(map(str, harmonics))
    path = folder / f"{cls.__name__.lower()}_{fingerprint}{suffix}.py"
    if not _is_intact(path):  # missing, corrupted or edited by hand
        if source is None:
            source = _generate_source(cls, harmonics)
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_writer(path) as fh:
            fh.write(_with_digest(source).encode("utf-8"))
    module_name = f"mobile_ik_generated.{path.stem}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    return module
