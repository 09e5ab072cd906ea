#!/usr/bin/env bash
# The experiment scripts' job specs are valid as submit would check them: closed-loop.sh
# writes every spec of the paper's three experiments with DRY_RUN=1 and `wla3 validate`s
# each (no cluster, nothing trained), so a change to a stage's options that breaks an
# experiment fails here rather than an hour into it. The modes that build on a policy.sh
# run refuse to start without one, saying so (settings-data runs its own shared job
# then), and their specs are valid on one.
set -uo pipefail
bin=${WLA3_BIN_DIR:?}
repo=${WLA3_REPO_DIR:?}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
for mode in ablation scaling alignment settings-data; do
  out=$(env -u SHARED DRY_RUN=1 WLA3_BIN_DIR=$bin "$repo/deploy/experiments/closed-loop.sh" "$mode" \
    "$tmp/$mode" 2>&1)
  rc=$?
  [[ $rc == 0 && $out == *"every spec of $mode is valid"* ]] || fail "$mode: exit $rc: $out"
  specs=$(ls "$tmp/$mode/specs"/*.yaml 2>/dev/null | wc -l)
  ((specs >= 3)) || fail "$mode: $specs specs written"
done
# The ablation's variants differ by their component alone: one gpm_mid data mix for all.
mixes=$(grep -ho 'variant: [a-z]*, .*family_weights: "[^"]*"' "$tmp/ablation/specs"/*-s1.yaml |
  sed 's/variant: [a-z]*, //; s/.*family_weights/family_weights/' | sort -u)
variants=$(grep -ho 'variant: [a-z]*' "$tmp/ablation/specs"/*-s1.yaml | sort -u | wc -l)
[[ $variants == 4 && $(wc -l <<<"$mixes") == 1 ]] ||
  fail "ablation: $variants variants mid-train on $(wc -l <<<"$mixes") data mixes: $mixes"
# settings-data trains on the settings SETTINGS_TRAIN names, as a job of its own.
out=$(env -u SHARED DRY_RUN=1 SETTINGS_TRAIN=illumination,background WLA3_BIN_DIR=$bin \
  "$repo/deploy/experiments/closed-loop.sh" settings-data "$tmp/settings-ib" 2>&1)
[[ $? == 0 && -f $tmp/settings-ib/specs/with-illumination-background.yaml ]] ||
  fail "settings-data SETTINGS_TRAIN: $out"
# augment: both policy stages of a job perturb their frames alike, one job per entry.
out=$(env -u SHARED DRY_RUN=1 AUGMENTS="colour=0.5 colour=0.3,shift=1 brightness=0.4" WLA3_BIN_DIR=$bin \
  "$repo/deploy/experiments/closed-loop.sh" augment "$tmp/augment" 2>&1)
[[ $? == 0 && $out == *"every spec of augment is valid"* ]] || fail "augment: $out"
[[ $(grep -c 'augment_colour: 0.3, augment_shift: 1' "$tmp/augment/specs/aug-colour-0.3-shift-1.yaml") == 2 &&
  $(grep -c 'augment_colour: 0.5}' "$tmp/augment/specs/aug-colour-0.5.yaml") == 2 &&
  $(grep -c 'augment_brightness: 0.4}' "$tmp/augment/specs/aug-brightness-0.4.yaml") == 2 ]] ||
  fail "augment: gpm_mid and gpm_post do not both carry the entry's options"
out=$(env -u SHARED DRY_RUN=1 AUGMENTS="hue=1" WLA3_BIN_DIR=$bin \
  "$repo/deploy/experiments/closed-loop.sh" augment "$tmp/augment-bad" 2>&1)
[[ $? == 2 && $out == *"'hue=1' in 'hue=1' is none of"* ]] || fail "an unknown AUGMENTS entry: $out"
# The modes on a policy.sh run: refused without one; with the layout of one (its main
# job's spec and stage folders; nothing in them is read by a dry run), every spec valid.
shared=$tmp/shared
mkdir -p "$shared/specs" "$shared/cluster/artifacts/job-1/3-lacwm"
echo job-1 > "$shared/specs/main.job"
printf 'version: 1\nname: policy-main\nseed: 1\n' > "$shared/specs/main.yaml"
for mode in post-steps settings-data dagger noise-scale model augment; do
  if [[ $mode != settings-data && $mode != augment ]]; then
    out=$(env -u SHARED DRY_RUN=1 WLA3_BIN_DIR=$bin "$repo/deploy/experiments/closed-loop.sh" "$mode" "$tmp/$mode" 2>&1)
    rc=$?
    [[ $rc == 2 && $out == *"set SHARED=OUT"* ]] || fail "$mode without SHARED: exit $rc: $out"
  fi
  out=$(SHARED=$shared DRY_RUN=1 TAKEOVER_SHARE=0.25 WLA3_BIN_DIR=$bin \
    "$repo/deploy/experiments/closed-loop.sh" "$mode" "$tmp/$mode-shared" 2>&1)
  rc=$?
  [[ $rc == 0 && $out == *"every spec of $mode is valid"* ]] || fail "$mode on SHARED: exit $rc: $out"
done
# SHARED as another closed-loop.sh run's OUT: its shared job's stages, no main run; the
# ablation runs only the VARIANTS named, and a mode that needs a main run's policy refuses.
loop=$tmp/loop-shared
mkdir -p "$loop/specs" "$loop/cluster/artifacts/job-3/3-lacwm"
echo job-3 > "$loop/specs/shared.job"
printf 'version: 1\nname: settings-data-shared\nseed: 1\n' > "$loop/specs/shared.yaml"
out=$(SHARED=$loop SEEDS=2 VARIANTS="lacwm lara" DRY_RUN=1 WLA3_BIN_DIR=$bin \
  "$repo/deploy/experiments/closed-loop.sh" ablation "$tmp/ablation-loop" 2>&1)
[[ $? == 0 && $(ls "$tmp/ablation-loop/specs") == $'lacwm-s2.yaml\nlara-s2.yaml' ]] ||
  fail "ablation VARIANTS on a closed-loop.sh SHARED: $out; $(ls "$tmp/ablation-loop/specs")"
grep -q "job-3/3-lacwm/lacwm.ckpt" "$tmp/ablation-loop/specs/lara-s2.yaml" ||
  fail "ablation on a closed-loop.sh SHARED does not train on its shared job's LAC-WM"
out=$(SHARED=$loop VARIANTS="baseline sla" DRY_RUN=1 WLA3_BIN_DIR=$bin \
  "$repo/deploy/experiments/closed-loop.sh" ablation "$tmp/ablation-bad" 2>&1)
[[ $? == 2 && $out == *"'sla' is not one of"* ]] || fail "an unknown VARIANTS entry: $out"
out=$(SHARED=$loop DRY_RUN=1 WLA3_BIN_DIR=$bin \
  "$repo/deploy/experiments/closed-loop.sh" dagger "$tmp/dagger-loop" 2>&1)
[[ $? == 2 && $out == *"policy.sh"* ]] || fail "dagger on a closed-loop.sh SHARED: $out"
# FROM: another job's policy stages (a model row) instead of the main job's.
mkdir -p "$shared/cluster/artifacts/job-2/"{0-gpm_mid,1-gpm_post,2-eval}
out=$(SHARED=$shared FROM=$shared/cluster/artifacts/job-2 DRY_RUN=1 WLA3_BIN_DIR=$bin \
  "$repo/deploy/experiments/closed-loop.sh" dagger "$tmp/dagger-from" 2>&1)
[[ $? == 0 ]] || fail "dagger FROM a model row: $out"
grep -q "job-2/0-gpm_mid/gpm_mid.ckpt" "$tmp/dagger-from/specs/round-1.yaml" ||
  fail "dagger FROM a model row: round 1 does not post-train from its gpm_mid"
out=$(SHARED=$shared FROM=$tmp DRY_RUN=1 WLA3_BIN_DIR=$bin \
  "$repo/deploy/experiments/closed-loop.sh" dagger "$tmp/dagger-from-nothing" 2>&1)
[[ $? == 1 && $out == *"has no gpm_mid stage folder"* ]] || fail "FROM without stages: $out"
# tables.py combine: the rows of several runs' tables in one, a later file's record of
# the same run and seed replacing an earlier one's, with the mean over seeds.
rec() {  # rec RUN SEED STANDARD
  printf '{"run": "%s", "seed": %s, "variant": "%s", "g1_training_episodes": 648, "per_setting": {"standard": %s, "spatial": 0.1, "illumination": 0.2, "background": 0.3}, "macro_spatial_illumination_background": 0.2, "fit": 0.5, "episodes": 240, "open_loop_joint_rmse_rad": 0.04}' "$1" "$2" "$1" "$3"
}
echo "[$(rec baseline 1 0.8), $(rec lara 1 0.4)]" > "$tmp/a.json"
echo "[$(rec lara 1 0.6), $(rec lara 2 0.5), $(rec baseline 2 0.7)]" > "$tmp/b.json"
out=$(python3 "$repo/deploy/experiments/tables.py" combine "$tmp" combined "$tmp/a.json" "$tmp/b.json" 2>&1)
[[ $? == 0 && -f $tmp/combined.json ]] || fail "tables.py combine: $out"
grep -qF '| baseline | 1, 2 | **75.0** (80.0, 70.0) |' "$tmp/combined.md" ||
  fail "tables.py combine: no baseline mean over seeds 1, 2: $(cat "$tmp/combined.md")"
grep -qF '| lara | 1, 2 | **55.0** (60.0, 50.0) |' "$tmp/combined.md" ||
  fail "tables.py combine: lara's seed 1 is not the later file's: $(cat "$tmp/combined.md")"
out=$("$repo/deploy/experiments/closed-loop.sh" nonsense "$tmp/x" 2>&1)
[[ $? == 2 && $out == *usage* ]] || fail "an unknown mode: $out"
((fails == 0)) && echo "experiment specs: ok"
exit $((fails > 0))
