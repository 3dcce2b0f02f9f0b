# expect: more than the limit of 2,000,000 a stage
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
output: {max_interval: 1e-9 s}
stages:
  - creep: {dq: 5 kPa, duration: 1 h}
