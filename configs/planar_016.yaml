# Planar runs (Section 4.2.1, Figure 13): r_tar = 0.16 m, three targets in the x-z plane
# (one per delivery-segment bend, see scenarios.planar_targets), axis along y.
# The paper's planar runs use no posture field (k_atto = 0). r_tar = 0.12 m (Figure 12) is
# configs/planar.yaml.
name: planar_016
seed: 0
precision: float64
chunk_size: 3
scenario: {kind: planar, r_tar: 0.16, target_length: 0.5, delivery_bends: [-0.2, 0.0, 0.2]}
c0: [0.0, -0.2, 0.0, 0.15, 0.0, 0.15, 0.0, 0.2]       # planar C0 (Section 4.2.1)
preset: paper_best
variants:
  - {name: planar, params: {k_atto: 0.0}}
trajectories: {rounds: [0, 1, 2], variants: [planar]}
