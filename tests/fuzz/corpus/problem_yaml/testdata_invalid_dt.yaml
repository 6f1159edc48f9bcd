problem: chamber-sine
horizon:
  N: 100
  dt: -1
