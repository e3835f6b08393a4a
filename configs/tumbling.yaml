# A tumbling target (ours; docs/MODEL.md "Time, target motion and the hold"): Table 3's
# box of targets, valid starts, each target in a flat spin about a momentum direction drawn
# per round, at 0, 1, 2, 5 and 10 deg/s. After the stop test first holds, the plan must
# keep the target encircled and collision-free for a 5 s hold while it turns (`held`).
# Run: python -m jaxcr.experiment configs/tumbling.yaml   (writes results/tumbling/)
#      python -m jaxcr.figures results/tumbling            (held and time to encircle)
#
# Variants (with posture, K_atto = 2, everywhere):
# * enveloping_rate_<r>: the enveloping preset with three settings for a moving target,
#   chosen on seed 1 (24 rounds at 2 and 5 deg/s; docs/MODEL.md): a 2 cm clearance goal for
#   the caging objective (clr_goal: 0.02 instead of 0.01), a hold that starts only from a
#   cage 5 mm narrower than the target (hold_margin: 0.005) and fields that see the target
#   0.5 s ahead (world.lookahead: 0.5);
# * table3_settings_rate_<r>: the enveloping preset exactly as Table 3 runs it (no
#   lookahead, clr_goal 0.01): at 0 deg/s its time to encircle is Table 3's steps x 0.1 s;
# * paper_best_rate_<r>: the paper's planner (its best reading) in the same world.
name: tumbling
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
  period: 0.1        # s: the planning period T (0.03 rad per period = 0.3 rad/s per joint)
  hold: 5.0          # s: the cage must last this long after the stop test first holds
  nutation: 90.0     # deg: flat spin (the momentum normal to the axis)
  density: 2700.0    # kg/m^3 (mass and momentum only)
variants:
  - {name: enveloping_rate_0, params: {clr_goal: 0.02, hold_margin: 0.005}, world: {tumble_rate: 0.0, lookahead: 0.5}}
  - {name: enveloping_rate_1, params: {clr_goal: 0.02, hold_margin: 0.005}, world: {tumble_rate: 1.0, lookahead: 0.5}}
  - {name: enveloping_rate_2, params: {clr_goal: 0.02, hold_margin: 0.005}, world: {tumble_rate: 2.0, lookahead: 0.5}}
  - {name: enveloping_rate_5, params: {clr_goal: 0.02, hold_margin: 0.005}, world: {tumble_rate: 5.0, lookahead: 0.5}}
  - {name: enveloping_rate_10, params: {clr_goal: 0.02, hold_margin: 0.005}, world: {tumble_rate: 10.0, lookahead: 0.5}}
  - {name: table3_settings_rate_0, world: {tumble_rate: 0.0}}
  - {name: table3_settings_rate_5, world: {tumble_rate: 5.0}}
  - {name: paper_best_rate_0, preset: paper_best, world: {tumble_rate: 0.0}}
  - {name: paper_best_rate_2, preset: paper_best, world: {tumble_rate: 2.0}}
engine: {cpu_fma: false}
trajectories: {rounds: [0, 1], variants: [enveloping_rate_2, enveloping_rate_5]}
