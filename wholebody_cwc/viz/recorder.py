"""Meshcat without a server: record the scene commands and build the static page directly.

meshcat's ``Visualizer`` sends every command (``set_object``, ``set_transform``,
``set_property``, ``set_animation``, ``delete``) to a window; the stock window is a ZMQ client of
a server subprocess (which also serves the viewer over HTTP on every interface, port 7000 and up)
and ``static_html()`` asks that server for the page. :class:`SceneRecorder` is a window that keeps
the same scene tree in-process, with the same bookkeeping as meshcat 0.3.2's server
(``meshcat.servers.zmqserver``), and builds the same page: the exported HTML is byte-identical to
the server's, and no socket is opened, no process is started.

:func:`start_local_server` starts meshcat's server for a live viewer bound to 127.0.0.1 only (the
stock server's HTTP listener binds every interface).

Example:
    >>> viewer = offline_visualizer()  # doctest: +SKIP
    >>> viewer["box"].set_object(meshcat.geometry.Box([1, 1, 1]))  # doctest: +SKIP
    >>> html = viewer.static_html()  # doctest: +SKIP
"""

from __future__ import annotations

import base64
import os
import subprocess
import sys
import time

from .html import VIEWER_LINE

_MESHCAT_HINT = (
    "wholebody_cwc.viz needs the 'meshcat' package (tested with 0.3.2): "
    "pip install 'meshcat>=0.3.2'"
)

#: The page meshcat 0.3.2's server returns for ``get_scene`` (``{mainminjs}``, ``{commands}``;
#: ``{viewer_line}`` is :data:`~wholebody_cwc.viz.html.VIEWER_LINE`).
_PAGE = """
                <!DOCTYPE html>
                <html>
                    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
                    <body>
                        <div id="meshcat-pane">
                        </div>
                        <script>
                            {mainminjs}
                        </script>
                        <script>
                            {viewer_line}
                            {commands}
                        </script>
                         <style>
                            body {{margin: 0; }}
                            #meshcat-pane {{
                                width: 100vw;
                                height: 100vh;
                                overflow: hidden;
                            }}
                        </style>
                        <script id="embedded-json"></script>
                    </body>
                </html>
            """


def _command_script(data: bytes) -> str:
    """One embedded command (as meshcat's server's ``create_command``)."""
    return """
fetch("data:application/octet-binary;base64,{}")
    .then(res => res.arrayBuffer())
    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));
    """.format(base64.b64encode(data).decode("utf-8"))


class _Node(dict):
    """A scene-tree node (meshcat's ``TreeNode``): children by name, and the last commands."""

    def __init__(self) -> None:
        super().__init__()
        self.object: bytes | None = None
        self.transform: bytes | None = None
        self.properties: list[bytes] = []
        self.animation: bytes | None = None

    def child(self, path: list[str]) -> _Node:
        node = self
        for name in path:
            node = node.setdefault(name, _Node())
        return node

    def walk(self):
        yield self
        for child in self.values():
            yield from child.walk()


class SceneRecorder:
    """A meshcat window that records commands in-process (no server, no socket).

    Pass it as ``meshcat.Visualizer(window=SceneRecorder())``; ``static_html()`` of that
    visualizer then returns the self-contained page.

    Attributes:
        n_commands: Commands received.
    """

    server_proc = None
    web_url = None

    def __init__(self) -> None:
        """An empty scene."""
        try:
            import umsgpack
        except ImportError as exc:  # pragma: no cover - a meshcat dependency
            raise ImportError(_MESHCAT_HINT) from exc
        self._pack = umsgpack.packb
        self.tree = _Node()
        self.n_commands = 0

    def send(self, command) -> None:
        """Record a meshcat command (what the server does with one, without forwarding it)."""
        data = command.lower()
        kind = data["type"]
        path = [part for part in data["path"].split("/") if part]
        packed = self._pack(data)
        self.n_commands += 1
        if kind == "set_transform":
            self.tree.child(path).transform = packed
        elif kind == "set_object":
            node = self.tree.child(path)
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            self.tree.child(path).properties.append(packed)
        elif kind == "set_animation":
            self.tree.child(path).animation = packed
        elif kind == "delete":
            if path:
                parent = self.tree.child(path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = _Node()
        else:
            raise ValueError(f"meshcat command {kind!r} cannot be recorded offline")

    def get_scene(self) -> str:
        """The static page of the recorded scene (meshcat's viewer JavaScript inline)."""
        import meshcat

        commands = []
        for node in self.tree.walk():
            if node.object is not None:
                commands.append(_command_script(node.object))
            commands.extend(_command_script(p) for p in node.properties)
            if node.transform is not None:
                commands.append(_command_script(node.transform))
            if node.animation is not None:
                commands.append(_command_script(node.animation))
        script = os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist", "main.min.js")
        with open(script) as stream:
            source = "".join(stream.readlines())
        return _PAGE.format(
            mainminjs=source, viewer_line=VIEWER_LINE, commands="".join(commands)
        )

    def open(self):  # pragma: no cover - nothing to open
        """No browser window for a recording."""
        return self

    def close(self) -> None:
        """Nothing to stop."""


def offline_visualizer():
    """A ``meshcat.Visualizer`` drawing into a :class:`SceneRecorder` (no server)."""
    try:
        import meshcat
    except ImportError as exc:  # pragma: no cover - meshcat is a declared dependency
        raise ImportError(_MESHCAT_HINT) from exc
    return meshcat.Visualizer(window=SceneRecorder())


#: Started with ``python -c``: meshcat's server, with its HTTP listener bound to ``host``.
_SERVER = """
import sys
import tornado.web
host = sys.argv[1]
listen = tornado.web.Application.listen
def listen_on_host(self, port, address=None, **kwargs):
    return listen(self, port, address=host, **kwargs)
tornado.web.Application.listen = listen_on_host
import meshcat.servers.zmqserver as server
server.ZMQWebSocketBridge.__init__.__defaults__ = (None, host, None, None, None, False)
sys.argv = sys.argv[:1]
server.main()
"""


def start_local_server(host: str = "127.0.0.1", timeout: float = 30.0):
    """Start meshcat's server with every listener on ``host``; returns a live Visualizer.

    The caller stops it with ``visualizer.window.server_proc`` (``MotionViewer.close`` does).

    Raises:
        RuntimeError: the server did not start within ``timeout`` seconds.
    """
    import meshcat
    from meshcat.visualizer import ViewerWindow

    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER, host],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    try:
        while len(urls) < 2:
            line = proc.stdout.readline().decode("utf-8", "replace").strip()
            if not line and proc.poll() is not None:
                raise RuntimeError(f"the meshcat server exited with code {proc.returncode}")
            if "=" in line and line.split("=", 1)[0] in ("zmq_url", "web_url"):
                key, value = line.split("=", 1)
                urls[key] = value
            if time.monotonic() > deadline:
                raise RuntimeError(f"the meshcat server did not start within {timeout} s")
        window = ViewerWindow.__new__(ViewerWindow)
        window.server_proc, window.zmq_url, window.web_url = proc, urls["zmq_url"], urls["web_url"]
        window.connect_zmq()
        return meshcat.Visualizer(window=window)
    except BaseException:
        proc.kill()
        proc.wait()
        raise
