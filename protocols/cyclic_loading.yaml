triaxlab: 1
name: cyclic-loading
description: >
  Drained cyclic triaxial loading of dense Toyoura sand at sigma3 = 100 kPa:
  loading to q = 100 kPa, then five strain-controlled cycles between q = 60 kPa and
  150 kPa at 0.05 %/min, five stress-controlled cycles at 5 kPa/min, and three held
  steps of 10 minutes at each limit. Each leg ends exactly on its limit; the result's
  `cycle` dataset and the stages table number the cycles.
material: toyoura
path: drained
initial: {cell_pressure: 100 kPa}
output: {max_interval: 60 s}
stages:
  - strain_rate: {rate: 0.05 %/min, until: {q: 100 kPa}, label: first loading}
  - cyclic: {cycles: 5, rate: 0.05 %/min, between: {q: [60 kPa, 150 kPa]}, label: strain-controlled cycles}
  - cyclic: {cycles: 5, stress_rate: 5 kPa/min, between: {q: [60 kPa, 150 kPa]}, label: stress-controlled cycles}
  - cyclic: {cycles: 3, hold: 10 min, between: {q: [60 kPa, 150 kPa]}, label: held steps}
