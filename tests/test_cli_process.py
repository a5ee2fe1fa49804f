"""The command line as a real process: what the in-process tests (conftest ``cli``) cannot show.

The console script and ``python -m swarmpath`` start, exit with the documented codes
(0 feasible, 1 infeasible, 2 bad input or usage), keep the report on stdout and the one-line
error on stderr, and print no traceback and no warning. Each test starts one or two
processes (a few seconds each: the imports of NumPy, SciPy, Shapely and the kernels), so
everything else runs in-process.
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT

EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"
CORRIDOR = ROOT / "swarmpath" / "scenarios" / "corridor.yaml"


def python_m(*args):
    return subprocess.run([sys.executable, "-m", "swarmpath", *map(str, args)], capture_output=True, text=True)


def console_script() -> str:
    """The ``swarmpath`` entry point installed beside this interpreter (pip install -e .)."""
    found = Path(sys.executable).with_name("swarmpath")
    if not found.exists():
        found = shutil.which("swarmpath")
        if found is None:
            pytest.skip("the swarmpath console script is not installed")
    return str(found)


def test_python_m_verify_prints_the_json_report_on_stdout_only():
    out = python_m("verify", CORRIDOR, EXAMPLE, "--json")
    assert out.returncode == 0 and out.stderr == "", out.stderr
    report = json.loads(out.stdout)
    assert report["feasible"] is True and report["violations"] == []


def test_console_script_exit_codes(tmp_path):
    exe = console_script()
    plan = json.loads(EXAMPLE.read_text())
    W = np.array(plan["waypoints"])
    W[2, 1] = W[2, 0] + [0.1, 0.0]  # MAV 1 onto MAV 0
    plan["waypoints"] = W.tolist()
    (tmp_path / "bad.json").write_text(json.dumps(plan))
    infeasible = subprocess.run([exe, "verify", "corridor", str(tmp_path / "bad.json")], capture_output=True, text=True)
    assert infeasible.returncode == 1 and "INFEASIBLE" in infeasible.stdout and infeasible.stderr == ""
    version = subprocess.run([exe, "--version"], capture_output=True, text=True)
    assert version.returncode == 0 and version.stdout.startswith("swarmpath ")


def test_bad_input_is_one_line_on_stderr_exit_2_no_traceback(tmp_path):
    (tmp_path / "broken.yaml").write_text("world: [")
    out = python_m("verify", tmp_path / "broken.yaml", EXAMPLE)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
    assert out.stderr.startswith(f"swarmpath: error: {tmp_path / 'broken.yaml'}: ") and "not valid YAML" in out.stderr


def test_usage_error_exit_2():
    out = python_m("verify")
    assert out.returncode == 2 and out.stdout == "" and out.stderr.startswith("usage: swarmpath verify")
