# expect: expected a mapping (a protocol)
- just
- a list
