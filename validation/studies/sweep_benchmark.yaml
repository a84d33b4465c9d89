# The fixed study the benchmark times on 1 and 2 Dask workers (python validation/benchmark.py):
# 24 cycloidal circles of radius 0.05 m from a 4 x 6 grid well inside the TriMule's workspace at
# z_A = 0.75 m, 101 samples each, no parameter varied. Every case runs (none fails fast), so the
# cases cost alike and two workers can share them evenly.
name: sweep_benchmark
description: trimule
level: exact
samples: 101
trajectories:
  grid:
    center: [0.0, -0.145, 0.75]
    axes: [0, 1]
    ranges:
      - {start: -0.3, stop: 0.3, count: 4}
      - {start: -0.45, stop: 0.25, count: 6}
  motion: {type: circle, law: cycloidal, radius_m: 0.05, speed_m_s: 0.5, acceleration_m_s2: 5.0}
