"""The live viewer: meshcat's page and websocket protocol on 127.0.0.1, for one browser user.

:func:`serve` records the scene (:class:`.Recorder`) and serves it with tornado from a
thread.  Every request — the page, meshcat's script and the websocket — is refused with
403 unless

* its ``Host`` header names the loopback (``127.0.0.1``, ``localhost`` or ``[::1]``, with or
  without a port), which defeats DNS rebinding, and
* it carries the viewer's random token (``?token=…``, as notebook servers do), which another
  local user or a page from another site cannot know;

and the websocket also refuses a cross-origin page (tornado's origin check).
"""

from __future__ import annotations

import asyncio
import errno
import hmac
import re
import secrets
import threading
import warnings
from typing import Any

from ..paths import PathResult
from ..results import Result
from ._meshcat import viewer_root
from .errors import ViewerError, VizWarning
from .recorder import Recorder, recorded
from .scene import SceneSummary

__all__ = ["DEFAULT_PORT", "Viewer", "serve"]

#: First port tried by :func:`serve` when none is requested (meshcat's default).
DEFAULT_PORT = 7000
_PORT_TRIES = 20
_ADDRESS = "127.0.0.1"
_LOOPBACK_HOST = re.compile(r"(?:127\.0\.0\.1|localhost|\[::1\])(?::[0-9]{1,5})?", re.IGNORECASE)


def serve(result: Result | PathResult, *, port: int | None = None, **options: Any) -> Viewer:
    """Run a live meshcat viewer of ``result`` on 127.0.0.1 (loopback only).

    The viewer serves meshcat's page at :attr:`Viewer.url` (which holds the access token) and
    speaks meshcat's websocket protocol; the scene and the animation are sent when a browser
    connects, and later drawing through :attr:`Viewer.visualizer` reaches connected browsers
    at once.

    Args:
        result: a solve result, or a path result (its samples animated).
        port: TCP port, default 7000.  A port in use is replaced by the next free one,
            with a :class:`VizWarning` (also in :attr:`Viewer.note`).  0 lets the system
            choose.
        **options: passed to :func:`scene` (:func:`path_scene` for a path result).

    Returns:
        A running :class:`Viewer`; call :meth:`Viewer.close` (or use it as a context
        manager) to stop it.

    Raises:
        ViewerError: a port outside 0..65535, or no free port.
        ResultFileError: the result cannot be drawn.
    """
    if port is not None and (isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535):
        raise ViewerError(f"port must be an integer in 0..65535, got {port!r}")

    recorder, summary = recorded(result, **options)
    sockets, actual, note = _bind(port)
    if note:
        warnings.warn(note, VizWarning, stacklevel=2)
    return Viewer(recorder, summary, sockets, actual, note)


class Viewer:
    """A live meshcat viewer on 127.0.0.1, started by :func:`serve`.

    Attributes:
        url: the page to open, ``http://127.0.0.1:<port>/static/?token=<token>``.
        port: the TCP port served.
        token: the access token every request must carry.
        addresses: the addresses listened on (``("127.0.0.1",)``).
        note: why the port differs from the requested one, or ``None``.
        visualizer: a ``meshcat.Visualizer`` on this viewer's scene (draw more with it).
        summary: what :func:`scene` drew.
    """

    def __init__(
        self, recorder: Recorder, summary: SceneSummary, sockets: list[Any], port: int, note: str | None
    ) -> None:
        self.visualizer = recorder.visualizer
        self.summary = summary
        self.port = port
        self.token = secrets.token_urlsafe(16)
        self.url = f"http://{_ADDRESS}:{port}/static/?token={self.token}"
        self.addresses = tuple(sorted({str(s.getsockname()[0]) for s in sockets}))
        self.note = note
        self._recorder = recorder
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
            for sock in sockets:
                sock.close()
            raise ViewerError(f"the viewer could not start: {self._failure}") from None
        recorder.subscribe(self._forward)

    # -- lifetime
    @property
    def running(self) -> bool:
        """Whether the server thread is serving."""
        return self._thread.is_alive()

    def close(self) -> None:
        """Stop serving: close the browsers' connections and free the port.  Idempotent.

        The server thread closes the listening sockets itself, in its event loop, before
        the connections: no accept runs on a closed socket.
        """
        self._recorder.unsubscribe(self._forward)
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and self._thread.is_alive():
            try:
                loop.call_soon_threadsafe(stop.set)
            except RuntimeError:  # the loop has already closed
                pass
        self._thread.join(10.0)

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

        self._loop = asyncio.get_running_loop()
        self._loop.set_exception_handler(_quiet_accept_race)
        self._stop = asyncio.Event()
        server = tornado.httpserver.HTTPServer(_application(self))
        try:
            server.add_sockets(self._sockets)
            self._ready.set()
            await self._stop.wait()
        finally:
            server.stop()  # removes the accept handlers, then closes the listening sockets
            for client in list(self._clients):
                client.close()
            try:
                await asyncio.wait_for(server.close_all_connections(), 2.0)
            except TimeoutError:
                pass

    def _allows(self, request: Any) -> bool:
        """Whether a request names the loopback in ``Host`` and carries the token."""
        host = request.headers.get("Host", "")
        token = request.query_arguments.get("token", [b""])[-1]
        return bool(_LOOPBACK_HOST.fullmatch(host)) and hmac.compare_digest(token, self.token.encode())

    def _page(self) -> str:
        return _PAGE.format(token=self.token)

    def _forward(self, message: bytes) -> None:
        loop = self._loop
        if loop is None or loop.is_closed():
            return

        def send() -> None:
            for client in list(self._clients):
                _send(client, message)

        try:
            loop.call_soon_threadsafe(send)
        except RuntimeError:  # closed meanwhile
            pass


