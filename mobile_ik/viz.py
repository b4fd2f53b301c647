"""Meshcat playback of a solve result: the motion over ``[0, T]`` and the iterations.

The scene holds the platform (drawn by its plugin, see :mod:`mobile_ik.visuals`), the arm
from its URDF visuals (Pinocchio's geometry model; meshes resolved relative to the URDF
file or through ``package://``), the target as a marker, the tool path ``y(t)`` and the
platform path on the ground (the drawing, under ``/meshcat/mobile_ik``, is shifted
horizontally so that its centre is at meshcat's origin, where the camera looks).  One meshcat
animation, with meshcat's own play / pause / scrub controls (the "Animations" folder),
carries two clips of the same length:

* ``motion``: the platform driving from ``q0`` to ``q(T)``, the arm fixed at ``x``;
* ``iterations``: the platform path and the arm pose at ``T`` of each iterate, from the
  first to the solution (at most ``max_iterates`` of them, evenly sampled).  This group is
  hidden unless ``show_iterations=True``; tick it in meshcat's "Scene" folder.

Entry points: :func:`scene` fills a ``meshcat.Visualizer``; :func:`write_html` writes one
standalone ``.html`` file (no server, no network); :func:`serve` runs a live viewer bound
to 127.0.0.1; :func:`notebook` returns an object a Jupyter cell displays inline.

Example::

    import mobile_ik as mi
    from mobile_ik import viz

    result = mi.solve(*mi.load_problem("examples/paper_fig2.toml"))
    viz.write_html(result, "fig2.html")
    with viz.serve(result) as viewer:
        print(viewer.url)
"""

from __future__ import annotations

import asyncio
import base64
import dataclasses
import errno
import html as html_lib
import math
import os
import threading
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ._io import atomic_writer
from .errors import MobileIKError, ProblemError, ResultFileError
from .results import Result, rebuild, trajectory
from .visuals import VisualPart, planar_transform, rotation_x

__all__ = [
    "NotebookScene",
    "SceneSummary",
    "Viewer",
    "ViewerError",
    "VizWarning",
    "notebook",
    "scene",
    "serve",
    "write_html",
]

FloatArray = NDArray[np.float64]

#: Group of everything this module draws, under the visualizer's path (``/meshcat/mobile_ik``).
ROOT = "mobile_ik"
#: First port tried by :func:`serve` when none is requested (meshcat's default).
DEFAULT_PORT = 7000
_PORT_TRIES = 20
#: rtol = atol of the integrations behind the drawing (pixels, not digits).
_DRAW_TOLERANCE = 1e-9

_TOOL_PATH_COLOUR = 0xF28C28
_PLATFORM_PATH_COLOUR = 0x2060C0
_TARGET_COLOUR = 0xD02020


class ViewerError(MobileIKError, ValueError):
    """Playback cannot start: a bad port, or no free port on 127.0.0.1."""


class VizWarning(UserWarning):
    """The drawing fell back (kinematic skeleton, plain box) or the port was changed."""


@dataclass(frozen=True)
class SceneSummary:
    """What :func:`scene` drew.

    Attributes:
        objects: scene paths that received an object (``set_object``), e.g.
            ``"/meshcat/mobile_ik/motion/platform/body/shape"``.
        animated: scene paths animated by the clips.
        arm: ``"visuals"`` (URDF visuals) or ``"skeleton"`` (lines between joint frames).
        iterates: indices (into ``result.iterates``) shown by the iterations clip.
        duration: playback length of both clips, seconds.
        notes: what fell back, one line each (also issued as :class:`VizWarning`).
    """

    objects: tuple[str, ...]
    animated: tuple[str, ...]
    arm: Literal["visuals", "skeleton"]
    iterates: tuple[int, ...]
    duration: float
    notes: tuple[str, ...]


# -- the public entry points -------------------------------------------------------------------


