#!/usr/bin/env bash
# make train-v2: from an empty folder to models/cpu-v2.safetensors, labels
# included. Every stage resumes where it stopped (label shards, imitation
# checkpoints), so the command may be stopped and run again any number of
# times; on a fresh checkout it continues from the state committed in
# models/v2-run/ (manifests, logs and the latest checkpoint of each round).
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
# Sizes (environment variables) and their defaults:
#   V2_LABEL_EPISODES (700), V2_UPDATES0 (8000), V2_DAGGER_EPISODES (150),
#   V2_UPDATES1 (4000), V2_VALUE_EPISODES (240), V2_VALUE_UPDATES (1200),
#   V2_DIR (runs/v2), DRYSTACK (target/release/drystack).
set -euo pipefail
cd "$(dirname "$0")/.."
D=${DRYSTACK:-target/release/drystack}
RUN=${V2_DIR:-runs/v2}
SAVED=models/v2-run
LABEL_EPISODES=${V2_LABEL_EPISODES:-700}
UPDATES0=${V2_UPDATES0:-8000}
DAGGER_EPISODES=${V2_DAGGER_EPISODES:-150}
UPDATES1=${V2_UPDATES1:-4000}
VALUE_EPISODES=${V2_VALUE_EPISODES:-240}
VALUE_UPDATES=${V2_VALUE_UPDATES:-1200}

mkdir -p "$RUN"
stamp() { echo "[$(date -u +%H:%M:%S)] $*"; }

# scripts/train-v2.sh snapshot: copies what a fresh checkout needs to go on
# (small files only: no label shards) into models/v2-run/ for committing.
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
        mkdir -p "$SAVED/$round/checkpoints"
        for f in config.json baselines.json log.csv learning_curve.png best.safetensors; do
            [ -f "$RUN/$round/$f" ] && cp "$RUN/$round/$f" "$SAVED/$round/"
        done
        latest=$(ls "$RUN/$round"/checkpoints/ckpt-*.safetensors 2>/dev/null | tail -1)
        [ -n "$latest" ] && cp "$latest" "$SAVED/$round/checkpoints/"
    done
    stamp "snapshot of $RUN in $SAVED"
    exit 0
fi

# A round's folder starts from its committed state when there is one.
restore() {
    local round=$1
    if [ ! -d "$RUN/$round/checkpoints" ] && [ -d "$SAVED/$round/checkpoints" ]; then
        stamp "restoring $round from $SAVED/$round"
        mkdir -p "$RUN/$round"
        cp -r "$SAVED/$round/." "$RUN/$round/"
    fi
}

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

stamp "1/7 labels: $LABEL_EPISODES teacher episodes into $RUN/labels"
"$D" label --out "$RUN/labels" --episodes "$LABEL_EPISODES"

stamp "2/7 round 0: $UPDATES0 updates on the teacher's labels"
imitate round0 "$UPDATES0" "$RUN/labels"

stamp "3/7 DAgger labels: $DAGGER_EPISODES episodes rolled out half by round 0's network"
"$D" label --out "$RUN/dagger1" --episodes "$DAGGER_EPISODES" --seed 2000000 \
    --rollout "$RUN/round0/best.safetensors" --teacher-share 0.5

stamp "4/7 round 1: $UPDATES1 updates on both label sets, from round 0's weights"
imitate round1 "$UPDATES1" "$RUN/labels,$RUN/dagger1" "$RUN/round0/best.safetensors"

# A round's best evaluation, IoU_30 + 0.3 AD_30 on the tuning episodes: the
# measure by which imitate keeps best.safetensors.
best_score() {
    awk -F, 'NR > 1 && $7 != "" { s = $7 + 0.3 * $8; if (s > b) b = s } END { printf "%.6f", b + 0 }' \
        "$RUN/$1/log.csv"
}
s0=$(best_score round0)
s1=$(best_score round1)
if awk -v a="$s1" -v b="$s0" 'BEGIN { exit !(a > b) }'; then ship=round1; else ship=round0; fi
stamp "5/7 shipping $ship's best network as models/cpu-v2.safetensors (IoU + 0.3 AD: round 0 $s0, round 1 $s1)"
cp "$RUN/$ship/best.safetensors" models/cpu-v2.safetensors

stamp "6/7 value labels: $VALUE_EPISODES episodes of lookahead-learned's proposers, fast physics"
"$D" label --out "$RUN/value-labels" --episodes "$VALUE_EPISODES" --physics fast \
    --proposer both --candidates 1 --ad-weight 1 --planner-network models/cpu-v2.safetensors

stamp "7/7 value: $VALUE_UPDATES updates of cpu-v2's value stream on what the next 3 placements add"
imitate value "$VALUE_UPDATES" "$RUN/value-labels" models/cpu-v2.safetensors \
    --choice-weight 0 --score-weight 0 --value-weight 1 --value-steps 3 \
    --eval-every "$VALUE_UPDATES" --eval-episodes 1
cp "$RUN/value/last.safetensors" models/cpu-v2-value.safetensors
stamp "done: evaluate them with  $D evaluate --policy learned,lookahead-learned"
