"""What the angle of repose (repose_angle) adds to a CPU step, against the same rules without it,
timed in turns in one process (issue #29's bound: at most 15 % of a dense 512² step).

    .venv/bin/python benchmarks/repose_cost.py [--side 512] [--angle 30] [--repeats 7]

Prints one JSON object: per workload the median milliseconds a step with and without the rule and
the extra share (repose / plain − 1). "dense": every grain moving; "collapsing block": a block of
sand slumping into a heap, where most grains are blocked on a slope and the rule looks sideways.
"""

from __future__ import annotations

import argparse
import json

from pixelsand_ros.tools.bench import repose_cost


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=512)
    parser.add_argument("--angle", type=float, default=30.0)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--backend", default="cpu")
    args = parser.parse_args()
    print(json.dumps(repose_cost(args.side, repeats=args.repeats, angle=args.angle, backend=args.backend), indent=2))


if __name__ == "__main__":
    main()
