# expect: expected a whole number from 1 to 1000
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
output: {points_per_decade: 2.5}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
