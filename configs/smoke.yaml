# An end-to-end check of the whole pipeline (box scenario, short plans): 20-50 s on 2 CPU
# cores, nearly all of it compiling. With 150 steps the paper's planner without the
# posture field (mean 209 steps on Table 3) stops at the step limit: its 0 % is that
# limit, not a fault. For a run that pre-grasps, use configs/table3_enveloping.yaml.
name: smoke
seed: 0
rounds: 16
precision: float64
chunk_size: 8
scenario: {kind: box, r_tar: 0.12}
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]
preset: paper_best
options: {max_steps: 150}
variants:
  - {name: with_posture, params: {k_atto: 2.0}}
  - {name: without_posture, params: {k_atto: 0.0}}
trajectories: {rounds: [0, 1], variants: []}
