triaxlab: 1
name: quickstart
description: >
  Drained triaxial compression of dense Miho sand at sigma3 = 50 kPa: loading at
  0.0625 %/min with two strain-rate jumps (x10 up, back down), a one-hour creep at
  the reached stress plus 10 kPa, a 30-minute relaxation, and reloading.
material: miho
path: drained
initial: {cell_pressure: 50 kPa}
solver: {accuracy: default}
model: {viscous: true}
output: {max_interval: 30 s}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 1.0 %}}
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1.5 %}}
  - creep: {dq: 10 kPa, duration: 1 h}
  - relaxation: {duration: 30 min}
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 3 %}}
