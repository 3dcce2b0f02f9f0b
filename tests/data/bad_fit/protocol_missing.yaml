# expect: protocol file 'nowhere.yaml' not found
triaxlab_fit: 1
name: bad
material: ../../../examples/synthetic/synthetic_sand.yaml
parameters:
  M: {bounds: [1.5, 2.9]}
tests:
  - name: creep
    protocol: nowhere.yaml
    data: ../../../examples/synthetic/multistage_creep.csv
