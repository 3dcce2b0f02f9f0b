# expect: a stage is a mapping with one key
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - {creep: {dq: 1 kPa, duration: 1 s}, relaxation: {duration: 1 s}}
