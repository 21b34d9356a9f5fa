"""Fly one LDC 2021 round on an arena file of your own and read the referee's score sheet.

    python examples/fly_ldc2021_round.py examples/arenas/ldc2021_rotated.yaml --seed 2

The arena file (copy one of ``examples/arenas``) says all the team is told: the known boxes with their
heights, the pads, the PTZ pole. The round (take-off pad, robot ids, the two collaborative ones, the reward
string, the robots' regions) is drawn from the seed; the referee, the only code that reads ground truth,
scores the flight by the LDC 2021 rules (``../shared/ARENAS.md``).
"""

from __future__ import annotations

import argparse
import json

from uavgnc.harness.ldc2021_run import Ldc2021RunParams, build_ldc2021_round
from uavgnc.io.arena_yaml import load_arena


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("arena", nargs="?", default="ldc2021", help="built-in arena name or YAML file")
    ap.add_argument("--seed", type=int, default=0, help="the round's seed")
    ap.add_argument("--duration", type=float, default=1800.0, help="longest simulated flight [s]")
    args = ap.parse_args()

    arena = load_arena(args.arena)
    round_run = build_ldc2021_round(arena, args.seed, Ldc2021RunParams(duration_s=args.duration))
    print(f"round {args.seed} on {arena.name}: take-off pad {round_run.round.takeoff_pad}, "
          f"collaborative robots {round_run.round.collaborative_ids}")
    _, sheet, _ = round_run.fly()
    for landing in sheet.landings:
        offset = "-" if landing.offset_xy_m is None else f"{100 * max(map(abs, landing.offset_xy_m)):.1f} cm"
        print(f"  t = {landing.t_s:6.1f} s  pad {landing.pad}: {'valid' if landing.valid else landing.reason}, "
              f"{landing.points} points, offset {offset}")
    print(json.dumps({k: v for k, v in sheet.to_dict().items() if k != "landings"}))


if __name__ == "__main__":
    main()
