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

import contextlib
import hashlib
import inspect
import os
import stat
import sys
import threading
import types
from collections.abc import Callable, Mapping, Sequence
from functools import cache, cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from . import _codegen, _compiling
from ._codegen import generate_source
from ._io import atomic_writer, owner_only
from .errors import ProblemError, printable
from .registry import Registry
from .validate import harmonics as valid_harmonics
from .validate import is_number, number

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

_GENERATOR_VERSION = "7"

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
    #: The rate limits the platform offers as keys (``[platform] max_speed``): key → (group,
    #: name), the control (``"controls"``) or state rate (``"state_rates"``) whose absolute value
    #: it bounds, in that quantity's units per second (docs/design.md §1.12); none by default.
    rate_limits: ClassVar[Mapping[str, tuple[str, str]]] = {}
    #: The keys of the platform's wheel model (:meth:`wheels`), such as ``("wheel_radius",
    #: "track")``, metres; none: the platform has no wheel commands beyond its controls.
    wheel_keys: ClassVar[tuple[str, ...]] = ()
    #: Whether :meth:`G` takes a stack of states (N, n) and returns (N, n, m), as the generated
    #: one does: :func:`mobile_ik.verify_many` then integrates many records at once.  A subclass
    #: that overrides :meth:`G` without setting this is taken to take one state (its records
    #: are verified one by one, as :func:`mobile_ik.verify` does).
    G_broadcasts: ClassVar[bool] = True

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "G" in vars(cls) and "G_broadcasts" not in vars(cls):
            cls.G_broadcasts = False

    def __init__(self, **parameters: float) -> None:
        values = dict(self.parameters)
        drive: dict[str, float] = {}
        label = self.name or type(self).__qualname__
        for key, value in parameters.items():
            if key not in self.parameters and key not in self.drive_keys():
                reason = f"unknown key of platform '{label}' ({self._keys()})"
                raise ProblemError(reason, key=key, value=value)
            if not is_number(value):  # a bool is an int to Python, and "1" converts with float()
                raise ProblemError(
                    f"a parameter of platform '{label}' must be a number", key=key, value=value
                )
            if key in self.parameters:
                values[key] = number(value, key)
            else:  # a limit of zero would stop the motion; a wheel of no size has no speed
                drive[key] = number(value, key, positive=True)
        self.values: dict[str, float] = values
        #: the rate limits and wheel dimensions given (:attr:`rate_limits`, :attr:`wheel_keys`)
        self.drive: dict[str, float] = drive
        self._prm = np.array([values[k] for k in self.parameters], dtype=float)
        self.check()
        self.check_drive()

    @classmethod
    def drive_keys(cls) -> tuple[str, ...]:
        """The keys of :attr:`rate_limits` and :attr:`wheel_keys`: what a platform takes beside its
        :attr:`parameters` (they do not enter its vector fields)."""
        return (*cls.rate_limits, *cls.wheel_keys)

    @classmethod
    def _keys(cls) -> str:
        """What the platform takes, for a message: parameters, rate limits, wheel keys."""
        groups = (
            ("parameters", cls.parameters),
            ("rate limits", cls.rate_limits),
            ("wheels", cls.wheel_keys),
        )
        return "; ".join(f"{what}: {', '.join(keys) or 'none'}" for what, keys in groups)

    # -- what a plugin writes -------------------------------------------------------------
    def check(self) -> None:
        """Reject parameter values outside the model (raise :class:`ProblemError`); optional."""

    def fields(self, q: Sequence[Any], p: Any) -> Sequence[Sequence[Any]]:
        """The n × m matrix ``G(q)`` as SymPy expressions of ``q`` and ``p.<parameter>``."""
        raise NotImplementedError

    def pose(self, q: Sequence[Any], p: Any) -> tuple[Any, Any, Any]:
        """Planar pose ``(x, y, heading)`` of the arm mount, as SymPy expressions."""
        raise NotImplementedError

    def wheels(self, q: FloatArray, u: FloatArray) -> dict[str, FloatArray]:
        """Wheel commands at states ``q`` (N, n) under controls ``u`` (N, m), by name, each (N,),
        from :attr:`drive` (the keys :attr:`wheel_keys` name); optional, default none.

        The plugin states each command's units in its docstring (rad/s for a wheel's rotation,
        m/s for a speed, rad for a steering angle).  Called with the motion's controls, already
        scaled by its time law.
        """
        return {}

    def check_drive(self) -> None:
        """Refuse an incomplete wheel model (raise :class:`ProblemError` naming the key); by
        default every key of :attr:`wheel_keys` or none of them must be given.

        Raises:
            TypeError: a rate limit that names no control or state of the platform (the plugin's
                declaration is wrong, whatever the problem).
        """
        for key, (group, name) in self.rate_limits.items():
            names = {"controls": self.controls, "state_rates": self.state}.get(group, ())
            if name not in names:
                where = f"{type(self).__qualname__}.rate_limits[{key!r}]"
                raise TypeError(f"{where} names no control or state rate: {(group, name)}")
        given = [key for key in self.wheel_keys if key in self.drive]
        if given and len(given) < len(self.wheel_keys):
            missing = next(key for key in self.wheel_keys if key not in self.drive)
            label = self.name or type(self).__qualname__
            raise ProblemError(
                f"the wheel model of platform '{label}' needs {' and '.join(self.wheel_keys)}; "
                f"'{missing}' is missing",
                key=given[0],
                value=self.drive[given[0]],
            )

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

    def rhs_states_for(self, harmonics: Sequence[int]) -> Any:
        """The compiled right-hand side of the platform alone, ``q' = G(q) P(t) λ`` (no
        sensitivity; the same parameters ``prm_all`` as :attr:`rhs`), from the module of
        :meth:`kernels_for`: an integration of ``n`` states instead of ``n (1 + s)``, for the
        task error without its Jacobian (:meth:`mobile_ik.Kinematics.residual`).  Parameters of
        other harmonics give NaN; beyond :data:`MAX_UNROLLED` coefficients, the generic module's.

        Raises:
            ValueError: ``harmonics`` does not have one entry per control.
        """
        key = self._harmonics_key(harmonics)
        if sum(1 + 2 * h for h in key) > MAX_UNROLLED:
            return self._generated.rhs_states
        return _unrolled_module(type(self), key).rhs_states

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
        return valid_harmonics(harmonics, controls=self.m)  # a ProblemError is a ValueError

    @property
    def parameter_vector(self) -> FloatArray:
        """Parameter values in declaration order (as the generated code reads them)."""
        return self._prm

    def G(self, q: FloatArray) -> FloatArray:
        """Vector fields ``G(q)``: shape (n, m) at one state ``q`` (n,); shape (N, n, m) at a
        stack of states (N, n), by NumPy over the stack (the generated ``fields_stacked``; the
        one-state value is the plain-Python ``fields``', unchanged).  A subclass that overrides
        this method declares whether its own takes a stack (:attr:`G_broadcasts`)."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 2:
            return np.asarray(self._generated.fields_stacked(q.T, self._prm), dtype=float).transpose(2, 0, 1)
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
        args = ", ".join(f"{k}={v!r}" for k, v in {**self.values, **self.drive}.items())
        return f"{type(self).__name__}({args})"


# -- code generation ----------------------------------------------------------------------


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

    It covers the generator (:func:`_generator_key`), the class's source and the full source
    of every module in the class's MRO whose class defines ``fields`` or ``pose`` (the plugin's
    own module, so a module-level helper those methods call is covered too). Computing it
    reads files only: SymPy is imported when a kernel is generated, never on a cache hit.
    """
    try:
        parts = [_generator_key(), cls.__module__, cls.__qualname__, _class_source(cls)]  # type: ignore[arg-type]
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


