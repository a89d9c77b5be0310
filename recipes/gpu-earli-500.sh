#!/usr/bin/env bash
# The EARLI N=500 stage on one GPU: fine-tune the shipped N=500 model with PPO at the paper's
# batch size, far more rollouts than one CPU thread gives in the same minutes.
#
# Inputs:  olistvrp/checkpoints/earli-synthetic-500.pt (the start), this source tree, a Python with
#          torch (CUDA) and numpy; PyVRP for the validation references (a wheel in .whl/ is installed
#          first where the machine has no network).
# Outputs: $RUN (default runs/earli-500-gpu): earli-synthetic-500.pt (the model), state.pt (what
#          --resume continues from), log.jsonl (one line per epoch), curve.png and val/; then `olistvrp evaluate --init-option earli.checkpoint=...`
#          and the studies that use earli-synthetic-500.pt are rerun with the new model.
#
# Every setting can be overridden from the environment; the CPU dry run of the tests uses
#   DEVICE=cpu SIZES=20 MINUTES=0.05 BATCH=4 VAL_N=2 VAL_SECONDS=0.1 INIT= RUN=/tmp/x bash recipes/gpu-earli-500.sh
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
DEVICE="${DEVICE:-cuda}"
SIZES="${SIZES:-500}"
MINUTES="${MINUTES:-8}"          # fits one 10-minute device call with start-up and validation
BATCH="${BATCH:-256}"            # PPO instances per iteration (32 on the CPU)
LR="${LR:-5e-5}"
LAMBDA="${LAMBDA:-1.0}"
VAL_N="${VAL_N:-32}"
VAL_SECONDS="${VAL_SECONDS:-1}"  # PyVRP seconds per validation reference
SEED="${SEED:-0}"
INIT="${INIT-olistvrp/checkpoints/earli-synthetic-500.pt}"
RUN="${RUN:-runs/earli-500-gpu}"

if compgen -G ".whl/*.whl" >/dev/null; then
  "$PYTHON" -m pip install -q --no-index --no-deps --no-compile --target /tmp/olistvrp-site .whl/*.whl
  export PYTHONPATH="/tmp/olistvrp-site${PYTHONPATH:+:$PYTHONPATH}"
fi
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"

"$PYTHON" - "$DEVICE" <<'PY'
import sys, torch
device = sys.argv[1]
if device.startswith("cuda") and not torch.cuda.is_available():
    sys.exit(f"gpu-earli-500: DEVICE={device} but torch {torch.__version__} sees no CUDA device")
print(f"gpu-earli-500: torch {torch.__version__} on {torch.cuda.get_device_name() if device.startswith('cuda') else 'cpu'}")
PY

resume=()
[ -e "$RUN" ] && resume=(--resume)  # a stopped run continues where it stopped
init=()
[ -n "$INIT" ] && [ ${#resume[@]} -eq 0 ] && init=(--init "$INIT")
"$PYTHON" -m olistvrp train --model earli --dataset synthetic --sizes "$SIZES" --minutes "$MINUTES" \
  --batch "$BATCH" --lr "$LR" --lambda "$LAMBDA" --val-n "$VAL_N" --val-seconds "$VAL_SECONDS" --seed "$SEED" --device "$DEVICE" \
  --no-progress --out "$RUN" "${init[@]}" "${resume[@]}"
ls -l "$RUN"
