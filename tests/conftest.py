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
