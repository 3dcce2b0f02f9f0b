# expect: 'strain_rate_below' can never end a strain_rate stage
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {strain_rate_below: 1e-8 1/s}}
  - creep: {dq: 10 kPa, duration: 10 min}
