triaxlab_study: 1
name: creep-vs-pressure-and-I0
description: >
  Creep strain after 300 s at half the drained quasi-static capacity, against cell
  pressure (0.1 kPa to 1 MPa, log) and I0. The step q moves with the pressure
  (zip), so every case loads the sand to the same stress ratio.
protocol: creep_base.yaml
vary:
  zip:
    initial.cell_pressure: [100, 316.2, 1000, 3162, 10000, 31620, 100000, 316200, 1000000]
    stages[0].creep.q: [304, 961.3, 3040, 9613, 30400, 96130, 304000, 961300, 3040000]
  material.I0: {log: [4e-9, 4e-5], num: 5}
