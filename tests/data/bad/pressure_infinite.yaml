# expect: is not a finite number
triaxlab: 1
material: miho
initial: {cell_pressure: 1e400 kPa}
stages:
  - creep: {dq: 5 kPa, duration: 600 s}
