# The validation suite: every case `pkm-dyn suite` runs (`pkm-dyn suite FILE` runs another file).
# Keys of a case: description (a shipped name, or a path relative to this file), level (exact or
# paper), samples, threshold (every channel's max |residual| / peak must stay below it), and
# optional duration_s and name. pkm_dyn/harness/suite.py reads it.
cases:
  # exact level: both solvers read the same description and agree to round-off; 1e-8 is
  # EXACT_THRESHOLD_REL (pkm_dyn/harness/harness.py says why that bound)
  - {description: trimule, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: trimule_shared_frame, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: trimule_full, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: trimule_loaded, level: exact, samples: 201, threshold: 1.0e-8}
  # the CSV trajectory resampled by its spline at 201 times (its own 751 rows: pkm-dyn validate trimule_csv)
  - {description: trimule_csv, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: tricept, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: three_rps, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: stewart, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: exechon, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: stewart_pose, level: exact, samples: 201, threshold: 1.0e-8}
  - {description: spherical_3rrr, level: exact, samples: 201, threshold: 1.0e-8}
  # paper level on the full TriMule: the paper's simplifications cost 10.3 % of F_a1's peak on
  # this fast circle (README, "The paper-style study"), more than the level's 5 % bound. The
  # verdict pins the shipped trimule_full parameters (pkm_dyn/mechanisms/trimule.py,
  # FullParameters: S-joint bodies 2.3 kg per joint, mass ratio 0.086, socket share 0.35, lead
  # 0.025 m, rotor 5e-5 and screw 7e-5 kg m^2, gravity 9.81 m/s^2) and T = 2 s; the sensitivity
  # study (pkm-dyn validate --level paper --study) shows how the share moves with them. This case
  # holds that share below 12 %, so a change in either solver's handling of the S-joint bodies,
  # the screw drives or the products of inertia shows here. Only the forces decide: the
  # simplified model drops the S-joint bodies, so the reactions at those joints differ by up to
  # their whole (small) moment peaks; the exact-level cases above compare every reaction.
  - {description: trimule_full, level: paper, samples: 201, threshold: 0.12, groups: [forces]}
