"""The package's layout: stages that import only downwards, no cycles, no private names across
modules, and the old module paths of 0.1 still working (with a deprecation warning)."""
from __future__ import annotations

import ast
import importlib
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from pm2e_pin import compat

from conftest import ROOT

PACKAGE = ROOT / "pm2e_pin"
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
        "sys.exit(lint_imports_command())"]


def lint_imports(cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(LINT, cwd=cwd, capture_output=True, text=True,
                          env={"PYTHONPATH": str(cwd), "PATH": "/usr/bin:/bin"})


def copy_of_the_project(tmp_path: Path) -> Path:
    shutil.copytree(PACKAGE, tmp_path / "pm2e_pin", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def test_the_layers_and_the_acyclic_contract_hold():
    out = lint_imports(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "2 kept, 0 broken" in out.stdout


@pytest.mark.parametrize("lower, higher", [("model/poses.py", "from ..statics import loading"),
                                           ("kinematics/screws.py", "from ..viz import scene"),
                                           ("statics/ellipsoids.py", "from .. import cli")])
def test_a_lower_stage_importing_a_higher_one_breaks_the_lint(tmp_path, lower, higher):
    project = copy_of_the_project(tmp_path)
    module = project / "pm2e_pin" / lower
    module.write_text(module.read_text() + f"\n{higher}  # a layering violation\n")
    out = lint_imports(project)
    assert out.returncode == 1
    assert "stages of the data flow" in out.stdout and "BROKEN" in out.stdout


def test_an_import_cycle_between_sibling_modules_breaks_the_lint(tmp_path):
    project = copy_of_the_project(tmp_path)
    module = project / "pm2e_pin" / "statics" / "joint_space.py"  # pm2e imports joint_space
    module.write_text(module.read_text() + "\nfrom . import pm2e  # a cycle\n")
    out = lint_imports(project)
    assert out.returncode == 1 and "no import cycles" in out.stdout and "BROKEN" in out.stdout


def private_imports(source: str) -> list[str]:
    """Names ``_x`` in ``from X import _x`` where X is a module of the package (relative or absolute)."""
    return [a.name for node in ast.walk(ast.parse(source)) if isinstance(node, ast.ImportFrom)
            and (node.level or (node.module or "").startswith("pm2e_pin"))
            for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]


def test_no_module_imports_another_modules_private_names():
    found = {str(p.relative_to(ROOT)): private_imports(p.read_text()) for p in sorted(PACKAGE.rglob("*.py"))}
    assert {p: names for p, names in found.items() if names} == {}


def test_the_private_name_detector_finds_relative_and_absolute_imports():
    assert private_imports("from .kinematics.assembly import _newton, assemble\n"
                           "from pm2e_pin.statics.loading import _x\nfrom numpy import _y\n") == ["_newton", "_x"]


@pytest.mark.parametrize("stage", ["model", "formats", "kinematics", "statics", "studies", "check", "viz"])
def test_each_stage_says_what_it_does_and_what_it_may_import(stage):
    doc = ast.get_docstring(ast.parse((PACKAGE / stage / "__init__.py").read_text()))
    assert doc and "May import:" in doc, stage


@pytest.mark.parametrize("old", sorted(compat.MOVED))
def test_old_module_paths_work_with_a_deprecation_warning(old):
    sys.modules.pop(f"pm2e_pin.{old}", None)
    with pytest.warns(DeprecationWarning, match=f"pm2e_pin.{old} is deprecated"):
        module = importlib.import_module(f"pm2e_pin.{old}")
    new = importlib.import_module(f"pm2e_pin.{compat.MOVED[old][0]}")
    public = [n for n in vars(new) if not n.startswith("_") and getattr(new, n).__class__.__name__ in
              ("function", "type")]
    assert public and all(getattr(module, n) is getattr(new, n) for n in public)


def test_old_names_of_the_cartesian_stiffness_module_are_found_in_their_new_modules():
    sys.modules.pop("pm2e_pin.cartesian_stiffness", None)
    with pytest.warns(DeprecationWarning):
        from pm2e_pin.cartesian_stiffness import LOADINGS, StiffnessResult, chain_torques, stiffness
    from pm2e_pin.statics import cartesian, joint_space, loading, result
    assert (stiffness, StiffnessResult, chain_torques, LOADINGS) == (
        cartesian.stiffness, result.StiffnessResult, joint_space.chain_torques, loading.LOADINGS)


def test_the_viewer_api_is_pm2e_pin_viz_and_its_other_old_names_warn():
    from pm2e_pin import viz
    from pm2e_pin.viz import viewer
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert viz.view is viewer.view and viz.View is viewer.View
    with pytest.warns(DeprecationWarning, match="pm2e_pin.viz.ROOT is deprecated"):
        assert viz.ROOT == viewer.ROOT


def test_import_pm2e_pin_is_light():
    """The top-level names are imported when used: ``import pm2e_pin`` loads neither Pinocchio nor
    scipy, so that the CLI starts fast."""
    code = "import sys, pm2e_pin; print(sorted(m for m in ('pinocchio', 'scipy', 'numpy') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
