"""Headless Chromium driven over the DevTools protocol: load a page, record its JavaScript
errors, evaluate expressions, take screenshots. No display is needed.

Debian's ``chromium`` (``apt-get install chromium``) is started with a fresh profile and the
flags that keep it off the network (no background networking, component updates, sync or
QUIC); the DevTools port is read from the profile's ``DevToolsActivePort`` file and the
protocol spoken with ``websocket-client``. Errors recorded: uncaught exceptions
(``Runtime.exceptionThrown``), ``console.error`` calls and error entries of the browser log.
"""
from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--remote-debugging-port=0"]


def find_chromium() -> str | None:
    for name in (os.environ.get("PM2E_CHROMIUM"), "chromium", "chromium-browser", "google-chrome"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


class Chromium:
    """One headless browser with one page; use as a context manager."""

    def __init__(self, executable: str, width: int = 1200, height: int = 800, timeout: float = 60.0):
        import websocket
        self.timeout = timeout
        self.width, self.height = width, height
        self.profile = tempfile.mkdtemp(prefix="pm2e-chromium-")
        self.proc = subprocess.Popen([executable, *FLAGS, f"--user-data-dir={self.profile}",
                                      f"--window-size={width},{height}", "about:blank"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port, path = self._devtools_address()
        self.ws = websocket.create_connection(f"ws://127.0.0.1:{port}{path}", timeout=timeout, suppress_origin=True)
        self._id = 0
        self.events: list[dict] = []
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable", session=True)
        self.call("Emulation.setDeviceMetricsOverride", session=True, width=width, height=height,
                  deviceScaleFactor=1, mobile=False)

    def _devtools_address(self) -> tuple[str, str]:
        port_file = os.path.join(self.profile, "DevToolsActivePort")
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"chromium exited with status {self.proc.returncode}")
            if os.path.exists(port_file):
                lines = open(port_file).read().split()
                if len(lines) >= 2:
                    return lines[0], lines[1]
            time.sleep(0.05)
        raise TimeoutError("chromium did not open its DevTools port")

    # ------------------------------------------------------------------ protocol
    def call(self, method: str, session: bool = False, **params) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if session:
            msg["sessionId"] = self.session
        self.ws.send(json.dumps(msg))
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            reply = json.loads(self.ws.recv())
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)
        raise TimeoutError(method)

    def wait_for(self, method: str) -> dict:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            for k, e in enumerate(self.events):
                if e.get("method") == method:
                    return self.events.pop(k)
            self.events.append(json.loads(self.ws.recv()))
        raise TimeoutError(method)

    # ------------------------------------------------------------------ page
    def open(self, url: str) -> None:
        """Navigate and wait for the load event and two rendered frames."""
        self.call("Page.navigate", session=True, url=url)
        self.wait_for("Page.loadEventFired")
        self.next_frames()

    def next_frames(self, n: int = 3) -> None:
        self.evaluate("new Promise(r => { let k = %d; const f = () => (--k > 0 ? requestAnimationFrame(f) : r(0));"
                      " requestAnimationFrame(f); })" % n)

    def evaluate(self, expression: str):
        result = self.call("Runtime.evaluate", session=True, expression=expression, returnByValue=True,
                           awaitPromise=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression[:60]}...: {result['exceptionDetails']}")
        return result["result"].get("value")

    def errors(self) -> list[str]:
        """JavaScript errors seen so far (uncaught exceptions, console.error, error log entries)."""
        self.evaluate("0")  # drain pending events
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                out.append(d.get("exception", {}).get("description") or d.get("text", "exception"))
            elif m == "Runtime.consoleAPICalled" and p.get("type") == "error":
                out.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
            elif m == "Log.entryAdded" and p["entry"].get("level") == "error":
                out.append(p["entry"].get("text", ""))
        return out

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", session=True, format="png")["data"])

    # ------------------------------------------------------------------ cleanup
    def close(self) -> None:
        try:
            self.call("Browser.close")
        except Exception:  # noqa: BLE001 - the browser may already be gone
            pass
        try:
            self.ws.close()
        finally:
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


#: the scene tree of a meshcat page: every node path below the root, e.g. "/meshcat/pm2e/mechanism"
SCENE_PATHS_JS = """(() => { const out = [];
  const walk = (node, path) => { for (const [name, child] of Object.entries(node.children)) {
      const p = path + "/" + name; out.push(p); walk(child, p); } };
  walk(viewer.scene_tree, ""); return out; })()"""


def node_matrix_js(path: str) -> str:
    """JS giving the local 4x4 matrix (column-major, as three.js keeps it) of an existing node."""
    parts = json.dumps([p for p in path.split("/") if p])
    return f"""(() => {{ let n = viewer.scene_tree;
      for (const p of {parts}) {{ n = n.children[p]; if (n === undefined) return null; }}
      n.object.updateMatrix(); return Array.from(n.object.matrix.elements); }})()"""


def set_visible_js(path: str, visible: bool) -> str:
    parts = json.dumps([p for p in path.split("/") if p])
    return f"""(() => {{ let n = viewer.scene_tree;
      for (const p of {parts}) n = n.children[p];
      n.object.visible = {str(visible).lower()}; viewer.set_dirty(); return true; }})()"""
