# How good can the enveloping planner (ours) get? The planner objective: encircled and
# collision-free success first, then axis error and steps (jaxcr.objectives.planner_loss).
# Run: python -m jaxcr.tune configs/tune_enveloping.yaml   (writes results/tune_enveloping/)
name: tune_enveloping
precision: float64
chunk_size: 250
scenario: {kind: box, r_tar: 0.12, invalid_starts: resample}
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]
preset: enveloping
variants:
  - {name: with_posture, params: {k_atto: 2.0}}
tune:
  objective: planner
  iterations: 20
  population: 16
  rounds: 128
  seed: 100                         # tuning targets: rounds 128 i .. 128 i + 127 of seed 100
  learning_rate: 0.05
  sigma: 0.1
  weights: {encircled: 1.0, collision_free: 0.5, axis_error: 1.0, steps: 0.1}
  search:
    - {name: k_cgap, low: 20.0, high: 2000.0}
    - {name: k_cenv, low: 0.2, high: 20.0}
    - {name: k_cerr, low: 100.0, high: 10000.0}
    - {name: k_coff, low: 100.0, high: 10000.0}
    - {name: k_canchor, low: 100.0, high: 10000.0}
    - {name: lm_damping, low: 0.003, high: 0.3}
  evaluation: {seed: 0, rounds: 1000}   # the reported seed, held out from the tuning
