# expect: law unified and viscous: false contradict each other
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
model: {law: unified, viscous: false}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
