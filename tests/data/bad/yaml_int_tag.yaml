# expect: cannot read 'fifty' as int
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - creep: {dq: !!int "fifty", duration: 1 h}
