# How the base-attitude weight was chosen (ours; docs/MODEL.md "A free-floating servicer"):
# on the development seed 1, 24 rounds of Table 3's box (valid starts), a free base of 20
# times the arm's mass, the enveloping planner through the generalized Jacobian, with
# k_attitude 100, 1000, 10000 and 100000. configs/floating_base.yaml uses 1000 and 10000.
# Run: python -m jaxcr.experiment configs/floating_attitude_sweep.yaml
#      python experiments/floating_table.py results/floating_attitude_sweep
name: floating_attitude_sweep
seed: 1
rounds: 24
precision: float64
chunk_size: 250
scenario: {kind: box, r_tar: 0.12, target_length: 0.5, invalid_starts: resample}
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]
preset: enveloping
params: {k_atto: 2.0}
world: {base: free, mass_ratio: 20}
variants:
  - {name: att_100, options: {reaction: aware}, params: {k_attitude: 100.0}}
  - {name: att_1000, options: {reaction: aware}, params: {k_attitude: 1000.0}}
  - {name: att_10000, options: {reaction: aware}, params: {k_attitude: 10000.0}}
  - {name: att_100000, options: {reaction: aware}, params: {k_attitude: 100000.0}}
engine: {cpu_fma: false}
