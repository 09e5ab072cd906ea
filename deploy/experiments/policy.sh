#!/usr/bin/env bash
# The main closed-loop experiment: a WLA3 policy trained from an empty folder and
# evaluated on scene seeds it never trained on (docs/results.md "A working policy",
# docs/results/closed-loop.json). Every number is computed by the jobs it submits to a
# local cluster (coordinator + 2 workers) kept in OUT.
#
#   deploy/experiments/policy.sh OUT
#
# One job records the demonstrations (g1: DEMOS per task, seeds 0..DEMOS-1, and PARTIAL
# partial ones per task, the demonstration's reach and grasp (the record stage's
# partial_steps) on seeds DEMOS..; human
# and UMI: OTHER per task, for WLAM and the latent branch), then runs WLAM -> annotate ->
# LAC-WM -> GPM mid-training -> GPM post-training -> closed-loop eval on every setting
# (EVAL_EPISODES per task x setting, seeds from 1000: never trained on, never used for
# selection) with FIT_EPISODES per task on the training seeds beside them. The eval
# first selects the checkpoint it evaluates among gpm_post's checkpoints at 1/4, 1/2 and
# 3/4 of its steps and the final one, by SELECT_EPISODES standard-setting episodes per
# task on validation seeds 500.. (never recorded for training, never evaluated on).
# Then the learning curves, each point its own job on the same artifacts:
#   success against training steps: the gpm_post checkpoints at 1/4 and 1/2 of its steps
#     and the final one, evaluated on the standard setting (no selection);
#   success against demonstrations per task: gpm_mid + gpm_post + eval on the first 1/4
#     and 1/2 of the whole g1 demonstrations (the partial ones all kept; same schedule),
#     and the main run.
# Writes OUT/report.md, OUT/closed-loop.json (copied to docs/results/closed-loop.json by
# hand when it is the figure of record) and OUT/wall.txt.
#
# Knobs (environment), defaults the recipe docs/gpm.md chose: DEMOS (40), PARTIAL (80),
# OTHER (3),
# VARIANT (baseline: at this budget the WLA3 additions cost success, docs/results.md),
# MODEL (small: gpm_mid's model widths, which gpm_post inherits; tiny, half the width
# and about half the depth, succeeded less than half as often, docs/results.md "Model
# size"),
# KEYPOINTS (16: the gpm_mid keypoint stem; 0 for patch tokens only), MID_STEPS (6000),
# POST_STEPS (6000: the plateau of docs/results.md "Longer post-training"; both set in
# policy-stages.sh), MID_FAMILIES (the gpm_mid family_weights; g1=1 for every variant:
# the recording has OTHER human demos per task beside DEMOS g1 ones, and an equal weight
# gave those few episodes half of every batch), EVAL_EPISODES (10),
# FIT_EPISODES (5), HEAD_CROP ("": the whole frame; e.g. "0.1,0.3,0.9,0.75", the
# head_crop of lacwm and gpm_mid, docs/gpm.md), SELECT_EPISODES (3; 0: evaluate the final
# checkpoint), LOCATE (1: gpm_mid's locate_object, an auxiliary head that regresses the
# object's position from the head keypoint token, docs/gpm.md; 0: none), CURVE_EPISODES
# (10, standard setting), LOCKSTEP (1: every eval applies each chunk one control step
# after its request, a 30 Hz robot whose policy answers within a period, so results
# repeat whatever the load; 0: real time, unpaced), SEED (1), CURVES (1; 0 skips the
# curves). Binaries: WLA3_BIN_DIR (default build/bin). The job resumes where it
# stopped when the script is run again on the same OUT (stages checkpoint; the cluster
# keeps its database there).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=$(realpath -m "${1:?"usage: policy.sh OUT"}")
bin=${WLA3_BIN_DIR:-$repo/build/bin}
for b in wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim; do
  [[ -x "$bin/$b" ]] || { echo "policy.sh: $bin/$b is missing: cmake --build --preset dev" >&2; exit 1; }
