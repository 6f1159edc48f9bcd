problem: chamber-sine
horizon: {dt: 1.0e308, N: 10}
