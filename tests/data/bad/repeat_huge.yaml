# expect: more than the limit of 100,000
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - repeat: {times: 1000000000, stages: [{creep: {dq: 0 kPa, duration: 1 s}}]}
