"""pm2e_pin/files.py: writing a user's files whole, and what cannot be replaced written directly."""
from __future__ import annotations

import os
import threading

import pytest

from pm2e_pin.files import write_atomic


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc/self/fd")
def test_a_pipe_named_by_a_path_is_written_directly():
    """bash's process substitution, --csv >(cat): /dev/fd/N names a pipe whose realpath
    ('pipe:[...]') is not a file; the data go into the pipe."""
    r, w = os.pipe()
    got = []
    reader = threading.Thread(target=lambda: got.append(os.read(r, 1 << 16)))
    reader.start()
    try:
        write_atomic(f"/proc/self/fd/{w}", "x,y\n1,2\n", "CSV file")
    finally:
        os.close(w)
    reader.join(5)
    os.close(r)
    assert got == [b"x,y\n1,2\n"]


def test_a_regular_file_is_replaced_whole(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("old\n")
    write_atomic(path, "new\n")
    assert path.read_text() == "new\n" and [p.name for p in tmp_path.iterdir()] == ["out.csv"]
