#!/usr/bin/env python3
"""The probe tables over job seeds: mean ± standard deviation of each cell, each seed's
figure in a folded detail (docs/results.md, "WLAM probes").

    tests/bench/wlam/probe_seeds.py NAME=OUT[,OUT...] [NAME=OUT,...]...

Each OUT is a `tests/bench/wlam/run.sh pipeline` folder (its 2-probe/probe.json); the
OUTs of one NAME are that variant's seeds. Prints, as markdown:
  1. the LARYBench-style table at the matched width (table_matched): human and robot
     composite top-1, their mean, control MSE;
  2. the cross-embodiment table (table_transfer): H->H, R->R, H->R, R->H and the means;
one row per variant and feature (the trained WLAM's z_bar and g, and the baselines of
the first variant), then a folded list of every seed's figures. The standard library
only.
"""
import json
import math
import os
import sys

FEATURES = ["chance", "pixel difference", "random-init WLAM z_bar", "WLAM g", "WLAM z_bar"]
BASELINES = FEATURES[:3]


def feature_key(name):
    """The row's feature without its width suffix, e.g. 'WLAM g (64 -> 32 PCA)' -> 'WLAM g'."""
    name = name.split(" (")[0]
    return "chance" if name.startswith("chance") else name


def load(out):
    path = os.path.join(out, "2-probe", "probe.json")
    with open(path) as f:
        return json.load(f)


def mean_sd(xs):
    xs = [x for x in xs if x is not None]
    if not xs:
        return None, None
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return m, sd


def cell(xs, scale, digits):
    m, sd = mean_sd(xs)
    if m is None:
        return "n/a"
    return f"{m * scale:.{digits}f} ± {sd * scale:.{digits}f}"


def rows_of(probe, table):
    return {feature_key(r["feature"]): r for r in probe[table]}


def table(variants, table_name, columns, header):
    lines = [header, "| " + " | ".join(["---"] * (2 + len(columns))) + " |"]
    details = []
    first = True
    for name, outs in variants:
        probes = [(out, load(out)) for out in outs]
        for feature in FEATURES:
            if feature in BASELINES and not first:
                continue  # the baselines do not depend on the WLAM: shown once
            per_seed = [rows_of(p, table_name).get(feature) for _, p in probes]
            if any(r is None for r in per_seed):
                continue
            cells = [cell([r.get(k) for r in per_seed], scale, digits) for k, scale, digits in columns]
            label = name if feature not in BASELINES else "(baseline)"
            lines.append(f"| {label} | {feature} | " + " | ".join(cells) + " |")
            if feature == "WLAM z_bar":
                for (out, _), r in zip(probes, per_seed):
                    figs = ", ".join(
                        "n/a" if r.get(k) is None else f"{r[k] * scale:.{digits}f}" for k, scale, digits in columns)
                    details.append(f"- {name}, {out}: {figs}")
        first = False
    return lines, details


def main(argv):
    if not argv or any("=" not in a for a in argv):
        sys.exit(__doc__)
    variants = [(a.split("=", 1)[0], a.split("=", 1)[1].split(",")) for a in argv]
    seeds = ", ".join(f"{n} {len(o)}" for n, o in variants)
    lary, lary_d = table(
        variants, "table_matched",
        [("human_top1", 100, 2), ("robot_top1", 100, 2), ("avg_top1", 100, 2), ("control_mse", 1, 3)],
        "| variant | feature | human top-1 % | robot top-1 % | avg % | control MSE |")
    print(f"Mean ± standard deviation over seeds ({seeds}); every feature at the matched width.\n")
    print("\n".join(lary))
    print("\n<details><summary>z_bar per seed (human, robot, avg, control MSE)</summary>\n")
    print("\n".join(lary_d))
    print("\n</details>\n")
    # The cross-embodiment table exists in probes written since it was added.
    with_transfer = [(n, o) for n, o in variants if all("table_transfer" in load(x) for x in o)]
    if with_transfer:
        cross, cross_d = table(
            with_transfer, "table_transfer",
            [("human_to_human_top1", 100, 2), ("robot_to_robot_top1", 100, 2), ("within_avg_top1", 100, 2),
             ("human_to_robot_top1", 100, 2), ("robot_to_human_top1", 100, 2), ("cross_avg_top1", 100, 2)],
            "| variant | feature | H->H % | R->R % | within avg % | H->R % | R->H % | cross avg % |")
        print("\n".join(cross))
        print("\n<details><summary>z_bar per seed (H->H, R->R, within, H->R, R->H, cross)</summary>\n")
        print("\n".join(cross_d))
        print("\n</details>")
    skipped = [n for n, o in variants if (n, o) not in with_transfer]
    if skipped:
        print("\n(no cross-embodiment rows for " + ", ".join(skipped) +
              ": a probe.json without table_transfer, from before it existed)")


if __name__ == "__main__":
    main(sys.argv[1:])
