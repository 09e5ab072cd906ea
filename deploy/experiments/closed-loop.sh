#!/usr/bin/env bash
# The paper's three policy experiments (Figure 6 protocol) with the recipe of the main
# experiment (deploy/experiments/policy.sh, docs/gpm.md), on a local cluster; every
# number is computed by the jobs it submits, and docs/results.md quotes the tables it
# writes.
#
#   deploy/experiments/closed-loop.sh ablation  OUT   baseline, + LAC-WM, + LARA, + SLA
#   deploy/experiments/closed-loop.sh scaling   OUT   mid-training data: 1/4, 1/2, all
#   deploy/experiments/closed-loop.sh alignment OUT   Eraser post-training: all Eraser
#                                                     robot demos, 5 % of them, 5 % + human
#   SHARED=... closed-loop.sh post-steps OUT          the recipe's gpm_post schedule
#                                                     length, from one gpm_mid
#   closed-loop.sh settings-data OUT                  the recipe plus demos recorded in
#                                                     the spatial, illumination and
#                                                     background settings
#   SHARED=... closed-loop.sh dagger OUT              DAgger: expert takeovers of the
#                                                     policy's own episodes, retrained on
#   SHARED=... closed-loop.sh noise-scale OUT         the SHARED run's policy sampled
#                                                     from scaled initial noise
#   SHARED=... closed-loop.sh model OUT               the recipe with a wider, deeper GPM
#   closed-loop.sh augment OUT                        the recipe with its training frames
#                                                     colour-, brightness-jittered, shifted
#
# What the variants share (record -> wlam -> annotate -> lacwm, policy.sh's first four
# stages and data) is one job, unless SHARED names the OUT of a policy.sh run: then its
# main job's stages are reused, and (ablation) its main run is the baseline at its seed.
# SHARED may also name the OUT of another closed-loop.sh run, whose shared job is reused
# (it trained no policy, so there is no main run to reuse); the modes that start from a
# main run's policy (post-steps, dagger, noise-scale, model) need a policy.sh OUT.
# Each variant is then one job on those artifacts:
#   Every variant of these three runs at every job seed of SEEDS; the first seed's jobs
#   are named for the variant alone, the others' NAME-sSEED.
#   ablation: gpm_mid's variant baseline, lacwm (+ LAC-WM), lara (+ LARA), full (+ SLA)
#     (VARIANTS: those of them to run); gpm_post and eval as policy.sh.
#   scaling: gpm_mid on the first quarter, half or all of the g1 demos per task (whole and
#     partial alike; human and UMI kept), gpm_post on all of them with the same schedule;
#     with SHARED, the main run is the "all" row at its seed; with ABLATION=OUT of an
#     ablation run on the same SHARED, its baseline at a seed is the "all" row at that
#     seed (the same recipe on the same data), once that job has finished.
#   alignment: per seed, one gpm_mid on everything (variant ALIGN_VARIANT: full, whose latent branch
#     is what human demos train), then gpm_post on the g1 demos of the other five tasks
#     with 100 % of the Eraser g1 demos, 5 % of them, or that 5 % plus HUMAN_ERASER human
#     Eraser demos (recorded by a job of its own; latent branch only, the robot loss
#     masked), and an Eraser-only eval.
#   post-steps: gpm_post (cosine) of POST_STEPS_LIST steps each from the SHARED run's
#     gpm_mid, the main run's own gpm_post beside them, evaluated on POST_SETTINGS
#     (standard); needs SHARED.
#   settings-data: one job records g1 demos in the spatial, illumination and background
#     settings (SETTINGS_WHOLE whole and SETTINGS_PARTIAL partial ones per task and
#     setting, seeds 0.., never the eval's 1000.. nor the validation's 500..) and annotates
#     them with the shared WLAM, then the recipe's gpm_mid -> gpm_post -> eval on those and the shared demos together;
#     with SHARED, its main job is the row without them (without SHARED the shared job
#     trains no policy, so the table has no such row: compare with a policy.sh run of
#     the same job seed, whose recordings are the same scenes).
#   dagger: DAgger with the scripted expert as the oracle. Round k runs the previous
#     round's policy (round 1: the SHARED run's) on the training seeds 0..DAGGER_SEEDS-1
#     of every task (standard setting), and at each of DAGGER_STEPS the expert finishes
#     a copy of the episode from the state the policy reached (eval option
#     takeover_steps); then gpm_post of POST_STEPS (DAGGER_POST_STEPS) from the SHARED
#     run's gpm_mid on its demos and every round's takeovers so far (TAKEOVER_SHARE,
#     when set, is gpm_post's takeover_share: the takeovers' share of each batch). The
#     row without takeovers is gpm_post of the same length on the demos alone (FROM's own
#     gpm_post when it ran that length). Needs SHARED.
#   noise-scale: the checkpoint the SHARED run's eval served, evaluated again with the
#     eval option noise_scale at each of NOISE_SCALES (the flow's initial noise scaled:
#     1 is the main eval itself, 0 a deterministic chunk) on POST_SETTINGS (standard),
#     with the fit beside it. Needs SHARED.
#   FROM (post-steps, dagger, noise-scale): the artifact folder of another job of the recipe
#     on the SHARED run's data (a model row), whose gpm_mid, gpm_post and eval the mode
#     starts from instead of the main job's.
#   model: the recipe (gpm_mid -> gpm_post -> eval on the SHARED run's data) with
#     gpm_mid's `model` at each of MODELS (tiny small); gpm_post inherits it from the
#     checkpoint. The SHARED run's main job is the row of its own model. Needs SHARED.
#   augment: the recipe with gpm_mid and gpm_post both augmenting their training frames,
#     one job per entry of AUGMENTS, a comma list of colour=C, brightness=B, shift=S (the
#     stage options augment_colour, augment_brightness, augment_shift; docs/job-spec.md). With SHARED a policy.sh
#     OUT, its main run is the row without augmentation ("none") at its seed.
# Every eval is lockstep on unseen seeds 1000.. for every setting (EVAL_EPISODES per task x
# setting; the headline macro averages spatial, illumination and background, as the
# paper does), after choosing among gpm_post's checkpoints on validation seeds 500.. as
# policy.sh does. Writes OUT/MODE.md and OUT/MODE.json (deploy/experiments/tables.py;
# `tables.py combine` joins the JSON of runs in several OUTs, e.g. seeds run apart, into
# one table). Rerunning on the same OUT follows the jobs already submitted (stages
# checkpoint and resume).
#
# Knobs (environment): DEMOS (40), PARTIAL (80), OTHER (3), MID_STEPS (6000), POST_STEPS
# (6000; both as policy.sh, from policy-stages.sh), POST_STEPS_LIST ("3000 9000"), POST_SETTINGS (standard), EVAL_EPISODES (10),
# FIT_EPISODES (5; alignment 0), SELECT_EPISODES (3), SEEDS ("1 2 3"; the other modes use
# the first), ABLATION (scaling: ""), VARIANTS (ablation: "baseline lacwm lara full"), VARIANT
# (scaling: baseline, the recipe), ALIGN_VARIANT (full), MID_FAMILIES (g1=1: gpm_mid's
# family_weights in run_variant's modes), HUMAN_ERASER
# (40), SETTINGS_WHOLE (4), SETTINGS_PARTIAL (24), SETTINGS_TRAIN
# ("spatial,illumination,background": the recorded settings whose demos train the
# policy), DAGGER_ROUNDS (2), DAGGER_SEEDS (20),
# DAGGER_STEPS (30,70,110,150,200,260), DAGGER_POST_STEPS (6000), TAKEOVER_SHARE (""),
# NOISE_SCALES
# ("0 0.5"), AUGMENTS ("colour=0.5"), MODEL (small: gpm_mid's widths in every other mode), MODELS ("tiny small"),
# KEYPOINTS (16), LOCATE (1), LOCKSTEP
# (1), SHARED (""), DRY_RUN (1: write and validate every spec, submit nothing). Binaries:
# WLA3_BIN_DIR (default build/bin).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
usage="usage: closed-loop.sh ablation|scaling|alignment|post-steps|settings-data|dagger|noise-scale|model|augment OUT"
mode=${1:?$usage}
out=$(realpath -m "${2:?$usage}")
case "$mode" in ablation | scaling | alignment | post-steps | settings-data | dagger | noise-scale | model | augment) ;; *) echo "$usage" >&2; exit 2 ;; esac
[[ $mode == ablation || $mode == scaling || $mode == alignment || $mode == settings-data || $mode == augment ||
  -f ${SHARED:-/nonexistent}/specs/main.job ]] ||
  { echo "closed-loop.sh: $mode builds on a policy.sh run's policy: set SHARED=OUT of policy.sh" >&2; exit 2; }
