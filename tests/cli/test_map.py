"""``pm2e map`` as a user runs it: the acceptance command, its CSV, NPZ and PNG, progress and Ctrl-C."""
from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import MODELS
from PIL import Image
from support import interrupt_on_progress, run

import pm2e_pin
from pm2e_pin.studies import map_plots as plots
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map


def png(path):
    image = Image.open(path)
    pixels = np.asarray(image.convert("RGB"), dtype=float)
    return image.size, pixels


def test_the_acceptance_command_writes_the_csv_and_the_heat_map(tmp_path):
    plot, table = tmp_path / "map-mechanism_I.png", tmp_path / "map.csv"
    out = run("map", MODELS / "mechanism_I.urdf", "--grid", "x=0.12:0.24:61,y=0.10:0.20:51", "--fixed", "rz=0",
              "--metric", "kmin-trans", "--plot", plot, "--csv", table).stdout
    assert "3111 poses, 3111 reachable, 0 unreachable" in out and "kmin-trans (N/m): min" in out
    rows = list(csv.reader(io.StringIO(table.read_text())))
    assert rows[0] == ["x", "y", "rz", "kmin-trans", "reachable", "reason"]
    assert len(rows) == 1 + 61 * 51
    assert rows[1][:3] == ["0.12", "0.1", "0"] and rows[2][:2] == ["0.12", "0.102"]  # the last coordinate fastest
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    cfg = pm2e_pin.assemble(mech, pm2e_pin.Pose({"ee": pm2e_pin.parse_pose_text("x=0.12,y=0.102,rz=0", True)}))
    K = pm2e_pin.stiffness(mech, cfg).K
    block = np.array([[K["x", "x"], K["x", "y"]], [K["y", "x"], K["y", "y"]]])
    assert float(rows[2][3]) == pytest.approx(np.linalg.eigvalsh(0.5 * (block + block.T))[0], rel=1e-9)
    size, pixels = png(plot)
    assert size == plots.figure_size(1, 1)
    assert pixels.std() > 20 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200  # a heat map, not a blank


def test_a_pm2e_map_over_opening_and_height_with_npz_and_json(tmp_path):
    out = run("map", MODELS / "mechanism_IV.urdf", "--grid", "dx=0.1:0.14:5,z=0.2:0.22:4", "--metric",
              "e1.kmin-trans,rel.kmin-trans,K[e1.x,e2.x]", "--out", tmp_path / "m.npz", "--json").stdout
    summary = json.loads(out)
    assert summary["poses"] == 20 and summary["reachable"] == 20 and summary["metrics"]["K[e1.x,e2.x]"]["unit"] == "N/m"
    data = np.load(tmp_path / "m.npz")
    assert data["K"].shape == (20, 12, 12) and list(data["axes"][:2]) == ["e1.rx", "e1.ry"]
    meta = json.loads(str(data["meta"]))
    assert meta["units"]["e1.kmin-trans"] == "N/m" and meta["shape"] == [5, 4] and not meta["partial"]
    assert np.array_equal(data["metric:K[e1.x,e2.x]"], data["K"][:, 3, 9])
    assert list(data["coord:dx"][:5]) == pytest.approx([0.1, 0.1, 0.1, 0.1, 0.11])


@pytest.mark.parametrize("grid, fixed, rows, cols", [("x=0.14:0.22:9", "y=0.147", 1, 2),
                                                     ("x=0.14:0.22:5,y=0.12:0.17:4,rz=-0.1:0.1:3", None, 2, 3)])
def test_one_and_three_dimensional_maps_are_plotted(tmp_path, grid, fixed, rows, cols):
    plot = tmp_path / "m.png"
    run("map", MODELS / "mechanism_I.urdf", "--grid", grid, *(["--fixed", fixed] if fixed else []), "--metric",
        "kmin-trans,cond", "--plot", plot)
    size, pixels = png(plot)
    assert size == plots.figure_size(rows, cols)
    assert pixels.std() > 20


def test_unreachable_cells_are_masked_counted_and_explained(tmp_path):
    table, plot = tmp_path / "m.csv", tmp_path / "m.png"
    out = run("map", MODELS / "mechanism_I.urdf", "--grid", "x=0.05:0.31:14,y=0.147:0.5:4", "--fixed", "rz=0",
              "--metric", "kmin-trans", "--csv", table, "--plot", plot).stdout
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    bad = [r for r in rows if r["reachable"] == "0"]
    assert bad and all(r["kmin-trans"] == "" and r["reason"].startswith("unreachable") for r in bad)
    assert all(r["reason"] == "" and float(r["kmin-trans"]) > 0 for r in rows if r["reachable"] == "1")
    assert f"{len(bad)} unreachable" in out


def test_a_map_without_a_terminal_prints_no_progress(tmp_path):
    out = run("map", MODELS / "mechanism_I.urdf", "--grid", "x=0.17:0.19:3", "--metric", "kmin-trans")
    assert out.stderr == ""


def test_a_terminal_gets_a_progress_bar_with_rate_and_eta(mech_I, monkeypatch, capsys):
    class Terminal(io.StringIO):
        def isatty(self):
            return True
    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    stiffness_map(mech_I, make_grid(mech_I, "x=0.17:0.19:3,y=0.14:0.15:2", "rz=0"), route="per-pose")
    text = term.getvalue()
    assert text.startswith("\rmap:") and "/6 [" in text and "pose/s]" in text and "<" in text  # elapsed<remaining


