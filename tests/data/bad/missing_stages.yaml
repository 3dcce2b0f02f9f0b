# expect: missing required key 'stages'
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