bin=${WLA3_BIN_DIR:-$repo/build/bin}
for b in wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim; do
  [[ -x "$bin/$b" ]] || { echo "closed-loop.sh: $bin/$b is missing: cmake --build --preset dev" >&2; exit 1; }
done
demos=${DEMOS:-40}
partial=${PARTIAL:-80}
other=${OTHER:-3}
eval_episodes=${EVAL_EPISODES:-10}
default_fit=5
[[ $mode == alignment ]] && default_fit=0
fit_episodes=${FIT_EPISODES:-$default_fit}
select_episodes=${SELECT_EPISODES:-3}
read -r -a seeds <<<"${SEEDS:-1 2 3}"
human_eraser=${HUMAN_ERASER:-40}
keypoints=${KEYPOINTS:-16}
locate=false
[[ ${LOCATE:-1} == 1 && $keypoints != 0 ]] && locate=true
lockstep=true
[[ ${LOCKSTEP:-1} == 0 ]] && lockstep=false
head_crop=""
shared_out=${SHARED:+$(realpath "$SHARED")}
dry=${DRY_RUN:-0}
export WLA3_BIN_DIR=$bin OMP_WAIT_POLICY=passive
mkdir -p "$out/specs" "$out/data"
# shellcheck source=deploy/experiments/policy-stages.sh
source "$repo/deploy/experiments/policy-stages.sh"
if [[ $dry == 1 ]]; then
  # Validates each spec where the real run would submit it; no cluster.
  cluster=$out/cluster-dry wla3=$bin/wla3
  run_job() {
    "$wla3" validate "$out/specs/$1.yaml" >&2 || exit 1
    echo "$cluster/artifacts/dry-$1"
  }
