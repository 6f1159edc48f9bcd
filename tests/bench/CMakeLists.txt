# Google Benchmark binaries (not tests: they print figures and assert nothing).
# `pneuma bench` is the one-run, ratio-reporting view of the same kernels.
foreach(b bench_ddp bench_models)
  add_executable(${b} ${b}.cc)
  target_link_libraries(${b} PRIVATE pneuma_control benchmark::benchmark)
  pneuma_warnings(${b})
endforeach()
