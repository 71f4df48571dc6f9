"""Shared fixtures: the bundled models, loaded once per test session."""
from __future__ import annotations

from pathlib import Path

import pytest

import pm2e_pin

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


def model_path(name: str) -> Path:
    return MODELS / name


@pytest.fixture(scope="session")
def mech_I():
    return pm2e_pin.load_mechanism(model_path("mechanism_I.urdf"))


@pytest.fixture(scope="session")
def gd_3rpr():
    return pm2e_pin.load_mechanism(model_path("griffis_duffy_3rpr.urdf"))


@pytest.fixture(scope="session")
def gd_6ups():
    return pm2e_pin.load_mechanism(model_path("griffis_duffy_6ups.urdf"))


@pytest.fixture(scope="session")
def ur10():
    return pm2e_pin.load_mechanism(model_path("ur10.pm2e.xml"))


@pytest.fixture(scope="session")
def mech_II():
    return pm2e_pin.load_mechanism(model_path("mechanism_II.urdf"))


@pytest.fixture(scope="session")
def rrr():
    return pm2e_pin.load_mechanism(model_path("rrr_1dof.urdf"))


@pytest.fixture(scope="session")
def mech_III():
    return pm2e_pin.load_mechanism(model_path("mechanism_III.urdf"))


@pytest.fixture(scope="session")
def mech_IV():
    return pm2e_pin.load_mechanism(model_path("mechanism_IV.urdf"))


@pytest.fixture(scope="session")
def five():
    return pm2e_pin.load_mechanism(model_path("pm2e_five_legs.urdf"))


#: every bundled model kind the batched kinematics covers (planar and spatial PMs, PM2Es, MJCF, a serial arm)
STACKED_MODELS = ["mechanism_I.urdf", "griffis_duffy_3rpr.urdf", "griffis_duffy_6ups.urdf", "mechanism_II.urdf",
                  "rrr_1dof.urdf", "mechanism_III.urdf", "mechanism_IV.urdf", "pm2e_five_legs.urdf",
                  "three_rps.urdf", "three_rps.mjcf.xml", "delta.urdf", "five_bar.urdf", "ur10.pm2e.xml"]


@pytest.fixture(scope="module", params=STACKED_MODELS)
def batched_model(request):
    """(mechanism, its BatchedMechanism) of each of STACKED_MODELS."""
    from pm2e_pin.kinematics.batched import BatchedMechanism
    mech = pm2e_pin.load_mechanism(model_path(request.param))
    return mech, BatchedMechanism(mech)


@pytest.fixture
def drawn(monkeypatch):
    """The matplotlib figures the code under test saves, in order (Figure.savefig recorded)."""
    from matplotlib.figure import Figure
    figures = []
    save = Figure.savefig

    def record(fig, *args, **kw):
        figures.append(fig)
        return save(fig, *args, **kw)
    monkeypatch.setattr(Figure, "savefig", record)
    return figures