else
  # shellcheck source=deploy/experiments/cluster-env.sh
  source "$repo/deploy/experiments/cluster-env.sh"
fi

spec_head() { printf 'version: 1\nname: %s\npreset: tiny\nseed: %s\npipeline:\n' "$1" "$2"; }

# 1. The shared stages: a policy.sh run's, or this experiment's own job.
# SHARED is a policy.sh OUT (its main job: the shared stages, then a policy of the
# recipe, the "main run") or another closed-loop.sh OUT (its shared job: no main run).
shared_main=false
if [[ -n $shared_out ]]; then
  shared_job=shared
  [[ -f $shared_out/specs/main.job ]] && shared_job=main shared_main=true
  [[ -f $shared_out/specs/$shared_job.job ]] ||
    { echo "closed-loop.sh: SHARED=$shared_out has neither specs/main.job (policy.sh) nor specs/shared.job (closed-loop.sh)" >&2; exit 1; }
  base=$shared_out/cluster/artifacts/$(cat "$shared_out/specs/$shared_job.job")
  [[ -d $base/3-lacwm ]] || { echo "closed-loop.sh: $base has no finished lacwm stage" >&2; exit 1; }
  shared_seed=$(sed -n 's/^seed: //p' "$shared_out/specs/$shared_job.yaml")
else
  { spec_head "$mode-shared" "${seeds[0]}"; shared_stages; } >"$out/specs/shared.yaml"
  base=$(run_job shared)
  shared_seed=""
