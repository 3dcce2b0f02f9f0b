triaxlab: 1
name: creep-300s
description: >
  Base protocol of the creep study: Yurakucho sand, drained, a step to half the
  drained quasi-static capacity at the given cell pressure (q = 0.5 M sigma3 /
  (1 - M/3) = 3.04 sigma3), held 300 s.
material: yurakucho
initial: {cell_pressure: 10 kPa}
stages:
  - creep: {q: 30.4 kPa, duration: 300 s}
