"""A live meshcat viewer for notebooks and scripts: a loopback-only server in a subprocess.

:class:`LiveViewer` starts :mod:`twolink_pin.viewer.server` as a child process (web and
ZeroMQ sockets on 127.0.0.1 only), connects to it, and sends meshcat commands. Nothing blocks:
the constructor returns once the server has printed its URLs (or raises after ``timeout``), and
every request gives up after ``timeout`` seconds instead of hanging on a dead server. Open
:attr:`LiveViewer.url` in a browser on the same machine, or show it in a notebook with
:meth:`LiveViewer.iframe`. :meth:`LiveViewer.close` (or leaving a ``with`` block, or the
interpreter exiting) stops the server.
"""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time
import weakref
from typing import Any

from twolink_pin._validation import as_scalar
from twolink_pin.exceptions import ViewerError
from twolink_pin.viewer.server import HOST

#: meshcat command, as built by ``meshcat.commands.*.lower()``
Command = dict[str, Any]


def server_command() -> list[str]:
    """The command that starts the loopback meshcat server (this interpreter, ``-m``)."""
    return [sys.executable, "-m", "twolink_pin.viewer.server"]


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=3)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=3)
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()


class LiveViewer:
    """A meshcat server on 127.0.0.1 and a connection to it.

    Args:
        timeout: seconds to wait for each request [s], finite and > 0.
        start_timeout: seconds to wait for the server to start [s]; None for ``timeout``.
            Starting imports meshcat in a new interpreter, which a loaded machine can take
            several seconds to do.

    Raises:
        ViewerError: the server did not start within ``start_timeout``.
        InputError: ``timeout`` or ``start_timeout`` not a finite number > 0.

    Example:
        >>> with LiveViewer() as viewer:          # doctest: +SKIP
        ...     replay.show(viewer)
        ...     print(viewer.url)
    """

    def __init__(self, timeout: float = 10.0, *, start_timeout: float | None = None) -> None:
        import zmq

        self.timeout = as_scalar("timeout", timeout, low=0.0, strict=True)
        self.start_timeout = (
            self.timeout
            if start_timeout is None
            else as_scalar("start_timeout", start_timeout, low=0.0, strict=True)
        )
        self._socket: Any = None
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self._proc = subprocess.Popen(
            server_command(),
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
        self._finalizer = weakref.finalize(self, _stop, self._proc)
        urls = self._read_urls()
        self.zmq_url: str = urls["zmq_url"]
        self.url: str = urls["web_url"]
        self._context: Any = zmq.Context.instance()
        self._connect()

    def _read_urls(self) -> dict[str, str]:
        """The two ``key=url`` lines the server prints, read by a thread (works on any OS)."""
        stdout = self._proc.stdout
        assert stdout is not None
        lines: queue.Queue[bytes] = queue.Queue()

        def pump() -> None:
            for raw in iter(stdout.readline, b""):
                lines.put(raw)
            lines.put(b"")  # end of output: the server exited

        threading.Thread(target=pump, name="meshcat-server-stdout", daemon=True).start()
        found: dict[str, str] = {}
        deadline = time.monotonic() + self.start_timeout
        while len(found) < 2:
            try:
                raw = lines.get(timeout=max(deadline - time.monotonic(), 1e-3))
            except queue.Empty:
                self.close()
                raise ViewerError(
                    f"meshcat server did not start within {self.start_timeout:g} s"
                ) from None
            if not raw:
                code = self._proc.wait(timeout=self.start_timeout)
                self.close()
                raise ViewerError(f"meshcat server exited with status {code} on start-up")
            key, sep, value = raw.decode("utf-8", "replace").strip().partition("=")
            if sep and key in ("zmq_url", "web_url"):
                found[key] = value
        return found

    def _connect(self) -> None:
        import zmq

        if self._socket is not None:
            self._socket.close(linger=0)
        self._socket = self._context.socket(zmq.REQ)
        self._socket.setsockopt(zmq.RCVTIMEO, int(self.timeout * 1000))
        self._socket.setsockopt(zmq.SNDTIMEO, int(self.timeout * 1000))
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(self.zmq_url)

    @property
    def host(self) -> str:
        """The address the server listens on (always 127.0.0.1)."""
        return HOST

    @property
    def closed(self) -> bool:
        """Whether the server has been stopped."""
        return not self._finalizer.alive

    def send(self, command: Command) -> None:
        """Send one meshcat command (a dict as built by ``meshcat.commands.*.lower()``).

        Raises:
            ViewerError: the viewer is closed, or the server did not answer within ``timeout``.
        """
        import umsgpack
        import zmq

        if self.closed:
            raise ViewerError("viewer: closed; create a new LiveViewer")
        frames = [
            str(command["type"]).encode("utf-8"),
            str(command.get("path", "")).encode("utf-8"),
            umsgpack.packb(command),
        ]
        try:
            self._socket.send_multipart(frames)
            self._socket.recv()
        except zmq.Again:
            self._connect()  # a REQ socket that missed its reply cannot be reused
            raise ViewerError(
                f"meshcat server at {self.zmq_url} did not answer within {self.timeout:g} s"
            ) from None

    def delete(self, path: str = "/meshcat") -> None:
        """Delete a subtree of the scene (default: everything the user added)."""
        self.send({"type": "delete", "path": path})

    @property
    def visualizer(self) -> Any:
        """A ``meshcat.Visualizer`` on this server, for code that speaks meshcat's own API
        (e.g. Pinocchio's ``MeshcatVisualizer(...).initViewer(viewer=live.visualizer)``).

        Its requests have no time-out; this viewer's own :meth:`send` does.
        """
        if self.closed:
            raise ViewerError("viewer: closed; create a new LiveViewer")
        import contextlib
        import io

        import meshcat

        with contextlib.redirect_stdout(io.StringIO()):  # it prints the URL on connecting
            return meshcat.Visualizer(zmq_url=self.zmq_url)

    def iframe(self, height: int = 420) -> Any:
        """An ``IPython.display.HTML`` iframe showing the live viewer (same machine only)."""
        from IPython.display import HTML

        return HTML(
            f'<div><iframe src="{self.url}" style="width: 100%; height: {int(height)}px; '
            'border: none"></iframe></div>'
        )

    def close(self) -> None:
        """Stop the server and close the connection (idempotent)."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
        self._finalizer()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else self.url
        return f"LiveViewer({state})"
