# expect: YAML syntax error
triaxlab: 1
material: miho
  initial: {cell_pressure: 50 kPa}
