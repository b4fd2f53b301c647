"""mobile_ik.viz.server: the live viewer's options and port, its Host header, token and shutdown,
and `mobile-ik view` under signals and in headless Chromium."""

from __future__ import annotations

import http.client
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import textwrap
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import mobile_ik as mi
from mobile_ik import viz

from .viz_helpers import (
    SCENE_LOADED,
    _check_two_times,
    _wait,
    needs_browser,
)

# -- options and ports ---------------------------------------------------------------------------


def test_bad_port_and_bad_options(fig2_result: mi.Result) -> None:
    with pytest.raises(viz.ViewerError, match="port"):
        viz.serve(fig2_result, port=70000)
    with pytest.raises(viz.ViewerError, match="duration"):
        viz.write_html(fig2_result, Path(tempfile.gettempdir()) / "never.html", duration=0.0)
    with pytest.raises(mi.ResultFileError, match=r"expected a mobile_ik\.Result"):
        viz.write_html({"problem": {}}, Path(tempfile.gettempdir()) / "never.html")  # type: ignore[arg-type]
    assert issubclass(viz.ViewerError, mi.MobileIKError)


def test_port_in_use_picks_another(fig2_result: mi.Result) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        with pytest.warns(viz.VizWarning, match=f"port {taken} is in use"):
            viewer = viz.serve(fig2_result, port=taken)
        with viewer:
            assert viewer.port != taken and viewer.note and str(viewer.port) in viewer.note
            assert viewer.url == f"http://127.0.0.1:{viewer.port}/static/?token={viewer.token}"
            assert viewer.addresses == ("127.0.0.1",)


# -- the live viewer: Host header, token, shutdown ------------------------------------------------

UPGRADE = {
    "Upgrade": "websocket",
    "Connection": "Upgrade",
    "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
    "Sec-WebSocket-Version": "13",
}


def _status(port: int, path: str, **headers: str) -> int:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", path, headers={"Host": f"127.0.0.1:{port}", **headers})
        return conn.getresponse().status
    finally:
        conn.close()


@pytest.fixture(scope="module")
def live(unicycle_result: mi.Result) -> Iterator[viz.Viewer]:
    with viz.serve(unicycle_result, port=0) as viewer:
        yield viewer


def test_live_viewer_needs_its_token(live: viz.Viewer) -> None:
    token, port = live.token, live.port
    assert len(token) >= 20 and f"token={token}" in live.url
    for path in ("/static/", "/static/main.min.js", "/"):
        extra = UPGRADE if path == "/" else {}
        ok = 101 if path == "/" else 200
        assert _status(port, f"{path}?token={token}", **extra) == ok, path
        assert _status(port, path, **extra) == 403, path
        assert _status(port, f"{path}?token=wrong{token[5:]}", **extra) == 403, path
        assert _status(port, f"{path}?token=", **extra) == 403, path
    assert _status(port, f"/static/animation-dev.html?token={token}") == 404  # only what the page needs


@pytest.mark.parametrize(
    "host", ["127.0.0.1", "localhost", "LOCALHOST:7000", "[::1]", "[::1]:8000", "127.0.0.1:{port}"]
)
def test_live_viewer_accepts_loopback_names(live: viz.Viewer, host: str) -> None:
    host = host.format(port=live.port)
    assert _status(live.port, f"/static/?token={live.token}", Host=host) == 200
    assert _status(live.port, f"/?token={live.token}", Host=host, **UPGRADE) == 101


@pytest.mark.parametrize(
    "host",
    ["evil.example", "evil.example:{port}", "127.0.0.1.evil.example", "localhost.evil", "10.0.0.1", ""],
)
def test_live_viewer_refuses_a_forged_host(live: viz.Viewer, host: str) -> None:
    host = host.format(port=live.port)
    assert _status(live.port, f"/static/?token={live.token}", Host=host) == 403
    assert _status(live.port, f"/static/main.min.js?token={live.token}", Host=host) == 403
    assert _status(live.port, f"/?token={live.token}", Host=host, **UPGRADE) == 403


