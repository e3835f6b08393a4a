# Table 3 with every open choice read as printed (preset literal).
# Run: python -m jaxcr.experiment configs/table3_literal.yaml   (writes results/table3_literal/)
name: table3_literal
seed: 0
rounds: 1000
precision: float64
chunk_size: 1000         # one part: the engine's queue ends (its slow tail) once, not 4 times
scenario:
  kind: box
  r_tar: 0.12
  target_length: 0.5
  box: {x: [0.2, 0.4], y: [-0.2, 0.2], z: [0.3, 0.4]}
  axis_angle: [0.5235987755982988, 1.0471975511965976]   # [pi/6, pi/3]
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]      # spatial C0 (Section 4.2.2)
robot: {}
preset: literal
options: {}
params: {}
variants:
  - {name: with_posture, params: {k_atto: 2.0}}
  - {name: without_posture, params: {k_atto: 0.0}}
engine: {cpu_fma: false}   # slots, chunk_steps, cpu_devices, compilation_cache: see config.Engine
trajectories: {rounds: [], variants: []}
paper:   # the paper's Table 3, row labels as the prose reads them (docs/PAPER.md); shown only
         # for a run of Table 3's scenario (config.paper_applies)
  with_posture: {success_rate: 0.978, axis_error: 0.16029, steps: 113.16}
  without_posture: {success_rate: 0.726, axis_error: 0.51197, steps: 208.75}