def scene(
    result: Result,
    vis: Any,
    *,
    duration: float = 4.0,
    samples: int = 121,
    max_iterates: int = 60,
    show_iterations: bool = False,
    play: bool = True,
) -> SceneSummary:
    """Draw ``result`` into the meshcat visualizer ``vis`` and load its animation.

    Args:
        result: a solve result (from :func:`mobile_ik.solve` or :meth:`Result.load`).
        vis: a ``meshcat.Visualizer`` (live, or built on any meshcat window).
        duration: playback length of each clip in seconds (the motion's ``[0, T]`` is
            stretched to it).
        samples: time samples of the motion clip and of the paths.
        max_iterates: at most this many iterates in the iterations clip (evenly sampled,
            the first and the last always included).
        show_iterations: make the iterations group visible from the start.
        play: start playing when the page loads.

    Returns:
        A :class:`SceneSummary`.

    Raises:
        ResultFileError: the result cannot be drawn (its platform plugin is not
            installed, its problem tables are incomplete, its controls cannot be integrated).
    """
    _import_meshcat()
    import meshcat.animation as ma

    if not duration > 0 or not math.isfinite(duration):
        raise ViewerError(f"duration must be a positive number of seconds, got {duration!r}")
    if samples < 2 or max_iterates < 2:
        raise ViewerError(f"samples and max_iterates must be at least 2, got {samples}, {max_iterates}")
    drawing = _Drawing.of(result)
    root = vis[ROOT]
    writer = _SceneWriter(root)
    anim = ma.Animation(default_framerate=1)  # key times in seconds

    # -- static markers and paths of the solution
    target = np.asarray(result.problem["task"]["target"], dtype=float)
    writer.sphere("target", 0.06, _TARGET_COLOUR, translation=target)
    writer.line("target_drop", np.array([[target[0], target[1], 0.0], target]), _TARGET_COLOUR, opacity=0.5)

    t, qs, ys = drawing.motion(np.linspace(0.0, drawing.horizon, samples))
    writer.line("motion/tool_path", ys, _TOOL_PATH_COLOUR)
    writer.line("motion/platform_path", drawing.ground_path(qs), _PLATFORM_PATH_COLOUR)

    # -- the motion clip: the platform and the mount (with the arm fixed at x) over [0, T]
    writer.platform("motion/platform", drawing.parts)
    writer.arm("motion/mount/arm", drawing.arm_shapes)
    writer.pose_arm("motion/mount/arm", drawing.arm_poses(result.x))
    frames = t / drawing.horizon * duration
    for frame, q in zip(frames, qs):
        poses = drawing.platform_poses(q)
        mount = drawing.mount(q)
        with anim.at_frame(root, float(frame)) as f:
            for name, pose in poses.items():
                writer.animate(f, f"motion/platform/{name}", pose)
            writer.animate(f, "motion/mount", mount)
    writer.pose_platform("motion/platform", drawing.platform_poses(qs[0]))
    writer.transform("motion/mount", drawing.mount(qs[0]))

    # -- the iterations clip
    indices = _sample_iterates(len(result.iterates), max_iterates)
    shown = writer.iterations(
        anim, drawing, result, indices, duration=duration, visible=show_iterations, samples=min(samples, 61)
    )
    _frame_scene(vis, root, np.vstack([ys, drawing.ground_path(qs), target[None, :]]))
    vis.set_animation(anim, play=play, repetitions=1)
    return SceneSummary(
        objects=tuple(writer.objects),
        animated=tuple(f"{root.path.lower()}/{p}" for p in sorted(writer.animated)),
        arm=drawing.arm_mode,
        iterates=tuple(shown),
        duration=float(duration),
        notes=tuple(drawing.notes + writer.notes),
    )


def write_html(result: Result, path: str | Path, **options: Any) -> Path:
    """Write the scene and its animation as one standalone HTML file (meshcat's ``static_html``).

    The file embeds meshcat's viewer script and every drawing command; it opens offline
    in a browser, with no server.

    Args:
        result: a solve result.
        path: the ``.html`` file to write (its folder must exist); written whole or not at all.
        **options: passed to :func:`scene` (``duration``, ``samples``, ``max_iterates``,
            ``show_iterations``, ``play``).

    Returns:
        The path written.
    """
    path = Path(path)
    vis, _ = _recorded(result, **options)
    text = vis.static_html()
    try:
        with atomic_writer(path) as fh:
            fh.write(text.encode("utf-8"))
    except OSError as exc:
        raise ViewerError(f"{path}: cannot write the HTML file ({exc.strerror or exc})") from None
    return path


class NotebookScene:
    """A standalone scene that a Jupyter cell displays inline (an ``<iframe srcdoc>``).

    Attributes:
        html: the standalone HTML page (as :func:`write_html` writes it).
        height: height of the inline frame, pixels.
    """

    def __init__(self, html: str, height: int = 480) -> None:
        self.html = html
        self.height = height

    def _repr_html_(self) -> str:
        doc = html_lib.escape(self.html, quote=True)
        return (
            f'<div style="height: {self.height}px; width: 100%; resize: both; overflow: hidden">'
            f'<iframe srcdoc="{doc}" style="width: 100%; height: 100%; border: none"></iframe></div>'
        )


