#!/usr/bin/env bash
# make train-v2: from an empty folder to models/cpu-v2.safetensors, labels
# included. Every stage resumes where it stopped (label shards, imitation
# checkpoints), so the command may be stopped and run again any number of
# times; with V2_SAVED it continues from a snapshot (`scripts/train-v2.sh
# snapshot`: manifests, logs, the stage record and the latest checkpoint of
# each round) copied there from another machine.
#
# Stages (docs/imitation.md):
#   1. labels/    the planner (lookahead defaults) labels its own episodes
#   2. round0/    a network of 8 yaws learns them
#   3. dagger1/   the round-0 network rolls out half the steps, the planner labels every state
#   4. round1/    it learns both label sets, from round 0's weights
#   5. models/cpu-v2.safetensors is the better of round 0's and round 1's
#                 best networks (DAgger need not help; the tuning episodes decide)
#   6. value-labels/  lookahead-learned's proposers (the network's and
#                 cross-correlation's best position per yaw, IoU + AD, fast
#                 physics) label their own episodes
#   7. value/     cpu-v2's value stream learns what the next 3 placements
#                 add; its last network is models/cpu-v2-value.safetensors
#
# stages.csv records the wall time of every stage run (stage, seconds,
# done or stopped, when, host): a stage recorded done is skipped, a label
# set is made (again, on a fresh machine) only while a stage after it still
# needs it, and the sum of the seconds is the compute the pipeline has cost.
# Stop it with Ctrl-C, or `kill -TERM -- -PGID` when it runs in the
# background (where SIGINT is ignored), to have the time so far recorded;
# SIGKILL loses only the running stage's time, never its work.
#
# Sizes (environment variables) and their defaults:
#   V2_LABEL_EPISODES (350), V2_UPDATES0 (2000), V2_DAGGER_EPISODES (150),
#   V2_UPDATES1 (2000), V2_VALUE_EPISODES (240), V2_VALUE_UPDATES (1200),
#   V2_EVAL_EPISODES (20, rounds 0 and 1's tuning episodes), V2_DIR (runs/v2),
#   V2_SAVED (runs/train-v2-saved), V2_MODELS (models: where cpu-v2.safetensors and
#   cpu-v2-value.safetensors go), DRYSTACK (target/release/drystack).
set -euo pipefail
cd "$(dirname "$0")/.."
D=${DRYSTACK:-target/release/drystack}
RUN=${V2_DIR:-runs/v2}
SAVED=${V2_SAVED:-runs/train-v2-saved}
LABEL_EPISODES=${V2_LABEL_EPISODES:-350}
UPDATES0=${V2_UPDATES0:-2000}
DAGGER_EPISODES=${V2_DAGGER_EPISODES:-150}
UPDATES1=${V2_UPDATES1:-2000}
VALUE_EPISODES=${V2_VALUE_EPISODES:-240}
VALUE_UPDATES=${V2_VALUE_UPDATES:-1200}
EVAL_EPISODES=${V2_EVAL_EPISODES:-20}
MODELS=${V2_MODELS:-models}

mkdir -p "$RUN"
stamp() { echo "[$(date -u +%H:%M:%S)] $*"; }

STAGES="$RUN/stages.csv"
done_stage() { grep -q "^$1,[0-9]*,done," "$STAGES" 2>/dev/null; }

# scripts/train-v2.sh snapshot: copies what a fresh checkout needs to go on
# (small files only: no label shards) into $SAVED (runs/train-v2-saved/) to carry to another machine.
if [ "${1:-}" = snapshot ]; then
    for labels in labels dagger1 value-labels; do
        if [ -f "$RUN/$labels/manifest.json" ]; then
            mkdir -p "$SAVED/$labels"
            cp "$RUN/$labels/manifest.json" "$SAVED/$labels/"
        fi
    done
    for round in round0 round1 value; do
        [ -d "$RUN/$round/checkpoints" ] || continue
        rm -rf "${SAVED:?}/$round"
        mkdir -p "$SAVED/$round"
        for f in config.json baselines.json log.csv learning_curve.png best.safetensors; do
            [ -f "$RUN/$round/$f" ] && cp "$RUN/$round/$f" "$SAVED/$round/"
        done
        # The value's product is its last network, not its best evaluation.
        [ "$round" = value ] && [ -f "$RUN/$round/last.safetensors" ] &&
            cp "$RUN/$round/last.safetensors" "$SAVED/$round/"
        # A round recorded done is never resumed: its checkpoint (weights
        # and Adam's moments, 6 MB) stays behind.
        done_stage "$round" && continue
        latest=$(ls "$RUN/$round"/checkpoints/ckpt-*.safetensors 2>/dev/null | tail -1)
        if [ -n "$latest" ]; then
            mkdir -p "$SAVED/$round/checkpoints"
            cp "$latest" "$SAVED/$round/checkpoints/"
        fi
    done
    for f in stages.csv cpu-v2.safetensors; do
        if [ -f "$RUN/$f" ]; then
            mkdir -p "$SAVED"
            cp "$RUN/$f" "$SAVED/"
        fi
    done
    stamp "snapshot of $RUN in $SAVED"
    exit 0
fi

# A round's folder starts from its committed state when there is one.
restore() {
    local round=$1
    if [ ! -f "$RUN/$round/config.json" ] && [ -f "$SAVED/$round/config.json" ]; then
        stamp "restoring $round from $SAVED/$round"
        mkdir -p "$RUN/$round"
        cp -r "$SAVED/$round/." "$RUN/$round/"
    fi
}

