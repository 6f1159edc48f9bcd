problem: chamber-sine
supply: {pc_kPa: 90, pr_kPa: 101.325}
