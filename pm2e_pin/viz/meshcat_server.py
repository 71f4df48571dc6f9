"""A meshcat server that listens on 127.0.0.1 only, answers every request, and ends with its parent.

meshcat's own server (``meshcat.servers.zmqserver``) binds its web server to every network
interface; this one is the same bridge with the web server bound to the loopback address, so
a scene is visible from this machine only. It is also hardened where meshcat's is not:

- its ZMQ socket is a REP socket, which must answer every request before it can receive the
  next one; meshcat's handler raises on a frame it cannot decode (``b"\\xff\\xfe"``) and never
  answers ``capture_image`` while no browser is attached, after which the bridge answers
  nothing at all. Here every request gets a reply, an ``error: ...`` one where it cannot be
  served (``capture_image`` waits :data:`BROWSER_WAIT` s for a browser, then
  :data:`IMAGE_WAIT` s for its image);
- :func:`start` runs it as a subprocess (as meshcat does) that ends with the Python process
  that started it, however that ends: at exit (atexit), and after a SIGKILL or SIGHUP too,
  because the server reads a pipe from its parent and exits at its end of file (the kernel
  closes the pipe when the parent dies), and on Linux also asks for SIGKILL when its parent
  dies (``prctl(PR_SET_PDEATHSIG)``).

    python -m pm2e_pin.viz.meshcat_server      # prints zmq_url=... and web_url=...
"""
from __future__ import annotations

import argparse
import atexit
import os
import signal
import subprocess
import sys
import threading
import time

import zmq
from meshcat.servers.zmqserver import ZMQWebSocketBridge

HOST = "127.0.0.1"
BROWSER_WAIT = 3.0  # s: how long capture_image waits for a browser to attach
IMAGE_WAIT = 10.0  # s: how long it waits for the browser's image


class LocalBridge(ZMQWebSocketBridge):
    """meshcat's websocket bridge with its web server bound to :data:`HOST`, and a reply to
    every ZMQ request."""

    _image_timeout = None  # the pending capture_image's timeout, while the browser draws

    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kwargs: listen(port, address=HOST, **kwargs)
        return app

    def handle_zmq(self, frames):
        try:
            cmd = frames[0].decode("utf-8")
            if cmd == "capture_image":
                self._capture(frames, time.monotonic() + BROWSER_WAIT)
            else:
                super().handle_zmq(frames)
        except Exception as exc:  # noqa: BLE001 - any request it cannot serve gets an error reply
            self._reply(f"error: {type(exc).__name__}: {exc}".encode("utf-8", "replace"))

    def _capture(self, frames, deadline: float) -> None:
        if len(frames) != 3:
            self._reply(b"error: capture_image: expected 3 frames")
        elif self.websocket_pool:
            self.forward_to_websockets(frames)
            self._image_timeout = self.ioloop.call_later(IMAGE_WAIT, self._no_image)
        elif time.monotonic() < deadline:
            self.ioloop.call_later(0.1, lambda: self._guarded(self._capture, frames, deadline))
        else:
            self._reply(b"error: capture_image: no browser is attached to the viewer")

    def _guarded(self, fn, *args) -> None:
        try:
            fn(*args)
        except Exception as exc:  # noqa: BLE001
            self._reply(f"error: {type(exc).__name__}: {exc}".encode("utf-8", "replace"))

    def _no_image(self) -> None:
        self._image_timeout = None
        self._reply(f"error: capture_image: the browser sent no image within {IMAGE_WAIT:g} s".encode())

    def send_image(self, data):
        """The browser's image, the reply to the pending capture_image (an image nobody waits
        for is dropped)."""
        if self._image_timeout is None:
            return
        self.ioloop.remove_timeout(self._image_timeout)
        self._image_timeout = None
        try:
            super().send_image(data)
        except Exception as exc:  # noqa: BLE001 - e.g. a malformed data URL
            self._reply(f"error: capture_image: {type(exc).__name__}: {exc}".encode("utf-8", "replace"))

    def _reply(self, data: bytes) -> None:
        try:
            self.zmq_socket.send(data)
        except zmq.ZMQError:  # the request was answered already: nothing is owed
            pass


def start() -> tuple[subprocess.Popen, str, str]:
    """Start the server; returns (process, zmq_url, web_url). It ends with this process."""
    args = [sys.executable, "-u", "-m", "pm2e_pin.viz.meshcat_server", "--parent", str(os.getpid())]
    if threading.current_thread() is threading.main_thread():  # PR_SET_PDEATHSIG follows the forking thread
        args.append("--kill-with-parent")
    proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True, start_new_session=True)
    atexit.register(_stop, proc)
    urls = {}
    while len(urls) < 2:
        line = proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the meshcat server exited with status {proc.wait()}")
        key, _, value = line.strip().partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    return proc, urls["zmq_url"], urls["web_url"]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def end_with_parent(parent: int, kill_signal: bool) -> None:
    """Exit when the process ``parent`` ends: at the end of file of stdin (a pipe the parent
    holds) and, with ``kill_signal`` on Linux, by SIGKILL from the kernel when it dies."""
    if kill_signal and sys.platform.startswith("linux"):
        try:
            import ctypes
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the pipe alone
            pass
    if os.getppid() != parent:  # the parent died before we got here
        os._exit(0)

    def watch() -> None:
        try:
            while sys.stdin.buffer.read(4096):
                pass
        except (OSError, ValueError):
            pass
        os._exit(0)
    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m pm2e_pin.viz.meshcat_server", description=__doc__.split("\n")[0])
    ap.add_argument("--parent", type=int, help="end when this process ends (stdin is a pipe from it)")
    ap.add_argument("--kill-with-parent", action="store_true", help="Linux: SIGKILL when the parent dies")
    args = ap.parse_args(argv)
    if args.parent is not None:
        end_with_parent(args.parent, args.kill_with_parent)
    bridge = LocalBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}", flush=True)
    if args.parent is not None:  # nobody reads the pipe any more: output must not fill it and block the bridge
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