# The stage record: a fresh checkout goes on from the committed one.
if [ ! -f "$STAGES" ]; then
    if [ -f "$SAVED/stages.csv" ]; then
        cp "$SAVED/stages.csv" "$STAGES"
    else
        echo "stage,seconds,outcome,finished_utc,host" >"$STAGES"
    fi
fi
current=""
started=0
record() { echo "$current,$((SECONDS - started)),$1,$(date -u +%Y-%m-%dT%H:%M:%SZ),$HOSTNAME" >>"$STAGES"; }
begin() {
    current=$1
    started=$SECONDS
    shift
    stamp "$*"
}
finish() {
    record done
    current=""
}
# A stage stopped by a signal or an error keeps the time it ran.
trap '[ -z "$current" ] || record stopped' EXIT
trap 'exit 130' INT TERM

# imitate ROUND UPDATES LABELS [INIT [OPTIONS...]]: trains to UPDATES,
# resuming if it can (a resumed run keeps its own settings).
imitate() {
    local round=$1 updates=$2 labels=$3 init=${4:-}
    shift $(($# < 4 ? $# : 4))
    restore "$round"
    if ls "$RUN/$round"/checkpoints/ckpt-*.safetensors >/dev/null 2>&1; then
        "$D" imitate --labels "$labels" --out "$RUN/$round" --updates "$updates" --resume
    elif [ -n "$init" ]; then
        "$D" imitate --labels "$labels" --out "$RUN/$round" --updates "$updates" --init "$init" "$@"
    else
        "$D" imitate --labels "$labels" --out "$RUN/$round" --updates "$updates" "$@"
    fi
}

# A label set is needed while a stage that learns from it is not done.
if ! done_stage round0 || ! done_stage round1; then
    begin labels "1/7 labels: $LABEL_EPISODES teacher episodes into $RUN/labels"
    "$D" label --out "$RUN/labels" --episodes "$LABEL_EPISODES"
    finish
fi

if ! done_stage round0; then
    begin round0 "2/7 round 0: $UPDATES0 updates on the teacher's labels"
    imitate round0 "$UPDATES0" "$RUN/labels" "" --eval-episodes "$EVAL_EPISODES"
    finish
fi

if ! done_stage round1; then
    begin dagger1 "3/7 DAgger labels: $DAGGER_EPISODES episodes rolled out half by round 0's network"
    restore round0
    "$D" label --out "$RUN/dagger1" --episodes "$DAGGER_EPISODES" --seed 2000000 \
        --rollout "$RUN/round0/best.safetensors" --teacher-share 0.5
    finish

    begin round1 "4/7 round 1: $UPDATES1 updates on both label sets, from round 0's weights"
    # Round 1's teacher and evaluation episodes are round 0's: its
    # baselines need not be measured again.
    restore round1
    if [ ! -f "$RUN/round1/baselines.json" ] && [ -f "$RUN/round0/baselines.json" ]; then
        mkdir -p "$RUN/round1"
        cp "$RUN/round0/baselines.json" "$RUN/round1/"
    fi
    imitate round1 "$UPDATES1" "$RUN/labels,$RUN/dagger1" "$RUN/round0/best.safetensors" \
        --eval-episodes "$EVAL_EPISODES"
    finish
fi

# A round's best evaluation, IoU_30 + 0.3 AD_30 on the tuning episodes: the
# measure by which imitate keeps best.safetensors.
best_score() {
    awk -F, 'NR > 1 && $7 != "" { s = $7 + 0.3 * $8; if (s > b) b = s } END { printf "%.6f", b + 0 }' \
        "$RUN/$1/log.csv"
}
if ! done_stage ship; then
    begin ship "5/7 choosing between round 0's and round 1's best networks"
    restore round0
    restore round1
    s0=$(best_score round0)
    s1=$(best_score round1)
    if awk -v a="$s1" -v b="$s0" 'BEGIN { exit !(a > b) }'; then ship=round1; else ship=round0; fi
    stamp "5/7 shipping $ship's best network as $MODELS/cpu-v2.safetensors (IoU + 0.3 AD: round 0 $s0, round 1 $s1)"
    cp "$RUN/$ship/best.safetensors" "$RUN/cpu-v2.safetensors"
    cp "$RUN/cpu-v2.safetensors" "$MODELS/cpu-v2.safetensors"
    finish
fi

if ! done_stage value; then
    # The value learns from the network stage 5 chose, whether or not
    # models/ holds it on this checkout.
    [ -f "$RUN/cpu-v2.safetensors" ] || cp "$SAVED/cpu-v2.safetensors" "$RUN/"
    begin value-labels "6/7 value labels: $VALUE_EPISODES episodes of lookahead-learned's proposers, fast physics"
    "$D" label --out "$RUN/value-labels" --episodes "$VALUE_EPISODES" --physics fast \
        --proposer both --candidates 1 --ad-weight 1 --planner-network "$RUN/cpu-v2.safetensors"
    finish

    begin value "7/7 value: $VALUE_UPDATES updates of cpu-v2's value stream on what the next 3 placements add"
    imitate value "$VALUE_UPDATES" "$RUN/value-labels" "$RUN/cpu-v2.safetensors" \
        --choice-weight 0 --score-weight 0 --value-weight 1 --value-steps 3 \
        --eval-every "$VALUE_UPDATES" --eval-episodes 1
    cp "$RUN/value/last.safetensors" "$MODELS/cpu-v2-value.safetensors"
    finish
fi

total=$(awk -F, 'NR > 1 { s += $2 } END { print s + 0 }' "$STAGES")
stamp "done in $total s of stage wall time in all ($STAGES): evaluate with  $D evaluate --policy learned,lookahead-learned"
