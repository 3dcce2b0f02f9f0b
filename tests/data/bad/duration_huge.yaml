# expect: must lie between 1e-09 and 1e+15 s
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - creep: {dq: 5 kPa, duration: 1e20 s}
