"""errors.py: every error is one printable line ``FILE: ELEMENT: PROBLEM``, raised by the package on
a bundled model's bad input."""
from __future__ import annotations

import random

import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.errors import LoadError, ModelError, Pm2eError, PoseError, StiffnessError, SingularityError, printable


def test_message_is_file_element_problem():
    err = ModelError("m.urdf", "<joint name='j1'>", "axis is zero")
    assert str(err) == "m.urdf: <joint name='j1'>: axis is zero"
    assert (err.file, err.element, err.problem) == ("m.urdf", "<joint name='j1'>", "axis is zero")


@pytest.mark.parametrize("file, element, text", [
    (None, "--ee", "--ee: bad"),
    ("m.urdf", None, "m.urdf: bad"),
    (None, None, "bad"),
])
def test_missing_parts_are_left_out(file, element, text):
    assert str(PoseError(file, element, "bad")) == text


@pytest.mark.parametrize("cls", [ModelError, PoseError, SingularityError, LoadError, StiffnessError])
def test_every_error_is_a_pm2e_error(cls):
    assert isinstance(cls("f", "e", "p"), Pm2eError)


def test_control_characters_and_undecodable_bytes_are_escaped():
    name = "a\x1b[31mb\udcff.urdf"
    err = ModelError(name, "line\nbreak", "p")
    assert str(err) == "a\\x1b[31mb\\xff.urdf: line\nbreak: p"  # white space of element/problem kept
    assert "\x1b" not in str(err) and "\udcff" not in str(err)
    assert printable("line\nbreak") == "line\\nbreak"


def test_printable_output_is_printable():
    """Random strings over ASCII controls, printable text, surrogate-escaped bytes and non-ASCII letters."""
    rng = random.Random(0)
    alphabet = [chr(c) for c in range(0, 0x80)] + ["\udc80", "\udcff", "\u00e9", "\u2028", "\u200b", "\u03c0"]
    for _ in range(500):
        text = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 30)))
        out = printable(text)
        assert out.isprintable(), repr(text)
        if text.isprintable():
            assert out == text


def test_the_package_raises_file_element_problem_for_an_unknown_pose():
    """A bundled model's unknown pose name: the message names the model file, the pose and the known names."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    with pytest.raises(PoseError) as exc:
        pm2e_pin.named_pose(mech, "nope")
    msg = str(exc.value)
    file, element, problem = msg.split(": ", 2)
    assert "mechanism_I.urdf" in file and element == "pose 'nope'"
    assert problem.startswith("unknown pose name (known: I-a, I-b")
    assert "\n" not in msg
