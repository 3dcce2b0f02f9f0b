triaxlab: 1
name: creep-24h
description: >
  A drained creep test as a laboratory runs it: Toyoura sand on a 100 mm by 50 mm
  specimen, consolidated from 20 kPa to 100 kPa, sheared at 0.1 mm/min to
  q = 250 kPa, held for 24 hours under a 10 kPa step, then unloaded to q = 0.
material: toyoura
path: drained
initial: {cell_pressure: 20 kPa}
specimen: {height: 100 mm, diameter: 50 mm}
output: {max_interval: 10 min}
stages:
  - consolidate: {to: 100 kPa, duration: 2 h, label: consolidation}
  - strain_rate: {rate: 0.1 mm/min, until: {q: 250 kPa}, label: shear}
  - creep: {dq: 10 kPa, duration: 24 h, label: 24 h creep}
  - strain_rate: {rate: -0.1 mm/min, until: {q: 0 kPa}, label: unloading}
