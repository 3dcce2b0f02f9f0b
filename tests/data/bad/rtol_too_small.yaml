# expect: must lie between 1e-14 and 0.1
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
solver: {rtol: 1e-20}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
