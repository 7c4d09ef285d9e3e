#!/usr/bin/env bash
# Reproduces the shipped top-down model (agorp/weights/agorp_cpu_topdown.pt) on 2 CPU cores:
# data, crop stage, person detector, the temporal half fitted to the model's own detections,
# release. Every stage resumes: re-run the script after an interruption (datagen resumes by
# itself; a training stage with --resume when its last.pt exists).
# Usage: scripts/train_topdown.sh [DATA_DIR] [RUN_DIR]   (defaults /work/data, /work/runs)
set -euo pipefail
DATA=${1:-/work/data}
RUNS=${2:-/work/runs}
AGORP=${AGORP:-.venv/bin/agorp}
PY=${PY:-.venv/bin/python}
mkdir -p "$DATA" "$RUNS"

train() {  # train OUT INIT ARGS...: a new run (started with the INIT flags), or resumed if it has a last.pt
  local out=$1 init=$2; shift 2
  if [[ -f "$out/last.pt" ]]; then
    "$AGORP" train --out "$out" --resume --no-progress "$@"  # a finished run returns at once
  else
    # shellcheck disable=SC2086
    "$AGORP" train --out "$out" --no-progress $init "$@"
  fi
}

for s in 7 8; do  # two 16,000-frame sets of 320x240 RGB-D renders (about 7 min each)
  name=img16k; [[ $s == 8 ]] && name=img16k_b
  "$AGORP" datagen --out "$DATA/$name" --frames 16000 --seed $s --width 320 --height 240 --workers 2 --no-progress
done
# 1. the image half on 128x96 person crops from the true boxes, jittered (about 45 min)
train "$RUNS/crop" "--init-temporal agorp/weights/agorp_cpu_temporal.pt" --data "$DATA/img16k" "$DATA/img16k_b" --config crop --stage crop --epochs 3 \
  --batch-size 16 --lr 1e-3 --seed 0 --threads 2 --workers 1 --val-max-batches 50
# 2. the person detector on the whole frame, starting from the crop stage's model (about 13 min)
train "$RUNS/detector" "--init-model $RUNS/crop/best.pt" --data "$DATA/img16k" "$DATA/img16k_b" --config crop --stage detector --epochs 1 \
  --batch-size 16 --lr 2e-3 --seed 0 --threads 2 --workers 1 --val-max-batches 50
"$PY" -m agorp.training.release "$RUNS/detector/best.pt" "$RUNS/topdown_image.pt"
# 3. the OATT + TCN fitted to this detector's outputs on the train and val frames (about 20 min)
[[ -f "$RUNS/detections_img16k.npz" ]] || "$PY" -m agorp.training.file_detections \
  --checkpoint "$RUNS/topdown_image.pt" --data "$DATA/img16k" --out "$RUNS/detections_img16k.npz" --threads 2
train "$RUNS/temporal_ft" "--init-model agorp/weights/agorp_cpu_temporal.pt" --data "$DATA/img16k" \
  --config crop --stage temporal --epochs 3 --batch-size 16 --lr 2e-4 --seed 0 --threads 2 --window-stride 4 \
  --detections "$RUNS/detections_img16k.npz"
# 4. a second, slower epoch of the detector (it ran beside step 3 here, one thread each; about 15 min)
train "$RUNS/detector2" "--init-model $RUNS/detector/best.pt" --data "$DATA/img16k" "$DATA/img16k_b" \
  --config crop --stage detector --epochs 1 --batch-size 16 --lr 5e-4 --seed 1 --threads 1 --workers 1 \
  --val-max-batches 50
# 5. release: detector + crop model of step 4, the fitted temporal half of step 3, the detector's
#    score threshold chosen on val for F1 (DETECTOR_THRESHOLD, see the README): the shipped model
"$PY" -m agorp.training.release "$RUNS/detector2/best.pt" "$RUNS/topdown_v1.pt" \
  --temporal-from "$RUNS/temporal_ft/best.pt" --detector-threshold "${DETECTOR_THRESHOLD:-0.4}"
# 5b. the intention stage on this release's own depth-fused skeletons (cameras like the cells':
#     img_wide2, 12,000 frames with 55-80 deg cameras, about 8 min with 2 workers), then the release
#     with that TCN: the shipped model (about 15 min for the pipeline's skeletons + 14 min training)
"$AGORP" datagen --out "$DATA/img_wide2" --frames 12000 --seed 10 --width 320 --height 240 --workers 2 \
  --fovy-deg 55 80 --no-progress
"$AGORP" train-intention --checkpoint "$RUNS/topdown_v1.pt" --data "$DATA/img_wide2" \
  --out "$RUNS/intention" --epochs 20 --synthetic 10000 $([[ -f "$RUNS/intention/last.pt" ]] && echo --resume)
"$PY" -m agorp.training.release "$RUNS/topdown_v1.pt" "$RUNS/topdown_v2.pt" \
  --intention-from "$RUNS/intention/best.pt"
# 5c. the image half fine-tuned from that release: 3 more crop-stage epochs on img16k and a third
#     16,000-frame set (about 7 min of datagen, 58 min of training sharing the cores), then the
#     release with that image half and everything else of step 5b: the shipped model
"$AGORP" datagen --out "$DATA/img16k_c" --frames 16000 --seed 11 --width 320 --height 240 --workers 2 --no-progress
train "$RUNS/crop_ft" "--init-model $RUNS/topdown_v2.pt" --data "$DATA/img16k" "$DATA/img16k_c" --config crop \
  --stage crop --epochs 3 --batch-size 16 --lr 5e-4 --seed 1 --threads 2 --workers 1 --val-max-batches 50
