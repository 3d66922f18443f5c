#!/usr/bin/env bash
# ./run demo: the whole chain on LaFAN1: database, fit, export, evaluate (Python), compare
# (C++), a BVH of a reconstruction, and the benchmarks. Called by ./run, which builds first.
set -euo pipefail

usage() {
  cat <<USAGE
usage: ./run demo [--data DIR] [--out DIR] [--iterations N] [--long] [--no-bench] [--reuse]
                  [--full [--full-iterations N]]

  --data DIR      motion capture folder with lafan1/ (default \$LMM_DATA or ../shared/mocap)
  --out DIR       where everything goes (default build/demo)
  --iterations N  training iterations (default 40000: about 13 minutes on 2 cores)
  --long          the longer schedule (200000 iterations, about an hour)
  --no-bench      skip the benchmark suite at the end
  --reuse         keep an existing database and fit in --out instead of recomputing them
  --full          also train the Stepper and the Projector after the fit, store them in model.lmm
                  and model_int8.lmm, print their evaluate-full summary (evaluate_full_*.json), and
                  play the pad scripts in basic and learned mode (play/: BVH, stats, play.png)
  --full-iterations N
                  their training iterations (default: the fit's --iterations)
USAGE
}

DATA_ARGS=()
OUT="${BUILD:-build}/demo"
ITER=40000
DECAY=200
BENCH=1
REUSE=0
FULL=0
FULL_ITER=""
while [ $# -gt 0 ]; do
  case "$1" in
    --data) DATA_ARGS=(--data "$2"); shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --iterations) ITER="$2"; shift 2 ;;
    --long) ITER=200000; DECAY=1000; shift ;;
    --no-bench) BENCH=0; shift ;;
    --reuse) REUSE=1; shift ;;
    --full) FULL=1; shift ;;
    --full-iterations) FULL_ITER="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; echo "demo: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
mkdir -p "$OUT"
step() { printf '\n\033[1m==> %s\033[0m\n' "$*" >&2; }
T0=$(date +%s)

if [ "$REUSE" = 0 ] || [ ! -f "$OUT/db.npz" ]; then
  step "1/6 database: LaFAN1 locomotion takes (walk4, obstacles, multipleActions; subjects 1-4), mirrored, 60 Hz"
  "$PY" -m lmm_train database --demo-takes --mirror "${DATA_ARGS[@]+"${DATA_ARGS[@]}"}" --out "$OUT/db.npz"
fi
if [ "$REUSE" = 0 ] || [ ! -f "$OUT/fit/checkpoint.pt" ]; then
  step "2/6 fit: $ITER iterations (lr decay 0.99 every $DECAY)"
  T1=$(date +%s)
  "$PY" -m lmm_train fit "$OUT/db.npz" --out "$OUT/fit" --iterations "$ITER" --decay-every "$DECAY"
  echo "fit took $(( $(date +%s) - T1 )) s" >&2
fi
EXTRA=()
if [ "$FULL" = 1 ]; then
  FULL_ITER="${FULL_ITER:-$ITER}"
  for NET in stepper projector; do
    if [ "$REUSE" = 0 ] || [ ! -f "$OUT/$NET/checkpoint.pt" ]; then
      step "full: fit-$NET, $FULL_ITER iterations (lr decay 0.99 every $DECAY)"
      T1=$(date +%s)
      "$PY" -m lmm_train "fit-$NET" "$OUT/db.npz" "$OUT/fit" --out "$OUT/$NET" --iterations "$FULL_ITER" \
        --decay-every "$DECAY"
      echo "fit-$NET took $(( $(date +%s) - T1 )) s" >&2
    fi
    EXTRA+=(--"$NET" "$OUT/$NET")
  done
fi
step "3/6 export: model.lmm (decompressor + x, z) and raw.lmm (x, y)"
"$PY" -m lmm_train export "$OUT/db.npz" "$OUT/fit" --out "$OUT" "${EXTRA[@]+"${EXTRA[@]}"}"
step "4/6 evaluate (trainer, Python)"
"$PY" -m lmm_train evaluate "$OUT/model.lmm" "$OUT/raw.lmm" --json --worst 10 --sliding --figure "$OUT/figure.png" \
  --joints-figure "$OUT/joints.png" > "$OUT/evaluate.json"
