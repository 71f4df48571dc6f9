"""A meshcat server that listens on 127.0.0.1 only.

meshcat's own server (``meshcat.servers.zmqserver``) binds its web server to every network
interface; this one is the same bridge with the web server bound to the loopback address, so
a scene is visible from this machine only. :func:`start` runs it as a subprocess (as meshcat
does) and stops it when the Python process exits.

    python -m pm2e_pin.viz.meshcat_server      # prints zmq_url=... and web_url=...
"""
from __future__ import annotations

import atexit
import subprocess
import sys

from meshcat.servers.zmqserver import ZMQWebSocketBridge

HOST = "127.0.0.1"


class LocalBridge(ZMQWebSocketBridge):
    """meshcat's websocket bridge with its web server bound to :data:`HOST`."""

    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kwargs: listen(port, address=HOST, **kwargs)
        return app


def start() -> tuple[subprocess.Popen, str, str]:
    """Start the server; returns (process, zmq_url, web_url). It is killed at exit."""
    proc = subprocess.Popen([sys.executable, "-u", "-m", "pm2e_pin.viz.meshcat_server"], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, start_new_session=True)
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


def main() -> None:
    bridge = LocalBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