@cache
def _class_source(cls: type[Platform]) -> str:
    """``inspect.getsource(cls)``, read once a process (it tokenizes the class's whole file: 10 ms
    each for the generic and the unrolled module of one platform)."""
    return inspect.getsource(cls)


@cache
def _generator_key() -> str:
    """What of the generator the cache key covers: :data:`_GENERATOR_VERSION` and the source of
    :mod:`mobile_ik._codegen` (the templates), so that a changed generator never loads a module
    an older one wrote (:func:`_is_intact` checks only that a file is whole); the version alone
    where that source cannot be read.  The signatures the templates compile to are imported
    from :mod:`mobile_ik._kernel` when a module loads, so they need no key."""
    try:
        source = Path(_codegen.__file__).read_text(encoding="utf-8")
    except (OSError, TypeError, UnicodeDecodeError):  # no file (a frozen install): the version
        source = ""
    return _digest(f"{_GENERATOR_VERSION}\n{source}")


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


_DIGEST_LINE = "# mobile_ik kernel; sha256 of the lines below: {digest}\n"


def _with_digest(source: str) -> str:
    """The generated module as written: a first line holding the digest of the rest."""
    return _DIGEST_LINE.format(digest=hashlib.sha256(source.encode()).hexdigest()) + source


def _intact_text(path: Path) -> str | None:
    """The text of ``path`` if it is a generated kernel whose first line matches the rest."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    first, _, rest = text.partition("\n")
    return text if _with_digest(rest) == text and first.startswith("# mobile_ik kernel;") else None


#: The folder of this process's kernels when the cache folder cannot be trusted (made once).
_PRIVATE: list[Path] = []


def _kernel_folder() -> Path:
    """:func:`cache_dir`, created ``0o700``, if it is this user's own and no one else may write
    it; else this process's private folder (:func:`_private_folder`)."""
    folder = cache_dir()
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError:
        return _private_folder(f"the kernel cache {printable(str(folder))} cannot be made")
    if not owner_only(folder, folder=True):
        return _private_folder(
            f"the kernel cache {printable(str(folder))} is not this user's own or others may write it"
        )
    return folder


