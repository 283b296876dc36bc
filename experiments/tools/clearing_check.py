"""How often an agent clears a puck resting on its own half before its 15-s foul.

  python experiments/tools/clearing_check.py --agent balanced --trials 40
  python experiments/tools/clearing_check.py --agent runs/b/policy --opponent hold --seed 1000
  python experiments/tools/clearing_check.py --agent aggressive --serves --trials 100  # from serves

Each trial is a fresh match with the puck at rest at a uniform spot of the agent's (left) half,
corners and rims included, against --opponent (default baseline). Prints the outcomes
(cleared, own foul, conceded, scored, stuck, other) overall, inside the rules' start area and
beyond it; the last stdout line is one JSON object (with every trial). AGENT is any spec of
evaluate.py. With --serves the puck rests in the rules' start area instead and play goes on past
the centre line: the outcomes are then goals either way, fouls either way, stuck and other
(none of these within --limit steps).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from airhockey_training.clearing import clearing_trials, summarise
from airhockey_training.evaluation import argument_error
from airhockey_training.worker_pools import default_workers


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--agent", required=True, metavar="AGENT")
    parser.add_argument("--opponent", default="baseline", metavar="AGENT")
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0, help="trial i uses seed + i")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--sample", action="store_true", help="learned agents sample actions")
    parser.add_argument(
        "--serves", action="store_true", help="start-area spots, play on until a goal or foul"
    )
    parser.add_argument("--limit", type=int, default=800, help="control steps per trial at most")
    args = parser.parse_args(argv)
    counts = {"trials": args.trials, "workers": args.workers, "limit": args.limit}
    error = argument_error((args.agent, args.opponent), **counts)
    if error is not None:
        print(f"clearing_check.py: {error}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    trials = clearing_trials(
        args.agent,
        args.opponent,
        args.trials,
        args.seed,
        args.workers,
        args.sample,
        args.serves,
        args.limit,
    )
    summary = summarise(trials)
    for group in ("all", "start_area", "beyond"):
        c = summary[group]
        print(
            f"{group:10s} {c['trials']:3d} trials: cleared {c['cleared']}, own fouls "
            f"{c['own_foul']}, opponent fouls {c['opp_foul']}, conceded {c['conceded']}, "
            f"scored {c['scored']}, stuck "
            f"{c['stuck']}, other {c['other']} (mean time to clear {c['clear_s_mean']} s)"
        )
    result = {"agent": args.agent, "opponent": args.opponent, "seed": args.seed}
    result |= {"serves": args.serves, "limit_steps": args.limit}
    result |= {"sampled": args.sample, "wall_s": round(time.perf_counter() - start, 1)}
    print(json.dumps(result | summary | {"trials": trials}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
