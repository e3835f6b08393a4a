# A tumbling target and a free-floating servicer together (ours; docs/MODEL.md "A
# free-floating servicer" and "Time, target motion and the hold"): Table 3's box of
# targets, valid starts, each target in a flat spin at 0, 2 or 5 deg/s, a 5 s hold after
# the stop test first holds (`held`), and the arm on a fixed base or on a free base of 20
# times its mass, planned through the generalized Jacobian (reaction: aware). The
# planner settings are those of configs/tumbling.yaml.
# Run: python -m jaxcr.experiment configs/floating_tumbling.yaml
#      python experiments/moving_table.py results/floating_tumbling
#      python experiments/floating_table.py results/floating_tumbling
name: floating_tumbling
seed: 0
rounds: 500
precision: float64
chunk_size: 250
scenario:
  kind: box
  r_tar: 0.12
  target_length: 0.5
  invalid_starts: resample
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]
preset: enveloping
params: {k_atto: 2.0, clr_goal: 0.02, hold_margin: 0.005}
world:
  period: 0.1
  hold: 5.0
  nutation: 90.0
  lookahead: 0.5
  mass_ratio: 20.0
variants:
  - {name: fixed_rate_0, world: {tumble_rate: 0.0}}
  - {name: fixed_rate_2, world: {tumble_rate: 2.0}}
  - {name: fixed_rate_5, world: {tumble_rate: 5.0}}
  - {name: aware_rate_0, options: {reaction: aware}, world: {base: free, tumble_rate: 0.0}}
  - {name: aware_rate_2, options: {reaction: aware}, world: {base: free, tumble_rate: 2.0}}
  - {name: aware_rate_5, options: {reaction: aware}, world: {base: free, tumble_rate: 5.0}}
engine: {cpu_fma: false}
