#!/usr/bin/env python3
"""The result tables of deploy/experiments/closed-loop.sh, written from the jobs' reports
or combined from earlier tables' JSON.

  tables.py rows OUT MODE ROW...        ROW: name|seed|variant|mid,post,eval dirs|data dirs
      reads each row's eval report.json and gpm_post eval.json; writes OUT/MODE.md and
      OUT/MODE.json (closed-loop.sh calls this).
  tables.py combine OUT NAME JSON...    the records of several MODE.json files (a later
      file's record of the same run and seed replaces an earlier one's); writes
      OUT/NAME.md and OUT/NAME.json, e.g. one ablation table over seeds that ran in
      different experiment folders.

Each table has one row per run and seed and, where a run has several seeds, a second
table of their mean with each seed's figure beside it.
"""
import glob
import json
import os
import re
import sys

PCT = lambda v: "–" if v is None else f"{100 * v:.1f}"
SETTINGS = ("standard", "spatial", "illumination", "background")


def record_from_row(row):
    name, seed, variant, stages, data = row.split("|")
    _mid, post, ev = stages.split(",")
    r = json.load(open(f"{ev}/report.json"))
    ol = json.load(open(f"{post}/eval.json"))
    s = r["per_setting"]
    headline = [s[k] for k in ("spatial", "illumination", "background") if k in s]
    # TASK_SETTING_g1_SEED.h5, or TASK_SETTING_g1_SEED_tSTEP.h5 (an expert takeover).
    seeds = [re.search(r"_g1_(\d+)(_t\d+)?\.h5$", f) for d in data.split(",")
             for f in glob.glob(f"{d}/*_g1_*.h5")]
    g1 = sum(1 for m in seeds if m and int(m.group(1)) % 10 != 9)
    return {"run": name, "seed": int(seed), "variant": variant, "g1_training_episodes": g1,
            "per_setting": s, "per_task": r["per_task"],
            "macro_spatial_illumination_background": sum(headline) / len(headline) if headline else None,
            "fit": (r.get("fit") or {}).get("macro"), "episodes": r["episodes"],
            "selected_step": (r.get("selection") or {}).get("selected_step"),
            "open_loop_joint_rmse_rad": ol["policy"]["joint_rmse_rad"],
            "chunks_rejected": r.get("chunks_rejected"), "report": f"{ev}/report.md"}


def markdown(records):
    lines = ["| run | seed | gpm_mid variant | g1 episodes trained on | open-loop joint RMSE rad | standard % | spatial % "
             "| illumination % | background % | macro (spatial, illumination, background) % | fit % | episodes |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for rec in records:
        s = rec["per_setting"]
        lines.append(f"| {rec['run']} | {rec['seed']} | {rec['variant']} | {rec['g1_training_episodes']} | "
                     f"{rec['open_loop_joint_rmse_rad']:.3f} | "
                     + " | ".join(PCT(s.get(k)) for k in SETTINGS)
                     + f" | **{PCT(rec['macro_spatial_illumination_background'])}** | {PCT(rec['fit'])} "
                     f"| {rec['episodes']} |")
    runs = list(dict.fromkeys(r["run"] for r in records))
    if len(records) > len(runs):
        # Each run over its seeds: the mean, and the seeds' own figures beside it.
        mean = lambda xs: None if any(x is None for x in xs) else sum(xs) / len(xs)
        each = lambda xs: ", ".join(PCT(x) for x in xs)
        lines += ["", "| run | seeds | standard %, mean (per seed) | macro (s, i, b) %, mean (per seed) "
                  "| fit %, mean |", "| --- | --- | --- | --- | --- |"]
        for name in runs:
            rs = [r for r in records if r["run"] == name]
            std = [r["per_setting"].get("standard") for r in rs]
            mac = [r["macro_spatial_illumination_background"] for r in rs]
            lines.append(f"| {name} | {', '.join(str(r['seed']) for r in rs)} | **{PCT(mean(std))}** ({each(std)}) "
                         f"| **{PCT(mean(mac))}** ({each(mac)}) | {PCT(mean([r['fit'] for r in rs]))} |")
    return lines


def write(out, name, records):
    lines = markdown(records)
    os.makedirs(out, exist_ok=True)
    open(f"{out}/{name}.md", "w").write("\n".join(lines) + "\n")
    json.dump(records, open(f"{out}/{name}.json", "w"), indent=1)
    print("\n".join(lines))


def main(argv):
    if len(argv) >= 3 and argv[0] == "rows":
        write(argv[1], argv[2], [record_from_row(row) for row in argv[3:]])
    elif len(argv) >= 4 and argv[0] == "combine":
        by_key = {}
        for path in argv[3:]:
            for rec in json.load(open(path)):
                by_key[(rec["run"], rec["seed"])] = rec
        order = list(dict.fromkeys(k[0] for k in by_key))
        records = sorted(by_key.values(), key=lambda r: (order.index(r["run"]), r["seed"]))
        write(argv[1], argv[2], records)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