def notebook(result: Result, *, height: int = 480, **options: Any) -> NotebookScene:
    """The scene for a notebook cell: make it the cell's last expression to display it.

    Works offline and on a remote kernel (no server; the page is embedded in the cell).

    Args:
        result: a solve result.
        height: height of the inline view, pixels.
        **options: passed to :func:`scene`.
    """
    vis, _ = _recorded(result, **options)
    return NotebookScene(vis.static_html(), height=height)


def serve(result: Result, *, port: int | None = None, **options: Any) -> Viewer:
    """Run a live meshcat viewer of ``result`` on 127.0.0.1 (loopback only).

    The viewer serves meshcat's page at :attr:`Viewer.url` and speaks meshcat's websocket
    protocol; the scene and the animation are loaded when a browser connects, and
    later drawing through :attr:`Viewer.visualizer` reaches connected browsers at once.

    Args:
        result: a solve result.
        port: TCP port, default 7000.  A port in use is replaced by the next free one,
            with a :class:`VizWarning` (also in :attr:`Viewer.note`).  0 lets the system
            choose.
        **options: passed to :func:`scene`.

    Returns:
        A running :class:`Viewer`; call :meth:`Viewer.close` (or use it as a context
        manager) to stop it.

    Raises:
        ViewerError: a port outside 0..65535, or no free port.
        ResultFileError: the result cannot be drawn.
    """
    if port is not None and (isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535):
        raise ViewerError(f"port must be an integer in 0..65535, got {port!r}")
    vis, summary = _recorded(result, **options)
    sockets, actual, note = _bind(port)
    if note:
        warnings.warn(note, VizWarning, stacklevel=2)
    return Viewer(vis, summary, sockets, actual, note)


