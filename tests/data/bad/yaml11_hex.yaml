# expect: unknown unit 'x10'
triaxlab: 1
material: miho
initial: {cell_pressure: 0x10}
stages:
  - creep: {dq: 5 kPa, duration: 1 h}