fi
all_data=$base/0-record
annotations=$base/2-annotate
lacwm=$base/3-lacwm/lacwm.ckpt
# The policy post-steps, dagger and noise-scale start from: the SHARED run's main job, or
# FROM, the artifact folder of another job of the recipe on the same data (a model row).
if [[ -n ${FROM:-} ]]; then
  from_stage() {
    local d
    d=$(ls -d "$FROM"/*-"$1" 2>/dev/null | head -1)
    [[ -n $d ]] || { echo "closed-loop.sh: FROM=$FROM has no $1 stage folder" >&2; exit 1; }
    realpath "$d"
  }
  from_mid=$(from_stage gpm_mid) from_post=$(from_stage gpm_post) from_eval=$(from_stage eval)
else
  from_mid=$base/4-gpm_mid from_post=$base/5-gpm_post from_eval=$base/6-eval
fi

# subset NAME KEEP: a folder of links to the episodes of $all_data (plus EXTRA, a folder
# of more episodes, when set) that `KEEP STEM` accepts. Built aside and swapped in only
# when it differs: on a rerun, the jobs already submitted resume as soon as the cluster
# is up, and a stage listing the folder while it is rebuilt would miss episodes.
subset() {
  local name=$1 keep=$2 f
  local dir=$out/data/$name new=$out/data/.$name.new
  rm -rf "$new"
  mkdir -p "$new"
  for f in "$all_data"/*.h5 ${extra:+"$extra"/*.h5}; do
    if "$keep" "$(basename "$f" .h5)"; then ln -sf "$f" "$new/"; fi
  done
  if [[ -d $dir ]] && diff -q <(ls -l "$dir" | awk '{print $9, $11}') \
    <(ls -l "$new" | awk '{print $9, $11}') >/dev/null; then
    rm -rf "$new"
  else
    rm -rf "$dir"
    mv "$new" "$dir"
  fi
  echo "$dir"
}
# joined_annotations NAME DIR...: OUT/data/NAME, a folder of links to every annotation of
# the DIRs (the stages read one annotations folder); prints its path.
joined_annotations() {
  local dest=$out/data/$1 d f
  shift
  mkdir -p "$dest"
  for d in "$@"; do
    for f in "$d"/*.wlam; do [[ -e $f ]] && ln -sf "$f" "$dest/"; done
  done
  echo "$dest"
}
# Episode stems are TASK_SETTING_FAMILY_SEED; g1 seeds below DEMOS are whole demos, the
# next PARTIAL partial ones; seed % 10 == 9 is held out (never trained on) and kept.
seed_of() { echo "${1##*_}"; }
family_of() { local s=${1%_*}; echo "${s##*_}"; }
task_of() { local s=${1%_*_*_*}; echo "$s"; }
g1_first() {  # g1_first STEM FRACTION_DENOMINATOR: within the first 1/D of its kind
  local s d=$2
  s=$(seed_of "$1")
  ((s % 10 == 9)) && return 0
  if ((s < demos)); then ((s < demos / d)); else ((s - demos < partial / d)); fi
}
quarter() { [[ $(family_of "$1") != g1 ]] || g1_first "$1" 4; }
half() { [[ $(family_of "$1") != g1 ]] || g1_first "$1" 2; }
everything() { true; }
# Alignment: every g1 demo of the other tasks; of Eraser's, all, or 5 % (1 in 20 of the
# whole and of the partial ones), with or without the human Eraser demos.
eraser_g1_5pct() { [[ $(task_of "$1") != eraser ]] || g1_first "$1" 20; }
robot_all() { [[ $(family_of "$1") == g1 ]]; }
robot_5pct() { robot_all "$1" && eraser_g1_5pct "$1"; }
robot_5pct_human() { robot_5pct "$1" || [[ $(family_of "$1") == human && $(task_of "$1") == eraser ]]; }

# seeded NAME SEED: a job's name, NAME at the first seed of SEEDS, NAME-sSEED at the others.
seeded() { if [[ $2 == "${seeds[0]}" ]]; then echo "$1"; else echo "$1-s$2"; fi; }

# run_variant NAME SEED VARIANT MID_DATA: one job of the three policy stages.
run_variant() {
  local name=$1 seed=$2
  variant=$3
  # Every variant mid-trains on the same batches, so that a row differs from the next by
  # its component alone (the paper's policy ablation: "the same data, initialization,
  # and evaluation protocol"): the main experiment's g1 alone unless MID_FAMILIES says
  # otherwise. Weighting the recording's few human demos (OTHER per task) as g1 gave
  # those 18 episodes half of every batch.
  mid_families=${MID_FAMILIES:-g1=1}
  { spec_head "$mode-$name" "$seed"; policy_stages "$4" all "$eval_episodes" "$fit_episodes" 0; } \
    >"$out/specs/$name.yaml"
  run_job "$name"
}

# run_post NAME SEED INIT DATA SETTINGS: one job of gpm_post from the checkpoint INIT on
# DATA and the eval of its checkpoints on SETTINGS (post_eval_stages).
run_post() {
  { spec_head "$mode-$1" "$2"; post_eval_stages "$3" "$4" "$5" "$eval_episodes" "$fit_episodes" 0; } \
    >"$out/specs/$1.yaml"
  run_job "$1"
}

# selected EVAL_DIR DEFAULT: the checkpoint that eval served (its selection's choice);
# DEFAULT before the eval has run (a dry run).
selected() {
  if [[ -f $1/report.json ]]; then
    python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["checkpoint"])' "$1/report.json"
  else echo "$2"; fi
}

# last_step STAGE_DIR: the last step a training stage logged (empty before it ran).
last_step() {
  [[ -f $1/metrics.jsonl ]] || return 0
  tail -1 "$1/metrics.jsonl" | python3 -c 'import json,sys; print(json.load(sys.stdin)["step"])'
}

# name|seed|variant|artifact folder|mid-training episodes folder
rows=()
case "$mode" in
  ablation)
    for seed in "${seeds[@]}"; do
      for v in ${VARIANTS:-baseline lacwm lara full}; do
        case $v in baseline | lacwm | lara | full) ;;
          *) echo "closed-loop.sh: VARIANTS: '$v' is not one of baseline lacwm lara full" >&2; exit 2 ;; esac
        if [[ $v == baseline && $shared_main == true && $seed == "$shared_seed" ]]; then
          a=$base  # the policy.sh main run: this recipe at this seed
          rows+=("$v|$seed|$v|$a/4-gpm_mid,$a/5-gpm_post,$a/6-eval|$all_data")
          continue
        fi
        a=$(run_variant "$v-s$seed" "$seed" "$v" "$all_data")
        rows+=("$v|$seed|$v|$a/0-gpm_mid,$a/1-gpm_post,$a/2-eval|$all_data")
      done
    done ;;
  scaling)
    ablation_out=${ABLATION:+$(realpath "$ABLATION")}
    for seed in "${seeds[@]}"; do
      for part in quarter half everything; do
        post_data=$all_data
        d=$(subset "$part" "$part")
        if [[ $part == everything && ${VARIANT:-baseline} == baseline ]]; then
          if [[ $shared_main == true && $seed == "$shared_seed" ]]; then
            a=$base  # the policy.sh main run is this row: all the data, the recipe, this seed
            rows+=("$part|$seed|baseline|$a/4-gpm_mid,$a/5-gpm_post,$a/6-eval|$d")
            continue
          fi
          # The ablation's baseline at this seed is this row, once it has finished.
          j=${ablation_out:+$ablation_out/specs/baseline-s$seed.job}
          if [[ -n $j && -f $j && -f $ablation_out/cluster/artifacts/$(cat "$j")/2-eval/report.json ]]; then
            a=$ablation_out/cluster/artifacts/$(cat "$j")
            rows+=("$part|$seed|baseline|$a/0-gpm_mid,$a/1-gpm_post,$a/2-eval|$d")
            continue
          fi
        fi
        a=$(run_variant "$(seeded "$part" "$seed")" "$seed" "${VARIANT:-baseline}" "$d")
        rows+=("$part|$seed|${VARIANT:-baseline}|$a/0-gpm_mid,$a/1-gpm_post,$a/2-eval|$d")
      done
    done ;;
  alignment)
    # The human Eraser demos are recorded once (scene seeds from OTHER, whatever the job
    # seed) and annotated by the SHARED run's WLAM.
    seed=${seeds[0]}
    { spec_head alignment-human-eraser "$seed"
      cat <<SPEC
  - stage: record
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {families: human, tasks: eraser, settings: standard, episodes: $human_eraser, seed: $other, image_size: 64}
  - stage: annotate
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {data: ../0-record, checkpoint: "$base/1-wlam/wlam.ckpt"}
SPEC
    } >"$out/specs/human-eraser.yaml"
    h=$(run_job human-eraser)
    # Annotations of both recordings in one folder, as gpm_post reads them.
    annotations=$(joined_annotations annotations "$annotations" "$h/1-annotate")
    extra=$h/0-record
    for seed in "${seeds[@]}"; do
      variant=${ALIGN_VARIANT:-full} mid_families=g1=1,human=1
      mid=$(seeded mid "$seed")
      { spec_head "alignment-$mid" "$seed"; mid_stage "$all_data"; } >"$out/specs/$mid.yaml"
      m=$(run_job "$mid")
      mid_ckpt=$m/0-gpm_mid/gpm_mid.ckpt
      for v in robot_all robot_5pct robot_5pct_human; do
        d=$(subset "$v" "$v")
        post_families=g1=1
        [[ $v == robot_5pct_human ]] && post_families=g1=3,human=1
        eval_tasks=eraser
        a=$(run_post "$(seeded "$v" "$seed")" "$seed" "$mid_ckpt" "$d" all)
        rows+=("$v|$seed|$variant|$m/0-gpm_mid,$a/0-gpm_post,$a/1-eval|$d")
      done
    done ;;
  post-steps)
    seed=$shared_seed
    main_post=$(last_step "$from_post")  # the length the SHARED (FROM) run trained
    rows+=("post-${main_post:-$post_steps}|$seed|baseline|$from_mid,$from_post,$from_eval|$all_data")
    for n in ${POST_STEPS_LIST:-3000 9000}; do
      post_steps=$n
      a=$(run_post "post-$n" "$seed" "$from_mid/gpm_mid.ckpt" "$all_data" \
        "${POST_SETTINGS:-standard}")
      rows+=("post-$n|$seed|baseline|$from_mid,$a/0-gpm_post,$a/1-eval|$all_data")
    done ;;
  settings-data)
    seed=${shared_seed:-${seeds[0]}}
    [[ $shared_main == true ]] &&
      rows+=("standard-only|$seed|baseline|$base/4-gpm_mid,$base/5-gpm_post,$base/6-eval|$all_data")
    { spec_head settings-record "$seed"
      cat <<SPEC
  - stage: record
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {families: g1, tasks: all, settings: "spatial,illumination,background", episodes: ${SETTINGS_WHOLE:-4}, partial_episodes: "g1=${SETTINGS_PARTIAL:-24}", image_size: 64}
  - stage: annotate
    world_size: {min: 1, max: 2}
    max_attempts: 3
    options: {data: ../0-record, checkpoint: "$base/1-wlam/wlam.ckpt"}
SPEC
    } >"$out/specs/settings-record.yaml"
    r=$(run_job settings-record)
    extra=$r/0-record
    # Every setting recorded trains the policy unless SETTINGS_TRAIN names fewer (the same
    # recordings, so a rerun into OUT reuses the record job).
    train_settings=${SETTINGS_TRAIN:-spatial,illumination,background}
    in_train_settings() {
      local s=${1%_*_*}
      s=${s##*_}
      [[ $s == standard || ,$train_settings, == *,$s,* ]]
    }
    row=with-settings
    [[ $train_settings != spatial,illumination,background ]] && row=with-${train_settings//,/-}
    d=$(subset "$row" in_train_settings)
    # The policy stages read one annotation folder: the shared one's and the settings
    # demos' (the same WLAM), so every demo trains the latent branch.
    annotations=$(joined_annotations annotations-with-settings "$base/2-annotate" "$r/1-annotate")
    variant=baseline mid_families=g1=1
    { spec_head "settings-data" "$seed"; policy_stages "$d" all "$eval_episodes" "$fit_episodes" 0; } \
      >"$out/specs/$row.yaml"
    a=$(run_job "$row")
    rows+=("$row|$seed|baseline|$a/0-gpm_mid,$a/1-gpm_post,$a/2-eval|$d") ;;
  dagger)
    seed=$shared_seed
    post_steps=${DAGGER_POST_STEPS:-6000}
    mid_ckpt=$from_mid/gpm_mid.ckpt
    # Round 1 takes over the checkpoint the SHARED run's eval selected.
    policy_ckpt=$(selected "$from_eval" "$from_post/gpm_post.ckpt")
    data=$all_data
    for k in $(seq 1 "${DAGGER_ROUNDS:-2}"); do
      { spec_head "dagger-collect-$k" "$seed"
        cat <<SPEC
  - stage: eval
    world_size: {min: 1, max: 2}
    max_attempts: 2
    options: {policy: gpm, checkpoint: "$policy_ckpt", tasks: all, settings: standard, episodes: 1, fit_episodes: ${DAGGER_SEEDS:-20}, fit_seed: 0, lockstep: true, videos: 0, takeover_steps: "${DAGGER_STEPS:-30,70,110,150,200,260}"}
SPEC
      } >"$out/specs/collect-$k.yaml"
      c=$(run_job "collect-$k")
      data="$data,$c/0-eval/takeover"
      post_extra=${TAKEOVER_SHARE:+", takeover_share: $TAKEOVER_SHARE"}
      a=$(run_post "round-$k" "$seed" "$mid_ckpt" "$data" "${POST_SETTINGS:-standard}")
      post_extra=
      rows+=("round-$k|$seed|baseline|$from_mid,$a/0-gpm_post,$a/1-eval|$data")
      # The next round takes over the checkpoint this round's eval selected.
      policy_ckpt=$(selected "$a/1-eval" "$a/0-gpm_post/gpm_post.ckpt")
    done
    # The row without takeovers: FROM's own gpm_post when it ran this many steps on the
    # demos (the recipe), else a gpm_post of that length.
    if [[ -n ${FROM:-} && $(last_step "$from_post") == "$post_steps" ]]; then
      none="$from_post,$from_eval"
    else
      a=$(run_post "no-takeovers" "$seed" "$mid_ckpt" "$all_data" "${POST_SETTINGS:-standard}")
      none="$a/0-gpm_post,$a/1-eval"
    fi
    rows=("no-takeovers|$seed|baseline|$from_mid,$none|$all_data" "${rows[@]}") ;;
  noise-scale)
    seed=$shared_seed
    rows+=("noise-1|$seed|baseline|$from_mid,$from_post,$from_eval|$all_data")
    ckpt=$(selected "$from_eval" "$from_post/gpm_post.ckpt")
    for s in ${NOISE_SCALES:-0 0.5}; do
      { spec_head "noise-$s" "$seed"
        cat <<SPEC
  - stage: eval
    world_size: {min: 1, max: 2}
    max_attempts: 2
    options: {policy: gpm, checkpoint: "$ckpt", tasks: all, settings: ${POST_SETTINGS:-standard}, episodes: $eval_episodes, fit_episodes: $fit_episodes, fit_seed: 0, lockstep: $lockstep, noise_scale: $s}
SPEC
      } >"$out/specs/noise-$s.yaml"
      a=$(run_job "noise-$s")
      rows+=("noise-$s|$seed|baseline|$from_mid,$from_post,$a/0-eval|$all_data")
    done ;;
  model)
    seed=$shared_seed
    # The SHARED run's model (runs from before policy.sh named one were tiny).
    main_model=$(sed -n 's/.*{variant: [a-z]*, model: \([a-z]*\),.*/\1/p' "$shared_out/specs/main.yaml" | head -1)
    main_model=${main_model:-tiny}
    rows+=("$main_model|$seed|baseline|$base/4-gpm_mid,$base/5-gpm_post,$base/6-eval|$all_data")
    for m in ${MODELS:-tiny small}; do
      [[ $m == "$main_model" ]] && continue
      model=$m
      a=$(run_variant "model-$m" "$seed" baseline "$all_data")
      rows+=("$m|$seed|baseline|$a/0-gpm_mid,$a/1-gpm_post,$a/2-eval|$all_data")
    done ;;
  augment)
    seed=${shared_seed:-${seeds[0]}}
    [[ $shared_main == true ]] &&
      rows+=("none|$seed|baseline|$base/4-gpm_mid,$base/5-gpm_post,$base/6-eval|$all_data")
    for aug in ${AUGMENTS:-colour=0.5}; do
      extra_opts=""
      IFS=, read -r -a kvs <<<"$aug"
      for kv in "${kvs[@]}"; do
        case ${kv%%=*} in
          colour) extra_opts+=", augment_colour: ${kv#*=}" ;;
          shift) extra_opts+=", augment_shift: ${kv#*=}" ;;
          brightness) extra_opts+=", augment_brightness: ${kv#*=}" ;;
          *) echo "closed-loop.sh: AUGMENTS: '$kv' in '$aug' is none of colour=C, brightness=B, shift=S" >&2; exit 2 ;;
        esac
      done
      # Both policy stages see the same perturbations: gpm_post starts from gpm_mid's
      # weights, and unaugmented post-training would fit the recorded look back.
      mid_extra=$extra_opts post_extra=$extra_opts
      a=$(run_variant "aug-${aug//[=,]/-}" "$seed" baseline "$all_data")
      rows+=("$aug|$seed|baseline|$a/0-gpm_mid,$a/1-gpm_post,$a/2-eval|$all_data")
    done ;;
esac
[[ $dry == 1 ]] && { echo "closed-loop.sh: every spec of $mode is valid (DRY_RUN; nothing submitted)"; exit 0; }

python3 "$repo/deploy/experiments/tables.py" rows "$out" "$mode" "${rows[@]}"
