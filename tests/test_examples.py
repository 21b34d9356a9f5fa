"""Every script in ``examples/`` runs (shortened) and prints what it promises."""

import json
import os
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(script: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True,
                          timeout=600, env=env)


def test_fly_ldc2021_round_on_an_example_arena_prints_the_score_sheet():
    proc = run("fly_ldc2021_round.py", str(EXAMPLES / "arenas" / "ldc2021_warehouse.yaml"), "--seed", "1",
               "--duration", "12")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("round 1 on ldc2021-warehouse: take-off pad ")
    sheet = json.loads(lines[-1])
    assert sheet["crashed"] is False and sheet["max_achievable"] == sum(int(d) for d in sheet["reward_true"])
    assert 11.0 <= sheet["duration_s"] <= 12.5


def test_run_scenario_on_an_edited_copy_of_the_built_in_contest(tmp_path):
    shown = subprocess.run([sys.executable, "-m", "uavgnc.cli.main", "scenario", "show", "ldc2021"],
                           capture_output=True, text=True, timeout=300)
    assert shown.returncode == 0, shown.stderr
    copy = tmp_path / "my_contest.yaml"
    copy.write_text(shown.stdout.replace("base: 0", "base: 3"))  # the user's edit: another round
    proc = run("run_scenario.py", str(copy), "--rounds", "1", "--duration", "10")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("round seed 3: ")
    summary = json.loads(lines[-1])
    assert summary["rounds"] == 1 and isinstance(summary["contest_score"], int)
