"""End-to-end: the kernels compiled for a user's potential are cached on disk.

Every distinct expression paid about 42 s of numba compilation in every process.  Now the
first ``apfcheck simulate`` compiles and stores the kernels in ``APFCHECK_CACHE_DIR``, and a
second process loads them: numba's own counters say it compiled nothing.
"""

import json
import os
import subprocess
import sys

import pytest

from apfcheck.scenario import load_scenario
from apfcheck.sim.codegen import force_source_for

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

SCENARIO = """name = "own-expression"
[potential]
repulsive = "expression"
expression = "k_rep * exp(-rho / rho0) / (1 + d_goal)"
[[fires]]
center = [0.5, 0.5]
[robots]
count = 3
battery = [90.0, 80.0, 70.0]
"""

# A second process: the same command, then numba's cache counters of the kernels it used.
SECOND = """
import json, sys
from apfcheck.cli import run
from apfcheck.scenario import load_scenario
from apfcheck.sim.codegen import kernels_for
from apfcheck.sim.kernel_cache import kernel_cache_info

code = run(["simulate", "--scenario", sys.argv[1], "--steps", "20", "--json", sys.argv[2]])
info = kernel_cache_info(kernels_for([load_scenario(sys.argv[1])]))
print(json.dumps({"code": code, "folder": info.folder, "loaded": info.loaded,
                  "compiled": info.compiled}))
"""


@pytest.mark.slow
def test_second_process_loads_the_compiled_kernels_instead_of_compiling(tmp_path):
    scenario = tmp_path / "own.toml"
    scenario.write_text(SCENARIO)
    cache = tmp_path / "cache"
    env = {**os.environ, "APFCHECK_CACHE_DIR": str(cache), "APFCHECK_PROGRESS": "0"}
    first = subprocess.run([sys.executable, "-m", "apfcheck.cli", "simulate", "--scenario",
                            str(scenario), "--steps", "20", "--json", str(tmp_path / "1.json")],
                           capture_output=True, text=True, timeout=HANG_S, env=env)
    assert first.returncode == 0, first.stderr
    (folder,) = (cache / "kernels").iterdir()
    # The folder holds exactly the force it is named after, and numba's compiled functions.
    source = force_source_for(load_scenario(str(scenario)))
    assert (folder / "force.py").read_text(encoding="utf-8") == source
    assert any(p.suffix == ".nbi" for p in (folder / "__pycache__").iterdir())

    second = subprocess.run([sys.executable, "-c", SECOND, str(scenario),
                             str(tmp_path / "2.json")],
                            capture_output=True, text=True, timeout=HANG_S, env=env)
    assert second.returncode == 0, second.stderr
    info = json.loads(second.stdout.strip().splitlines()[-1])
    assert info["code"] == 0 and info["folder"] == str(folder)
    assert info["compiled"] == 0 and info["loaded"] >= 1
    # The cache saves time only: both runs wrote the same summary.
    assert (tmp_path / "1.json").read_text() == (tmp_path / "2.json").read_text()

