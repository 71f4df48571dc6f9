"""pytest plugin (entry point ``pytest11``, name ``pm2e``): model files under test.

A model file (``NAME.urdf``, or a sidecar such as ``NAME.pm2e.xml``) with an expectation file
beside it (``NAME.expect.toml``, ``NAME.pm2e.expect.toml``) in a folder that pytest collects
becomes a test file: one test per check of ``pm2e check``, i.e. per model x pose x
expectation plus the validation checks, with node ids such as
``models/mechanism_I.urdf::I-a::K[x,x]``. A failing test prints the line ``pm2e check``
prints. Model files without an expectation file beside them are not collected, so adding the
plugin changes nothing for other projects (``-p no:pm2e`` turns it off).

Fixtures for custom tests, both session-wide and cached:

    def test_stiff_enough(pm2e_model, pm2e_pose):
        mech = pm2e_model("models/mechanism_I.urdf")     # relative to pytest's rootdir
        cfg = pm2e_pose(mech, "I-a")                      # assembled named pose
        assert pm2e_pin.stiffness(mech, cfg).K["x", "x"] > 200
"""
from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from .checks import MODEL_SUFFIXES, check_model, expectation_path
from .outcome import problem_text
from .outcome import FAIL, SKIP, Outcome


class Pm2eCheckWarning(UserWarning):
    """A check passed with a warning (e.g. a near-singular pose)."""


class CheckFailed(Exception):
    """A failing check; its message is the line ``pm2e check`` prints."""


def pytest_collect_file(file_path: Path, parent):
    if file_path.suffix in MODEL_SUFFIXES and expectation_path(file_path).is_file():
        return ModelFile.from_parent(parent, path=file_path)
    return None


class ModelFile(pytest.File):
    """A model file: its checks run once, at collection, and each becomes an item."""

    def collect(self):
        label = _label(self.path, self.config.invocation_params.dir)
        try:
            report = check_model(self.path, label=label)
        except Exception as exc:  # noqa: BLE001 - a failing test, never a collection error
            yield CheckItem.from_parent(self, name="model", outcome=Outcome(label, None, "model", FAIL,
                                                                            problem_text(exc, label)))
            return
        poses: dict[str, list[Outcome]] = {}
        for o in report.outcomes:
            if o.pose is None:
                yield CheckItem.from_parent(self, name=o.check, outcome=o)
            else:
                poses.setdefault(o.pose, []).append(o)
        for pose, outcomes in poses.items():
            yield PoseNode.from_parent(self, name=pose, outcomes=outcomes)


def _label(path: Path, start: Path) -> str:
    """The model's path relative to where pytest was started (as the CLI would be given it)."""
    try:
        return str(path.relative_to(start))
    except ValueError:
        return str(path)


class PoseNode(pytest.Collector):
    def __init__(self, *, outcomes: list[Outcome], **kwargs):
        super().__init__(**kwargs)
        self.outcomes = outcomes

    def collect(self):
        for o in self.outcomes:
            yield CheckItem.from_parent(self, name=o.check, outcome=o)


class CheckItem(pytest.Item):
    def __init__(self, *, outcome: Outcome, **kwargs):
        super().__init__(**kwargs)
        self.outcome = outcome

    def runtest(self):
        o = self.outcome
        if o.warning:
            warnings.warn(Pm2eCheckWarning(f"{o.line}; {o.warning}"))
        if o.status == SKIP:
            pytest.skip(o.line)
        if o.status == FAIL:
            raise CheckFailed(o.line)

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, CheckFailed):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        return self.path, None, f"{self.outcome.model}: {self.outcome.name}"


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="session")
def pm2e_model(request):
    """``pm2e_model(path)``: the Mechanism of a model file (relative paths: to the rootdir)."""
    from ..model.mechanism import load_native_mechanism
    cache = {}

    def load(path):
        p = Path(path)
        p = p if p.is_absolute() else Path(request.config.rootpath) / p
        if p not in cache:
            cache[p] = load_native_mechanism(p)
        return cache[p]
    return load


@pytest.fixture(scope="session")
def pm2e_pose(pm2e_model):
    """``pm2e_pose(model, pose)``: the assembled Configuration of a named pose (or a Pose);
    ``model`` is a Mechanism or a model path."""
    from ..kinematics.assembly import assemble
    cache = {}

    def pose(model, name):
        mech = pm2e_model(model) if isinstance(model, (str, Path)) else model
        key = (id(mech), name) if isinstance(name, str) else None
        if key is None:
            return assemble(mech, name)
        if key not in cache:
            cache[key] = (mech, assemble(mech, name))  # the Mechanism is kept so that its id stays unique
        return cache[key][1]
    return pose
