#!/usr/bin/env python3
"""Per kind, the loop's held-out figures of loop_held_out.sh's case lines
(kind case rms_without rms_with sigma bound effects floor) and the
acceptance: the plan with the effect terms within 1.5 x the floor plus its
tables' bound, and at least 80 % below the plan without them wherever the
effect is at least 5 x the floor (below that the floor itself is more than
a fifth of the error without the terms, so no plan can shrink it by 80 %).
The effect is sqrt(rms_without^2 - floor^2): what the plan without the
terms leaves beyond the floor. Exit 1 if any case fails."""
import math
import statistics
import sys

by_kind = {}
for line in open(sys.argv[1]) if len(sys.argv) > 1 else sys.stdin:
    f = line.split()
    if len(f) != 8 or line.startswith("#"):
        continue
    kind, case = f[0], f[1]
    r0, r1, bound, floor = float(f[2]), float(f[3]), float(f[5]), float(f[7])
    effect = math.sqrt(max(r0 * r0 - floor * floor, 0.0))
    shrink = 1.0 - r1 / r0
    within = r1 <= 1.5 * floor + bound
    large = effect >= 5.0 * floor
    ok = within and (shrink >= 0.8 or not large)
    by_kind.setdefault(kind, []).append((case, shrink, r1 / floor, effect / floor, within, large, ok))

failed = 0
print("# kind: cases passing; median shrink; residual/floor median (max); effect >= 5 x floor: cases (of them >= 80 %)")
for kind, cases in by_kind.items():
    n_ok = sum(c[6] for c in cases)
    failed += len(cases) - n_ok
    large = [c for c in cases if c[5]]
    print(
        "# %s: %d/%d; %.0f %%; %.2f (%.2f); %d (%d)"
        % (
            kind,
            n_ok,
            len(cases),
            100 * statistics.median(c[1] for c in cases),
            statistics.median(c[2] for c in cases),
            max(c[2] for c in cases),
            len(large),
            sum(c[1] >= 0.8 for c in large),
        )
    )
    for c in cases:
        if not c[6]:
            print(
                "#   %s fails: shrink %.1f %%, residual %.2f x floor, effect %.2f x floor"
                % (c[0], 100 * c[1], c[2], c[3])
            )
sys.exit(1 if failed else 0)
