triaxlab_study: 1
name: rate-effect-three-sands
description: >
  The rate effect of a 10x strain-rate jump against cell pressure for the three
  sands of Table 1 (each with the I0 reading its material file states).
protocol: rate_base.yaml
vary:
  material: [yurakucho, miho, toyoura]
  initial.cell_pressure: {log: [0.1 kPa, 1 MPa], num: 9}
outputs: {plot: q_jump_1}
