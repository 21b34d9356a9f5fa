"""How the commands print their results: one strict-JSON object (``--json``) or a rich table of metrics."""

from __future__ import annotations

import json
import math
import sys

from rich.console import Console
from rich.table import Table


def finite_metrics(metrics: dict[str, object]) -> dict[str, object]:
    """NaN and infinities become None (null), so that the output is strict JSON."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in metrics.items()}


def _json_default(value: object) -> object:
    if hasattr(value, "item"):
        return value.item()  # numpy scalars
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def report(title: str, metrics: dict[str, object], as_json: bool) -> None:
    """Print ``metrics`` as one JSON object on stdout, or as a table titled ``title``."""
    if as_json:
        sys.stdout.write(json.dumps(finite_metrics(metrics), default=_json_default) + "\n")
        return
    table = Table(title=title, show_header=True)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in metrics.items():
        if isinstance(value, dict):  # provenance and other nested records: in metrics.json and --json
            continue
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    Console().print(table)