def test_live_viewer_refuses_a_cross_origin_websocket(live: viz.Viewer) -> None:
    path = f"/?token={live.token}"
    assert _status(live.port, path, Origin="http://evil.example", **UPGRADE) == 403
    assert _status(live.port, path, Origin=f"http://127.0.0.1:{live.port}", **UPGRADE) == 101


def _view(result_file: Path, *, python: str | None = None) -> subprocess.Popen[str]:
    command = ["-m", "mobile_ik", "view", str(result_file), "--port", "0"]
    return subprocess.Popen(
        [sys.executable, *(["-c", python, *command[2:]] if python else command)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.slow
def test_view_command_stops_on_sigterm_with_a_pending_connection(
    fig2_result: mi.Result, tmp_path: Path
) -> None:
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    proc = _view(result_file)
    pending = []
    try:
        line = proc.stderr.readline()  # type: ignore[union-attr]
        url = line.split()[1]
        port = int(url.split(":")[2].split("/")[0])
        for partial in (b"", b"GET /static/ HTTP/1.1\r\nHost: 127.0.0.1\r\n"):
            connection = socket.create_connection(("127.0.0.1", port))
            connection.sendall(partial)
            pending.append(connection)
        backlog = socket.socket()  # one more connecting as the signal arrives
        backlog.setblocking(False)
        backlog.connect_ex(("127.0.0.1", port))
        pending.append(backlog)
        proc.send_signal(signal.SIGTERM)
        _out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        for connection in pending:
            connection.close()
    assert proc.returncode == 143, err  # 128 + SIGTERM, as docs/cli.md says of every command
    assert "viewer stopped" in err and "Traceback" not in err and "Bad file descriptor" not in err


# Ctrl-C inside trimesh's `try: from scipy.sparse import ...; except BaseException` (trimesh.base).
SIGINT_IN_TRIMESH = textwrap.dedent(
    """
    import builtins, os, signal, sys
    real_import = builtins.__import__
    def hooked(name, globals=None, *args, **kwargs):
        importer = (globals or {}).get("__name__", "")
        if name.startswith("scipy") and importer == "trimesh.base" and not getattr(hooked, "sent", False):
            hooked.sent = True
            os.kill(os.getpid(), signal.SIGINT)
        return real_import(name, globals, *args, **kwargs)
    builtins.__import__ = hooked
    from mobile_ik.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)
# Ctrl-C some time after the CLI is imported (the viewer's start-up).
SIGINT_AFTER = textwrap.dedent(
    """
    import os, signal, sys, threading
    from mobile_ik.cli import main
    threading.Timer(float(os.environ["SIGINT_AFTER"]), os.kill, (os.getpid(), signal.SIGINT)).start()
    sys.exit(main(sys.argv[1:]))
    """
)


# The bug these reproduce is outside mobile_ik.viz: the result's Arm is validated by yourdfpy (which
# imports trimesh) in Result.load, which cli._cmd_view runs before _serve installs its flag handler.


@pytest.mark.slow
@pytest.mark.parametrize(
    "when",
    [
        "trimesh",
        "0.3",
        "1.0",
    ],
)
def test_view_command_stops_on_a_first_ctrl_c_during_start_up(
    fig2_result: mi.Result, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, when: str
) -> None:
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    if when == "trimesh":  # a cold cache: the URDF is validated, which imports trimesh
        monkeypatch.setenv("MOBILE_IK_CACHE_DIR", str(tmp_path / "cache"))
    else:
        monkeypatch.setenv("SIGINT_AFTER", when)
    proc = _view(result_file, python=SIGINT_IN_TRIMESH if when == "trimesh" else SIGINT_AFTER)
    try:
        _out, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        _out, err = proc.communicate()
        pytest.fail(f"the viewer kept running after a Ctrl-C: {err}")
    assert proc.returncode == 130, err  # before: 0 once the viewer's flag handler was in place
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert lines[-1] in ("mobile-ik: interrupted", "viewer stopped", "viewer stopped before it started"), err


def _reset_after_upgrade(port: int, token: str, read: int) -> None:
    """A websocket opened on the viewer and reset (RST) after ``read`` bytes of the scene, as
    a browser tab closed while the scene loads."""
    upgrade = "".join(f"{k}: {v}\r\n" for k, v in UPGRADE.items())
    request = f"GET /?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{upgrade}\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        connection.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
        connection.sendall(request.encode())
        if read:
            connection.recv(read)
        connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))


@pytest.mark.slow
def test_a_websocket_closed_while_the_scene_loads_prints_nothing(
    fig2_result: mi.Result, tmp_path: Path
) -> None:
    """Before: each printed tornado's "Uncaught exception GET /?token=…" traceback (the token
    on the terminal) and "Task exception was never retrieved"; now the viewer goes on quietly."""
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    proc = _view(result_file)
    try:
        url = proc.stderr.readline().split()[1]  # type: ignore[union-attr]
        port, token = int(url.split(":")[2].split("/")[0]), url.split("token=")[1]
        for i in range(20):
            _reset_after_upgrade(port, token, 200 * (i % 3))
        assert _status(port, f"/static/?token={token}") == 200  # still serving
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert (proc.returncode, err) == (130, "viewer stopped\n")


@pytest.mark.slow
@pytest.mark.parametrize("every", [None, 0.002, 0.05])
def test_view_command_ends_130_on_ctrl_c_however_many(
    fig2_result: mi.Result, tmp_path: Path, every: Any
) -> None:
    """Before: ``view`` exited 0 on a Ctrl-C once it served, where docs/cli.md says 130 (and
    130 on one in its first 0.1 s, where the viewer guide said 0).  Now 130 at any moment
    (after Python's own start-up), one Ctrl-C or many, and the last line says it stopped."""
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    proc = subprocess.Popen(
        [sys.executable, "-m", "mobile_ik", "view", str(result_file), "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        line = proc.stderr.readline()  # type: ignore[union-attr]
        assert line.startswith("viewer: http://127.0.0.1:"), line
        while proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            if every is None:
                break
            time.sleep(every)
        _out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert (proc.returncode, err) == (130, "viewer stopped\n")


@pytest.mark.slow
@needs_browser
def test_live_viewer_on_loopback(browser: Any, unicycle_result: mi.Result, tmp_path: Path) -> None:
    viewer = viz.serve(unicycle_result, play=False, duration=3.0)
    try:
        assert viewer.running
        assert viewer.url.startswith("http://127.0.0.1:")
        assert viewer.addresses == ("127.0.0.1",)
        browser.get(viewer.url)
        _wait(browser, SCENE_LOADED)
        _check_two_times(browser, 3.0, tmp_path, "live")
        # drawing after the page connected reaches it at once
        viewer.visualizer["mobile_ik/extra"].set_object(__import__("meshcat").geometry.Sphere(0.2))
        extra = "viewer.scene_tree.find(['meshcat', 'mobile_ik', 'extra', '<object>']).object"
        _wait(browser, f"return {extra}.type === 'Mesh'")
    finally:
        viewer.close()
    assert not viewer.running
    browser.get("about:blank")
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        again = viz.serve(unicycle_result, port=viewer.port)  # the port is free again
    again.close()
    assert again.port == viewer.port and again.note is None and not again.running


@pytest.mark.slow
@needs_browser
def test_view_command_serves_on_loopback_and_exits_cleanly(
    browser: Any, fig2_result: mi.Result, tmp_path: Path
) -> None:
    import signal
    import socket
    import subprocess
    import sys

    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    taken = busy.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "mobile_ik", "view", str(result_file), "--port", str(taken)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        warning = proc.stderr.readline()
        assert "warning" in warning and str(taken) in warning  # the port was in use: said so
        line = proc.stderr.readline()
        url = line.split()[1]
        assert url.startswith("http://127.0.0.1:") and f":{taken}/" not in url and "?token=" in url
        browser.get(url)
        _wait(browser, SCENE_LOADED)
        duration = browser.execute_script("return viewer.animator.duration")
        _check_two_times(browser, duration, tmp_path, "cli")
    finally:
        browser.get("about:blank")
        proc.send_signal(signal.SIGTERM)
        _out, err = proc.communicate(timeout=30)
        busy.close()
    assert proc.returncode == 143
    assert "viewer stopped" in err and "Traceback" not in err
