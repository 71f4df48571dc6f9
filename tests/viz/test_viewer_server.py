"""The meshcat server of ``pm2e view`` ends with its parent however the parent ends, and keeps
answering after requests meshcat's own bridge chokes on."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from urllib.parse import urlparse

import pytest
import zmq
from conftest import MODELS
from support import COMMAND
from support import needs_proc

from pm2e_pin.viz import meshcat_server


def process_state(pid: int) -> str | None:
    """The state letter of a process (``R``, ``S``, ``Z`` ...), None if there is none."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return None


def children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(d))
            except OSError:
                pass
    return out


def listening_sockets() -> set[tuple[int, str]]:
    """(port, socket inode) of every listening TCP socket on this machine (/proc/net/tcp*)."""
    out = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        if os.path.exists(name):
            with open(name) as f:
                table = f.read().splitlines()[1:]
            for line in table:
                fields = line.split()
                if fields[3] == "0A":
                    out.add((int(fields[1].split(":")[1], 16), fields[9]))
    return out


def sockets_of(pid: int) -> set[tuple[int, str]]:
    """The listening sockets process ``pid`` holds (its file descriptors' socket inodes)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return {(port, inode) for port, inode in listening_sockets() if inode in inodes}


@needs_proc
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGHUP])
def test_the_server_ends_with_pm2e_view_however_it_is_killed(sig):
    view = subprocess.Popen(COMMAND + ["view", str(MODELS / "mechanism_I.urdf"), "--pose", "I-a"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = next(line for line in view.stdout if line.startswith("meshcat viewer: ")).split()[2]
        (server,) = children(view.pid)
        sockets = sockets_of(server)
        assert len(sockets) == 2 and urlparse(url).port in {port for port, _ in sockets}  # web server, ZMQ
    finally:
        view.send_signal(sig)
        view.wait(timeout=30)
    # within 2 s (the bound) the server is gone and nothing listens on its ports any more
    # (its own sockets: another process may take a freed port; and a thread group's leader is a
    # zombie before its last thread has exited and closed the sockets, hence the wait for both)
    deadline = time.monotonic() + 2.0
    while (process_state(server) not in (None, "Z") or sockets & listening_sockets()) and \
            time.monotonic() < deadline:
        time.sleep(0.01)
    assert process_state(server) in (None, "Z"), f"the server outlived pm2e view's {signal.Signals(sig).name}"
    assert not sockets & listening_sockets()



@pytest.fixture
def server():
    proc, zmq_url, web_url = meshcat_server.start()
    context = zmq.Context()
    yield zmq_url, web_url, context
    context.destroy(linger=0)
    proc.kill()
    proc.wait()


def request(context, url: str, frames: list[bytes], timeout_s: float) -> bytes | None:
    """One request on a fresh REQ socket; the reply, or None if none came in time."""
    s = context.socket(zmq.REQ)
    s.setsockopt(zmq.LINGER, 0)
    s.connect(url)
    try:
        s.send_multipart(frames)
        return s.recv() if s.poll(int(timeout_s * 1000)) else None
    finally:
        s.close()


@pytest.mark.parametrize("frames, reply", [
    ([b"\xff\xfe"], b"error: UnicodeDecodeError"),  # not UTF-8
    ([b"set_transform", b"\xff", b"x"], b"error: UnicodeDecodeError"),  # a path that is not UTF-8
    ([b"set_object", b"/a"], b"error: expected 3 frames"),
    ([b"no such command"], b"error: unrecognized"),
])
def test_a_malformed_request_gets_an_error_reply_and_the_bridge_keeps_serving(server, frames, reply):
    zmq_url, web_url, context = server
    assert request(context, zmq_url, frames, 5).startswith(reply)
    assert request(context, zmq_url, [b"url"], 5) == web_url.encode()


def test_capture_image_without_a_browser_is_answered_and_the_bridge_keeps_serving(server):
    zmq_url, web_url, context = server
    reply = request(context, zmq_url, [b"capture_image", b"", b""], meshcat_server.BROWSER_WAIT + 5)
    assert reply == b"error: capture_image: no browser is attached to the viewer"
    assert request(context, zmq_url, [b"url"], 5) == web_url.encode()


def test_the_server_exits_when_its_parent_pipe_closes():
    """The portable fallback: without PR_SET_PDEATHSIG, the end of the pipe from the parent."""
    p = subprocess.Popen([sys.executable, "-m", "pm2e_pin.viz.meshcat_server", "--parent", str(os.getpid())],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert p.stdout.readline().startswith("zmq_url=")
        p.stdin.close()
        assert p.wait(timeout=2) == 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