done
demos=${DEMOS:-40}
partial=${PARTIAL:-80}
other=${OTHER:-3}
variant=${VARIANT:-baseline}
keypoints=${KEYPOINTS:-16}
eval_episodes=${EVAL_EPISODES:-10}
fit_episodes=${FIT_EPISODES:-5}
select_episodes=${SELECT_EPISODES:-3}
lockstep=true
[[ ${LOCKSTEP:-1} == 0 ]] && lockstep=false
curve_episodes=${CURVE_EPISODES:-10}
seed=${SEED:-1}
head_crop=${HEAD_CROP:-}
locate=false
[[ ${LOCATE:-1} == 1 && $keypoints != 0 ]] && locate=true
# UMI's wrist camera shares the G1's hand_left patch embedding; with UMI in mid-training
# the G1 policy succeeded half as often (docs/gpm.md "Training recipe").
mid_families=${MID_FAMILIES:-g1=1}
export WLA3_BIN_DIR=$bin OMP_WAIT_POLICY=passive
mkdir -p "$out/specs" "$out/data"
# Wall time counts from the first run on this OUT (an empty folder), reruns included.
[[ -f $out/started_s ]] || date +%s >"$out/started_s"
started=$(cat "$out/started_s")
# shellcheck source=deploy/experiments/cluster-env.sh
source "$repo/deploy/experiments/cluster-env.sh"

# shellcheck source=deploy/experiments/policy-stages.sh
source "$repo/deploy/experiments/policy-stages.sh"

# 1. Data and the shared stages, and the main run.
annotations=../2-annotate
lacwm=../3-lacwm/lacwm.ckpt
{
  cat <<SPEC
version: 1
name: policy-main
preset: tiny
seed: $seed
pipeline:
SPEC
  shared_stages
  policy_stages ../0-record all "$eval_episodes" "$fit_episodes" 4
} >"$out/specs/main.yaml"
main=$(run_job main)
# A rerun that follows a finished job keeps the first figure.
grep -q '^main_done_s ' "$out/wall.txt" 2>/dev/null ||
  echo "main_done_s $(($(date +%s) - started))" >>"$out/wall.txt"
main_wall=$(sed -n 's/^main_done_s //p' "$out/wall.txt" | head -1)
# Like the total, the curves' wall time counts from the first run that reached them.
[[ -f $out/curves_started_s ]] || date +%s >"$out/curves_started_s"
curves_started=$(cat "$out/curves_started_s")

curve_rows=()
if [[ ${CURVES:-1} != 0 ]]; then
  # 2. Success against training steps: gpm_post's checkpoints at 1/4 and 1/2 of its steps
  #    and the final one, standard setting, no selection.
  for frac in 4 2 1; do
    step=$((post_steps / frac))
    ckpt=$main/5-gpm_post/checkpoints/step-$step/gpm_post.ckpt
    ((frac == 1)) && ckpt=$main/5-gpm_post/gpm_post.ckpt
    [[ -f $ckpt ]] || { echo "policy.sh: no checkpoint at step $step ($ckpt)" >&2; continue; }
    cat >"$out/specs/steps-$step.yaml" <<SPEC
version: 1
name: policy-steps-$step
preset: tiny
seed: $seed
pipeline:
  - stage: eval
    world_size: {min: 1, max: 2}
    options: {policy: gpm, checkpoint: "$ckpt", settings: standard, episodes: $curve_episodes, lockstep: $lockstep}
