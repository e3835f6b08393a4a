# Ablation of the enveloping preset (ours): each ingredient removed alone, plus the
# planner forms that lost (the paper's fields with our posture potential, capsule or
# sphere obstacles, and our field-based caging attempt), all on the Table 3 targets.
# Run: python -m jaxcr.experiment configs/enveloping_ablation.yaml
#      python experiments/beyond_table.py results/enveloping_ablation
name: enveloping_ablation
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
c0: [0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2]
preset: enveloping
params: {k_atto: 2.0}
variants:
  - {name: enveloping}
  - {name: gradient_not_gauss_newton, options: {objective: hinge}}
  - {name: no_gradient_switch, params: {gd_step: 1.0e9}}
  - {name: backtrack_no_slide, options: {step_control: backtrack}}
  - {name: cap_only, options: {step_control: cap}}
  - {name: gap_stop_test, options: {stop_test: gap}}
  - {name: no_anchor, params: {k_canchor: 0.0}}
  - {name: no_clearance_term, params: {k_cclr: 0.0}}
  - {name: no_wrap_term, params: {k_cenv: 0.0}}
  - {name: no_plane_term, params: {k_coff: 0.0}}
  - {name: no_relaxation, params: {relax_step: 1.0e9}}
  # the paper's planner (paper_best) with one form of ours each
  - {name: paper_best_capped, preset: paper_best, params: {k_atto: 2.0, max_joint_step: 0.03}}
  - {name: paper_best_potential_posture, preset: paper_best,
     options: {posture_form: potential}, params: {k_atto: 2.0, max_joint_step: 0.03}}
  - {name: physical_capsule, preset: physical, options: {repulsion_distance: capsule},
     params: {k_atto: 2.0}}
  - {name: physical_sphere, preset: physical, options: {repulsion_distance: sphere},
     params: {k_atto: 2.0}}
  - {name: physical_backtrack, preset: physical, options: {step_control: backtrack},
     params: {k_atto: 2.0}}
  # our field-based caging attempt: IAPF fields on the key points (wrap circle, plane
  # offset, gap closing), posture potential, capsule repulsion, backtracking, encircled stop
  - {name: caging_fields, preset: paper_best,
     options: {attraction_point: circle, posture_form: potential, repulsion_distance: capsule,
               step_control: backtrack, stop_test: encircled, caging_fields: "on"},
     params: {dt: 0.003, k_atto: 10.0, k_gap: 50.0, k_offset: 500.0, k_wrap: 50.0,
              max_joint_step: 0.03, wrap_scale: 0.95}}
engine: {cpu_fma: false}
