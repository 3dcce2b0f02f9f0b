# expect: material is missing
triaxlab: 1
material: {M: 2.0, A0: 1000}
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
