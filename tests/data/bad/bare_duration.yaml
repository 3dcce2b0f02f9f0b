# expect: duration: a bare number has no unit: write it with one, e.g. '600 s'
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - creep: {dq: 5 kPa, duration: 600}
