# A free-floating servicer (ours; docs/MODEL.md "A free-floating servicer"): Table 3's box
# of targets (static), valid starts, the enveloping planner with posture (K_atto = 2), the
# arm mounted on a base that floats with zero momentum, over base-to-arm mass ratios.
# Run: python -m jaxcr.experiment configs/floating_base.yaml   (writes results/floating_base/)
#      python -m jaxcr.figures results/floating_base            (held/encircled and attitude vs ratio)
#
# Variants:
# * fixed: the base held (the paper's world, today's rows);
# * ignore_ratio_<m>: a free base of m times the arm's mass (about 2.7 kg), the planner
#   plans as if it were fixed (reaction: ignore) and suffers the reaction;
# * aware_ratio_<m>: the caging objective's step through the generalized Jacobian
#   (reaction: aware);
# * attitude_ratio_<m>: aware, plus the base-attitude rows (k_attitude 1000): the
#   planner's spare freedom keeps the servicer's attitude still; strong_attitude_20 weighs
#   them ten times more. Both weights were chosen on seed 1 (24 rounds at ratio 20: 100,
#   1000, 10000, 100000; docs/MODEL.md): 1000 halves the attitude change, 10000 keeps it
#   under 2 deg.
name: floating_base
seed: 0
rounds: 1000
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
  - {name: fixed}
  - {name: ignore_ratio_5, world: {base: free, mass_ratio: 5}}
  - {name: ignore_ratio_10, world: {base: free, mass_ratio: 10}}
  - {name: ignore_ratio_20, world: {base: free, mass_ratio: 20}}
  - {name: ignore_ratio_50, world: {base: free, mass_ratio: 50}}
  - {name: ignore_ratio_100, world: {base: free, mass_ratio: 100}}
  - {name: aware_ratio_5, options: {reaction: aware}, world: {base: free, mass_ratio: 5}}
  - {name: aware_ratio_10, options: {reaction: aware}, world: {base: free, mass_ratio: 10}}
  - {name: aware_ratio_20, options: {reaction: aware}, world: {base: free, mass_ratio: 20}}
  - {name: aware_ratio_50, options: {reaction: aware}, world: {base: free, mass_ratio: 50}}
  - {name: aware_ratio_100, options: {reaction: aware}, world: {base: free, mass_ratio: 100}}
  - {name: attitude_ratio_5, options: {reaction: aware}, params: {k_attitude: 1000.0}, world: {base: free, mass_ratio: 5}}
  - {name: attitude_ratio_10, options: {reaction: aware}, params: {k_attitude: 1000.0}, world: {base: free, mass_ratio: 10}}
  - {name: attitude_ratio_20, options: {reaction: aware}, params: {k_attitude: 1000.0}, world: {base: free, mass_ratio: 20}}
  - {name: attitude_ratio_50, options: {reaction: aware}, params: {k_attitude: 1000.0}, world: {base: free, mass_ratio: 50}}
  - {name: attitude_ratio_100, options: {reaction: aware}, params: {k_attitude: 1000.0}, world: {base: free, mass_ratio: 100}}
  - {name: strong_attitude_20, options: {reaction: aware}, params: {k_attitude: 10000.0}, world: {base: free, mass_ratio: 20}}
engine: {cpu_fma: false}
trajectories: {rounds: [0, 1], variants: [fixed, ignore_ratio_20, attitude_ratio_20]}
