# The enveloping preset with the gains python -m jaxcr.tune configs/tune_enveloping.yaml found
# (tuned on seed 100; README "Tuning"). Regenerate: that command, then copy
# results/tune_enveloping/tuned.yaml here. Run: python -m jaxcr.experiment configs/table3_enveloping_tuned.yaml
# tuned by python -m jaxcr.tune (config digest 78c8c9e68d28)
name: table3_enveloping_tuned
seed: 0
rounds: 1000
precision: float64
chunk_size: 1000         # one part: the engine's queue ends (its slow tail) once, not 4 times
scenario:
  kind: box
  r_tar: 0.12
  target_length: 0.5
  invalid_starts: resample   # redraw targets that overlap the arm at C0 (valid starts)
  box:
    x:
    - 0.2
    - 0.4
    y:
    - -0.2
    - 0.2
    z:
    - 0.3
    - 0.4
  axis_angle:
  - 0.5235987755982988
  - 1.0471975511965976
  delivery_bends:
  - -0.2
  - 0.0
  - 0.2
  grid:
    x: 5
    y: 5
    z: 3
    axis_angle: 1
c0:
- 0.05
- 0.05
- 0.05
- 0.15
- -0.05
- 0.15
- 0.0
- 0.2
c0_perturbation: 0.0
robot: {}
preset: enveloping
options: {}
params: {}
variants:
- name: with_posture
  options: {}
  params:
    k_atto: 2.0
    k_cgap: 364.5694480106505
    k_cenv: 7.478651863781346
    k_cerr: 2405.720954048783
    k_coff: 375.49725266730434
    k_canchor: 794.4158293757869
    lm_damping: 0.016366602803459446
engine:
  chunk_steps: 8
  compilation_cache: true
  cpu_fma: false
trajectories:
  rounds: []
  variants: []
limits:
  memory_gib: 4.0
distributed:
  cpus_per_shard: 1.0
  gpus_per_shard: 0.0
  retries: 2
paper: {}
