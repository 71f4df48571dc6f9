"""Bad input of ``pm2e map`` and ``pm2e sweep`` on Dask: ``--scheduler`` at addresses where no Dask
scheduler answers (servers started here, on 127.0.0.1: one that says nothing, HTTP servers, one that
hangs up, one that never accepts), malformed addresses, and ``--workers``. Each gives one line
``pm2e: error: --scheduler ADDRESS: ...`` and exit 2, within the handshake timeout (1 s here, 5 s
by default): no traceback, no hang, no allocation of what an HTTP status line reads as a length."""
from __future__ import annotations

import os
import re
import socket
import subprocess
import threading

import pytest
from conftest import MODELS
from support import COMMAND, Case, assert_one_line, pm2e

from pm2e_pin.studies import scaleout

import distributed  # noqa: E402,F401  (in the test extras: a missing one fails, not skips)

HTTP_400 = b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"


class Server:
    """A TCP server on a free port of 127.0.0.1 that runs ``answer(connection)`` for every connection
    (in a thread; connections stay open until the server is closed)."""

    def __init__(self, answer):
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.answer, self.open = answer, []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:  # closed
                return
            self.open.append(conn)
            threading.Thread(target=self.answer, args=(conn,), daemon=True).start()

    def close(self):
        self.sock.close()
        for conn in self.open:
            conn.close()


def _read_all(conn):
    try:
        while conn.recv(65536):
            pass
    except OSError:
        pass


def _silent(conn):  # accepts and says nothing
    _read_all(conn)


def _http_greeting(conn):  # answers at once, as a server that answers any bytes with a 400
    conn.sendall(HTTP_400)
    _read_all(conn)


def _http(conn):  # waits for a request line, then answers it
    data = b""
    while b"\r\n" not in data:
        chunk = conn.recv(65536)
        if not chunk:
            return
        data += chunk
    conn.sendall(HTTP_400)


def _hang_up(conn):
    conn.close()


def _huge_frame(conn):  # what a Dask read would take for the length of a 3 EiB message
    conn.sendall(b"HTTP/1.1")
    _read_all(conn)


ANSWERS = {"silent": _silent, "http greeting": _http_greeting, "http": _http, "hang up": _hang_up,
           "huge frame": _huge_frame}
ADDRESS: dict[str, str] = {}  # filled by the servers fixture


@pytest.fixture(scope="module", autouse=True)
def servers():
    started = {name: Server(answer) for name, answer in ANSWERS.items()}
    ADDRESS.update({name: s.address for name, s in started.items()})
    full = socket.create_server(("127.0.0.1", 0), backlog=0)  # its accept queue filled: a connect waits
    filler = socket.create_connection(full.getsockname())  # as one to an address with no route to it
    ADDRESS["no route"] = f"tcp://127.0.0.1:{full.getsockname()[1]}"
    closed = socket.socket()
    closed.bind(("127.0.0.1", 0))  # bound, not listening: refused
    ADDRESS["refused"] = f"tcp://127.0.0.1:{closed.getsockname()[1]}"
    yield
    for s in started.values():
        s.close()
    for s in (filler, full, closed):
        s.close()


@pytest.fixture(autouse=True)
def short_timeout(monkeypatch):
    monkeypatch.setattr(scaleout, "HANDSHAKE_TIMEOUT", 1.0)


def _map(*extra) -> list:
    return ["map", MODELS / "mechanism_I.urdf", "--grid", "x=0.17:0.19:2", "--fixed", "rz=0", "--metric",
            "kmin-trans", *extra]


def _sweep(*extra) -> list:
    return ["sweep", MODELS / "mechanism_I.urdf", "--vary", "leg1_p.stiffness=100:200:2", "--over", "x=0.17:0.19:2",
            "--fixed", "rz=0", "--metric", "kmin-trans", *extra]


def _at(name: str, command=_map) -> object:
    return lambda t: command("--scheduler", ADDRESS[name])