"$PY" - "$OUT/evaluate.json" <<'PYEOF'
import json, sys
e = json.load(open(sys.argv[1]))
print(f"joint error (cm): mean {e['mean_joint_error_cm']:.3f}, p99 {e['p99_joint_error_cm']:.3f}, "
      f"p99.9 {e['p999_joint_error_cm']:.3f}, max {e['max_joint_error_cm']:.2f}; rotation mean "
      f"{e['mean_rotation_error_deg']:.2f} deg; foot sliding in contact {e['foot_sliding_cm_s']:.2f} cm/s "
      f"(the data: {e['data_foot_sliding_cm_s']:.2f}); ratio {e['compression_ratio']:.2f}x")
print("the 10 worst frames (clip, frame, joint, error):")
for r in e["worst_frames"]:
    print(f"  {r['error_cm']:7.2f} cm  {r['clip']}, frame {r['frame']}, {r['joint']}")
j = max(e["per_joint"], key=lambda r: r["p99_cm"])
print(f"joint with the largest p99: {j['joint']} ({j['p99_cm']:.2f} cm; every joint in joints.png)")
PYEOF
step "5/6 compare (runtime, C++)"
# The same figures from the runtime's own decode (tests/python/test_compare.py holds the two equal).
"$LMM_BIN" compare "$OUT/model.lmm" "$OUT/raw.lmm" --json --worst 10 > "$OUT/compare.json"
"$LMM_BIN" compare "$OUT/model.lmm" "$OUT/raw.lmm" > "$OUT/compare.txt"
head -5 "$OUT/compare.txt"
step "int8: post-training quantisation of the same decompressor (first layer kept float32; --all-int8 for all)"
"$PY" -m lmm_train quantise "$OUT/model.lmm" "$OUT/model_int8.lmm"
"$LMM_BIN" compare "$OUT/model_int8.lmm" "$OUT/raw.lmm" --json > "$OUT/compare_int8.json"
"$PY" -c "import json,sys; e=json.load(open(sys.argv[1])); print(f\"int8: mean {e['mean_joint_error_cm']:.3f}, p99 {e['p99_joint_error_cm']:.3f}, p99.9 {e['p999_joint_error_cm']:.3f}, max {e['max_joint_error_cm']:.2f} cm, {e['ns_per_pose_batch256']:.0f} ns per pose (batch 256, {e['kernel_path']})\")" "$OUT/compare_int8.json"
if [ "$FULL" = 1 ]; then
  step "full: evaluate-full (stepper rollout, projector accuracy), float32 and int8"
  for M in model model_int8; do
    "$PY" -m lmm_train evaluate-full "$OUT/$M.lmm" "$OUT/raw.lmm" --json > "$OUT/evaluate_full_$M.json"
    echo "$M.lmm:"
    "$PY" - "$OUT/evaluate_full_$M.json" <<'PYEOF'
import json, sys
e = json.load(open(sys.argv[1]))
for r in e["stepper"]:
    if r["starts"]:
        print(f"  stepper {r['frames_ahead']:2d} frames: mean {r['mean_cm']:.3f}, p99 {r['p99_cm']:.3f}, "
              f"max {r['max_cm']:.2f} cm ({r['starts']} rollouts)")
for r in e["projector"]:
    print(f"  projector, noise {r['noise_std']:.1f} std: {r['hit_rate'] * 100:.1f}% within 1 cm of the nearest "
          f"frame, misses {r['miss_mean_cm']:.2f} cm; distance {r['projected_distance']:.3f} "
          f"(nearest {r['nearest_distance']:.3f})")
PYEOF
  done
fi
if [ "$FULL" = 1 ]; then
  step "full: lmm play, the pad scripts of tools/scripts/ in basic and learned mode (BVH, stats, play.png)"
  "$PY" "$ROOT_DIR/bench/play.py" --lmm "$LMM_BIN" --raw "$OUT/raw.lmm" --model "$OUT/model.lmm" \
    --int8 "$OUT/model_int8.lmm" --out "$OUT/play" | sed -n '/^| script/,/^$/p'
fi
step "6/6 a reconstructed clip as BVH"
"$LMM_BIN" decompress "$OUT/model.lmm" --clip 0 --out "$OUT/clip0_reconstructed.bvh"
"$LMM_BIN" decompress "$OUT/model.lmm" --clip 0 --raw "$OUT/raw.lmm" --out "$OUT/clip0_original.bvh"
if [ "$BENCH" = 1 ] && [ -x "$ROOT_DIR/run" ]; then
  step "benchmarks (quick)"
  "$ROOT_DIR/run" bench --quick --model "$OUT/model.lmm" --raw "$OUT/raw.lmm" --int8 "$OUT/model_int8.lmm"
fi
echo >&2
echo "demo finished in $(( $(date +%s) - T0 )) s; outputs in $OUT (figure.png, joints.png, fit/loss.png, *.bvh, evaluate.json)" >&2
