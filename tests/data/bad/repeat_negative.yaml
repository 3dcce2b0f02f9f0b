# expect: 'times' must be a whole number of at least 1
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - repeat: {times: -2, stages: [{creep: {dq: 1 kPa, duration: 1 s}}]}
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
