"""One BLAS thread per process (pm2e_pin.threads), in the command and in a chunk of a map, unless the
user set a count."""
from __future__ import annotations

import json
import os
import subprocess
import sys


PROBE = """
import json, sys
from threadpoolctl import threadpool_info
import numpy, scipy.linalg
from pm2e_pin.threads import one_thread_per_process, one_blas_thread
def counts():
    return sorted({i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})
out = {"before": counts()}
with one_blas_thread():
    out["block"] = counts()
out["after_block"] = counts()
one_thread_per_process()
out["command"] = counts()
out["env"] = {k: __import__("os").environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
print(json.dumps(out))
"""


def probe(env: dict) -> dict:
    return json.loads(subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                                     check=True).stdout)


def clean_env() -> dict:
    return {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                                               "MKL_NUM_THREADS")}


def test_a_chunk_and_the_command_run_with_one_blas_thread():
    out = probe(clean_env())
    assert out["block"] == [1] and out["command"] == [1]
    assert out["after_block"] == out["before"]  # the block gives the count back
    assert out["env"] == {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}  # for the worker processes


def test_a_count_the_user_set_is_left_alone():
    out = probe({**clean_env(), "OPENBLAS_NUM_THREADS": "2"})
    assert out["block"] == out["before"] == out["command"]  # 2, or what the BLAS allows on this machine
    assert out["env"]["OMP_NUM_THREADS"] is None


def test_a_map_chunk_runs_in_one_thread(monkeypatch):
    from threadpoolctl import threadpool_info

    from pm2e_pin.studies import scaleout
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.delenv(k, raising=False)

    def job(x, update=None):
        return x, sorted({i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})

    outcome = scaleout.run_chunks(job, [1, 2], [1, 1])
    assert [r[1] for r in outcome.results] == [[1], [1]]
