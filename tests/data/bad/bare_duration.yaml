# expect: duration: a bare number has no unit: write '600 s', '600 min' or '600 h'
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - creep: {dq: 5 kPa, duration: 600}
