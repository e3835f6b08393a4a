# A drifting target (ours; docs/MODEL.md "Time, target motion and the hold"): Table 3's box
# of targets, valid starts, each target's centre drifting at a constant speed in a
# direction drawn per round (uniform on the sphere), no tumble; a 5 s hold after the stop
# test first holds. Settings as configs/tumbling.yaml's enveloping_rate_<r> variants.
# Run: python -m jaxcr.experiment configs/drifting.yaml   (writes results/drifting/)
name: drifting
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
world: {period: 0.1, hold: 5.0, lookahead: 0.5}
variants:
  - {name: drift_0mm, world: {drift_speed: 0.0}}
  - {name: drift_2mm, world: {drift_speed: 0.002}}
  - {name: drift_5mm, world: {drift_speed: 0.005}}
  - {name: drift_10mm, world: {drift_speed: 0.01}}
  - {name: drift_20mm, world: {drift_speed: 0.02}}
engine: {cpu_fma: false}
