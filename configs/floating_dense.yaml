# The dense check of a free base (ours; README "A free-floating servicer"): the first 30
# rounds of configs/floating_base.yaml's ignore_ratio_5 (the variant the certificate
# flags most) and aware_ratio_20, seed 0, re-planned and checked densely between steps.
# Run: python -m jaxcr.experiment configs/floating_dense.yaml --out results/floating_dense
#      python experiments/dense_check.py results/floating_dense --rounds 30
name: floating_dense
seed: 0
rounds: 30
precision: float64
chunk_size: 250
scenario:
  kind: box
  r_tar: 0.12
  target_length: 0.5
  invalid_starts: resample   # valid starts: targets that overlap the arm at C0 are redrawn
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]      # spatial C0 (Section 4.2.2)
preset: enveloping
params: {k_atto: 2.0}
world:
  base_size: 1.0       # m: the cubic base's side (the arm at the centre of its top face)
  link_density: 2700.0 # kg/m^3: aluminium links
  link_wall: 0.003     # m: the links' tube wall
variants:
  - {name: ignore_ratio_5, world: {base: free, mass_ratio: 5}}
  - {name: aware_ratio_20, options: {reaction: aware}, world: {base: free, mass_ratio: 20}}
engine: {cpu_fma: false}
