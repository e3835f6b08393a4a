#!/usr/bin/env bash
# Every number and figure in README.md and docs/MODEL.md, regenerated from scratch
# (about 10 minutes on 2 CPU cores). Run from the repository root:
#     bash experiments/reproduce.sh
set -euo pipefail
cd "$(dirname "$0")/.."
run() { out="$1"; shift; rm -rf "results/$out"; python -m jaxcr.experiment "$@" --out "results/$out" --quiet; }

run table3            configs/table3.yaml                                   # README Table 3, paper_best
run table3_seed1      configs/table3.yaml --set seed=1                      # same, another seed
run table3_literal    configs/table3_literal.yaml                           # README Table 3, literal
run table3_physical   configs/table3.yaml --set preset=physical             # README, collision-aware
run table3_f32        configs/table3.yaml --set precision=float32           # MODEL.md precision
run table3_physical_f32 configs/table3.yaml --set preset=physical --set precision=float32
run table2            configs/table2.yaml
run planar            configs/planar.yaml
run planar_016        configs/planar_016.yaml
run sweep             configs/sweep.yaml                                    # MODEL.md sweep table

python experiments/sweep_table.py results/sweep > results/sweep/sweep_table.md
python experiments/compare_runs.py results/table3 results/table3_f32 > results/table3_f32/agreement.txt
python experiments/compare_runs.py results/table3_physical results/table3_physical_f32 \
  > results/table3_physical_f32/agreement.txt

# the figures embedded in README.md (a few small PNGs are committed under docs/figures/)
python -m jaxcr.figures results/table3 --out results/table3/figures
python -m jaxcr.figures results/planar --out results/planar/figures
mkdir -p docs/figures
cp results/table3/figures/table3.png results/table3/figures/outcomes.png docs/figures/
cp results/planar/figures/fig_motion_planar_r1.png results/planar/figures/fig10_workspace_planar.png docs/figures/

for d in table3 table3_seed1 table3_literal table3_physical table2 planar planar_016; do
  echo "== results/$d"; cat "results/$d/summary.md"
done
cat results/sweep/sweep_table.md results/table3_f32/agreement.txt results/table3_physical_f32/agreement.txt