def _private_folder(why: str) -> Path:
    """A folder of this process's own (``0o700``, removed at exit), said once in one warning."""
    if not _PRIVATE:
        import atexit
        import shutil
        import tempfile
        import warnings

        _PRIVATE.append(Path(tempfile.mkdtemp(prefix="mobile_ik-kernels-")))
        atexit.register(shutil.rmtree, _PRIVATE[0], ignore_errors=True)
        warnings.warn(
            f"{why}: not used; kernels are generated in {_PRIVATE[0]} for this process", stacklevel=2
        )
    return _PRIVATE[0]


def _trusted(path: Path) -> bool:
    """Whether this user alone may have written the kernel ``path`` and numba's files of it
    (``__pycache__/STEM.*.nbi``, ``.nbc``: what numba loads, pickles among them)."""
    if os.path.lexists(path) and not owner_only(path):
        return False
    numba_folder = path.parent / "__pycache__"
    if not os.path.lexists(numba_folder):
        return True
    return owner_only(numba_folder, folder=True) and all(owner_only(file) for file in _numba_files(path))


def _numba_files(path: Path) -> list[Path]:
    """numba's cache files of the kernel ``path`` (``__pycache__/STEM.*.nbi``, ``.nbc``)."""
    folder = path.parent / "__pycache__"
    return [*folder.glob(f"{path.stem}.*.nbi"), *folder.glob(f"{path.stem}.*.nbc")]


def _keep_private(path: Path) -> None:
    """No group or other write permission on the kernel ``path`` and numba's files of it (which
    a umask of 002 would give them), so that the next process trusts them (:func:`_trusted`)."""
    for file in (path, *_numba_files(path)):
        try:
            mode = os.lstat(file).st_mode
            if mode & 0o022:
                os.chmod(file, stat.S_IMODE(mode) & ~0o022)
        except OSError:  # gone, or not this user's: the next load distrusts it
            pass


def _exec_source(module_name: str, path: Path, text: str) -> types.ModuleType:
    """The module of ``text`` (the verified text of ``path``), compiled from that text: no
    bytecode file is read or written (a ``__pycache__/*.pyc`` beside it is never looked at)."""
    code = compile(text, str(path), "exec", dont_inherit=True)
    module = types.ModuleType(module_name)
    module.__file__ = str(path)
    sys.modules[module_name] = module
    try:
        exec(code, module.__dict__)
    except BaseException:
        del sys.modules[module_name]
        raise
    return module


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
    """The kernel module of ``cls`` (unrolled for ``harmonics``): the cache's text when intact and
    trusted (:func:`_trusted`), else generated and written; compiled from the text it checked."""
    source = None
    fingerprint = _class_fingerprint(cls)
    if fingerprint is None:  # no source to key on: the generated text is the key
        source = generate_source(cls, harmonics)
        fingerprint = _digest(source)
    suffix = "" if harmonics is None else "_h" + "-".join(map(str, harmonics))
    path = _kernel_folder() / f"{cls.__name__.lower()}_{fingerprint}{suffix}.py"
    if not _trusted(path):
        path = (
            _private_folder(
                f"the kernel {printable(str(path))} is not this user's own or others may write it"
            )
            / path.name
        )
    text = _intact_text(path)
    if text is None:  # missing, corrupted or edited by hand
        _compiling.announce()
        if source is None:
            source = generate_source(cls, harmonics)
        text = _with_digest(source)
        with atomic_writer(path) as fh:
            fh.write(text.encode("utf-8"))
    with contextlib.suppress(OSError):  # numba's folder, before numba makes it with the umask's mode
        (path.parent / "__pycache__").mkdir(mode=0o700, exist_ok=True)
    module = _exec_source(f"{_compiling.GENERATED}.{path.stem}", path, text)
    _keep_private(path)
    return module
