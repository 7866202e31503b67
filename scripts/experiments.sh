#!/usr/bin/env bash
# Runs the paper's experiment set in the simulated cell for several seeds and writes the
# per-experiment table (e_gp cm, e_gr deg, SS, D_P cm, D_R deg, Q_G) as CSV and Markdown.
#
#   scripts/experiments.sh [OUT_DIR] [SEEDS]      (defaults: out/experiments, "1 2 3 4 5")
#   FLOWGRASP=path/to/flowgrasp EXPERIMENTS="model_free:sizes:normal ..." scripts/experiments.sh
#
# An experiment is GRAPH:SCENE:LIGHTING (graphs/GRAPH.yaml with --set cell.scene=SCENE
# --set cell.lighting=LIGHTING --set cell.seed=N). The paper's set: sizes for both
# approaches, shapes for the model-free one, low light for both.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/experiments}
seeds=${2:-"1 2 3 4 5"}
bin=${FLOWGRASP:-target/release/flowgrasp}
experiments=${EXPERIMENTS:-"model_free:sizes:normal model_free:shapes:normal model_free:sizes:low model_based:sizes:normal model_based:sizes:low"}
mkdir -p "$out"
for e in $experiments; do
  IFS=: read -r graph scene lighting <<<"$e"
  for seed in $seeds; do
    log="$out/${graph}_${scene}_${lighting}_seed${seed}.jsonl"
    echo "== $graph scene=$scene lighting=$lighting seed=$seed -> $log" >&2
    "$bin" run "graphs/$graph.yaml" --set cell.scene="$scene" --set cell.lighting="$lighting" \
      --set cell.seed="$seed" --report "${log%.jsonl}.report.json" >"$log" || echo "   run failed (exit $?)" >&2
  done
done
python3 scripts/grasp_table.py "$out" >"$out/summary.md"
echo "wrote $out/summary.md and $out/summary.csv" >&2