class Viewer:
    """A live meshcat viewer on 127.0.0.1, started by :func:`serve`.

    Attributes:
        url: the page to open, ``http://127.0.0.1:<port>/static/``.
        port: the TCP port served.
        note: why the port differs from the requested one, or ``None``.
        visualizer: a ``meshcat.Visualizer`` on this viewer's scene (draw more with it).
        summary: what :func:`scene` drew.
    """

    def __init__(
        self, vis: Any, summary: SceneSummary, sockets: list[Any], port: int, note: str | None
    ) -> None:
        self.visualizer = vis
        self.summary = summary
        self.port = port
        self.url = f"http://127.0.0.1:{port}/static/"
        self.note = note
        self._window: _SceneRecorder = vis.window
        self._sockets = sockets
        self._clients: set[Any] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=f"mobile_ik-viewer-{port}", daemon=True)
        self._thread.start()
        self._ready.wait(10.0)
        if self._failure is not None:
            raise ViewerError(f"the viewer could not start: {self._failure}") from None
        self._window.listeners.append(self._forward)

    # -- lifetime
    @property
    def running(self) -> bool:
        """Whether the server thread is serving."""
        return self._thread.is_alive()

    def close(self) -> None:
        """Stop serving: close the browsers' connections and free the port.  Idempotent."""
        if self._forward in self._window.listeners:
            self._window.listeners.remove(self._forward)
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and self._thread.is_alive():
            try:
                loop.call_soon_threadsafe(stop.set)
            except RuntimeError:  # the loop has already closed
                pass
        self._thread.join(10.0)
        for sock in self._sockets:
            sock.close()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the server stops (:meth:`close` from another thread) or ``timeout`` s.

        Returns:
            Whether the server is still running.
        """
        self._thread.join(timeout)
        return self._thread.is_alive()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.running else "closed"
        return f"<mobile_ik.viz.Viewer {self.url} ({state})>"

    # -- the server thread
    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:  # reported to the constructor, which is waiting
            self._failure = exc
            self._ready.set()

    async def _main(self) -> None:
        import tornado.httpserver
        import tornado.web
        import tornado.websocket

        viewer = self

        class Socket(tornado.websocket.WebSocketHandler):
            def open(self, *args: str, **kwargs: str) -> None:
                viewer._clients.add(self)
                for message in viewer._window.messages():
                    self.write_message(message, binary=True)

            def on_message(self, message: str | bytes) -> None:  # the page sends image captures only
                pass

            def on_close(self) -> None:
                viewer._clients.discard(self)

        app = tornado.web.Application(
            [
                (
                    r"/static/(.*)",
                    tornado.web.StaticFileHandler,
                    {"path": str(_viewer_root()), "default_filename": "index.html"},
                ),
                (r"/", Socket),
            ]
        )
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        server = tornado.httpserver.HTTPServer(app)
        server.add_sockets(self._sockets)
        self._ready.set()
        await self._stop.wait()
        server.stop()
        for client in list(self._clients):
            client.close()
        try:
            await asyncio.wait_for(server.close_all_connections(), 2.0)
        except TimeoutError:
            pass

    def _forward(self, message: bytes) -> None:
        loop = self._loop
        if loop is None or loop.is_closed():
            return

        def send() -> None:
            for client in list(self._clients):
                client.write_message(message, binary=True)

        loop.call_soon_threadsafe(send)


# -- what is drawn: platform, arm, paths ------------------------------------------------------


@dataclass
class _ArmShape:
    """One visual of the arm: a meshcat geometry attached to a joint."""

    name: str
    joint: int
    placement: FloatArray  # in the joint's frame (geometry placement, or identity for skeleton)
    geometry: Any  # a meshcat Geometry, or an Object (skeleton lines)
    colour: tuple[float, float, float, float]
    intrinsic: FloatArray  # applied to the shape before the placement (scale, cylinder axis)


class _Drawing:
    """Everything the scene needs from a result, computed once."""

    def __init__(self, result: Result) -> None:
        self.result = result
        try:
            platform, arm, basis = rebuild(result)
        except ProblemError as exc:  # UnknownNameError (plugin not installed), URDFError, …
            raise ResultFileError(f"cannot draw this result: {exc}") from None
        self.platform = platform
        self.arm = arm
        self.basis = basis
        self.horizon = float(basis.horizon)
        self.offset = _translation(
            *np.asarray(result.problem["arm"].get("mount", (0.0, 0.0, 0.0)), dtype=float)
        )
        self.notes: list[str] = []
        self.parts = self._parts()
        self.arm_mode: Literal["visuals", "skeleton"] = "visuals"
        self.arm_shapes = self._arm_shapes()

    @classmethod
    def of(cls, result: Result) -> _Drawing:
        if not isinstance(result, Result):
            raise ResultFileError(f"expected a mobile_ik.Result, got {type(result).__name__}")
        return cls(result)

    # -- motion
    def motion(
        self, times: FloatArray, result: Result | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        try:
            return trajectory(
                result or self.result,
                times,
                tolerance=_DRAW_TOLERANCE,
                models=(self.platform, self.arm, self.basis),
            )
        except (ValueError, FloatingPointError, ResultFileError) as exc:
            raise ResultFileError(f"cannot integrate the result's controls for drawing: {exc}") from None

    def mount(self, q: FloatArray) -> FloatArray:
        """World transform of the arm base: mount pose ∘ mount offset."""
        x, y, heading = (float(v) for v in self.platform.mount_pose(q))
        return planar_transform(x, y, heading) @ self.offset

    def ground_path(self, qs: FloatArray) -> FloatArray:
        poses = np.array([self.platform.mount_pose(q) for q in qs], dtype=float)
        return np.column_stack([poses[:, 0], poses[:, 1], np.full(len(poses), 0.005)])

    # -- platform
    def _parts(self) -> list[VisualPart]:
        plat = self.platform
        visual_parts = getattr(plat, "visual_parts", None)
        if callable(visual_parts) and callable(getattr(plat, "visual_poses", None)):
            parts = list(visual_parts())
            names = [p.name for p in parts]
            if len(set(names)) != len(names):
                raise ResultFileError(
                    f"platform '{plat.name}': visual part names repeat ({', '.join(names)})"
                )
            return parts
        self.notes.append(f"platform '{plat.name}' defines no visual_parts(); drawn as a box")
        return [VisualPart("body", "box", (0.8, 0.5, 0.2), (0.55, 0.55, 0.6, 1.0))]

    def platform_poses(self, q: FloatArray) -> dict[str, FloatArray]:
        plat = self.platform
        visual_poses = getattr(plat, "visual_poses", None)
        if callable(visual_poses) and callable(getattr(plat, "visual_parts", None)):
            poses = {k: np.asarray(v, dtype=float) for k, v in visual_poses(q).items()}
            missing = [p.name for p in self.parts if p.name not in poses]
            if missing:
                raise ResultFileError(f"platform '{plat.name}': visual_poses() lacks {', '.join(missing)}")
            return poses
        x, y, heading = (float(v) for v in plat.mount_pose(q))
        return {"body": planar_transform(x, y, heading, z=0.1)}

    # -- arm
    def _arm_shapes(self) -> list[_ArmShape]:
        urdf = self.arm.path
        text = self.arm.text
        try:
            resolved, missing = _resolve_meshes(text, urdf)
        except ET.ParseError as exc:
            missing, resolved = [f"(unreadable XML: {exc})"], text
        if missing:
            self._skeleton_note(f"mesh {', '.join(repr(m) for m in missing)} not found")
            return self._skeleton()
        try:
            return _visual_shapes(self.arm.model, resolved, self.notes)
        except (RuntimeError, ValueError, OSError) as exc:
            self._skeleton_note(f"Pinocchio cannot load its visuals ({str(exc).strip().splitlines()[0]})")
            return self._skeleton()

    def _skeleton_note(self, why: str) -> None:
        self.arm_mode = "skeleton"
        note = f"URDF {self.arm.path}: {why}; drawing the arm as its kinematic skeleton"
        self.notes.append(note)
        warnings.warn(note, VizWarning, stacklevel=4)

    def _skeleton(self) -> list[_ArmShape]:
        import meshcat.geometry as mg

        model = self.arm.model
        ends: dict[int, list[FloatArray]] = {j: [] for j in range(model.njoints)}
        for j in range(1, model.njoints):
            ends[model.parents[j]].append(np.asarray(model.jointPlacements[j].translation, dtype=float))
        tip = model.frames[self.arm.frame_id]
        ends[tip.parentJoint].append(np.asarray(tip.placement.translation, dtype=float))
        shapes = []
        for j in range(model.njoints):
            name = "base" if j == 0 else _safe(model.names[j])
            segments = [p for e in ends[j] for p in (np.zeros(3), e) if np.linalg.norm(e) > 1e-12]
            if segments:
                points = np.asarray(segments, dtype=np.float32).T
                line = mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=0x303030))
                shapes.append(
                    _ArmShape(f"skeleton_{name}", j, np.eye(4), line, (0.2, 0.2, 0.2, 1.0), np.eye(4))
                )
            shapes.append(
                _ArmShape(f"joint_{name}", j, np.eye(4), mg.Sphere(0.03), (0.9, 0.5, 0.1, 1.0), np.eye(4))
            )
        return shapes

    def arm_poses(self, x: FloatArray) -> dict[str, FloatArray]:
        """Shape name → transform in the arm's base frame at joint positions ``x``."""
        import pinocchio as pin

        model, data = self.arm.model, self.arm.data
        pin.forwardKinematics(model, data, np.asarray(x, dtype=float))
        return {s.name: data.oMi[s.joint].homogeneous @ s.placement for s in self.arm_shapes}