SPEC
    a=$(run_job "steps-$step")
    curve_rows+=("steps|$step|$a/0-eval/report.json")
  done
  # 3. Success against demonstrations per task: the first demos/4 and demos/2 g1 seeds
  #    (held-out and human/UMI episodes as in the main run).
  for frac in 4 2; do
    n=$((demos / frac))
    sub=$out/data/demos-$n
    mkdir -p "$sub"
    for f in "$main"/0-record/*.h5; do
      stem=$(basename "$f" .h5) s=${stem##*_}
      [[ $stem == *_g1_* && $s -ge $n && $s -lt $demos ]] || ln -sf "$f" "$sub/"
    done
    annotations=$main/2-annotate lacwm=$main/3-lacwm/lacwm.ckpt
    { printf 'version: 1\nname: policy-demos-%s\npreset: tiny\nseed: %s\npipeline:\n' "$n" "$seed"
      policy_stages "$sub" standard "$curve_episodes" 0 0; } >"$out/specs/demos-$n.yaml"
    a=$(run_job "demos-$n")
    curve_rows+=("demos|$n|$a/2-eval/report.json")
  done
  curve_rows+=("demos|$demos|$main/6-eval/report.json")
fi
curves_wall=$(($(date +%s) - curves_started))
echo "total_s $(($(date +%s) - started)) curves_s $curves_wall" >>"$out/wall.txt"

python3 - "$out" "$main" "$main_wall" "$curves_wall" "$model" "$demos" "$partial" "$other" "$variant" "$keypoints" "$lockstep" \
  "$mid_steps" "$post_steps" "$eval_episodes" "$fit_episodes" "$seed" "$head_crop" "$locate" \
  "${curve_rows[@]}" <<'PY'
import json, sys
out, main, wall, curves_wall, model, demos, partial, other, variant, keypoints, lockstep, mid, post, ep, fit, seed, head_crop, locate, *curves = sys.argv[1:]
r = json.load(open(f"{main}/6-eval/report.json"))
ol = json.load(open(f"{main}/5-gpm_post/eval.json"))
settings = ["standard", "spatial", "illumination", "background"]
per = {k: r["per_setting"].get(k) for k in settings}
headline = [per[k] for k in settings[1:] if per[k] is not None]
res = {
    "command": "deploy/experiments/policy.sh OUT",
    "knobs": {"MODEL": model, "DEMOS": int(demos), "PARTIAL": int(partial), "OTHER": int(other), "VARIANT": variant, "KEYPOINTS": int(keypoints),
              "LOCKSTEP": lockstep, "HEAD_CROP": head_crop, "LOCATE": locate == "true",
              "MID_STEPS": int(mid), "POST_STEPS": int(post), "SEED": int(seed)},
    "training_data": f"g1 standard-setting demonstrations, scene seeds 0..{int(demos) - 1} per task "
                     + (f"and partial recordings (the record stage's partial_steps) on seeds "
                        f"{demos}..{int(demos) + int(partial) - 1} " if int(partial) > 0 else "")
                     + f"(seed % 10 == 9 held out for the open-loop check), {other} human and {other} "
                     "UMI per task; failed demonstrations are not trained on",
    "eval_seeds": r["seeds"], "episodes_per_cell": r["episodes_per_cell"],
    "success": per, "per_task": r["per_task"],
    "macro_standard": per["standard"],
    "macro_spatial_illumination_background": sum(headline) / len(headline) if headline else None,
    "fit": r.get("fit"), "chunks_rejected": r.get("chunks_rejected"),
    "selection": r.get("selection"),
    "open_loop": {k: ol.get(k) for k in ("policy", "mean_action", "hold_state", "nearest_demo")},
    "wall_time_s": int(wall),  # from an empty folder to the main table
    "curves_wall_time_s": int(curves_wall) if curves else None,
    "curves": [],
}
for c in curves:
    kind, x, path = c.split("|")
    cr = json.load(open(path))
    standard = [e for e in cr["episode_list"] if e["setting"] == "standard" and not e["fit"]]
    res["curves"].append({"against": kind, "x": int(x), "standard": cr["per_setting"].get("standard"),
                          "episodes": len(standard)})
json.dump(res, open(f"{out}/closed-loop.json", "w"), indent=1)
pct = lambda v: "–" if v is None else f"{100 * v:.1f}"
lines = ["# Closed-loop success of the WLA3 policy (deploy/experiments/policy.sh)", "",
         f"Unseen seeds {r['seeds'][0]}–{r['seeds'][1]}, {r['episodes_per_cell']} episodes per task × setting; "
         f"wall time {int(wall) // 60} min from an empty folder. Robot: "
         + ("lockstep, each chunk applied one control step after its request (a 30 Hz robot "
            "whose policy answers within a period)." if lockstep == "true" else
            "real time, unpaced (chunks applied when they arrive)."), "",
         "| standard | spatial | illumination | background | macro (spatial, illumination, background) |",
         "| --- | --- | --- | --- | --- |",
         f"| {pct(per['standard'])} | {pct(per['spatial'])} | {pct(per['illumination'])} | "
         f"{pct(per['background'])} | **{pct(res['macro_spatial_illumination_background'])}** |", ""]
if r.get("selection"):
    sel = r["selection"]
    step = "final" if sel["selected_step"] is None else f"step {sel['selected_step']}"
    lines += [f"Checkpoint selected on validation seeds {sel['seeds'][0]}–{sel['seeds'][1]} "
              f"({sel['episodes_per_task']} per task, standard): {step} "
              f"({pct(sel['selected_macro'])} % there; candidates: "
              + ", ".join(("final" if c["step"] is None else str(c["step"])) + f" {pct(c['macro'])}"
                          for c in sel["candidates"]) + ").", ""]
if r.get("fit"):
    lines += [f"Fit (training seeds {r['fit']['seeds'][0]}–{r['fit']['seeds'][1]}, standard): "
              f"{pct(r['fit']['macro'])} %.", ""]
lines += ["| curve | x | standard % | episodes |", "| --- | --- | --- | --- |"]
lines += [f"| {c['against']} | {c['x']} | {pct(c['standard'])} | {c['episodes']} |" for c in res["curves"]]
open(f"{out}/report.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
