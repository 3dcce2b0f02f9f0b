triaxlab: 1
name: fig3-yurakucho-multistage-creep
description: >
  Multi-stage triaxial creep of loose Yurakucho sand at low effective stress, after
  Towhata et al. (paper, Fig. 3). Assumed sequence, as the paper prints no stage
  details: drained, sigma3 = 10 kPa (a low effective stress of post-liquefaction
  tests); seven deviatoric load steps of 8 kPa, each held 300 s, up to q = 56 kPa,
  which is 92 % of the drained quasi-static capacity M sigma3/(1 - M/3) = 60.9 kPa
  ("up to near failure"). Each step is carried by q^v at t = 0+ and creeps towards
  the quasi-static reference curve.
material: yurakucho
path: drained
initial: {cell_pressure: 10 kPa}
solver: {accuracy: default}
output: {max_interval: 5 s}
stages:
  - repeat:
      times: 7
      stages:
        - creep: {dq: 8 kPa, duration: 300 s}
