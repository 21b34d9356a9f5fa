"""``--vo-model FILE``: the VO error model (``vo_model.yaml`` from ``uavgnc vo-model --out``) a run flies with,
for the simulated ZED and the companion filters alike (issue 15)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

from uavgnc.cli.errors import InputError

if TYPE_CHECKING:
    from uavgnc.core.vo_model import VoErrorModel
    from uavgnc.harness.scenario_run import Scenario


def load_vo_model_option(path: Path | None, sensors: bool = True) -> VoErrorModel | None:
    """The model of ``--vo-model`` (None when not given); ``InputError`` naming the file and the key, or when the
    run simulates no sensors (``sensors`` False: nothing would use the model)."""
    if path is None:
        return None
    if not sensors:
        raise InputError("--vo-model needs the simulated sensors: add --sensors or --estimator ekf2")
    from uavgnc.io.vo_model_yaml import VoModelFileError, load_vo_model

    try:
        return load_vo_model(path)
    except VoModelFileError as exc:
        raise InputError(f"--vo-model {exc}") from None


def with_vo_model(s: Scenario, model: VoErrorModel | None) -> Scenario:
    """``s`` flying ``model`` (unchanged when None)."""
    if model is None:
        return s
    return dataclasses.replace(s, sensors=dataclasses.replace(s.sensors, vo_model=model))


def vo_model_input(path: Path | None) -> dict[str, tuple[str, str]]:
    """The provenance entry of ``--vo-model`` (``RunSession`` inputs)."""
    return {} if path is None else {"vo_model": ("vo_models", str(path))}