def test_ctrl_c_writes_what_is_done_marked_partial(tmp_path):
    """SIGINT to a running map, sent once its progress bar shows a first chunk done: the CSV and the
    NPZ hold the poses done, the others say why they are not."""
    table, npz = tmp_path / "m.csv", tmp_path / "m.npz"
    N = 20000  # 1000 chunks of exact pose by pose: far more than can be done between the bar and the signal
    status, out, err = interrupt_on_progress(
        ["map", MODELS / "mechanism_I.urdf", "--grid", "x=0.12:0.24:200,y=0.10:0.20:100", "--fixed", "rz=0",
         "--metric", "kmin-trans", "--loading", "exact", "--route", "per-pose", "--chunk-size", "20",
         "--csv", table, "--out", npz], rf"\| *[1-9]\d*/{N} \[")
    assert status == 130, (out, err)
    assert "map interrupted" in err and "marked partial" in err
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    assert len(rows) == N
    done = [r for r in rows if r["reachable"] == "1"]
    assert 0 < len(done) < N
    assert all(r["reason"] == "not computed (interrupted)" for r in rows if r["reachable"] == "0")
    meta = json.loads(str(np.load(npz)["meta"]))
    assert meta["partial"] and meta["summary"]["not_computed"] == N - len(done)


@pytest.mark.parametrize("model, pose, loading", [("mechanism_I", "I-a", "thesis"), ("mechanism_IV", "IV-a", "exact")])
def test_stiffness_does_not_import_what_it_does_not_need(model, pose, loading):
    """``pm2e stiffness`` starts fast: no scipy.linalg, matplotlib, Dask, tqdm, numba or viewer libraries,
    with the elastic model's solve (``exact``, structure on) either."""
    code = ("import sys; from pm2e_pin.cli import main; "
            "main(['stiffness', sys.argv[1], '--pose', sys.argv[2], '--loading', sys.argv[3]]); "
            "heavy = ('scipy', 'matplotlib', 'dask', 'distributed', 'tqdm', 'yourdfpy', 'meshcat', 'trimesh', "
            "'numba'); "
            "print(sorted({m.split('.')[0] for m in sys.modules if m.split('.')[0] in heavy}))")
    out = subprocess.run([sys.executable, "-c", code, str(MODELS / f"{model}.urdf"), pose, loading],
                         capture_output=True, text=True, check=True, env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_a_list_of_poses_maps_row_by_row(tmp_path):
    """``--poses FILE.csv``: one CSV row a listed pose, in the file's order, with its coordinates and the
    metric the single-pose API gives there; --plot and --grid with it are refused."""
    listed = tmp_path / "path.csv"
    listed.write_text("# a pick-and-place path\nx,y\n0.15,0.12\n0.2,0.18\n0.16,0.13\n")
    table = tmp_path / "along.csv"
    out = run("map", MODELS / "mechanism_I.urdf", "--poses", listed, "--fixed", "rz=0", "--metric", "kmin-trans",
              "--csv", table).stdout
    assert "map over 3 poses of" in out and "3 reachable" in out and "at pose 1 (x=0.15,y=0.12)" in out
    rows = list(csv.reader(io.StringIO(table.read_text())))
    assert rows[0] == ["x", "y", "rz", "kmin-trans", "reachable", "reason"]
    assert [r[:3] for r in rows[1:]] == [["0.15", "0.12", "0"], ["0.2", "0.18", "0"], ["0.16", "0.13", "0"]]
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    for r in rows[1:]:
        cfg = pm2e_pin.assemble(mech, pm2e_pin.Pose({"ee": pm2e_pin.parse_pose_text(f"x={r[0]},y={r[1]},rz=0", True)}))
        K = pm2e_pin.stiffness(mech, cfg).K.values[1:, 1:]
        assert abs(float(r[3]) - np.linalg.eigvalsh(K).min()) < 1e-8 * float(r[3])  # 10 digits in the CSV
    plot = run("map", MODELS / "mechanism_I.urdf", "--poses", listed, "--metric", "kmin-trans", "--plot",
               tmp_path / "a.png", check=False)
    assert plot.returncode == 2 and "--plot: a plot shows a grid" in plot.stderr and not (tmp_path / "a.png").exists()
    both = run("map", MODELS / "mechanism_I.urdf", "--poses", listed, "--grid", "x=0.1:0.2:3", "--metric",
               "kmin-trans", check=False)
    assert both.returncode == 2 and "not allowed with argument" in both.stderr


def test_the_pose_list_is_never_an_output(tmp_path):
    """``--csv`` naming the ``--poses`` file is refused before any work, the list unchanged."""
    listed = tmp_path / "path.csv"
    text = "x,y\n0.15,0.12\n0.16,0.13\n"
    listed.write_text(text)
    out = run("map", MODELS / "mechanism_I.urdf", "--poses", listed, "--fixed", "rz=0", "--metric", "kmin-trans",
              "--csv", listed, check=False)
    assert out.returncode == 2 and "the pose list" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert listed.read_text() == text
