# Beyond the paper: each preset on the Table 3 targets (posture field on, K_atto = 2).
# Run: python -m jaxcr.experiment configs/beyond.yaml   (writes results/beyond/)
#      python experiments/beyond_table.py results/beyond   (the README table)
name: beyond
seed: 0
rounds: 1000
precision: float64
chunk_size: 1000
scenario:
  kind: box
  r_tar: 0.12
  target_length: 0.5
  invalid_starts: resample   # redraw targets that overlap the arm at C0 (valid starts)
  box: {x: [0.2, 0.4], y: [-0.2, 0.2], z: [0.3, 0.4]}
  axis_angle: [0.5235987755982988, 1.0471975511965976]   # [pi/6, pi/3]
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]      # spatial C0 (Section 4.2.2)
preset: paper_best
variants:
  - {name: literal, preset: literal, params: {k_atto: 2.0}}
  - {name: paper_best, preset: paper_best, params: {k_atto: 2.0}}
  - {name: physical, preset: physical, params: {k_atto: 2.0}}
  - {name: enveloping, preset: enveloping, params: {k_atto: 2.0}}
engine: {cpu_fma: false}
