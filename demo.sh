#!/usr/bin/env bash
# ./run demo: the main job, end to end. Called by ./run (which builds first).
set -euo pipefail
if [ "${1:-}" = "--help" ]; then
  echo "usage: ./run demo"
  echo "  writes a model with the trainer's test exporter and describes it with 'lmm info'"
  exit 0
fi
OUT="${LMM_DEMO_OUT:-$BUILD/demo}"
mkdir -p "$OUT"
"$PY" -m lmm_train random-model "$OUT/random.lmm" --frames 1000
"$LMM_BIN" info "$OUT/random.lmm"