def _visual_shapes(model: Any, urdf_text: str, notes: list[str]) -> list[_ArmShape]:
    """The URDF visuals as meshcat geometries, by Pinocchio's geometry model."""
    import pinocchio as pin

    geom = pin.buildGeomFromUrdfString(model, urdf_text, pin.GeometryType.VISUAL)
    shapes = []
    for obj in geom.geometryObjects:
        made = _meshcat_geometry(obj)
        if made is None:
            notes.append(f"visual '{obj.name}' ({type(obj.geometry).__name__}) is not drawn")
            continue
        geometry, intrinsic = made
        scale = np.diag([*np.asarray(obj.meshScale, dtype=float), 1.0])
        colour = tuple(float(c) for c in np.clip(np.asarray(obj.meshColor, dtype=float), 0.0, 1.0))
        shapes.append(
            _ArmShape(
                _safe(obj.name),
                int(obj.parentJoint),
                obj.placement.homogeneous.copy(),
                geometry,
                colour,  # type: ignore[arg-type]
                scale @ intrinsic,
            )
        )
    return shapes


def _meshcat_geometry(obj: Any) -> tuple[Any, FloatArray] | None:
    """A meshcat geometry of a Pinocchio geometry object, and its intrinsic transform."""
    import coal
    import meshcat.geometry as mg

    shape = obj.geometry
    mesh = str(obj.meshPath)
    suffix = Path(mesh).suffix.lower()
    if isinstance(shape, coal.Box):
        return mg.Box([float(v) for v in 2.0 * np.asarray(shape.halfSide)]), np.eye(4)
    if isinstance(shape, coal.Sphere):
        return mg.Sphere(float(shape.radius)), np.eye(4)
    if isinstance(shape, (coal.Cylinder, coal.Capsule)):
        return mg.Cylinder(2.0 * float(shape.halfLength), float(shape.radius)), rotation_x(math.pi / 2)
    if suffix == ".stl":
        return mg.StlMeshGeometry.from_file(mesh), np.eye(4)
    if suffix == ".obj":
        return mg.ObjMeshGeometry.from_file(mesh), np.eye(4)
    if suffix == ".dae":
        return mg.MeshGeometry(Path(mesh).read_text(), "dae"), np.eye(4)
    if isinstance(shape, coal.BVHModelBase):
        from pinocchio.visualize.meshcat_visualizer import loadMesh

        return loadMesh(shape), np.eye(4)
    return None


