"""Runs that stop early keep their results; a run says how it was made; help shows units (issue 14)."""

import hashlib
import json
import signal
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

import pytest
from _bad_input import invoke
from mcap.reader import make_reader

from uavgnc.cli.errors import EXIT_CRASHED
from uavgnc.cli.run_session import RunSession, exit_code


def _wait_for_log(out: Path, proc: subprocess.Popen, min_bytes: int = 200_000, timeout_s: float = 120.0) -> Path:
    """The run folder's log.mcap once it holds ``min_bytes`` (the loop is flying by then)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        logs = list(out.glob("*/log.mcap"))
        if logs and logs[0].stat().st_size >= min_bytes:
            return logs[0]
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    raise AssertionError("the run never started logging")


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_finishes_the_step_and_keeps_a_complete_run_folder(tmp_path, signum):
    out = tmp_path / "runs"
    proc = subprocess.Popen([sys.executable, "-m", "uavgnc.cli.main", "sim", "hover", "--duration", "600",
                             "--out", str(out), "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = _wait_for_log(out, proc)
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, stderr
    assert f"stopped by {signal.Signals(signum).name}" in stderr and "Traceback" not in stderr
    metrics = json.loads((log.parent / "metrics.json").read_text())
    assert metrics["stopped_early"] is True and metrics["stop_signal"] == signal.Signals(signum).name
    assert 0 < metrics["duration_s"] < 600 and json.loads(stdout)["stopped_early"] is True
    assert metrics["provenance"]["command"] == f"uavgnc sim hover --duration 600 --out {out} --json"
    with log.open("rb") as f:  # a complete file: the summary and footer are there
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    n_imu = sum(n for cid, n in summary.statistics.channel_message_counts.items()
                if summary.channels[cid].topic == "/fmu/out/actuator_motors")
    assert n_imu > 100 * metrics["duration_s"]  # the motors at ≥ 100 Hz up to the stop


def test_metrics_record_the_command_the_version_the_seed_and_the_files(app, tmp_path):
    arena = tmp_path / "arena.yaml"
    arena.write_text("base: ldc\nname: mine\n")
    res = invoke(app, ["sim", "hover", "--duration", "1", "--seed", "7", "--arena", str(arena), "--out", "runs",
                       "--json"], tmp_path)
    assert res.exit_code == 0, res.stderr
    run_dir = tmp_path / json.loads(res.stdout)["run_dir"]
    prov = json.loads((run_dir / "metrics.json").read_text())["provenance"]
    assert prov["seed"] == 7 and prov["uavgnc_version"] == version("uavgnc")
    assert prov["inputs"]["arena"]["sha256"] == hashlib.sha256(arena.read_bytes()).hexdigest()
    assert prov["inputs"]["vehicle"]["given"] == "rog2" and len(prov["inputs"]["vehicle"]["sha256"]) == 64


def test_a_setup_failure_leaves_no_run_folder_and_a_flight_failure_keeps_its_log(tmp_path):
    session = RunSession(tmp_path, "setup", seed=0)
    with pytest.raises(ValueError), session.flying():
        raise ValueError("the world cannot be built")
    assert list(tmp_path.iterdir()) == []
    session = RunSession(tmp_path, "flight", seed=0)
    with pytest.raises(RuntimeError), session.flying() as run_dir:
        session.stop_with(lambda: None)
        raise RuntimeError("a bug mid-flight")
    assert (run_dir.path / "log.mcap").is_file()


def test_exit_codes_say_crash_and_signal(tmp_path):
    ok, crashed, stopped = (RunSession(tmp_path, n, seed=0) for n in ("a", "b", "c"))
    crashed.crashed = True
    stopped.stop_signal = signal.SIGTERM
    assert exit_code([ok]) == 0
    assert exit_code([ok, crashed]) == EXIT_CRASHED == 3
    assert exit_code([crashed, stopped]) == 143


def test_help_shows_every_unit_and_the_version(app, tmp_path):
    sim_help = invoke(app, ["sim", "--help"], tmp_path).stdout
    for unit in ("[s]", "[m]", "[deg]", "[rad/s]", "[m, rad]"):
        assert unit in sim_help, unit
    assert "[default: rog2" in sim_help
    assert "[s]" in invoke(app, ["mission", "ldc2021", "--help"], tmp_path).stdout
    assert invoke(app, ["--version"], tmp_path).stdout.strip() == f"uavgnc {version('uavgnc')}"


def test_options_given_with_a_scenario_override_it(app, tmp_path):
    """``--scenario`` gives the defaults; an option on the command line wins (it was silently dropped)."""
    res = invoke(app, ["sim", "localization", "--scenario", "ldc-localization", "--duration", "3", "--out", "runs",
                       "--json"], tmp_path)
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["duration_s"] == 3.0


def test_an_arena_file_flies_the_localization_of_its_edition(app, tmp_path):
    (tmp_path / "hall.yaml").write_text("base: ldc2020\nname: hall\n")
    res = invoke(app, ["sim", "localization", "--arena", "hall.yaml", "--duration", "2", "--out", "runs", "--json"],
                 tmp_path)
    assert res.exit_code == 0, res.stderr
    m = json.loads(res.stdout)
    assert (m["arena"], m["localization"], m["vehicle"]) == ("hall", "ekf_slam", "rog1")  # §4.2.2 on ROG-1


def test_a_vo_model_file_flies_and_is_recorded(app, tmp_path):
    """``--vo-model`` (issue 15): the run flies the file's model (the sensor and the filters) and its provenance
    names the file with its hash."""
    from uavgnc.core.vo_model import AxisErrorModel, VoErrorModel
    from uavgnc.io.vo_model_yaml import write_vo_model

    axis = AxisErrorModel(k_m_per_sqrt_s=3 * AxisErrorModel().k_m_per_sqrt_s)
    path = write_vo_model(VoErrorModel(axis, axis, axis, source="test: drift x3"), tmp_path / "vo_model.yaml")
    res = invoke(app, ["sim", "localization", "--vo-model", "vo_model.yaml", "--duration", "3", "--out", "runs",
                       "--json"], tmp_path)
    assert res.exit_code == 0, res.stderr
    m = json.loads(res.stdout)
    assert m["provenance"]["inputs"]["vo_model"]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert m["duration_s"] == 3.0 and "loc_nees_mean" in m
