"""A live Meshcat viewer of one plan, served on 127.0.0.1 only.

:func:`view` starts a meshcat server in a child process, sends it the scene and
the replay that :func:`vfplan_pin.adapters.report.scene_commands` builds (the same
commands ``report.html`` embeds), prints the URL and returns a
:class:`LiveViewer` (``close()`` it, or use it as a context manager).

Why a server of our own: meshcat's ``meshcat-server`` binds its ZeroMQ socket
to 127.0.0.1 but its web server (``tornado.web.Application.listen(port)``) to
every interface, and has no option to change that.  ``python -m
vfplan_pin.viewer --serve`` runs meshcat's own ``ZMQWebSocketBridge`` with
the web server bound to 127.0.0.1 too; it prints ``zmq_url=`` and ``web_url=``
like meshcat's server, and exits when its parent process is gone.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # no package imports at module level: ``--serve`` runs this file with meshcat only
    from vfplan_pin.adapters.report import Scene
    from vfplan_pin.engine.problem import Problem
    from vfplan_pin.engine.result import PlanResult

__all__ = ["LOCALHOST", "ServerProcess", "LiveViewer", "start_server", "view"]

LOCALHOST = "127.0.0.1"


class ServerProcess:
    """A running localhost meshcat server (child process).

    Attributes:
        proc: The ``subprocess.Popen`` of the server.
        zmq_url: Where commands go (``tcp://127.0.0.1:PORT``).
        web_url: The page to open (``http://127.0.0.1:PORT/static/``).
    """

    def __init__(self, proc: subprocess.Popen, zmq_url: str, web_url: str):
        self.proc = proc
        self.zmq_url = zmq_url
        self.web_url = web_url

    @property
    def pid(self) -> int:
        """The viewer server's process id."""
        return self.proc.pid

    def alive(self) -> bool:
        """Is the viewer server still running?"""
        return self.proc.poll() is None

    def stop(self, timeout_s: float = 5.0) -> None:
        """Terminate the server (SIGTERM, then SIGKILL after ``timeout_s``) and reap it."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=timeout_s)
        if self.proc.stdout is not None:
            self.proc.stdout.close()


def start_server(host: str = LOCALHOST, timeout_s: float = 30.0) -> ServerProcess:
    """Start ``python -m vfplan_pin.viewer --serve`` and wait for its URLs.

    Raises:
        RuntimeError: the server exited or printed no URLs within ``timeout_s``.
    """
    import selectors

    cmd = [sys.executable, "-u", "-m", "vfplan_pin.adapters.viewer", "--serve", "--host", host,
           "--parent-pid", str(os.getpid())]
    env = dict(os.environ)
    pkg_root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = pkg_root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            env=env, start_new_session=True)
    urls: dict[str, str] = {}
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)  # type: ignore[arg-type]
    deadline = time.monotonic() + timeout_s
    buf = b""
    try:
        while len(urls) < 2:
            left = deadline - time.monotonic()
            if left <= 0 or proc.poll() is not None:
                break
            if not sel.select(timeout=min(left, 0.5)):
                continue
            chunk = os.read(proc.stdout.fileno(), 4096)  # type: ignore[union-attr]
            if not chunk:
                break
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                key, _, val = line.decode("utf-8", "replace").strip().partition("=")
                if key in ("zmq_url", "web_url") and val:
                    urls[key] = val
    finally:
        sel.close()
    if len(urls) < 2:
        ServerProcess(proc, "", "").stop()
        raise RuntimeError(f"the meshcat server did not start (exit code {proc.poll()}); "
                           f"try: {sys.executable} -m vfplan_pin.viewer --serve")
    return ServerProcess(proc, urls["zmq_url"], urls["web_url"])


class LiveViewer:
    """A plan shown in a live meshcat server; stop it with :meth:`~vfplan_pin.adapters.viewer.LiveViewer.close`.

    Attributes:
        url: The page to open in a browser (``http://127.0.0.1:PORT/static/``).
        server: The :class:`ServerProcess`.
        scene: The :class:`~vfplan_pin.adapters.report.Scene` that was sent.
    """

    def __init__(self, server: ServerProcess, scene: Scene):
        self.server = server
        self.scene = scene
        self.url = server.web_url
        self.timeout_s = 30.0
        self._socket = None

    def _connect(self):
        # meshcat's own ViewerWindow prints, connects twice and leaves a socket unclosed: talk to the
        # server the way it does (REQ socket, frames: type, path, msgpack of the command) ourselves
        if self._socket is None:
            import zmq

            sock = zmq.Context.instance().socket(zmq.REQ)
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.RCVTIMEO, int(self.timeout_s * 1000))
            sock.setsockopt(zmq.SNDTIMEO, int(self.timeout_s * 1000))
            sock.connect(self.server.zmq_url)
            self._socket = sock
        return self._socket

    def send(self, commands) -> None:
        """Send meshcat command objects (``SetObject``, ``SetTransform``, ...) in order.

        Raises:
            RuntimeError: the server did not answer within ``timeout_s``.
        """
        import umsgpack
        import zmq

        sock = self._connect()
        for cmd in commands:
            d = cmd.lower()
            try:
                sock.send_multipart([d["type"].encode("utf-8"), d["path"].encode("utf-8"), umsgpack.packb(d)])
                reply = sock.recv()
            except zmq.Again:
                self._drop_socket()
                raise RuntimeError(f"the meshcat server at {self.server.zmq_url} did not answer") from None
            if reply != b"ok":
                raise RuntimeError(f"the meshcat server refused {d['type']} {d['path']}: {reply[:200]!r}")

    def replay(self) -> None:
        """Start the replay again in every open browser (the last scene command is the animation)."""
        if self.scene.commands:
            self.send(self.scene.commands[-1:])

    def wait(self, poll_s: float = 0.5) -> None:
        """Block until the server exits or Ctrl-C (which propagates as KeyboardInterrupt)."""
        while self.server.alive():
            time.sleep(poll_s)

    def _drop_socket(self) -> None:
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None

    def close(self) -> None:
        """Close the connection and stop the server."""
        self._drop_socket()
        self.server.stop()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"LiveViewer({self.url!r}, pid={self.server.pid}, alive={self.server.alive()})"


def view(problem: Problem, result: PlanResult, open_browser: bool = False, *, quiet: bool = False,
         host: str = LOCALHOST, **scene_kw) -> LiveViewer:
    """Show a plan in a live meshcat viewer on ``host`` (127.0.0.1); return the running :class:`LiveViewer`.

    Args:
        problem, result: The plan to show.
        open_browser: Also open the page in the default browser.
        quiet: Do not print the URL.
        host: Interface to bind (keep 127.0.0.1: the viewer has no authentication).
        **scene_kw: Passed to :func:`~vfplan_pin.adapters.report.scene_commands`.
    """
    from vfplan_pin.adapters.report import scene_commands

    scene = scene_commands(problem, result, **scene_kw)
    server = start_server(host)
    viewer = LiveViewer(server, scene)
    try:
        viewer.send(scene.commands)
    except BaseException:
        viewer.close()
        raise
    if not quiet:
        print(f"vfplan view: {viewer.url}  (Ctrl-C to stop)", flush=True)
    if open_browser:
        import webbrowser

        webbrowser.open(viewer.url, new=2)
    return viewer


# ----------------------------------------------------------------------
def _serve(host: str, parent_pid: int | None) -> None:
    """Run meshcat's ZMQ/websocket bridge with both sockets on ``host``."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import tornado.ioloop
        from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LocalBridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=host, **kw)  # meshcat listens on every interface
            return app

    bridge = LocalBridge(host=host)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}", flush=True)
    sys.stdout = open(os.devnull, "w")  # nobody reads our stdout from here on: never block on a full pipe
    if parent_pid:
        def watch() -> None:
            if os.getppid() != parent_pid:  # re-parented: the process that started us is gone
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(watch, 1000).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


def _main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m vfplan_pin.viewer",
                                description="a meshcat server bound to one interface (default 127.0.0.1)")
    p.add_argument("--serve", action="store_true", required=True)
    p.add_argument("--host", default=LOCALHOST)
    p.add_argument("--parent-pid", type=int, default=None)
    a = p.parse_args(argv)
    _serve(a.host, a.parent_pid)
    return 0


if __name__ == "__main__":
    sys.exit(_main())