def _package_dirs(urdf: Path) -> list[Path]:
    """Folders searched for ``package://NAME/...``: the URDF's ancestors, then the ROS paths."""
    dirs = list(urdf.resolve().parents)[:4]
    for var in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"):
        for entry in os.environ.get(var, "").split(os.pathsep):
            if entry:
                dirs += [Path(entry), Path(entry) / "share"]
    return dirs


def _resolve_meshes(text: str, urdf: Path) -> tuple[str, list[str]]:
    """The URDF with every visual mesh file name made absolute, and the names not found."""
    root = ET.fromstring(text)
    missing = []
    for mesh in root.iterfind("./link/visual/geometry/mesh"):
        name = mesh.get("filename", "")
        found = _find_mesh(name, urdf)
        if found is None:
            missing.append(name)
        else:
            mesh.set("filename", str(found))
    return ET.tostring(root, encoding="unicode"), missing


def _find_mesh(name: str, urdf: Path) -> Path | None:
    if name.startswith("package://"):
        rest = name[len("package://") :]
        for folder in _package_dirs(urdf):
            candidate = folder / rest
            if candidate.is_file():
                return candidate.resolve()
        return None
    if name.startswith("file://"):
        name = name[len("file://") :]
    path = Path(name)
    if not path.is_absolute():
        path = urdf.resolve().parent / path
    return path.resolve() if path.is_file() else None


# -- writing into the meshcat tree ------------------------------------------------------------


class _SceneWriter:
    """Sets objects and transforms under the root, and remembers what it did."""

    def __init__(self, root: Any) -> None:
        self.root = root
        self.objects: list[str] = []
        self.animated: set[str] = set()
        self.notes: list[str] = []

    def _set(self, path: str, obj: Any, material: Any = None) -> None:
        node = self.root[path]
        node.set_object(obj, material)
        self.objects.append(str(node.path.lower()))

    def transform(self, path: str, matrix: FloatArray) -> None:
        self.root[path].set_transform(np.asarray(matrix, dtype=float))

    def animate(self, frame: Any, path: str, matrix: FloatArray) -> None:
        frame[path].set_transform(np.asarray(matrix, dtype=float))
        self.animated.add(path)

    def sphere(self, path: str, radius: float, colour: int, *, translation: FloatArray) -> None:
        import meshcat.geometry as mg

        self._set(path, mg.Sphere(radius), mg.MeshLambertMaterial(color=colour))
        self.transform(path, _translation(*translation))

    def line(self, path: str, points: FloatArray, colour: int, *, opacity: float = 1.0) -> None:
        import meshcat.geometry as mg

        geometry = mg.PointsGeometry(np.asarray(points, dtype=np.float32).T)
        self._set(path, mg.Line(geometry, mg.LineBasicMaterial(color=colour, linewidth=2, opacity=opacity)))

    def platform(self, path: str, parts: Sequence[VisualPart], *, opacity: float = 1.0) -> None:
        import meshcat.geometry as mg

        for part in parts:
            if part.shape == "box":
                geometry, intrinsic = mg.Box(list(part.size)), np.eye(4)
            elif part.shape == "cylinder":
                geometry, intrinsic = mg.Cylinder(part.size[1], part.size[0]), rotation_x(math.pi / 2)
            else:
                geometry, intrinsic = mg.Sphere(part.size[0]), np.eye(4)
            self._set(f"{path}/{part.name}/shape", geometry, _material(part.colour, opacity))
            self.transform(f"{path}/{part.name}/shape", intrinsic)

    def pose_platform(self, path: str, poses: dict[str, FloatArray]) -> None:
        for name, pose in poses.items():
            self.transform(f"{path}/{name}", pose)

    def arm(self, path: str, shapes: Sequence[_ArmShape], *, opacity: float = 1.0) -> None:
        import meshcat.geometry as mg

        for shape in shapes:
            node = f"{path}/{shape.name}/shape"
            if isinstance(shape.geometry, mg.Object):  # lines of the skeleton carry their material
                self._set(node, shape.geometry)
            else:
                self._set(node, shape.geometry, _material(shape.colour, opacity))
            self.transform(node, shape.intrinsic)

    def pose_arm(self, path: str, poses: dict[str, FloatArray]) -> None:
        for name, pose in poses.items():
            self.transform(f"{path}/{name}", pose)

    def iterations(
        self,
        anim: Any,
        drawing: _Drawing,
        result: Result,
        indices: Sequence[int],
        *,
        duration: float,
        visible: bool,
        samples: int,
    ) -> list[int]:
        """Ghost platform and arm at ``q(T)`` of each sampled iterate; its paths, one per frame."""
        s = len(result.lam)
        times = np.linspace(0.0, drawing.horizon, samples)
        frames: list[tuple[int, FloatArray, FloatArray, FloatArray, FloatArray]] = []
        skipped = []
        for k in indices:
            z = result.iterates[k]
            if not np.all(np.isfinite(z)):
                skipped.append(k)
                continue
            trial = dataclasses.replace(result, lam=z[:s], x=z[s:])
            try:
                _, qs, ys = drawing.motion(times, trial)
            except ResultFileError:
                skipped.append(k)
                continue
            if not (np.all(np.isfinite(qs)) and np.all(np.isfinite(ys))):
                skipped.append(k)
                continue
            frames.append((k, z[s:], qs[-1], drawing.ground_path(qs), ys))
        if skipped:
            self.notes.append(
                f"iterates {skipped} cannot be integrated and are left out of the iterations clip"
            )
        if not frames:
            return []
        self.root["iterations"].set_property("visible", bool(visible))
        self.platform("iterations/platform", drawing.parts, opacity=0.55)
        self.arm("iterations/mount/arm", drawing.arm_shapes, opacity=0.55)
        step = duration / max(len(frames) - 1, 1)
        count = len(frames)
        for j, (k, x, q_end, ground, ys) in enumerate(frames):
            shade = j / max(count - 1, 1)
            colour = _blend(0x9A9A9A, 0x20A050, shade)
            self.line(f"iterations/paths/{k:05d}/platform_path", ground, colour)
            self.line(f"iterations/paths/{k:05d}/tool_path", ys, _blend(0xC0C0C0, _TOOL_PATH_COLOUR, shade))
            self.root[f"iterations/paths/{k:05d}"].set_property("visible", j == 0)
            with anim.at_frame(self.root, j * step) as f:
                for name, pose in drawing.platform_poses(q_end).items():
                    self.animate(f, f"iterations/platform/{name}", pose)
                self.animate(f, "iterations/mount", drawing.mount(q_end))
                for name, pose in drawing.arm_poses(x).items():
                    self.animate(f, f"iterations/mount/arm/{name}", pose)
            # each path is visible during its own frame only (boolean tracks are discrete)
            path = f"iterations/paths/{k:05d}"
            for when, shown in _visibility_keys(j, count, step):
                with anim.at_frame(self.root, when) as f:
                    f[path].set_property("visible", "boolean", shown)
            self.animated.add(path)
        _, x0, q0_end, _, _ = frames[0]
        self.pose_platform("iterations/platform", drawing.platform_poses(q0_end))
        self.transform("iterations/mount", drawing.mount(q0_end))
        self.pose_arm("iterations/mount/arm", drawing.arm_poses(x0))
        return [f[0] for f in frames]


