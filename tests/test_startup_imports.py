"""``synchron path`` imports what the leg uses (issue 27's start-up): on a held-out style leg (a steady
vortex field, static obstacles, local metres, no coast) none of the optimisers' or plotting libraries,
neither scipy's interpolation (the B-spline basis is models.spline's) nor its image processing (the
coast's distance transforms), and no survey-area reader load.
What makes a short command slow to start is what it imports; the test checks that outcome in a fresh
process, not a time."""
import json
import os
import subprocess
import sys
from pathlib import Path

from comparisons.perf import held_out_legs, leg_scenario

REPO = Path(__file__).resolve().parents[1]

_PATH_COMMAND = r'''
import contextlib, io, json, sys
from synchron.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = main(["path", sys.argv[1], "--json"])
print(json.dumps({"code": code, "status": json.loads(out.getvalue())["status"], "modules": sorted(sys.modules)}))
'''


def test_synchron_path_on_a_vortex_leg_imports_no_library_it_does_not_use(tmp_path):
    leg = tmp_path / "leg.toml"
    leg.write_text(leg_scenario(held_out_legs((7001,))[0]))
    env = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_COMPILE_NOTICE="0")
    r = subprocess.run([sys.executable, "-c", _PATH_COMMAND, str(leg)], cwd=REPO, env=env, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["code"] == 0 and out["status"] == "valid"
    modules = set(out["modules"])
    # (pyproj stays: the answer gives each sample's latitude and longitude; scipy.linalg too: numba imports it
    # at its first kernel load, to find BLAS)
    unused = {"casadi", "ompl", "cvxpy", "matplotlib", "xarray", "netCDF4", "dask", "sklearn", "scipy.ndimage",
              "scipy.interpolate", "scipy.optimize", "models.survey_areas", "mission.risk"}
    assert not unused & modules, sorted(unused & modules)
