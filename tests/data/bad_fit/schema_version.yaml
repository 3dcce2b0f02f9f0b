# expect: unsupported fit schema version
triaxlab_fit: 2
material: miho
parameters: {M: {bounds: [1, 2]}}
tests: []
