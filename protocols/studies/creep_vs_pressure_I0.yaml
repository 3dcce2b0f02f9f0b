triaxlab_study: 1
name: creep-vs-pressure-and-I0
description: >
  Creep strain after 300 s at half the drained quasi-static capacity, against cell
  pressure (0.1 kPa to 1 MPa, log) and I0. The step q moves with the pressure
  (zip), so every case loads the sand to the same stress ratio.
protocol: creep_base.yaml
vary:
  zip:
    initial.cell_pressure: [100 Pa, 316.2 Pa, 1 kPa, 3.162 kPa, 10 kPa, 31.62 kPa, 100 kPa, 316.2 kPa, 1 MPa]
    stages[0].creep.q: [304 Pa, 961.3 Pa, 3.04 kPa, 9.613 kPa, 30.4 kPa, 96.13 kPa, 304 kPa, 961.3 kPa, 3.04 MPa]
  material.I0: {log: [4e-9, 4e-5], num: 5}