def _application(viewer: Viewer) -> Any:
    """The tornado application: the page, meshcat's script, the websocket; each checks the request."""
    import tornado.web
    import tornado.websocket

    class Checked(tornado.web.RequestHandler):
        def prepare(self) -> None:
            if not viewer._allows(self.request):
                raise tornado.web.HTTPError(403)

    class Page(Checked):
        def get(self) -> None:
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store")
            self.write(viewer._page())

    class Script(tornado.web.StaticFileHandler):
        def prepare(self) -> None:
            Checked.prepare(self)  # type: ignore[arg-type]

    class Socket(tornado.websocket.WebSocketHandler):
        def prepare(self) -> None:
            Checked.prepare(self)  # type: ignore[arg-type]

        def open(self, *args: str, **kwargs: str) -> None:
            viewer._clients.add(self)
            for message in viewer._recorder.messages():
                if not _send(self, message):  # the browser left while the scene loaded
                    break

        def on_message(self, message: str | bytes) -> None:  # the page sends image captures only
            pass

        def on_close(self) -> None:
            viewer._clients.discard(self)

    return tornado.web.Application(
        [
            (r"/static/(?:index\.html)?", Page),
            (r"/static/(main\.min\.js)", Script, {"path": str(viewer_root())}),
            (r"/", Socket),
        ],
        log_function=lambda handler: None,  # no access log on the terminal
    )


def _send(client: Any, message: bytes) -> bool:
    """Send ``message`` to a websocket client; False, and nothing printed, if it has gone.

    A browser closing its websocket while the scene is sent made tornado print an "Uncaught
    exception GET /?token=…" traceback (the token in it) and "Task exception was never
    retrieved" for each write in flight: the closed write is dropped here, and the outcome of
    a write that fails later is retrieved (and dropped) when it ends.
    """
    import tornado.websocket

    try:
        future = client.write_message(message, binary=True)
    except tornado.websocket.WebSocketClosedError:
        return False
    future.add_done_callback(_retrieved)
    return True


def _retrieved(future: Any) -> None:
    """A done callback that retrieves a write's exception (a closed connection), so that it is
    not reported as never retrieved."""
    if not future.cancelled():
        future.exception()


def _quiet_accept_race(loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
    """The loop's exception handler: silent about an accept on a listening socket closed at shutdown."""
    exc = context.get("exception")
    if isinstance(exc, OSError) and exc.errno == errno.EBADF:
        return
    loop.default_exception_handler(context)


def _bind(port: int | None) -> tuple[list[Any], int, str | None]:
    """Listening sockets on 127.0.0.1: the requested port, or the next free one."""
    from tornado.netutil import bind_sockets

    first = DEFAULT_PORT if port is None else port
    candidates = [first] if first == 0 else [*range(first, min(first + _PORT_TRIES, 65536)), 0]
    for candidate in candidates:
        try:
            sockets = bind_sockets(candidate, address=_ADDRESS)
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                continue
            raise ViewerError(f"cannot listen on {_ADDRESS}:{candidate}: {exc.strerror or exc}") from None
        actual = int(sockets[0].getsockname()[1])
        note = None
        if first != 0 and actual != first:
            note = f"port {first} is in use; the viewer is on port {actual} instead"
        return sockets, actual, note
    raise ViewerError(f"no free port on {_ADDRESS} from {first}")


# meshcat's index.html, with the token on the script and on the websocket.
_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>mobile_ik — MeshCat</title></head>
<body>
<div id="meshcat-pane"></div>
<script src="main.min.js?token={token}"></script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
viewer.connect("ws://" + location.host + "/?token={token}");
</script>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</body>
</html>
"""
