"""The examples of examples/python run as they are and print what they promise."""

import re
import subprocess
import sys

import pytest

from conftest import EXAMPLES


def run(name, *args, cwd=None):
    done = subprocess.run([sys.executable, EXAMPLES / name, *args], capture_output=True, text=True, cwd=cwd)
    assert done.returncode == 0, done.stderr
    return done.stdout


def numbers(text, pattern):
    return [float(v) for v in re.search(pattern, text).groups()]


def test_learn_and_avoid(tmp_path):
    out = run("learn_and_avoid.py", cwd=tmp_path)
    (before,) = numbers(out, r"unmodulated path: ([-+.\d]+) m")
    after, miss = numbers(out, r"avoiding path: +([-+.\d]+) m, ([.\d]+) mm from the goal")
    assert before < 0 < after and miss < 20


def test_perceive_and_plan(tmp_path):
    out = run("perceive_and_plan.py", cwd=tmp_path)
    assert "Perception(5 obstacle(s), table=True" in out
    assert "0 collision(s), arrived: True" in out


def test_online_loop(tmp_path):
    out = run("online_loop.py", cwd=tmp_path)
    clearance, miss = numbers(out, r"clearance ([.\d]+) m, ([.\d]+) mm from the goal")
    assert clearance > 0.1 and miss < 50


def test_figure_3d(tmp_path):
    png = tmp_path / "plan.png"
    run("figure_3d.py", str(png), cwd=tmp_path)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(tmp_path.iterdir()) == [png]  # no temporary file left


def test_rerun_recording(tmp_path):
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader

    rrd = tmp_path / "plan.rrd"
    out = run("rerun_recording.py", str(rrd), cwd=tmp_path)
    assert "0 collision(s)" in out
    entities = set(RrdReader(rrd).store().schema().entity_paths())
    assert {"/world/paths/modulated", "/world/perception/cloud", "/world/perception/table"} <= entities
