# expect: did you mean 'strain_rate'
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rat: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
