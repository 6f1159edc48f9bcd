problem: chamber-sine
model:
  params_file: params/does_not_exist.yaml
