"""Full LDC 2021 rounds (issue 12's acceptance): the contest score of four rounds per arena, fast perception.

For each arena (the built-in ``ldc2021`` and, by default, the two arena files of ``examples/arenas`` that
uavgnc does not ship), rounds with seeds S … S+N−1 are flown to the end (30 min of simulated time at most) and
scored by the referee. The acceptance of issue 12, checked and printed per arena:

* no crash, every attempted landing valid;
* total score ≥ 95 % of the total max achievable (the sum of the ten rewards of each round);
* the intruder's picture readable within 10 minutes in every round.

Rounds run in parallel processes (``--jobs``; one round per process, each single-threaded).

Usage: ``python benchmarks/ldc2021_rounds.py [--arena ldc2021 --arena FILE ...] [--rounds 4] [--seed 0]
[--jobs 2] [--json]``. Exit status 1 when an acceptance check fails.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from uavgnc.harness.ldc2021_referee import contest_score
from uavgnc.harness.ldc2021_run import Ldc2021RunParams, build_ldc2021_round
from uavgnc.io.arena_yaml import load_arena

EXAMPLE_ARENAS = sorted(str(p) for p in (Path(__file__).resolve().parent.parent / "examples" / "arenas").glob("*.yaml"))
PICTURE_LIMIT_S = 600.0
SCORE_FRACTION = 0.95


def fly_one(arena: str, seed: int) -> dict:
    """One full round; its referee figures (and the wall time)."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    t0 = time.perf_counter()
    _, sheet, _ = build_ldc2021_round(load_arena(arena), seed, Ldc2021RunParams()).fly()
    out = {k: v for k, v in sheet.to_dict().items() if k != "landings"}  # the score sheet's figures
    out["landing_offsets_m"] = [None if rec.offset_xy_m is None else round(math.hypot(*rec.offset_xy_m), 4)
                                for rec in sheet.landings]
    return {"arena": arena, "seed": seed, "wall_s": time.perf_counter() - t0, **out}


def acceptance(rounds: list[dict]) -> dict[str, bool]:
    """Issue 12's checks over one arena's rounds."""
    total = sum(r["score"] for r in rounds)
    best = sum(r["max_achievable"] for r in rounds)
    return {
        "no_crash": not any(r["crashed"] for r in rounds),
        "every_landing_valid": all(r["landings_valid"] == r["landings_attempted"] for r in rounds),
        "score_at_least_95_percent": total >= SCORE_FRACTION * best,
        "picture_within_10_min": all(r["picture_readable"] and r["picture_time_s"] is not None
                                     and r["picture_time_s"] <= PICTURE_LIMIT_S for r in rounds),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arena", action="append", help="arena name or file (repeatable) [ldc2021 + examples]")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    arenas = args.arena or ["ldc2021", *EXAMPLE_ARENAS]
    tasks = [(a, s) for a in arenas for s in range(args.seed, args.seed + args.rounds)]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(fly_one, a, s) for a, s in tasks]
        results = []
        for f in futures:
            r = f.result()
            results.append(r)  # progress on stderr, also with --json
            print(f"  {Path(r['arena']).stem} seed {r['seed']}: {r['score']}/{r['max_achievable']}, "
                  f"landings {r['landings_valid']}/{r['landings_attempted']}, picture "
                  f"{r['picture_time_s']} s, crashed {r['crashed']}, {r['duration_s']:.0f} s simulated "
                  f"in {r['wall_s']:.0f} s", file=sys.stderr, flush=True)
    summary = []
    for a in arenas:
        rounds = [r for r in results if r["arena"] == a]
        checks = acceptance(rounds)
        summary.append({"arena": a, "total_score": sum(r["score"] for r in rounds),
                        "total_max_achievable": sum(r["max_achievable"] for r in rounds),
                        "contest_score_best3": contest_score([r["score"] for r in rounds]),
                        "checks": checks, "rounds": rounds})
    if args.json:
        print(json.dumps(summary, indent=1, default=str))
    else:
        head = (f"{'arena':<20} {'seed':>4} {'score':>9} {'landings':>8} {'picture s':>9} {'read ok':>7} "
                f"{'battery':>7} {'loc cm':>6} {'sim s':>6} {'RTF':>5}")
        print(head)
        for s in summary:
            for r in s["rounds"]:
                pic = "-" if r["picture_time_s"] is None else f"{r['picture_time_s']:.0f}"
                print(f"{Path(s['arena']).stem:<20} {r['seed']:>4} {r['score']:>4}/{r['max_achievable']:<4} "
                      f"{r['landings_valid']:>3}/{r['landings_attempted']:<4} {pic:>9} "
                      f"{r['reward_read'] == r['reward_true']!s:>7} {100 * r['battery_used']:>6.0f}% "
                      f"{100 * (r['loc_rmse_horizontal_m'] or float('nan')):>6.1f} {r['duration_s']:>6.0f} "
                      f"{r['real_time_factor']:>5.1f}")
            pct = 100 * s["total_score"] / max(s["total_max_achievable"], 1)
            print(f"{Path(s['arena']).stem:<20} total {s['total_score']}/{s['total_max_achievable']} ({pct:.1f} %), "
                  f"contest (best 3) {s['contest_score_best3']}; "
                  + ", ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in s["checks"].items()))
    return 0 if all(all(s["checks"].values()) for s in summary) else 1


if __name__ == "__main__":
    sys.exit(main())