def _line(problem: str) -> str:
    return rf"^pm2e: error: --scheduler tcp://127\.0\.0\.1:\d+: {problem}$"


NOT_DASK = "connected, but "
CASES = [
    Case("--scheduler", "a server that says nothing", _at("silent"), 2,
         _line(NOT_DASK + r"no Dask handshake within 1 s: the server there is not a Dask scheduler")),
    Case("--scheduler", "an HTTP server", _at("http"), 2,
         _line(NOT_DASK + r"no Dask handshake within 1 s: the server there is not a Dask scheduler")),
    Case("--scheduler", "an HTTP server that answers first", _at("http greeting"), 2,
         _line(NOT_DASK + r"the server there is not a Dask scheduler: it answers 'HTTP/1\.1'")),
    Case("--scheduler", "a length of 3 EiB", _at("huge frame"), 2,
         _line(NOT_DASK + r"the server there is not a Dask scheduler: it answers 'HTTP/1\.1'")),
    Case("--scheduler", "a server that hangs up", _at("hang up"), 2,
         _line(NOT_DASK + r"the server there closed the connection without a Dask handshake")),
    Case("--scheduler", "no route (a connect that waits)", _at("no route"), 2,
         _line(r"no connection within 1 s \(no route to that address, or a firewall\)")),
    Case("--scheduler", "nothing listening", _at("refused"), 2,
         _line(r"cannot connect \(Connection refused\)")),
    Case("--scheduler", "a sweep at a server that says nothing", _at("silent", _sweep), 2,
         _line(NOT_DASK + r"no Dask handshake within 1 s: the server there is not a Dask scheduler")),
    Case("--scheduler", "TLS without Dask's TLS configuration", lambda t: _map("--scheduler", "tls://127.0.0.1:8786"),
         2, r"^pm2e: error: --scheduler tls://127\.0\.0\.1:8786: tls:// needs Dask's TLS configuration "
         r"\(distributed\.comm\.tls: ca-file, client\.cert, client\.key\)$"),
    Case("--scheduler", "an http:// address", lambda t: _map("--scheduler", "http://127.0.0.1:8787/status"), 2,
         r"^pm2e: error: --scheduler http://127\.0\.0\.1:8787/status: 'http://' is not a scheme pm2e connects to "
         r"\(give tcp://HOST:PORT or tls://HOST:PORT\)$"),
    Case("--scheduler", "a port out of range", lambda t: _map("--scheduler", "tcp://127.0.0.1:99999"), 2,
         r"^pm2e: error: --scheduler tcp://127\.0\.0\.1:99999: not an address: give \[tcp://\]HOST\[:PORT\] "
         r"\(PORT 1 to 65535, default 8786\)$"),
    Case("--scheduler", "a port that is not a number", lambda t: _map("--scheduler", "tcp://host:http"), 2,
         r"^pm2e: error: --scheduler tcp://host:http: not an address"),
    Case("--scheduler", "no host", lambda t: _map("--scheduler", "tcp://"), 2,
         r"^pm2e: error: --scheduler tcp://: not an address"),
    Case("--scheduler", "an unknown host", lambda t: _map("--scheduler", "tcp://no-such-host.invalid:8786"), 2,
         r"^pm2e: error: --scheduler tcp://no-such-host\.invalid:8786: unknown host 'no-such-host\.invalid'"),
    Case("--scheduler", "a control character", lambda t: _map("--scheduler", "tcp://a\x1b[2Jb:1"), 2,
         r"^pm2e: error: --scheduler 'tcp://a\\x1b\[2Jb:1': unknown host 'a\\x1b\[2Jb' "),
    Case("--workers", "--workers and --scheduler", lambda t: _map("--workers", "2", "--scheduler", ADDRESS["silent"]),
         2, r"^pm2e: error: --workers/--scheduler: give --workers N \(local processes\) or --scheduler ADDRESS"),
    Case("--workers", "no workers", lambda t: _map("--workers", "0"), 2,
         r"^pm2e: error: --workers: 0: the number of worker processes must be at least 1$"),
    Case("--workers", "a sweep with no workers", lambda t: _sweep("--workers", "-3"), 2,
         r"^pm2e: error: --workers: -3: the number of worker processes must be at least 1$"),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}: {c.id}")