"$PY" -m agorp.training.release "$RUNS/topdown_v2.pt" "$RUNS/topdown_v3.pt" --image-from "$RUNS/crop_ft/best.pt"
# 5d. two more crop-stage epochs with img_wide2's training split too (Adam 2e-4, x0.1 for the second;
#     about 29 min), the release with that image half and the flip test (the image stage averages
#     each crop with its mirror image), the intention stage again on that release's own skeletons
#     (about 11 min for the pipeline's skeletons + 4 min training), and the release with that TCN
train "$RUNS/crop_ft2" "--init-model $RUNS/crop_ft/best.pt" --data "$DATA/img16k" "$DATA/img16k_c" \
  "$DATA/img_wide2" --config crop --stage crop --epochs 2 --batch-size 16 --lr 2e-4 --seed 2 --threads 2 \
  --workers 1 --val-max-batches 50
"$PY" -m agorp.training.release "$RUNS/topdown_v3.pt" "$RUNS/topdown_v4.pt" --image-from "$RUNS/crop_ft2/best.pt" \
  --flip-test
"$AGORP" train-intention --checkpoint "$RUNS/topdown_v4.pt" --data "$DATA/img_wide2" \
  --out "$RUNS/intention_v4" --epochs 20 --synthetic 10000 --threads 2 \
  $([[ -f "$RUNS/intention_v4/last.pt" ]] && echo --resume)
"$PY" -m agorp.training.release "$RUNS/topdown_v4.pt" "$RUNS/topdown_v5.pt" \
  --intention-from "$RUNS/intention_v4/best.pt"
# 5e. two more crop-stage epochs from 5d's image half, the same data and schedule with seed 3 (about
#     31 min), the release with that image half (the flip test carried over), the intention stage
#     on that release's skeletons (about 13 min) and the release with that TCN: the shipped model
train "$RUNS/crop_ft3" "--init-model $RUNS/crop_ft2/best.pt" --data "$DATA/img16k" "$DATA/img16k_c" \
  "$DATA/img_wide2" --config crop --stage crop --epochs 2 --batch-size 16 --lr 2e-4 --seed 3 --threads 2 \
  --workers 1 --val-max-batches 50
"$PY" -m agorp.training.release "$RUNS/topdown_v5.pt" "$RUNS/topdown_v6.pt" --image-from "$RUNS/crop_ft3/best.pt"
"$AGORP" train-intention --checkpoint "$RUNS/topdown_v6.pt" --data "$DATA/img_wide2" \
  --out "$RUNS/intention_v6" --epochs 20 --synthetic 10000 --threads 2 \
  $([[ -f "$RUNS/intention_v6/last.pt" ]] && echo --resume)
"$PY" -m agorp.training.release "$RUNS/topdown_v6.pt" "$RUNS/topdown_v7.pt" \
  --intention-from "$RUNS/intention_v6/best.pt"
cp "$RUNS/topdown_v7.pt" agorp/weights/agorp_cpu_topdown.pt
# Steps 6-9: the wide-camera candidate, measured and NOT shipped (README, "The loop on AGORP")
# 6. the loop's cameras have a 75 deg field of view, the sets above 42-62 deg: 6,400 frames with
#    60-80 deg cameras (about 3.5 min)
"$AGORP" datagen --out "$DATA/img_wide" --frames 6400 --seed 9 --width 320 --height 240 --workers 2 \
  --fovy-deg 60 80 --no-progress
# 7. the detector one more epoch on img16k and img_wide together (about 25 min)
train "$RUNS/detector_wide" "--init-model $RUNS/topdown_v1.pt" --data "$DATA/img16k" "$DATA/img_wide" \
  --config crop --stage detector --epochs 1 --batch-size 16 --lr 5e-4 --seed 3 --threads 2 --workers 1 \
  --val-max-batches 50
# 8. the temporal half one epoch on the first release's outputs on img_wide, every camera seen
#    through the canonical focal length fy = H (OattConfig.canonical_focal; about 5 min)
[[ -f "$RUNS/detections_wide.npz" ]] || "$PY" -m agorp.training.file_detections \
  --checkpoint "$RUNS/topdown_v1.pt" --data "$DATA/img_wide" --out "$RUNS/detections_wide.npz" --threads 2
train "$RUNS/temporal_wide_nodc" "--init-model $RUNS/topdown_v1.pt" --data "$DATA/img_wide" --config crop \
  --stage temporal --epochs 1 --batch-size 16 --lr 2e-4 --seed 0 --threads 1 --window-stride 2 \
  --detections "$RUNS/detections_wide.npz" --canonical-focal 1.0
# 9. release the candidate: the detector of step 7 (its crop model is step 1's), the temporal half of step 8
"$PY" -m agorp.training.release "$RUNS/detector_wide/best.pt" "$RUNS/topdown_wide.pt" \
  --temporal-from "$RUNS/temporal_wide_nodc/best.pt" --detector-threshold "${DETECTOR_THRESHOLD:-0.4}"
