# expect: YAML syntax error
triaxlab: 1
material:
	- miho
