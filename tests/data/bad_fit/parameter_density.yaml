# expect: fixed per specimen
triaxlab_fit: 1
name: bad
material: ../../../examples/synthetic/synthetic_sand.yaml
parameters:
  relative_density: {bounds: [0.2, 0.9]}
tests:
  - name: creep
    protocol: ../../../examples/synthetic/multistage_creep.yaml
    data: ../../../examples/synthetic/multistage_creep.csv
