# What prediction buys (ours): the enveloping planner at 5 deg/s flat spin, its fields
# seeing the target 0, 0.1, 0.5 and 2 s ahead (world.lookahead); otherwise as
# configs/tumbling.yaml's enveloping_rate_5.
# Run: python -m jaxcr.experiment configs/tumbling_prediction.yaml
name: tumbling_prediction
seed: 0
rounds: 250
precision: float64
chunk_size: 250
scenario: {kind: box, r_tar: 0.12, target_length: 0.5, invalid_starts: resample}
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]
preset: enveloping
params: {k_atto: 2.0, clr_goal: 0.02, hold_margin: 0.005}
world: {period: 0.1, hold: 5.0, nutation: 90.0, tumble_rate: 5.0}
variants:
  - {name: lookahead_0, world: {lookahead: 0.0}}
  - {name: lookahead_0.1, world: {lookahead: 0.1}}
  - {name: lookahead_0.5, world: {lookahead: 0.5}}
  - {name: lookahead_2, world: {lookahead: 2.0}}
engine: {cpu_fma: false}
