problem: joint-1dof
reference: {kind: sine, offset_kPa: 350}
