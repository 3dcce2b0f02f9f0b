# expect: has no time column
triaxlab_fit: 1
name: bad
material: ../../../examples/synthetic/synthetic_sand.yaml
parameters:
  M: {bounds: [1.5, 2.9]}
tests:
  - name: creep
    protocol: ../../../examples/synthetic/multistage_creep.yaml
    data: ../../../examples/dobrany/dobrany_CID_50kPa.csv
    columns: {axial_strain: 'epax=dh/h0 [%]'}
