# expect: unknown unit 'kpaa'; did you mean 'kPa'?
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kpaa}
stages:
  - creep: {dq: 5 kPa, duration: 600 s}
