"""The live viewer: a meshcat server that listens on 127.0.0.1 only, fed by ``View.show``."""
from __future__ import annotations

import os
import signal
import subprocess
import urllib.request
from urllib.parse import urlparse

import pytest
from conftest import MODELS
from support import COMMAND, needs_proc

from pm2e_pin.viz import meshcat_server
from pm2e_pin.viz import viewer as viz


def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp*) of the sockets listening on ``port``."""
    out = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(name):
            continue
        for line in open(name).read().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":  # LISTEN
                out.add(addr)
    return out




@needs_proc
def test_server_listens_on_loopback_only_and_receives_the_scene(mech_I):
    proc, zmq_url, web_url = meshcat_server.start()
    try:
        for url in (zmq_url, web_url):
            port = urlparse(url.replace("tcp://", "http://")).port
            assert listening_addresses(port) == {"0100007F"}, url  # 127.0.0.1, and nothing else
        v = viz.view(mech_I, "I-a", wrench="fx=1")
        vis = v.show(__import__("meshcat").Visualizer(zmq_url=zmq_url))
        page = vis.static_html()  # the server's own record of what it received
        assert page.count("fetch(\"data:application/octet-binary") == len(v.scene.commands())
        assert urllib.request.urlopen(web_url, timeout=10).status == 200
    finally:
        proc.kill()
        proc.wait()


@needs_proc
@pytest.mark.parametrize("model, args", [
    ("mechanism_I.urdf", ["--pose", "I-a", "--wrench", "fy=1"]),
    ("mechanism_IV.urdf", ["--pose", "IV-a", "--ee1-wrench", "fz=-1", "--ee2-wrench", "fz=-1"]),  # a PM2E
])
def test_pm2e_view_prints_the_url_and_stops_its_server_on_sigterm(model, args):
    p = subprocess.Popen(COMMAND + ["view", str(MODELS / model)] + args,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = [p.stdout.readline() for _ in range(2)]
        (line,) = [s for s in lines if s.startswith("meshcat viewer: ")]
        url = line.split()[2]
        assert url.startswith("http://127.0.0.1:") and "listening on 127.0.0.1 only" in line
        assert b"MeshCat" in urllib.request.urlopen(url, timeout=10).read()
        port = urlparse(url).port
        assert listening_addresses(port) == {"0100007F"}
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=30)
    assert not listening_addresses(port)  # the server went with it
