#!/usr/bin/env bash
# Every number and figure in README.md and docs/MODEL.md, regenerated from scratch.
# Run from the repository root:
#     bash experiments/reproduce.sh            # everything (about 90 minutes on 2 CPU cores)
#     bash experiments/reproduce.sh paper      # only the paper's tables (about 10 minutes)
#     bash experiments/reproduce.sh beyond     # only "Beyond the paper" (over an hour)
#     bash experiments/reproduce.sh tune       # only "Tuning" (about 30 minutes; not in "all")
set -euo pipefail
cd "$(dirname "$0")/.."
run() { out="$1"; shift; rm -rf "results/$out"; python -m jaxcr.experiment "$@" --out "results/$out" --quiet; }
what="${1:-all}"

if [ "$what" = all ] || [ "$what" = paper ]; then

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
cp results/table3/figures/summary.png docs/figures/table3.png
cp results/table3/figures/outcomes.png docs/figures/
cp results/planar/figures/fig_motion_planar_r1.png results/planar/figures/fig10_workspace_planar.png docs/figures/

for d in table3 table3_seed1 table3_literal table3_physical table2 planar planar_016; do
  echo "== results/$d"; cat "results/$d/summary.md"
done
cat results/sweep/sweep_table.md results/table3_f32/agreement.txt results/table3_physical_f32/agreement.txt
fi

if [ "$what" = all ] || [ "$what" = beyond ]; then
# README "Beyond the paper": each preset on three seeds, the enveloping preset's Table 3,
# its ablation, the other scenarios, robustness to C0, and the caging ceiling
for s in 0 1 2; do run beyond_s$s configs/beyond.yaml --set seed=$s; done
for s in 0 1 2; do run table3_enveloping_s$s configs/table3_enveloping.yaml --set seed=$s; done
run enveloping_ablation configs/enveloping_ablation.yaml
for s in 0 1; do
  run table3_enveloping_r016_s$s configs/table3_enveloping.yaml --set scenario.r_tar=0.16 --set seed=$s
done
run table3_enveloping_keep configs/table3_enveloping.yaml --set scenario.invalid_starts=keep
run table3_enveloping_L03 configs/table3_enveloping.yaml --set scenario.target_length=0.3
run table3_enveloping_L10 configs/table3_enveloping.yaml --set scenario.target_length=1.0
run table3_enveloping_c0pert configs/table3_enveloping.yaml --set c0_perturbation=0.05
run table2_enveloping  configs/table2.yaml --set preset=enveloping
run planar_enveloping  configs/planar.yaml --set preset=enveloping
run planar_016_enveloping configs/planar_016.yaml --set preset=enveloping
run enveloping_plans   configs/table3_enveloping.yaml --set rounds=2 --set chunk_size=2 \
  --set 'trajectories.rounds=[0,1]' --set 'trajectories.variants=[with_posture]'
python -m jaxcr.figures results/enveloping_plans --animate > /dev/null
cp results/enveloping_plans/figures/fig_motion_with_posture_r0.png docs/figures/enveloping_plan_r0.png
cp results/enveloping_plans/figures/fig_motion_with_posture_r0.gif docs/figures/enveloping_plan_r0.gif
python experiments/ceiling.py --n 200 --planner results/table3_enveloping_s0
python experiments/ceiling.py --n 200 --planner results/table3_enveloping_keep
python experiments/dense_check.py results/table3_enveloping_s1 --rounds 200

python experiments/beyond_table.py results/beyond_s0 results/beyond_s1 results/beyond_s2
python experiments/beyond_table.py results/table3_enveloping_s0 results/table3_enveloping_s1 \
  results/table3_enveloping_s2 results/table3_enveloping_keep results/table3_enveloping_r016_s0 \
  results/table3_enveloping_r016_s1 results/table3_enveloping_L03 results/table3_enveloping_L10 \
  results/table3_enveloping_c0pert results/table2_enveloping results/planar_enveloping \
  results/planar_016_enveloping
python experiments/beyond_table.py results/enveloping_ablation
fi

if [ "$what" = tune ]; then
# README "Tuning": every tune writes results/<name>/ (evaluation.md: start vs tuned, seed 0)
for c in tune_paper_best tune_paper_best_with_posture tune_physical tune_enveloping; do
  rm -rf "results/$c"; python -m jaxcr.tune "configs/$c.yaml" --quiet
done
python experiments/tune_report.py results/tune_paper_best results/tune_paper_best_with_posture \
  results/tune_physical
cat results/tune_enveloping/evaluation.md
for s in 0 1 2; do run table3_enveloping_tuned_s$s configs/table3_enveloping_tuned.yaml --set seed=$s; done
for s in 0 1; do
  run table3_enveloping_tuned_r016_s$s configs/table3_enveloping_tuned.yaml --set seed=$s --set scenario.r_tar=0.16
done
python experiments/beyond_table.py results/table3_enveloping_tuned_s0 \
  results/table3_enveloping_tuned_s1 results/table3_enveloping_tuned_s2 \
  results/table3_enveloping_tuned_r016_s0 results/table3_enveloping_tuned_r016_s1
python experiments/bptt_gradients.py
# CMA-ES against PGPE (needs pip install -e '.[cmaes]')
python experiments/cmaes_compare.py configs/tune_paper_best_with_posture.yaml \
  --pgpe results/tune_paper_best_with_posture
fi
