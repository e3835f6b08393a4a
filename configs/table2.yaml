# Table 2 of the paper: the fixed spatial targets P1-P3, with and without the posture field.
# rounds is left out: the table2 scenario always has its 3 targets (round 0-2 = P1-P3).
name: table2
seed: 0
precision: float64
chunk_size: 3
scenario: {kind: table2, r_tar: 0.12, target_length: 0.5}
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]
preset: paper_best
variants:
  - {name: with_posture, params: {k_atto: 2.0}}
  - {name: without_posture, params: {k_atto: 0.0}}
trajectories: {rounds: [0, 1, 2], variants: []}   # all variants
