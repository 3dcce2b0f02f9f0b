triaxlab: 1
name: fig6b-toyoura-tesra
description: >
  Beyond the paper: the Fig. 6b rate jumps on dense Toyoura sand at sigma3 = 400 kPa
  under the tesra law (the unified law's q^s with a viscous stress that fades over a
  decay strain gamma_d = 0.05 %, TESRA viscous-evanescent). The paper classes Toyoura at
  400 kPa as TESRA-viscous and leaves its Fig. 6b jumps "to be studied further"; the
  value of gamma_d is illustrative, not fitted to the paper's data.
material: {base: toyoura, gamma_d: 0.05 %}
model: {law: tesra}
path: drained
initial: {cell_pressure: 400 kPa}
solver: {accuracy: default}
output: {max_interval: 60 s}
stages:
  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 0.5 %}}
  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1.0 %}}
  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 1.5 %}}
  - strain_rate: {rate: 0.0005 %/min, until: {axial_strain: 2.0 %}}
  - strain_rate: {rate: 0.05 %/min, until: {axial_strain: 2.5 %}}
  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 3.0 %}}