def _visibility_keys(j: int, count: int, step: float) -> list[tuple[float, bool]]:
    keys = [(0.0, j == 0)]
    if j > 0:
        keys.append((j * step, True))
    if j < count - 1:
        keys.append(((j + 1) * step, False))
    if count > 1 and (count - 1) * step > keys[-1][0]:
        keys.append(((count - 1) * step, j == count - 1))
    return keys


def _frame_scene(vis: Any, root: Any, points: FloatArray) -> None:
    """Centre the drawing on meshcat's origin (where its orbit controls look) and aim the camera.

    meshcat 0.3's camera always looks at the origin of the scene, so the ``mobile_ik``
    group is shifted horizontally by minus the centre of its bounding box; the camera
    stands to the side and above, far enough to take in the whole motion.
    """
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) == 0:
        return
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2.0
    root.set_transform(_translation(-centre[0], -centre[1], 0.0))
    extent = max(float(np.linalg.norm(high[:2] - low[:2])), 2.0)
    # the camera node is in three.js's y-up coordinates: (x, z, -y) of the world
    offset = np.array([0.1 * extent, -0.6 * extent, 0.35 * extent])
    vis["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])


def _sample_iterates(count: int, at_most: int) -> list[int]:
    if count <= at_most:
        return list(range(count))
    return sorted({round(float(v)) for v in np.linspace(0, count - 1, at_most)})


def _material(colour: Sequence[float], opacity: float = 1.0) -> Any:
    import meshcat.geometry as mg

    r, g, b, a = (float(c) for c in colour)
    alpha = a * opacity
    rgb = (round(r * 255) << 16) | (round(g * 255) << 8) | round(b * 255)
    return mg.MeshLambertMaterial(color=rgb, opacity=alpha, transparent=alpha < 1.0)


def _blend(a: int, b: int, w: float) -> int:
    out = 0
    for shift in (16, 8, 0):
        ca, cb = (a >> shift) & 0xFF, (b >> shift) & 0xFF
        out |= round(ca + (cb - ca) * w) << shift
    return out


def _translation(x: float, y: float, z: float) -> FloatArray:
    out = np.eye(4)
    out[:3, 3] = (float(x), float(y), float(z))
    return out


def _safe(name: str) -> str:
    return name.replace("/", "_") or "_"


# -- a meshcat window without a server: records the scene, writes static HTML -----------------


class _SceneRecorder:
    """A meshcat window that keeps the scene tree in memory, as meshcat's server does.

    ``meshcat.Visualizer(window=_SceneRecorder())`` draws into it; ``static_html()``
    then returns the standalone page, and a :class:`Viewer` serves the same messages.
    """

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.listeners: list[Callable[[bytes], None]] = []
        self.counts: dict[str, int] = {}
        self.web_url = ""

    def send(self, command: Any) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = str(data["type"])
        packed = umsgpack.packb(data)
        path = [p for p in str(data.get("path", "")).split("/") if p]
        node = find_node(self.tree, path)
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        for listener in list(self.listeners):
            listener(packed)

    def messages(self) -> Iterator[bytes]:
        """The scene as meshcat messages: objects, properties, transforms, then animations."""
        from meshcat.servers.tree import walk

        animations = []
        for node in walk(self.tree):
            if node.object is not None:
                yield node.object
            yield from node.properties
            if node.transform is not None:
                yield node.transform
            if node.animation is not None:
                animations.append(node.animation)
        yield from animations

    def get_scene(self) -> str:
        """The standalone page (what ``Visualizer.static_html()`` returns)."""
        script = (_viewer_root() / "main.min.js").read_text(encoding="utf-8")
        commands = "".join(_command_js(m) for m in self.messages())
        return _PAGE.format(script=script, commands=commands)

    def close(self) -> None:
        pass

    def __repr__(self) -> str:
        return "<mobile_ik scene recorder>"


def _viewer_root() -> Path:
    """meshcat's viewer page and script (``meshcat/viewer/dist``)."""
    import meshcat

    return Path(meshcat.__file__).parent / "viewer" / "dist"


def _command_js(message: bytes) -> str:
    data = base64.b64encode(message).decode("ascii")
    return (
        f'await fetch("data:application/octet-binary;base64,{data}")'
        ".then(res => res.arrayBuffer())"
        ".then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n"
    )


# The page of meshcat's static_html(), with the commands applied in order: each decode is
# chained on the previous one, so the animation (last) finds every object in place, and
# `window.mobile_ik_ready` becomes true when all are applied.
_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>mobile_ik — MeshCat</title></head>
<body>
<div id="meshcat-pane"></div>
<script>
{script}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
window.mobile_ik_ready = false;
(async function () {{
{commands}
}})().then(() => {{ window.mobile_ik_ready = true; }});
</script>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
<script id="embedded-json"></script>
</body>
</html>
"""


def _import_meshcat() -> Any:
    """Import meshcat, muting the deprecation warning its server module raises under pyzmq ≥ 17."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"meshcat\.")
        warnings.filterwarnings(
            "ignore", message=r".*zmq\.eventloop\.ioloop is deprecated", category=DeprecationWarning
        )
        import meshcat

    return meshcat


def _recorded(result: Result, **options: Any) -> tuple[Any, SceneSummary]:
    meshcat = _import_meshcat()

    window = _SceneRecorder()
    vis = meshcat.Visualizer(window=window)
    summary = scene(result, vis, **options)
    return vis, summary


def _bind(port: int | None) -> tuple[list[Any], int, str | None]:
    """Listening sockets on 127.0.0.1: the requested port, or the next free one."""
    from tornado.netutil import bind_sockets

    first = DEFAULT_PORT if port is None else port
    candidates = [first] if first == 0 else [*range(first, min(first + _PORT_TRIES, 65536)), 0]
    for candidate in candidates:
        try:
            sockets = bind_sockets(candidate, address="127.0.0.1")
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                continue
            raise ViewerError(f"cannot listen on 127.0.0.1:{candidate}: {exc.strerror or exc}") from None
        actual = int(sockets[0].getsockname()[1])
        note = None
        if first != 0 and actual != first:
            note = f"port {first} is in use; the viewer is on port {actual} instead"
        return sockets, actual, note
    raise ViewerError(f"no free port on 127.0.0.1 from {first}")
