# expect: missing required key 'rate'
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
