# expect: a creep stage takes one of
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {q: 10 kPa, dq: 10 kPa, duration: 10 min}
