# The TriMule workspace study (pkm-dyn sweep trimule_workspace; README, "Design sweeps").
# From each point of a 9 x 9 grid (0.3 m apart) over x_A, y_A at z_A = 0.75 m (the height of the
# paper's Eq. 11 circle, whose centre is the grid's), a cycloidal circle of radius 0.05 m in the x-y
# plane at 0.5 m/s and 5 m/s^2 path acceleration; the grid reaches past the workspace (the URDF's
# 1.8 m limb stroke), so its edge shows as points not run. The base
# pivot of limb 1 (B1, y = -0.555 m in Table 1) moves by -10 %, 0 and +10 %: a geometric change,
# so each case re-assembles its home. pkm_dyn/sweep/study.py documents every key.
name: trimule_workspace
description: trimule
level: exact
samples: 101
parameters:
  - name: B1_y_scale
    urdf: "joint[name=L1_U1].origin.xyz[1]"
    scale: [0.9, 1.0, 1.1]
trajectories:
  grid:
    center: [0.0, -0.145, 0.75]
    axes: [0, 1]
    ranges:
      - {start: -1.2, stop: 1.2, count: 9}
      - {start: -1.345, stop: 1.055, count: 9}
  motion: {type: circle, law: cycloidal, radius_m: 0.05, speed_m_s: 0.5, acceleration_m_s2: 5.0}
