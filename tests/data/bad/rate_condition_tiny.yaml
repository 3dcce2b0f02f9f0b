# expect: must lie between 1e-20 and 1000 1/s
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - creep: {dq: 5 kPa, until: {strain_rate_below: 1e-300 1/s}}