def test_bad_input_gives_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)


def test_the_default_handshake_timeout_bounds_a_silent_server():
    """The command as a user runs it, with the documented 5 s: one line, exit 2 (a hang fails here)."""
    out = subprocess.run(COMMAND + [str(a) for a in _map("--scheduler", ADDRESS["silent"])], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2 and out.stdout == "", out
    assert re.fullmatch(_line(NOT_DASK + "no Dask handshake within 5 s: the server there is not a Dask "
                              "scheduler") + "\n", out.stderr, re.M), out.stderr


def test_a_real_scheduler_gives_the_map_computed_here(capfd):
    """The handshake check lets a Dask scheduler through: the map is the one computed without Dask."""
    from distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                      dashboard_address=None, scheduler_kwargs=scaleout.NO_DASHBOARD) as cluster:
        code, dask_out, err = pm2e(capfd, *_map("--scheduler", cluster.scheduler_address))
    assert code == 0 and err == [], err
    code, here, err = pm2e(capfd, *_map())
    assert code == 0 and dask_out == here


@pytest.mark.parametrize("command, tasks", [(_map, 1), (_sweep, 2)], ids=["map", "sweep"])
def test_workers_are_capped_at_the_work_and_the_cores(command, tasks, capfd):
    """``--workers 100000``: as many processes as there are tasks and cores, and a note saying so."""
    code, out, err = pm2e(capfd, *command("--workers", "100000"))
    assert code == 0, err
    n = min(tasks, scaleout.available_cores())
    assert err == [f"pm2e: note: --workers 100000: starting {n} worker process{'es' if n > 1 else ''} ({tasks} "
                   f"task{'s' if tasks > 1 else ''}, {scaleout.available_cores()} core"
                   f"{'s' if scaleout.available_cores() > 1 else ''})"], err
    assert os.cpu_count() is None or n <= os.cpu_count()



@pytest.fixture(scope="module")
def tls_configuration(tmp_path_factory):
    """Dask's TLS configuration with a self-signed certificate (made by the openssl command)."""
    import shutil

    import dask
    if shutil.which("openssl") is None:
        pytest.skip("needs the openssl command")
    d = tmp_path_factory.mktemp("tls")
    key, cert = d / "key.pem", d / "cert.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", key, "-out", cert,
                    "-days", "1", "-subj", "/CN=localhost"], check=True, capture_output=True)
    with dask.config.set({"distributed.comm.tls.ca-file": str(cert), "distributed.comm.tls.client.cert": str(cert),
                          "distributed.comm.tls.client.key": str(key)}):
        yield


@pytest.mark.parametrize("server, problem", [
    ("silent", r"connected, but no Dask handshake within 1 s: the server there is not a Dask scheduler$"),
    ("http greeting", r"connected, but the server there is not a Dask scheduler \(\[SSL"),
    ("hang up", r"connected, but the server there is not a Dask scheduler \(")], ids=["silent", "HTTP", "hang up"])
def test_tls_at_a_server_that_is_not_a_scheduler(server, problem, tls_configuration, capfd):
    """With Dask's TLS configuration, tls:// at a server that says nothing, answers in clear text or
    hangs up during the TLS handshake: one line, within the handshake timeout."""
    address = ADDRESS[server].replace("tcp://", "tls://")
    code, out, err = pm2e(capfd, *_map("--scheduler", address))
    assert code == 2 and len(err) == 1, err
    assert re.search(rf"^pm2e: error: --scheduler tls://127\.0\.0\.1:\d+: {problem}", err[0]), err[0]
