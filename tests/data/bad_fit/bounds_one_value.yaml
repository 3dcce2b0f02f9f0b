# expect: list of two values
triaxlab_fit: 1
name: bad
material: ../../../examples/synthetic/synthetic_sand.yaml
parameters:
  M: {bounds: [2.9]}
tests:
  - name: creep
    protocol: ../../../examples/synthetic/multistage_creep.yaml
    data: ../../../examples/synthetic/multistage_creep.csv
