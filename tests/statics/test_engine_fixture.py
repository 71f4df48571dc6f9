"""The analysis engine gives the numbers it gave before its rewrite (issue 19, "The same numbers").

``tests/fixtures/engine/`` holds, for every bundled model, K, its elastic part, the wrench and
the configuration's joint values at every named pose and 200 random poses, for every loading
variant with and without loads (a wrench on the end-effectors, gravity) and holds, made by the code
of the day (``scripts/make_engine_fixture.py``, which documents the content; never written
here). Each case is computed again and must equal the fixture to 1e-10 of max |K| (the wrench: of
its max |.|, at least the model's force scale; the joint values: 1e-10 rad or m), and a case the
fixture records as refused must still be refused, with the same error class. A case whose numbers
depended on round-off at a named pose (the index's ``fragile``: ``exact`` at the UR10's wrist
singularity, where the engine before the rewrite gave numbers that a re-solve moved by 1e18) is now
refused as a singularity (SingularityError: the held end-effector cannot move in one direction, K
is infinite there), deliberately: a number made of round-off is a silent wrong answer; the cases
refused there before as a singular system of equations (StiffnessError) are refused by that name.

By default the named poses and the first 10 random poses of each model (20 s on this 2-core
machine); ``PM2E_FULL_FIXTURE=1`` runs all of them (about 5 minutes).
"""
from __future__ import annotations

import json
import os

import numpy as np
import pytest
from engine_cases import INDEX, TOLERANCE, Fixture, assemble, bundled_models, compute, deviations, loads_of

FIXTURE_INDEX = json.loads(INDEX.read_text())
MODELS = {m.name: m for m in bundled_models()}
RANDOM_BY_DEFAULT = 10  # random poses per model in the default run


def selected_poses(fixture: Fixture) -> range:
    named = len(fixture.names)
    total = len(fixture.bases)
    return range(total if os.environ.get("PM2E_FULL_FIXTURE") == "1" else min(total, named + RANDOM_BY_DEFAULT))


def test_every_bundled_model_has_its_fixture():
    assert sorted(MODELS) == sorted(FIXTURE_INDEX["models"])


def differences(name: str, folder) -> list[str]:
    """Every case of the model's selected poses that differs from its fixture, in words."""
    fixture = Fixture(name, FIXTURE_INDEX)
    mech, heavy = MODELS[name].load(), MODELS[name].load_heavy(folder)
    entry = fixture.entry
    wrench, gravity = np.array(entry["wrench"]), np.array(entry["gravity"])
    starts, heavy_starts = {}, {}
    out = []
    for p in selected_poses(fixture):
        base, ee = fixture.pose(p)
        where = f"pose {p} ({base}{'' if ee is None else ', random'})"
        cfgs = {False: assemble(mech, base, ee, starts), True: assemble(heavy, base, ee, heavy_starts)}
        for c, case in enumerate(fixture.cases):
            m = heavy if case.load == "gravity" else mech
            got = compute(m, cfgs[case.load == "gravity"], case, loads_of(m, case, wrench, gravity))
            want = fixture.case(p, c)
            if ee is None and base in entry["fragile"]:  # the singular pose: refused as such now
                if case.key in entry["fragile"][base] or want == "StiffnessError":
                    want = "SingularityError"
            if isinstance(want, str) or isinstance(got, str):
                if got != want:
                    out.append(f"{where} {case.key}: {'refused by ' + got if isinstance(got, str) else 'computed'}, "
                               f"the fixture {'refused by ' + want if isinstance(want, str) else 'computed'}")
                continue
            if (got["rows"], got["declared"]) != (want["rows"], tuple(entry["declared"])):
                out.append(f"{where} {case.key}: axes {got['rows']} and {got['declared']}, the fixture "
                           f"{want['rows']} and {tuple(entry['declared'])}")
                continue
            bad = {k: v for k, v in deviations(m, got, want, entry["force_scale"]).items() if not v <= TOLERANCE}
            if bad:
                out.append(f"{where} {case.key}: " + ", ".join(f"{k} off by {v:.3g}" for k, v in bad.items()))
    return out


@pytest.mark.parametrize("name", sorted(FIXTURE_INDEX["models"]))
def test_the_engine_gives_the_numbers_of_the_fixture(name, tmp_path):
    out = differences(name, tmp_path)
    assert not out, f"{len(out)} case(s) differ from the fixture:\n" + "\n".join(out[:20])
